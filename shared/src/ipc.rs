//! The two ends of a pipeline hop over iceoryx2: a [`Sender`] (publisher + notifier)
//! and a [`Receiver`] (subscriber + listener), plus start-up cleanup of dead peers.
//!
//! Each hop is a publish-subscribe service of `f64` slices with a fixed user header
//! ([`crate::msg`]) and an event service of the same name: a reader waits as its
//! [`Wait`] says (blocks on the event, polls the subscriber, or polls for a bounded time
//! and then blocks). A sender's slices are as long as its problem needs, fixed when it opens the
//! service; the samples are written in place in shared memory and read in place. All
//! processes open services with the same settings, so any of them may be the first to
//! start.
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use std::fmt::Debug;
use std::time::{Duration, Instant};

/// The iceoryx2 service flavour of every hop: inter-process, shared memory, its ports
/// usable from several threads of a process (the solver's lanes send from their own).
pub type Ipc = ipc_threadsafe::Service;

/// A received message, read in place in shared memory until dropped: its header is
/// `user_header()`, its numbers `payload()`.
pub type Received<H> = Sample<Ipc, [f64], H>;

/// Publishers a service admits: one. A second writer on a hop (a second predictor, a
/// second simulator on the prefix, a rogue) is refused when it opens the service; a
/// killed writer's place is freed by the next process's start-up cleanup.
const MAX_PUBLISHERS: usize = 1;
/// Notifiers an event service admits: the writer, and the solver's wake-up of its own lane.
const MAX_NOTIFIERS: usize = 4;
/// Subscribers a service admits (problem: predictor, solver, monitors).
const MAX_SUBSCRIBERS: usize = 8;
/// Samples a subscriber buffers; a reader that falls behind sees the newest ones.
const BUFFER: usize = 4;

/// A failure of the shared-memory transport (creating ports, loaning, sending).
#[derive(Debug, thiserror::Error)]
#[error("iceoryx2: {what}: {detail}")]
pub struct IpcError {
    what: &'static str,
    detail: String,
}

fn err<E: Debug>(what: &'static str) -> impl FnOnce(E) -> IpcError {
    move |e| IpcError { what, detail: format!("{e:?}") }
}

/// Creates this process's node after removing the stale resources of dead nodes
/// (processes that crashed or were killed), saying on stderr how many there were.
pub fn node(name: &str) -> Result<Node<Ipc>, IpcError> {
    // iceoryx2 warns that it runs on its default configuration; that is intended.
    set_log_level(LogLevel::Error);
    let cleaned = remove_dead_nodes()?;
    if cleaned > 0 {
        eprintln!("{name}: removed the stale resources of {cleaned} dead process(es)");
    }
    let node_name: NodeName = name.try_into().map_err(err("node name"))?;
    NodeBuilder::new().name(&node_name).create::<Ipc>().map_err(err("creating node"))
}

/// Creates `file` (if given) once a process's ports are open, for launch scripts.
pub fn announce_ready(file: Option<&std::path::Path>) -> Result<(), String> {
    match file {
        Some(f) => std::fs::write(f, "ready\n").map_err(|e| format!("{}: {e}", f.display())),
        None => Ok(()),
    }
}

/// Removes the shared-memory resources of nodes whose process died; returns how many.
pub fn remove_dead_nodes() -> Result<usize, IpcError> {
    set_log_level(LogLevel::Error);
    let mut cleaned = 0;
    let listed = Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::<Ipc>::Dead(view) = state
            && view.try_remove_stale_resources().is_ok()
        {
            cleaned += 1;
        }
        CallbackProgression::Continue
    });
    listed.map_err(err("listing nodes"))?;
    Ok(cleaned)
}

/// Whether SIGINT or SIGTERM asked this process to stop.
pub fn stop_requested(node: &Node<Ipc>) -> bool {
    node.wait(Duration::ZERO).is_err()
}

/// Sleeps for `period`, or until SIGINT or SIGTERM asks this process to stop (then
/// `true`): a paced loop's wait between cycles, which a plain sleep of a long period
/// (`--rate 0.006`, 168 s) made deaf to SIGTERM (found by `faults.sh inputs`).
pub fn pause(node: &Node<Ipc>, period: Duration) -> bool {
    let until = Instant::now() + period;
    loop {
        let left = until.saturating_duration_since(Instant::now());
        if left.is_zero() || node.wait(left).is_ok() {
            return stop_requested(node);
        }
        // Any signal cuts the sleep short (SIGCONT after a SIGSTOP too): a stop only if
        // SIGINT or SIGTERM asked for one, else sleep on (faults.sh `stop`).
        if stop_requested(node) {
            return true;
        }
    }
}

/// How long a service that is passing (being removed: its last user just left, or a dead
/// process's resources are being cleaned; made and removed at once by another process) is
/// waited for before its opening fails. A bad-input case of `faults.sh` met one: a
/// service of the same name left by the same case of an earlier run with the same seed.
const PASSING_SERVICE_WAIT: Duration = Duration::from_secs(2);

