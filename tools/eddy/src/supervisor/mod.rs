//! The supervisor of `eddy up`: it owns a run from the first file to the last. It removes
//! what an earlier run of the same name left behind, creates the run's services (and keeps
//! them until the end), starts the processes, restarts them by policy, answers the control
//! socket, stops everything in order and removes the run's iceoryx2 files.

pub mod children;
pub mod control;
pub mod launch;
mod progress;
pub mod registry;
pub mod swap;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use eddy_ipc::{remove_run_files, Inbox, RunName, StackServices, StackSettings, Transport};
use eddy_runtime::ClockMode;
use eddy_shared_types::{Estimate, Measurement};
use eddy_stack::swap::SwapPlan;
use eddy_stack::MissionConfig;
use serde_json::{json, Value};

use children::Children;
use control::{Call, Request, Status};
use launch::{Launch, Role};
use swap::{Swaps, Watch};

/// The recorder's metadata (written by `eddy up`) and its report (read back into `run.json`),
/// in the run's registry directory.
pub const RECORDER_METADATA: &str = "recorder-metadata.json";
pub const RECORDER_REPORT: &str = "recorder-report.json";

/// How often the supervisor reaps, counts cycles and answers requests.
const POLL: Duration = Duration::from_millis(5);

/// Everything a run is started with.
pub struct Plan {
    pub run: RunName,
    /// The path of the `eddy` binary, which the children run (as `/proc/self/exe`).
    pub exe: PathBuf,
    pub launch: Launch,
    /// `--launch`, if given (the built-in file otherwise).
    pub launch_path: Option<PathBuf>,
    /// `--scenario` as the children get it: a built-in name or a file path.
    pub scenario_arg: String,
    /// The mission the children fly (the scenario with the duration applied).
    pub mission: MissionConfig,
    pub mode: ClockMode,
    pub duration: Option<f64>,
    pub out: PathBuf,
    /// Scripted observer swaps, and the shadow cycles of every swap.
    pub swaps: SwapPlan,
    /// Draw the progress line on stderr (`eddy up` without --quiet; drawn only on a terminal).
    pub progress: bool,
}

impl Plan {
    /// The measurement subscribers the simulator waits for before its first cycle: the
    /// observer, the MPC, this supervisor (it counts the cycles), the latency tool and the
    /// recorder.
    pub fn measurement_subscribers(&self) -> usize {
        3 + usize::from(self.launch.runs(Role::Latency)) + usize::from(self.launch.runs(Role::Recorder))
    }

    /// A file of the run's registry directory (removed with the run).
    pub fn registry_file(&self, name: &str) -> PathBuf {
        std::path::Path::new(registry::ROOT).join(self.run.as_str()).join(name)
    }

    /// The first cycles of the scripted swaps, where a lockstep simulator waits for the new
    /// observer; none in realtime (the clock does not wait).
    pub fn swap_steps(&self) -> Vec<u64> {
        let lockstep = self.mode == ClockMode::Lockstep;
        self.swaps.steps(self.mission.plant.ts).into_iter().filter(|_| lockstep).map(|(k, _)| k).collect()
    }
}

/// How a run ended.
#[derive(Clone, Debug)]
pub enum Ending {
    Finished,
    /// Stopped early; says by what.
    Stopped(&'static str),
    Failed(String),
}

/// What `run` reports.
pub struct Outcome {
    pub ending: Ending,
    pub restarts: u32,
    /// Per process, the real-time options asked for and applied (read once every process had
    /// started: at the first measurement), for `run.json`.
    pub realtime: Value,
    /// Per process, the CPU it used over its life (read just before the stop), for `run.json`.
    pub cpu: Value,
}

/// Runs `plan` to its end under the registry entry `entry`. SIGINT or SIGTERM stops it in
/// order; a second one exits at once (the children then get SIGTERM from the kernel, and the
/// next run of the name removes the files).
pub fn run(plan: &Plan, entry: &registry::Entry) -> anyhow::Result<Outcome> {
    let shutdown = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(signal, 130, Arc::clone(&shutdown))
            .context("installing a signal handler")?;
        signal_hook::flag::register(signal, Arc::clone(&shutdown)).context("installing a signal handler")?;
    }
    remove_run_files(&plan.run)?; // what an earlier run of this name left behind
    let transport = Transport::new(&plan.run)?;
    // Every process opens the services with these settings too (see StackSettings: the
    // publishers and subscribers of a run, with spares for a hand-over and a restart).
    let settings = StackSettings::default();
    let mut supervisor = Supervisor {
        plan,
        services: transport.create_services(&settings)?,
        measurements: transport.inbox(&settings)?,
        estimates: transport.inbox(&settings)?,
        watch: Watch::default(),
        swaps: Swaps::new(plan),
        transport,
        calls: control::serve(entry.listener.try_clone()?),
        children: Children::default(),
        started: Instant::now(),
        realtime: None,
        progress: progress::Progress::new(plan),
    };
    let ending = match supervisor.children.start(plan) {
        Ok(()) => supervisor.supervise(&shutdown),
        Err(e) => Ending::Failed(format!("{e:#}")),
    };
    let outcome = supervisor.stop(ending);
    remove_run_files(&plan.run)?;
    Ok(outcome)
}

