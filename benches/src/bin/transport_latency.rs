//! Per-hop transport latency of the pipeline's messages over iceoryx2: a ping-pong
//! between this process and a child, half the round trip per hop, as a distribution.
//!
//! ```text
//! taskset -c 0,1 target/release/transport-latency [--samples 20000] [--load] [--problem rover]
//! ```
//! For each message of the problem (problem, warm start, trajectory: header and numbers
//! of the problem's sizes), the pipeline's own hop (`toast_shared::ipc`: a loan zeroed
//! and filled in place, event wake-up) against a bare iceoryx2 ping-pong of the same
//! slice (`write_from_slice` of a prepared vector: the floor), each blocking on events
//! and spinning; with `--spin-us N` the pipeline's hop also polls for N us before it
//! blocks (the processes' `--spin-us`). `--load` keeps one core busy with a spinning
//! process, as the solver's IPOPT does.
#![forbid(unsafe_code)]

use clap::{Parser, Subcommand};
use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use std::process::{Child, Command};
use std::time::{Duration, Instant};
use toast_planner::{Builtin, Nlp, Problem, ProblemSettings, ProblemTask, Registry};
use toast_shared::Dims;
use toast_shared::ipc::{Header, Receiver, Sender, Wait};
use toast_shared::{ProblemHeader, TrajectoryHeader, WarmStartHeader};

/// Per-hop latency of toast-rt's iceoryx2 messages against bare iceoryx2, blocking and
/// spinning: prints p50, p90, p99 and max of half the round trip per message, in
/// microseconds, and how many cores the process may use.
#[derive(Parser)]
#[command(
    name = "transport-latency",
    version,
    max_term_width = 100,
    after_help = "Example:\n  taskset -c 0,1 transport-latency --load"
)]
struct Cli {
    /// Round trips measured per case (after 1000 not counted).
    #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    samples: u64,
    /// Keep one core busy with a spinning process, as the solver's IPOPT does.
    #[arg(long)]
    load: bool,
    /// Also measure the pipeline's hop polling for this many microseconds before it
    /// blocks (the processes' --spin-us).
    #[arg(long, value_name = "US", value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    spin_us: Option<u64>,
    /// The problem whose message sizes are sent (`toast-solver problems` lists them).
    #[arg(long, default_value = "rover")]
    problem: String,
    #[command(flatten)]
    set: toast_shared::cli::SetArgs,
    #[command(subcommand)]
    role: Option<Role>,
}

/// The child processes (not for users).
#[derive(Subcommand)]
enum Role {
    /// Answers pings.
    #[command(hide = true)]
    Pong { kind: usize, len: usize, bare: bool, mode: Mode, prefix: String, ready: String },
    /// Spins on a core.
    #[command(hide = true)]
    Burn,
}

/// How an end waits: block on events, poll, or poll for some microseconds then block
/// (`toast_shared::ipc::Wait`; the bare transport only blocks or polls).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Mode {
    Block,
    Spin,
    Bounded,
}

/// One end of a ping-pong: send with sequence `s`, wait for the message with `s`.
trait End {
    fn send(&self, s: u64);
    fn wait(&self, s: u64);
}

/// The sequence number of a header.
trait Seq: Header {
    fn seq(&self) -> u64;
    fn set_seq(&mut self, s: u64);
}

macro_rules! seq {
    ($t:ty) => {
        impl Seq for $t {
            fn seq(&self) -> u64 {
                self.seq
            }
            fn set_seq(&mut self, s: u64) {
                self.seq = s;
            }
        }
    };
}
seq!(ProblemHeader);
seq!(WarmStartHeader);
seq!(TrajectoryHeader);

struct Hop<H: Seq> {
    tx: Sender<H>,
    rx: Receiver<H>,
}

impl<H: Seq> End for Hop<H> {
    fn send(&self, s: u64) {
        self.tx
            .send(|h, numbers| {
                h.set_seq(s);
                // What a real sender writes: every number.
                numbers.fill(1.0);
            })
            .expect("send");
    }
    fn wait(&self, s: u64) {
        loop {
            match self.rx.receive_within(Duration::from_secs(10)).expect("receive") {
                Some(m) if m.user_header().seq() == s => return,
                Some(_) => {}
                None => panic!("no answer within 10 s"),
            }
        }
    }
}

