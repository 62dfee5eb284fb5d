//! Per-hop transport latency of the pipeline's payloads over iceoryx2: a ping-pong
//! between this process and a child, half the round trip per hop, as a distribution.
//!
//! ```text
//! taskset -c 0,1 target/release/transport-latency [--samples 20000] [--load]
//! ```
//! For each payload (ProblemMsg 184 B, WarmStartMsg 13.4 KB, TrajectoryMsg 13.3 KB),
//! the pipeline's own hop (`toast_shared::ipc`: zeroed in-place loan, fields written,
//! event wake-up) against a bare iceoryx2 ping-pong of the same payload type
//! (`send_copy` of a prepared value: the floor), each blocking on events and spinning.
//! `--load` keeps one core busy with a spinning process, as the solver's IPOPT does.

use bytemuck::Zeroable;
use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use std::fmt::Debug;
use std::process::{Child, Command};
use std::time::{Duration, Instant};
use toast_shared::ipc::{Receiver, Sender};
use toast_shared::{ProblemMsg, TrajectoryMsg, WarmStartMsg};

/// The payloads carry their sequence number first.
trait Seq: ZeroCopySend + Zeroable + Copy + Debug + 'static {
    fn seq(&self) -> u64;
    fn set_seq(&mut self, s: u64);
    /// Writes what a real sender writes besides the sequence: a full-length vector.
    fn fill(&mut self);
}

macro_rules! seq {
    ($t:ty, $fill:expr) => {
        impl Seq for $t {
            fn seq(&self) -> u64 {
                self.seq
            }
            fn set_seq(&mut self, s: u64) {
                self.seq = s;
            }
            fn fill(&mut self) {
                $fill(self)
            }
        }
    };
}
seq!(ProblemMsg, |m: &mut ProblemMsg| m.theta.fill(1.0));
seq!(WarmStartMsg, |m: &mut WarmStartMsg| m.w.fill(1.0));
seq!(TrajectoryMsg, |m: &mut TrajectoryMsg| m.w.fill(1.0));

/// One end of a ping-pong: send with sequence `s`, wait for the sample with `s`.
trait End<T> {
    fn send(&self, s: u64);
    fn wait(&self, s: u64);
}

struct Hop<T: Seq> {
    tx: Sender<T>,
    rx: Receiver<T>,
}

impl<T: Seq> End<T> for Hop<T> {
    fn send(&self, s: u64) {
        self.tx
            .send(|m| {
                m.set_seq(s);
                m.fill();
            })
            .expect("send");
    }
    fn wait(&self, s: u64) {
        loop {
            if let Some(m) = self.rx.receive_within(Duration::from_secs(10)).expect("receive") {
                if m.seq() == s {
                    return;
                }
            } else {
                panic!("no answer within 10 s");
            }
        }
    }
}

struct Bare<T: Seq> {
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
    value: Box<T>,
    spin: bool,
}

impl<T: Seq> End<T> for Bare<T> {
    fn send(&self, s: u64) {
        let mut v = *self.value;
        v.set_seq(s);
        self.publisher.send_copy(v).expect("send");
        self.notifier.notify().expect("notify");
    }
    fn wait(&self, s: u64) {
        loop {
            while let Some(m) = self.subscriber.receive().expect("receive") {
                if m.seq() == s {
                    return;
                }
            }
            if self.spin {
                std::hint::spin_loop();
            } else {
                self.listener.timed_wait(|_| {}, Duration::from_secs(10)).expect("wait");
            }
        }
    }
}

fn open<T: Seq>(node: &Node<ipc::Service>, bare: bool, tx: &str, rx: &str, spin: bool) -> Box<dyn End<T>> {
    if !bare {
        return Box::new(Hop {
            tx: Sender::open(node, tx).expect("tx"),
            rx: Receiver::open(node, rx, spin).expect("rx"),
        });
    }
    let pubsub = |name: &str| {
        node.service_builder(&name.try_into().expect("name"))
            .publish_subscribe::<T>()
            .subscriber_max_buffer_size(4)
            .open_or_create()
            .expect("service")
    };
    let event =
        |name: &str| node.service_builder(&name.try_into().expect("name")).event().open_or_create().expect("event");
    let mut value: Box<T> = bytemuck::zeroed_box();
    value.fill();
    Box::new(Bare {
        publisher: pubsub(tx).publisher_builder().create().expect("publisher"),
        subscriber: pubsub(rx).subscriber_builder().create().expect("subscriber"),
        notifier: event(tx).notifier_builder().create().expect("notifier"),
        listener: event(rx).listener_builder().create().expect("listener"),
        value,
        spin,
    })
}

