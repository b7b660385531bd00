//! The supervised processes: spawn, reap (waitpid without blocking, via `Child::try_wait`),
//! restart by policy, and the ordered stop.
//!
//! Each child is `<this binary> node <role> ...` in a process group of its own, so a Ctrl-C in
//! the terminal reaches only the supervisor, which stops the children in order. Each also
//! gets SIGTERM from the kernel when the supervisor dies (`PR_SET_PDEATHSIG`), so no child
//! outlives a killed supervisor.

use std::collections::VecDeque;
use std::io;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use eddy_ipc::Transport;
use eddy_runtime::exit as node_exit;
use eddy_shared_types::{Estimate, Measurement};
use eddy_stack::stage::ObserverSnapshot;
use eddy_stack::swap::ObserverKind;

use super::control::ProcessStatus;
use super::launch::{ProcessSpec, Restart, Role};
use super::{Ending, Plan, RECORDER_METADATA, RECORDER_REPORT};

/// How long the simulator gets to flush and write `run.json` after SIGTERM.
const SIMULATOR_GRACE: Duration = Duration::from_millis(400);
/// How long all children together get before the stragglers are SIGKILLed: every child is
/// gone within 1 s of the stop.
const STOP_GRACE: Duration = Duration::from_millis(900);
/// Reaping interval while stopping.
const POLL: Duration = Duration::from_millis(5);
/// How long the recorder gets after the stop began to write what it holds and close
/// `flight.mcap`.
const RECORDER_GRACE: Duration = Duration::from_secs(5);
/// How long an observer replaced in a swap gets to exit after SIGTERM before SIGKILL.
const RETIRE_GRACE: Duration = Duration::from_secs(1);

/// Where a process is.
#[derive(Clone, Copy, Debug)]
enum State {
    Running,
    /// Died as `after` says; it is started again at `at`.
    Restarting {
        at: Instant,
        after: ExitStatus,
    },
    /// Gone and staying down.
    Down(ExitStatus),
}

/// One supervised process.
struct Process {
    role: Role,
    spec: ProcessSpec,
    child: Option<Child>,
    state: State,
    restarts: u32,
    /// When the restarts within the policy's window happened.
    recent: VecDeque<Instant>,
    /// The observer's generation: a restarted observer publishes under the next one.
    generation: u32,
    /// The observer's kind once a swap has changed it from the controller's.
    kind: Option<ObserverKind>,
    /// The CPU its last life used, read as it exited.
    cpu: Option<eddy_runtime::realtime::CpuUse>,
}

/// How a swap's new observer starts, beyond what [`Process`] knows.
#[derive(Clone, Copy, Debug)]
pub struct Shadow<'a> {
    pub shadow_cycles: u64,
    /// The resume file (lockstep: the estimate with its measurement); none: it resumes from
    /// the live estimates of the observer in charge.
    pub resume_file: Option<&'a Path>,
    /// `--inject-fault` for the new observer (testing).
    pub fault: Option<&'a str>,
}

/// The stack's processes, in start order; during a swap the new observer beside them, and
/// after it the replaced one until it has exited.
#[derive(Default)]
pub struct Children {
    processes: Vec<Process>,
    incoming: Option<Process>,
    retiring: Vec<(Child, Instant)>,
    /// The highest observer generation given out: every new observer process, restarted or
    /// swapped in, gets a generation of its own.
    highest: u32,
}

impl Children {
    /// Starts every process of `plan`, the simulator last. On an error the ones already
    /// started are left for [`Children::stop`].
    pub fn start(&mut self, plan: &Plan) -> anyhow::Result<()> {
        for role in Role::ALL.into_iter().filter(|r| plan.launch.runs(*r)) {
            let spec = plan.launch.spec(role).clone();
            let mut process = Process {
                role,
                spec,
                child: None,
                state: State::Running,
                restarts: 0,
                recent: VecDeque::new(),
                generation: 1,
                kind: None,
                cpu: None,
            };
            let spawned = process.spawn(plan, None, None);
            self.processes.push(process);
            spawned?;
        }
        Ok(())
    }