/// Runs `open` until it gives something other than a passing service's error
/// (`passing`), for at most [`PASSING_SERVICE_WAIT`].
fn opened<T, E>(mut open: impl FnMut() -> Result<T, E>, passing: impl Fn(&E) -> bool) -> Result<T, E> {
    let since = Instant::now();
    loop {
        match open() {
            Err(e) if passing(&e) && since.elapsed() < PASSING_SERVICE_WAIT => {
                std::thread::sleep(Duration::from_millis(10))
            }
            result => return result,
        }
    }
}

fn event(node: &Node<Ipc>, name: &str) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, IpcError> {
    use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError as E};
    let service: ServiceName = name.try_into().map_err(err("service name"))?;
    let open = || {
        node.service_builder(&service)
            .event()
            .max_notifiers(MAX_NOTIFIERS)
            .max_listeners(MAX_SUBSCRIBERS)
            .open_or_create()
    };
    let passing = |e: &E| matches!(e, E::SystemInFlux | E::EventOpenError(EventOpenError::IsMarkedForDestruction));
    opened(open, passing).map_err(err("opening event service"))
}

type PubSub<H> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [f64], H>;

/// What a message header needs: plain data, the same bytes in every process.
pub trait Header: ZeroCopySend + Debug + Default + Copy + 'static {}
impl<H: ZeroCopySend + Debug + Default + Copy + 'static> Header for H {}

fn pubsub<H: Header>(node: &Node<Ipc>, name: &str) -> Result<PubSub<H>, IpcError> {
    use iceoryx2::service::builder::publish_subscribe::{
        PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError as E,
    };
    let service: ServiceName = name.try_into().map_err(err("service name"))?;
    let open = || {
        node.service_builder(&service)
            .publish_subscribe::<[f64]>()
            .user_header::<H>()
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .subscriber_max_buffer_size(BUFFER)
            .history_size(0)
            .enable_safe_overflow(true)
            .open_or_create()
    };
    let passing = |e: &E| {
        matches!(e, E::SystemInFlux | E::PublishSubscribeOpenError(PublishSubscribeOpenError::IsMarkedForDestruction))
    };
    let factory = opened(open, passing).map_err(err("opening publish-subscribe service"))?;
    // Another program may have made the service first, admitting more writers: then
    // nothing keeps a second writer out, and the run ids alone keep runs apart. Said once.
    let writers = factory.static_config().max_publishers();
    if writers > MAX_PUBLISHERS {
        eprintln!(
            "toast: {name} admits {writers} writers (made by another program, not toast-rt): messages of other runs on it are dropped by their run id"
        );
    }
    Ok(factory)
}

/// The writing end of a hop.
pub struct Sender<H: Header> {
    publisher: Publisher<Ipc, [f64], H>,
    notifier: Notifier<Ipc>,
    len: usize,
}

impl<H: Header> Sender<H> {
    /// Opens (or creates) service `name` for writing messages of `len` numbers.
    pub fn open(node: &Node<Ipc>, name: &str, len: usize) -> Result<Self, IpcError> {
        let publisher =
            pubsub::<H>(node, name)?.publisher_builder().initial_max_slice_len(len.max(1)).create().map_err(|e| {
                IpcError {
                    what: "creating publisher",
                    detail: if format!("{e:?}").contains("ExceedsMaxSupportedPublishers") {
                        format!("{name} has a writer already (a second predictor or simulator on this prefix?)")
                    } else {
                        format!("{e:?}")
                    },
                }
            })?;
        let notifier = event(node, name)?.notifier_builder().create().map_err(err("creating notifier"))?;
        Ok(Self { publisher, notifier, len })
    }

    /// Loans a message in shared memory (numbers zeroed, header default), lets `fill`
    /// write its header and numbers in place, sends it and wakes the readers. Returns what
    /// `fill` returned.
    pub fn send<R>(&self, fill: impl FnOnce(&mut H, &mut [f64]) -> R) -> Result<R, IpcError> {
        let uninit = self.publisher.loan_slice_uninit(self.len).map_err(err("loaning a sample"))?;
        let mut sample = uninit.write_from_fn(|_| 0.0);
        let mut header = H::default();
        let r = fill(&mut header, sample.payload_mut());
        *sample.user_header_mut() = header;
        sample.send().map_err(err("sending"))?;
        self.notifier.notify().map_err(err("notifying"))?;
        Ok(r)
    }
}

/// Wakes the readers of a hop without sending (a reader of another thread of the same
/// process re-checks what it holds).
pub struct Waker {
    notifier: Notifier<Ipc>,
}

impl Waker {
    /// Opens (or creates) the event service of hop `name`.
    pub fn open(node: &Node<Ipc>, name: &str) -> Result<Self, IpcError> {
        Ok(Self { notifier: event(node, name)?.notifier_builder().create().map_err(err("creating notifier"))? })
    }