fn names(prefix: &str, bare: bool) -> (String, String) {
    let k = if bare { "bare" } else { "hop" };
    (format!("{prefix}/{k}/ping"), format!("{prefix}/{k}/pong"))
}

fn pong<T: Seq>(prefix: &str, bare: bool, spin: bool, ready: &str) {
    let node = toast_shared::ipc::node("transport-pong").expect("node");
    let (ping, pong) = names(prefix, bare);
    let end = open::<T>(&node, bare, &pong, &ping, spin);
    std::fs::write(ready, "ready").expect("ready file");
    let mut s = 0;
    loop {
        s += 1;
        end.wait(s);
        end.send(s);
    }
}

fn ping<T: Seq>(exe: &str, kind: &str, bare: bool, spin: bool, samples: u64) -> Histogram<u64> {
    let prefix = format!("toast-bench-{}-{kind}-{bare}-{spin}", std::process::id());
    let ready = std::env::temp_dir().join(format!("{prefix}.ready"));
    let mut child = Command::new(exe)
        .args(["--pong", kind, if bare { "bare" } else { "hop" }, if spin { "spin" } else { "block" }, &prefix])
        .arg(&ready)
        .spawn()
        .expect("spawn pong");
    let node = toast_shared::ipc::node("transport-ping").expect("node");
    let (ping, pong) = names(&prefix, bare);
    let end = open::<T>(&node, bare, &ping, &pong, spin);
    while !ready.exists() {
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(50)); // connections settle
    let mut h = Histogram::<u64>::new(3).expect("histogram");
    for s in 1..=samples + 1000 {
        let t = Instant::now();
        end.send(s);
        end.wait(s);
        if s > 1000 {
            h.record(t.elapsed().as_nanos() as u64 / 2).expect("record");
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    let _ = std::fs::remove_file(&ready);
    h
}

fn burn() -> ! {
    loop {
        std::hint::spin_loop();
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("--burn") {
        burn();
    }
    if args.get(1).map(String::as_str) == Some("--pong") {
        let (kind, bare, spin, prefix, ready) = (&args[2], args[3] == "bare", args[4] == "spin", &args[5], &args[6]);
        match kind.as_str() {
            "ProblemMsg" => pong::<ProblemMsg>(prefix, bare, spin, ready),
            "WarmStartMsg" => pong::<WarmStartMsg>(prefix, bare, spin, ready),
            _ => pong::<TrajectoryMsg>(prefix, bare, spin, ready),
        }
        return;
    }
    let value = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).cloned();
    let samples: u64 = value("--samples").map_or(20_000, |s| s.parse().expect("--samples N"));
    let load = args.iter().any(|a| a == "--load");
    let exe = std::env::current_exe().expect("own path").to_string_lossy().into_owned();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut burner: Option<Child> = load.then(|| Command::new(&exe).arg("--burn").spawn().expect("burner"));
    println!(
        "per-hop transport latency (half the round trip), {samples} samples each; {cores} core(s) available; {}",
        if load { "one core kept busy by a spinning process" } else { "no other load" }
    );
    println!(
        "{:<14} {:<6} {:<10} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "payload", "bytes", "transport", "mode", "p50 us", "p90 us", "p99 us", "max us"
    );
    for kind in ["ProblemMsg", "WarmStartMsg", "TrajectoryMsg"] {
        let bytes = match kind {
            "ProblemMsg" => size_of::<ProblemMsg>(),
            "WarmStartMsg" => size_of::<WarmStartMsg>(),
            _ => size_of::<TrajectoryMsg>(),
        };
        for bare in [true, false] {
            for spin in [false, true] {
                let h = match kind {
                    "ProblemMsg" => ping::<ProblemMsg>(&exe, kind, bare, spin, samples),
                    "WarmStartMsg" => ping::<WarmStartMsg>(&exe, kind, bare, spin, samples),
                    _ => ping::<TrajectoryMsg>(&exe, kind, bare, spin, samples),
                };
                let q = |p: f64| h.value_at_quantile(p) as f64 / 1e3;
                println!(
                    "{:<14} {:<6} {:<10} {:>9} {:>9.1} {:>9.1} {:>9.1} {:>9.1}",
                    kind,
                    bytes,
                    if bare { "bare" } else { "toast hop" },
                    if spin { "spin" } else { "blocking" },
                    q(0.5),
                    q(0.9),
                    q(0.99),
                    h.max() as f64 / 1e3
                );
            }
        }
    }
    if let Some(b) = &mut burner {
        let _ = b.kill();
        let _ = b.wait();
    }
}