struct Supervisor<'a> {
    plan: &'a Plan,
    transport: Transport,
    /// Kept for the whole run: a service vanishes with its last handle.
    services: StackServices,
    measurements: Inbox<Measurement>,
    /// The observers' estimates, watched for the newest one in charge (a restarted observer
    /// resumes from it: its dead predecessor publishes nothing more) and for a swap's progress.
    estimates: Inbox<Estimate>,
    watch: Watch,
    swaps: Swaps,
    calls: Receiver<Call>,
    children: Children,
    started: Instant,
    realtime: Option<Value>,
    progress: progress::Progress,
}

impl Supervisor<'_> {
    fn supervise(&mut self, shutdown: &AtomicBool) -> Ending {
        loop {
            if shutdown.load(Ordering::Relaxed) {
                return Ending::Stopped("by a signal");
            }
            let watch = &mut self.watch;
            if let Err(e) = self.measurements.drain(|m| watch.measurement(m)) {
                return Ending::Failed(format!("counting cycles: {e}"));
            }
            if let Err(e) = self.estimates.drain(|e| watch.estimate(e)) {
                return Ending::Failed(format!("watching the estimates: {e}"));
            }
            if self.realtime.is_none() && self.watch.cycle.is_some() {
                // Every process applies its options before it opens a port, and the simulator
                // measures only once they all have subscribed.
                self.realtime = Some(Value::Object(self.children.realtime()));
            }
            if let Some(ending) = self.children.poll(self.plan, &self.transport, self.watch.last.as_ref()) {
                return ending;
            }
            self.swaps.poll(self.plan, &mut self.children, &self.watch);
            self.progress.update(self.watch.cycle);
            let calls: Vec<Call> = self.calls.try_iter().collect();
            for (request, reply) in calls {
                // A client that gave up waiting is no concern of the run.
                let _ = reply.send(match request {
                    Request::Status => self.status(),
                    Request::Down => {
                        let _ = reply.send(json!({ "ok": true }));
                        return Ending::Stopped("by eddy down");
                    }
                    Request::SwapObserver { kind, inject_fault } => self.request_swap(&kind, inject_fault),
                });
            }
            std::thread::sleep(POLL);
        }
    }

    /// Queues a swap to `kind`: the reply names it (`swap`: its index in the status' `swaps`).
    fn request_swap(&mut self, kind: &str, fault: Option<String>) -> Value {
        match kind.parse() {
            Ok(kind) => json!({ "ok": true, "swap": self.swaps.request(kind, fault) }),
            Err(e) => json!({ "error": format!("{e}") }),
        }
    }

    fn status(&self) -> Value {
        let plan = self.plan;
        let status = Status {
            run: plan.run.to_string(),
            supervisor_pid: std::process::id(),
            scenario: plan.mission.scenario.name.clone(),
            controller: plan.mission.controller.to_string(),
            mode: plan.mode.name().to_owned(),
            elapsed_s: self.started.elapsed().as_secs_f64(),
            cycle: self.watch.cycle,
            cycles_max: plan.mission.max_steps(),
            out: plan.out.display().to_string(),
            processes: self.children.status(),
            swaps: self.swaps.records().to_vec(),
            malformed_estimates: self.watch.malformed,
        };
        serde_json::to_value(status).unwrap_or_else(|e| json!({ "error": e.to_string() }))
    }

    /// Stops the children, then releases the run's ports and services; from now on the
    /// control socket answers that the run is shutting down.
    fn stop(self, ending: Ending) -> Outcome {
        let Self { mut children, calls, measurements, estimates, services, transport, realtime, progress, .. } = self;
        progress.finish();
        drop(calls);
        let realtime = realtime.unwrap_or_else(|| Value::Object(children.realtime()));
        let cpu = Value::Object(children.cpu());
        children.stop();
        drop((measurements, estimates, services, transport));
        Outcome { ending, restarts: children.restarts(), realtime, cpu }
    }
}
