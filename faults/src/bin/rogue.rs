//! `toast-rogue`: publishes well-formed messages of another run on a pipeline's services.
//!
//! Each tick it sends, on each of the three services, a message that passes every check
//! but the run: a problem (the next sequence number, the pipeline's current theta), a
//! warm start and a trajectory for the pipeline's current cycle (theta echoed, the
//! problem's fingerprint and lengths, finite numbers: the cold start, marked converged),
//! and now and then a predictor's announcement asking for a race. A process that used
//! any of them would change the pipeline's records.
//!
//! The services admit one writer each (`toast_shared::ipc`), so a rogue started after
//! the pipeline is refused, which it reports. With `--create` it starts first and
//! creates the services itself admitting four writers, as another program could: then
//! the pipeline's processes join them and the run ids alone keep the runs apart.
//! Prints what it sent on exit (after `--seconds`, or on SIGINT/SIGTERM).

use clap::Parser;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::error::Error;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use toast_planner::{Builtin, Nlp, Problem, ProblemSettings, ProblemTask, Registry};
use toast_shared::msg::{Dims, ProblemMut, TrajectoryMut, WarmStartMut};
use toast_shared::{ProblemHeader, Services, TrajectoryHeader, WarmSource, WarmStartHeader, WarmUsed, warm_flags};

type Ipc = toast_shared::ipc::Ipc;

/// Publish well-formed messages of another run on a pipeline's services.
#[derive(Parser, Debug)]
#[command(
    name = "toast-rogue",
    max_term_width = 100,
    after_help = "Example (as the fault suite runs it, against a live pipeline):\n  scripts/faults.sh --only rogue"
)]
struct Args {
    /// Problem whose messages to forge.
    #[arg(long, default_value = "rover")]
    problem: String,
    /// A setting of the problem, NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// The pipeline's service prefix.
    #[arg(long)]
    prefix: String,
    /// The run its messages claim (default: drawn at random).
    #[arg(long)]
    run: Option<u64>,
    /// Ticks per second (each tick: one message per service).
    #[arg(long, default_value_t = 200.0)]
    hz: f64,
    /// Stop after this many seconds.
    #[arg(long, default_value_t = 60.0)]
    seconds: f64,
    /// Create the services first, admitting four writers each.
    #[arg(long)]
    create: bool,
    /// File created once its publishers are open (or refused).
    #[arg(long)]
    ready_file: Option<PathBuf>,
}

const WRITERS: usize = 4;

struct Hop<H: toast_shared::ipc::Header> {
    publisher: Publisher<Ipc, [f64], H>,
    notifier: Notifier<Ipc>,
    len: usize,
    sent: u64,
}

impl<H: toast_shared::ipc::Header> Hop<H> {
    fn send(&mut self, fill: impl FnOnce(&mut H, &mut [f64])) -> Result<(), Box<dyn Error>> {
        let uninit = self.publisher.loan_slice_uninit(self.len).map_err(|e| format!("{e:?}"))?;
        let mut sample = uninit.write_from_fn(|_| 0.0);
        let mut header = H::default();
        fill(&mut header, sample.payload_mut());
        *sample.user_header_mut() = header;
        sample.send().map_err(|e| format!("{e:?}"))?;
        self.notifier.notify().map_err(|e| format!("{e:?}"))?;
        self.sent += 1;
        Ok(())
    }
}

/// Opens (with `create`: creates, admitting four writers) service `name` and a writer on
/// it; `Err` says why the writer was refused.
fn hop<H: toast_shared::ipc::Header>(node: &Node<Ipc>, name: &str, len: usize, create: bool) -> Result<Hop<H>, String> {
    let service: ServiceName = name.try_into().map_err(|e| format!("{e:?}"))?;
    let builder = node.service_builder(&service).publish_subscribe::<[f64]>().user_header::<H>();
    let factory = if create {
        builder
            .max_publishers(WRITERS)
            .max_subscribers(16)
            .subscriber_max_buffer_size(4)
            .history_size(0)
            .enable_safe_overflow(true)
            .create()
            .map_err(|e| format!("creating {name}: {e:?}"))?
    } else {
        builder.open().map_err(|e| format!("opening {name}: {e:?}"))?
    };
    let publisher = factory
        .publisher_builder()
        .initial_max_slice_len(len)
        .create()
        .map_err(|e| format!("a writer on {name}: {e:?}"))?;
    let event = node.service_builder(&service).event();
    let event = if create {
        event.max_notifiers(16).max_listeners(16).create().map_err(|e| format!("creating event {name}: {e:?}"))?
    } else {
        event.open().map_err(|e| format!("opening event {name}: {e:?}"))?
    };
    let notifier = event.notifier_builder().create().map_err(|e| format!("a notifier on {name}: {e:?}"))?;
    Ok(Hop { publisher, notifier, len, sent: 0 })
}

struct Rogue<'a>(&'a Args);