    /// Reaps what exited and restarts what is due; returns how the run ends if it does: the
    /// simulator finished, or a process is gone for good.
    /// `last_estimate` is the newest estimate seen: a restarted observer resumes from it.
    pub fn poll(&mut self, plan: &Plan, transport: &Transport, last_estimate: Option<&Estimate>) -> Option<Ending> {
        let now = Instant::now();
        self.retiring.retain_mut(|(child, since)| {
            if now.duration_since(*since) > RETIRE_GRACE {
                let _ = child.kill();
            }
            !matches!(child.try_wait(), Ok(Some(_)))
        });
        let floor = self.highest;
        let ending = self.processes.iter_mut().find_map(|p| p.poll(plan, transport, now, last_estimate, floor));
        self.highest = self.processes.iter().map(|p| p.generation).fold(floor, u32::max);
        ending
    }

    /// The generation and kind of the observer in charge, and whether it runs.
    pub fn observer(&self) -> (u32, Option<ObserverKind>, bool) {
        let p = self.processes.iter().find(|p| p.role == Role::Observer).expect("the stack has an observer");
        (p.generation, p.kind, matches!(p.state, State::Running))
    }

    /// Whether no swap's observer is starting or leaving: the next swap may begin (a new
    /// observer takes subscriber slots an old one may still hold).
    pub fn swap_settled(&self) -> bool {
        self.incoming.is_none() && self.retiring.is_empty()
    }

    /// Starts a swap's new observer of `kind` under the next generation; returns it.
    pub fn begin_swap(&mut self, plan: &Plan, kind: ObserverKind, shadow: &Shadow) -> anyhow::Result<u32> {
        let observer = self.processes.iter().find(|p| p.role == Role::Observer).expect("the stack has an observer");
        let spec = observer.spec.clone();
        let generation = observer.generation.max(self.highest) + 1;
        self.highest = generation;
        let mut process = Process {
            role: Role::Observer,
            spec,
            child: None,
            state: State::Running,
            restarts: 0,
            recent: VecDeque::new(),
            generation,
            kind: Some(kind),
            cpu: None,
        };
        let spawned = process.spawn(plan, shadow.resume_file, Some(shadow));
        spawned.map(|()| {
            self.incoming = Some(process);
            generation
        })
    }

    /// Reaps the swap's new observer if it has exited: its exit status, described.
    pub fn incoming_exit(&mut self) -> Option<String> {
        let status = self.incoming.as_mut()?.reap()?;
        self.incoming = None;
        Some(describe(status))
    }

    /// The new observer has taken over: it becomes the observer, the old one is told to exit.
    pub fn hand_over(&mut self) {
        let Some(incoming) = self.incoming.take() else { return };
        let observer = self.processes.iter_mut().find(|p| p.role == Role::Observer).expect("the stack has an observer");
        let old = std::mem::replace(&mut observer.child, incoming.child);
        (observer.generation, observer.kind, observer.state) = (incoming.generation, incoming.kind, State::Running);
        self.retire(old);
    }

    /// The swap is abandoned: its new observer is told to exit.
    pub fn abandon_swap(&mut self) {
        if let Some(incoming) = self.incoming.take() {
            self.retire(incoming.child);
        }
    }

    fn retire(&mut self, child: Option<Child>) {
        if let Some(child) = child {
            // Not reaped yet, so its pid cannot have been reused.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
            self.retiring.push((child, Instant::now()));
        }
    }