    /// Wakes the hop's readers (a failure only costs the reader its wake-up).
    pub fn wake(&self) {
        let _ = self.notifier.notify();
    }
}

/// How a reader waits for its next message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wait {
    /// Block on the hop's event: no core burnt; a message costs the wake-up (the
    /// scheduler's latency, long where every core is busy).
    #[default]
    Block,
    /// Poll the subscriber for at most this long, then block: a message that comes
    /// within it is taken without a wake-up, and a wait burns a core for at most that
    /// long.
    SpinThenBlock(Duration),
    /// Poll until the message or the deadline: the lowest latency, one core busy.
    Spin,
}

/// The reading end of a hop.
pub struct Receiver<H: Header> {
    subscriber: Subscriber<Ipc, [f64], H>,
    listener: Listener<Ipc>,
    wait: Wait,
}

impl<H: Header> Receiver<H> {
    /// Opens (or creates) service `name` for reading, waiting for messages as `wait` says.
    pub fn open(node: &Node<Ipc>, name: &str, wait: Wait) -> Result<Self, IpcError> {
        let subscriber = pubsub::<H>(node, name)?.subscriber_builder().create().map_err(err("creating subscriber"))?;
        let listener = event(node, name)?.listener_builder().create().map_err(err("creating listener"))?;
        Ok(Self { subscriber, listener, wait })
    }

    /// The next message if one is there, without waiting.
    pub fn try_receive(&self) -> Result<Option<Received<H>>, IpcError> {
        self.subscriber.receive().map_err(err("receiving"))
    }

    /// The next message, waiting at most `timeout` (as the receiver's [`Wait`] says).
    /// `None` when the time is up.
    pub fn receive_within(&self, timeout: Duration) -> Result<Option<Received<H>>, IpcError> {
        let now = Instant::now();
        let deadline = now + timeout;
        let spin_until = match self.wait {
            Wait::Block => now,
            Wait::SpinThenBlock(d) => now + d.min(timeout),
            Wait::Spin => deadline,
        };
        loop {
            if let Some(sample) = self.try_receive()? {
                return Ok(Some(sample));
            }
            let now = Instant::now();
            let left = deadline.saturating_duration_since(now);
            if left.is_zero() {
                return Ok(None);
            }
            if now < spin_until {
                std::hint::spin_loop();
            } else {
                // Wakes on a notification, at the deadline, or on a signal.
                let woke = self.listener.timed_wait(|_| {}, left);
                if woke.is_err() {
                    return self.try_receive();
                }
            }
        }
    }

    /// Like [`receive_within`](Self::receive_within), but if several messages are
    /// waiting, the newest (a reader that fell behind answers only the latest cycle),
    /// and only messages whose header `keep` accepts count: the others (another run's)
    /// are dropped and counted in `dropped`, and never hide this run's newest message,
    /// whichever writer sent last.
    pub fn receive_newest_within_where(
        &self,
        timeout: Duration,
        keep: impl Fn(&H) -> bool,
        dropped: &mut u64,
    ) -> Result<Option<Received<H>>, IpcError> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let Some(first) = self.receive_within(left)? else { return Ok(None) };
            let mut newest = None;
            for sample in std::iter::once(Ok(Some(first))).chain(std::iter::repeat_with(|| self.try_receive())) {
                let Some(sample) = sample? else { break };
                if keep(sample.user_header()) {
                    newest = Some(sample);
                } else {
                    *dropped += 1;
                }
            }
            if newest.is_some() || left.is_zero() {
                return Ok(newest);
            }
        }
    }

    /// Drops every buffered message and pending notification (stale messages of a
    /// previous cycle), returning how many messages there were.
    pub fn drain(&self) -> Result<usize, IpcError> {
        let _ = self.listener.try_wait(|_| {});
        let mut n = 0;
        while self.try_receive()?.is_some() {
            n += 1;
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_passing_service_is_waited_for_and_nothing_else() {
        // Passing twice, then open.
        let mut tries = 0;
        let r: Result<u8, &str> = opened(
            || {
                tries += 1;
                if tries < 3 { Err("passing") } else { Ok(7) }
            },
            |e| *e == "passing",
        );
        assert_eq!((r, tries), (Ok(7), 3));
        // Another error fails at once.
        let mut tries = 0;
        let r: Result<u8, &str> = opened(
            || {
                tries += 1;
                Err("refused")
            },
            |e| *e == "passing",
        );
        assert_eq!((r, tries), (Err("refused"), 1));
        // A service that never passes fails after the wait.
        let since = Instant::now();
        let r: Result<u8, &str> = opened(|| Err("passing"), |e| *e == "passing");
        assert_eq!(r, Err("passing"));
        assert!(since.elapsed() >= PASSING_SERVICE_WAIT);
    }
}