impl ProblemTask for Rogue<'_> {
    type Output = Result<(), Box<dyn Error>>;

    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Self::Output {
        let a = self.0;
        let run = a.run.unwrap_or_else(toast_shared::clock::run_id);
        let nlp = Nlp::new(problem).map_err(|e| e.to_string())?;
        let dims = Dims::new(nlp.problem().name(), settings.iter(), nlp.n_theta(), nlp.n_w(), nlp.n_g());
        let mut cold = vec![0.0; dims.n_w];
        nlp.cold_start(&mut cold);
        let services = Services::new(&a.prefix)?;
        set_log_level(LogLevel::Error);
        let node = NodeBuilder::new()
            .name(&"toast-rogue".try_into().map_err(|e| format!("{e:?}"))?)
            .create::<Ipc>()
            .map_err(|e| format!("{e:?}"))?;
        let mut problems = hop::<ProblemHeader>(&node, &services.problem, dims.problem_len(), a.create);
        let mut warms = hop::<WarmStartHeader>(&node, &services.warm_start, dims.warm_len(), a.create);
        let mut trajectories = hop::<TrajectoryHeader>(&node, &services.trajectory, dims.trajectory_len(), a.create);
        for (what, r) in [
            ("problems", problems.as_ref().err()),
            ("warm starts", warms.as_ref().err()),
            ("trajectories", trajectories.as_ref().err()),
        ] {
            match r {
                Some(e) => println!("toast-rogue: refused as a writer of {what}: {e}"),
                None => println!("toast-rogue: writing {what} of run {run:016x} on {}", a.prefix),
            }
        }
        // The pipeline's problems, to forge answers for its current cycle.
        let watched: Result<ServiceName, _> = services.problem.as_str().try_into();
        let watch: Option<Subscriber<Ipc, [f64], ProblemHeader>> = watched
            .ok()
            .and_then(|s| {
                node.service_builder(&s).publish_subscribe::<[f64]>().user_header::<ProblemHeader>().open().ok()
            })
            .and_then(|f| f.subscriber_builder().create().ok());
        if let Some(f) = &a.ready_file {
            std::fs::write(f, "ready\n")?;
        }
        let period = Duration::from_secs_f64(1.0 / a.hz.clamp(0.1, 10_000.0));
        let end = Instant::now() + Duration::from_secs_f64(a.seconds.clamp(0.0, 86_400.0));
        let (mut seq, mut theta, mut step, mut scenario) = (0u64, vec![0.0; dims.n_theta], 0u32, 0u32);
        let mut tick = 0u64;
        while Instant::now() < end {
            if node.wait(period).is_err() {
                break;
            }
            if let Some(w) = &watch {
                while let Ok(Some(p)) = w.receive() {
                    let h = p.user_header();
                    if h.run != run && p.payload().len() == dims.n_theta {
                        (seq, step, scenario) = (h.seq, h.mpc_step, h.scenario);
                        theta.copy_from_slice(p.payload());
                    }
                }
            }
            tick += 1;
            if let Ok(hop) = &mut problems {
                hop.send(|h, numbers| {
                    let m = ProblemMut::new(h, numbers, &dims);
                    m.theta.copy_from_slice(&theta);
                    (m.header.run, m.header.seq, m.header.mpc_step, m.header.scenario) =
                        (run, seq + 1, step + 1, scenario);
                    m.header.sent_ns = toast_shared::clock::now_ns();
                    m.header.deadline_ns = m.header.sent_ns + 5_000_000_000;
                })?;
            }
            if let Ok(hop) = &mut warms {
                hop.send(|h, numbers| {
                    let m = WarmStartMut::new(h, numbers, &dims);
                    m.theta.copy_from_slice(&theta);
                    m.w.copy_from_slice(&cold);
                    (m.header.run, m.header.seq, m.header.source) = (run, seq, WarmSource::Shift as u32);
                    m.header.sent_ns = toast_shared::clock::now_ns();
                    // Every tenth: the announcement of a racing predictor.
                    if tick % 10 == 0 {
                        (m.header.seq, m.header.flags) = (0, warm_flags::HELLO | warm_flags::RACE);
                    }
                    toast_shared::write_name(&mut m.header.predictor, "rogue");
                })?;
            }
            if let Ok(hop) = &mut trajectories {
                hop.send(|h, numbers| {
                    let m = TrajectoryMut::new(h, numbers, &dims);
                    m.w.copy_from_slice(&cold);
                    (m.header.run, m.header.seq, m.header.status) = (run, seq, 0);
                    (m.header.iterations, m.header.warm, m.header.cost) = (999, WarmUsed::Predictor as u32, 0.0);
                    m.header.sent_ns = toast_shared::clock::now_ns();
                    toast_shared::write_name(&mut m.header.predictor, "rogue");
                })?;
            }
        }
        println!(
            "toast-rogue: sent {} problems, {} warm starts, {} trajectories of run {run:016x} on {}",
            problems.as_ref().map_or(0, |h| h.sent),
            warms.as_ref().map_or(0, |h| h.sent),
            trajectories.as_ref().map_or(0, |h| h.sent),
            a.prefix
        );
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let a = Args::parse();
    let settings = ProblemSettings::parse(&a.set)?;
    Builtin::run(&a.problem, &settings, Rogue(&a))?
}