    /// Stops everything, in order: SIGTERM to the simulator (it flushes and writes
    /// `run.json`), then to the others; SIGKILL to whatever is left after [`STOP_GRACE`], the
    /// recorder after [`RECORDER_GRACE`].
    /// Pending restarts are cancelled. Returns once every child is reaped.
    pub fn stop(&mut self) {
        self.abandon_swap();
        let start = Instant::now();
        for p in &mut self.processes {
            if let State::Restarting { after, .. } = p.state {
                p.state = State::Down(after);
            }
        }
        self.terminate(|r| r == Role::Simulator, start + SIMULATOR_GRACE);
        self.terminate(|r| r != Role::Recorder, start + STOP_GRACE);
        self.terminate(|r| r == Role::Recorder, start + RECORDER_GRACE);
        for p in &mut self.processes {
            if let Some(child) = p.child.as_mut() {
                let _ = child.kill();
                p.state = State::Down(child.wait().unwrap_or(ExitStatus::from_raw(libc::SIGKILL)));
                p.child = None;
            }
        }
        for (mut child, _) in self.retiring.drain(..) {
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    /// SIGTERMs the running processes `which` selects and reaps them until `deadline`.
    fn terminate(&mut self, which: impl Fn(Role) -> bool, deadline: Instant) {
        for p in self.processes.iter_mut().filter(|p| which(p.role)) {
            p.signal(libc::SIGTERM);
        }
        while Instant::now() < deadline {
            let running =
                self.processes.iter_mut().filter(|p| which(p.role)).map(Process::running).filter(|r| *r).count();
            if running == 0 {
                break;
            }
            std::thread::sleep(POLL);
        }
    }

    /// The processes; a swap's new observer as role `observer-shadow`.
    pub fn status(&self) -> Vec<ProcessStatus> {
        let shadow = self.incoming.iter().map(|p| ProcessStatus { role: "observer-shadow".to_owned(), ..p.status() });
        self.processes.iter().map(Process::status).chain(shadow).collect()
    }

    pub fn restarts(&self) -> u32 {
        self.processes.iter().map(|p| p.restarts).sum()
    }

    /// Per process, the CPU it has used: while it runs, or in its last life.
    pub fn cpu(&self) -> serde_json::Map<String, serde_json::Value> {
        let used = |p: &Process| p.child.as_ref().map_or(p.cpu, |c| eddy_runtime::realtime::cpu_use(c.id()));
        self.processes.iter().map(|p| (p.role.name().to_owned(), serde_json::json!(used(p)))).collect()
    }

    /// Per running process: the real-time options asked for and what it runs with, read from
    /// `/proc` (`null` if it is gone).
    pub fn realtime(&self) -> serde_json::Map<String, serde_json::Value> {
        self.processes
            .iter()
            .map(|p| {
                let applied = p.child.as_ref().and_then(|c| eddy_runtime::realtime::observe(c.id()));
                let spec = &p.spec;
                let requested = serde_json::json!({
                    "sched": spec.sched,
                    "priority": spec.priority,
                    "mlockall": spec.mlockall,
                    "cpu": spec.cpu,
                    "require_rt": spec.require_rt,
                });
                (p.role.name().to_owned(), serde_json::json!({ "requested": requested, "applied": applied }))
            })
            .collect()
    }
}

impl Process {
    fn spawn(&mut self, plan: &Plan, resume_file: Option<&Path>, shadow: Option<&Shadow>) -> anyhow::Result<()> {
        let child = command(plan, self, resume_file, shadow)
            .spawn()
            .map_err(|e| anyhow::anyhow!("cannot start the {}: {e}", self.role.name()))?;
        self.child = Some(child);
        self.state = State::Running;
        Ok(())
    }

    /// The exit status if the process has exited (reaping it, after reading the CPU it used
    /// off its zombie), None while it runs.
    fn reap(&mut self) -> Option<ExitStatus> {
        let child = self.child.as_mut()?;
        if exited(child.id()) {
            self.cpu = eddy_runtime::realtime::cpu_use(child.id());
        }
        let status = child.try_wait().ok().flatten()?;
        self.child = None;
        self.state = State::Down(status);
        Some(status)
    }

    /// Whether the process still runs (reaping it if it has exited).
    fn running(&mut self) -> bool {
        self.child.is_some() && self.reap().is_none()
    }

    /// `floor`: the highest observer generation given out so far.
    fn poll(
        &mut self,
        plan: &Plan,
        transport: &Transport,
        now: Instant,
        last_estimate: Option<&Estimate>,
        floor: u32,
    ) -> Option<Ending> {
        match self.state {
            State::Running => self.reap().and_then(|status| self.exited(status, now)),
            State::Restarting { at, .. } if now >= at => {
                // The dead predecessor's ports still take slots until its node is cleaned.
                transport.cleanup_dead_nodes();
                self.restarts += 1;
                self.recent.push_back(now);
                if self.role == Role::Observer {
                    self.generation = self.generation.max(floor) + 1;
                }
                let resume_file = match (self.role, last_estimate) {
                    (Role::Observer, Some(e)) => match save_resume(plan, e, None) {
                        Ok(path) => Some(path),
                        Err(e) => return Some(Ending::Failed(format!("saving the observer's last estimate: {e}"))),
                    },
                    _ => None,
                };
                let spawned = self.spawn(plan, resume_file.as_deref(), None);
                spawned.err().map(|e| Ending::Failed(e.to_string()))
            }
            _ => None,
        }
    }

    /// Decides what an exit means: the end of the run, or a restart.
    fn exited(&mut self, status: ExitStatus, now: Instant) -> Option<Ending> {
        let role = self.role.name();
        if self.role == Role::Simulator {
            return Some(if status.success() {
                Ending::Finished
            } else {
                Ending::Failed(format!("the simulator {}", describe(status)))
            });
        }
        eprintln!("eddy up: the {role} {}", describe(status));
        if self.role.optional() {
            return None; // a listener: the run goes on without it
        }
        let window = Duration::from_secs_f64(self.spec.window_s);
        while self.recent.front().is_some_and(|t| now.duration_since(*t) > window) {
            self.recent.pop_front();
        }
        let refusal = if status.success() {
            Some("it is not restarted after a clean exit".to_owned())
        } else if status.code() == Some(node_exit::USAGE.into()) {
            Some("a configuration error is not restarted".to_owned())
        } else if self.spec.restart != Some(Restart::OnFailure) {
            Some("its restart policy is \"never\"".to_owned())
        } else if self.recent.len() >= self.spec.max_restarts as usize {
            Some(format!("{} restarts within {} s were allowed", self.spec.max_restarts, self.spec.window_s))
        } else {
            None
        };
        match refusal {
            Some(why) => Some(Ending::Failed(format!("the {role} {}; {why}", describe(status)))),
            None => {
                self.state = State::Restarting { at: now + Duration::from_millis(self.spec.backoff_ms), after: status };
                eprintln!("eddy up: restarting the {role} in {} ms", self.spec.backoff_ms);
                None
            }
        }
    }

    fn signal(&self, signal: libc::c_int) {
        if let Some(child) = &self.child {
            // The child is not reaped yet, so its pid cannot have been reused.
            unsafe { libc::kill(child.id() as libc::pid_t, signal) };
        }
    }

    fn status(&self) -> ProcessStatus {
        let state = match self.state {
            State::Running => "running".to_owned(),
            State::Restarting { .. } => "restarting".to_owned(),
            State::Down(status) => describe(status),
        };
        ProcessStatus {
            role: self.role.name().to_owned(),
            pid: self.child.as_ref().map(Child::id),
            restarts: self.restarts,
            state,
            generation: (self.role == Role::Observer).then_some(self.generation),
        }
    }
}

/// `<exe> node <role> --run R --scenario S --controller C --mode M [--duration D] [--cpu N]
/// --wait W --sched S --priority P [--mlockall] [--require-rt]`,
/// the role's own flags (an observer: `--generation G [--kind K]`, a restarted one
/// `--resume [--resume-file F]`, a swap's new one also `--shadow-cycles N`), then the launch
/// file's extra `args`; for the latency tool `<exe> latency --run R --out DIR --config-hash H
/// [--cpu N]` (H: the mission's `config_hash`, as a sweep records it), for the recorder
/// `<exe> record --run R --out DIR --metadata F --report F [--cpu N]`, both with the
/// real-time flags.
fn command(plan: &Plan, p: &Process, resume_file: Option<&Path>, shadow: Option<&Shadow>) -> Command {
    // The supervisor's own binary, even if the file has been replaced (rebuilt) since it
    // started; `ps` shows its path.
    let mut cmd = Command::new("/proc/self/exe");
    cmd.arg0(&plan.exe);
    let (role, spec) = (p.role, &p.spec);
    if role.optional() {
        cmd.args([role.verb(), "--run", plan.run.as_str()]).arg("--out").arg(&plan.out);
        if role == Role::Latency {
            let hash = crate::command::sweep::config_hash(&plan.mission.scenario, plan.mission.controller);
            cmd.args(["--config-hash", &hash]);
        }
        if role == Role::Recorder {
            cmd.arg("--metadata").arg(plan.registry_file(RECORDER_METADATA));
            cmd.arg("--report").arg(plan.registry_file(RECORDER_REPORT));
        }
        if let Some(cpu) = spec.cpu {
            cmd.args(["--cpu", &cpu.to_string()]);
        }
        rt_flags(&mut cmd, spec);
        cmd.args(&spec.args);
        return detach(cmd);
    }
    cmd.args(["node", role.name(), "--run", plan.run.as_str(), "--scenario", &plan.scenario_arg]);
    cmd.args(["--controller", plan.mission.controller.name(), "--mode", plan.mode.name()]);
    if let Some(d) = plan.duration {
        cmd.args(["--duration", &d.to_string()]);
    }
    if let Some(cpu) = spec.cpu {
        cmd.args(["--cpu", &cpu.to_string()]);
    }
    cmd.args(["--wait", spec.wait.name()]);
    rt_flags(&mut cmd, spec);
    match role {
        Role::Simulator => {
            cmd.arg("--out").arg(&plan.out).args(["--subscribers", &plan.measurement_subscribers().to_string()]);
            for k in plan.swap_steps() {
                cmd.args(["--swap-step", &k.to_string()]);
            }
        }
        Role::Observer => observer_flags(&mut cmd, p, resume_file, shadow),
        Role::Mpc | Role::Latency | Role::Recorder => {}
    }
    cmd.args(&spec.args);
    detach(cmd)
}

/// `--sched S --priority P [--mlockall] [--require-rt]`, as the launch file says.
fn rt_flags(cmd: &mut Command, spec: &ProcessSpec) {
    let rt = spec.rt();
    cmd.args(["--sched", rt.sched.name(), "--priority", &rt.priority.to_string()]);
    if rt.mlockall {
        cmd.arg("--mlockall");
    }
    if rt.require_rt {
        cmd.arg("--require-rt");
    }
}

/// A restarted observer (generation > 1) resumes from its predecessor's latest estimate when
/// one is still to be had, and starts fresh otherwise; a swap's new one runs in shadow first
/// (see `eddy node observer`).
fn observer_flags(cmd: &mut Command, p: &Process, resume_file: Option<&Path>, shadow: Option<&Shadow>) {
    cmd.args(["--generation", &p.generation.to_string()]);
    if let Some(kind) = p.kind {
        cmd.args(["--kind", kind.as_str()]);
    }
    if p.generation > 1 {
        cmd.arg("--resume");
    }
    if let Some(path) = resume_file {
        cmd.arg("--resume-file").arg(path);
    }
    if let Some(s) = shadow {
        cmd.args(["--shadow-cycles", &s.shadow_cycles.to_string()]);
        if let Some(fault) = s.fault {
            cmd.args(["--inject-fault", fault]);
        }
    }
}

/// Writes the observer stage's snapshot of `e` (with the measurement of its cycle, `at`) where
/// a restarted or swapped-in observer's `--resume-file` reads it: the run's registry
/// directory, removed with the run.
pub fn save_resume(plan: &Plan, e: &Estimate, at: Option<&Measurement>) -> io::Result<PathBuf> {
    let path = plan.registry_file("resume.json");
    std::fs::write(&path, ObserverSnapshot::of(e, at).to_json())?;
    Ok(path)
}

/// Its own process group (a terminal's Ctrl-C reaches only the supervisor, which stops the
/// children in order), no stdin, and SIGTERM when the supervisor dies.
fn detach(mut cmd: Command) -> Command {
    cmd.stdin(Stdio::null()).process_group(0);
    let supervisor = std::process::id() as libc::pid_t;
    // SAFETY: runs in the forked child before exec and only makes async-signal-safe calls.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(io::Error::last_os_error());
            }
            if libc::getppid() != supervisor {
                libc::raise(libc::SIGTERM); // the supervisor died before the line above
            }
            Ok(())
        });
    }
    cmd
}

/// "exited with code 7 (peer lost)", "was killed by signal 9".
/// Whether child `pid` has exited, without reaping it (its zombie keeps its `/proc` entry).
fn exited(pid: u32) -> bool {
    // SAFETY: an all-zero siginfo_t is valid; waitid writes it and leaves the child waitable.
    let mut info: libc::siginfo_t = unsafe { std::mem::zeroed() };
    let options = libc::WEXITED | libc::WNOHANG | libc::WNOWAIT;
    // SAFETY: `info` is a valid, writable siginfo_t.
    let rc = unsafe { libc::waitid(libc::P_PID, pid as libc::id_t, &mut info, options) };
    // SAFETY: si_pid is set by waitid (0 when the child has not exited).
    rc == 0 && unsafe { info.si_pid() } != 0
}

fn describe(status: ExitStatus) -> String {
    let class = |code: i32| node_exit::name(code).map(|name| format!(" ({name})")).unwrap_or_default();
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exited with code {code}{}", class(code)),
        (_, Some(signal)) => format!("was killed by signal {signal}"),
        _ => format!("ended ({status})"),
    }
}