struct Bare {
    publisher: iceoryx2::port::publisher::Publisher<toast_shared::ipc::Ipc, [f64], ()>,
    subscriber: iceoryx2::port::subscriber::Subscriber<toast_shared::ipc::Ipc, [f64], ()>,
    notifier: iceoryx2::port::notifier::Notifier<toast_shared::ipc::Ipc>,
    listener: iceoryx2::port::listener::Listener<toast_shared::ipc::Ipc>,
    value: Vec<f64>,
    spin: bool,
}

impl End for Bare {
    fn send(&self, s: u64) {
        let mut sample =
            self.publisher.loan_slice_uninit(self.value.len()).expect("loan").write_from_slice(&self.value);
        sample.payload_mut()[0] = s as f64;
        sample.send().expect("send");
        self.notifier.notify().expect("notify");
    }
    fn wait(&self, s: u64) {
        loop {
            while let Some(m) = self.subscriber.receive().expect("receive") {
                if m.payload()[0] == s as f64 {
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

fn hop<H: Seq>(node: &Node<toast_shared::ipc::Ipc>, tx: &str, rx: &str, len: usize, wait: Wait) -> Box<dyn End> {
    Box::new(Hop::<H> { tx: Sender::open(node, tx, len).expect("tx"), rx: Receiver::open(node, rx, wait).expect("rx") })
}

/// The wait of `mode`, with `spin_us` for the bounded one.
fn wait_of(mode: Mode, spin_us: u64) -> Wait {
    match mode {
        Mode::Block => Wait::Block,
        Mode::Spin => Wait::Spin,
        Mode::Bounded => Wait::SpinThenBlock(Duration::from_micros(spin_us)),
    }
}

fn open(
    node: &Node<toast_shared::ipc::Ipc>,
    kind: usize,
    len: usize,
    bare: bool,
    tx: &str,
    rx: &str,
    wait: Wait,
) -> Box<dyn End> {
    if !bare {
        return match kind {
            0 => hop::<ProblemHeader>(node, tx, rx, len, wait),
            1 => hop::<WarmStartHeader>(node, tx, rx, len, wait),
            _ => hop::<TrajectoryHeader>(node, tx, rx, len, wait),
        };
    }
    let pubsub = |name: &str| {
        node.service_builder(&name.try_into().expect("name"))
            .publish_subscribe::<[f64]>()
            .subscriber_max_buffer_size(4)
            .open_or_create()
            .expect("service")
    };
    let event =
        |name: &str| node.service_builder(&name.try_into().expect("name")).event().open_or_create().expect("event");
    Box::new(Bare {
        publisher: pubsub(tx).publisher_builder().initial_max_slice_len(len).create().expect("publisher"),
        subscriber: pubsub(rx).subscriber_builder().create().expect("subscriber"),
        notifier: event(tx).notifier_builder().create().expect("notifier"),
        listener: event(rx).listener_builder().create().expect("listener"),
        value: vec![1.0; len],
        spin: wait == Wait::Spin,
    })
}

fn names(prefix: &str, bare: bool) -> (String, String) {
    let k = if bare { "bare" } else { "hop" };
    (format!("{prefix}/{k}/ping"), format!("{prefix}/{k}/pong"))
}

/// The answering end: it polls where the pinging end does, else blocks (a bounded
/// pinger's answerer blocks, as a pipeline's other process does: the round trip is one
/// wake-up and one bounded wait).
fn pong(kind: usize, len: usize, bare: bool, mode: Mode, prefix: &str, ready: &str) {
    let node = toast_shared::ipc::node("transport-pong").expect("node");
    let (ping, pong) = names(prefix, bare);
    let wait = if mode == Mode::Spin { Wait::Spin } else { Wait::Block };
    let end = open(&node, kind, len, bare, &pong, &ping, wait);
    std::fs::write(ready, "ready").expect("ready file");
    let mut s = 0;
    loop {
        s += 1;
        end.wait(s);
        end.send(s);
    }
}

fn ping(exe: &str, kind: usize, len: usize, bare: bool, mode: Mode, spin_us: u64, samples: u64) -> Histogram<u64> {
    let prefix = format!("toast-bench-{}-{kind}-{bare}-{mode:?}", std::process::id());
    let ready = std::env::temp_dir().join(format!("{prefix}.ready"));
    let mode_arg = format!("{mode:?}").to_lowercase();
    let mut child = Command::new(exe)
        .args(["pong", &kind.to_string(), &len.to_string(), &bare.to_string(), &mode_arg, &prefix])
        .arg(&ready)
        .spawn()
        .expect("spawn pong");
    let node = toast_shared::ipc::node("transport-ping").expect("node");
    let (ping, pong) = names(&prefix, bare);
    let end = open(&node, kind, len, bare, &ping, &pong, wait_of(mode, spin_us));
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

/// The message sizes of a problem.
struct Sizes;

impl ProblemTask for Sizes {
    type Output = Result<Dims, String>;
    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Self::Output {
        let nlp = Nlp::new(problem).map_err(|e| e.to_string())?;
        Ok(Dims::new(nlp.problem().name(), settings.iter(), nlp.n_theta(), nlp.n_w(), nlp.n_g()))
    }
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    match cli.role {
        Some(Role::Burn) => loop {
            std::hint::spin_loop();
        },
        Some(Role::Pong { kind, len, bare, mode, prefix, ready }) => {
            pong(kind, len, bare, mode, &prefix, &ready);
            return std::process::ExitCode::SUCCESS;
        }
        None => {}
    }
    let dims = match toast_planner::ProblemSettings::parse(&cli.set.set)
        .map_err(|e| e.to_string())
        .and_then(|given| Builtin::run(&cli.problem, &given, Sizes).map_err(|e| e.to_string()))
        .and_then(|d| d)
    {
        Ok(d) => d,
        Err(e) => {
            eprintln!("transport-latency: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    let exe = std::env::current_exe().expect("own path").to_string_lossy().into_owned();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut burner: Option<Child> = cli.load.then(|| Command::new(&exe).arg("burn").spawn().expect("burner"));
    println!(
        "per-hop transport latency (half the round trip), {} samples each, {} messages; {cores} core(s) available; {}",
        cli.samples,
        cli.problem,
        if cli.load { "one core kept busy by a spinning process" } else { "no other load" }
    );
    println!(
        "{:<11} {:<6} {:<10} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "message", "bytes", "transport", "mode", "p50 us", "p90 us", "p99 us", "max us"
    );
    let messages = [
        ("problem", dims.problem_len(), size_of::<ProblemHeader>()),
        ("warm start", dims.warm_len(), size_of::<WarmStartHeader>()),
        ("trajectory", dims.trajectory_len(), size_of::<TrajectoryHeader>()),
    ];
    for (kind, (name, len, header)) in messages.into_iter().enumerate() {
        for bare in [true, false] {
            let bounded = cli.spin_us.filter(|_| !bare).map(|_| Mode::Bounded);
            for mode in [Mode::Block, Mode::Spin].into_iter().chain(bounded) {
                let h = ping(&exe, kind, len, bare, mode, cli.spin_us.unwrap_or(0), cli.samples);
                let q = |p: f64| h.value_at_quantile(p) as f64 / 1e3;
                println!(
                    "{:<11} {:<6} {:<10} {:>9} {:>9.1} {:>9.1} {:>9.1} {:>9.1}",
                    name,
                    8 * len + if bare { 0 } else { header },
                    if bare { "bare" } else { "toast hop" },
                    match mode {
                        Mode::Block => "blocking".to_string(),
                        Mode::Spin => "spin".to_string(),
                        Mode::Bounded => format!("spin {}us", cli.spin_us.unwrap_or(0)),
                    },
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
    std::process::ExitCode::SUCCESS
}
