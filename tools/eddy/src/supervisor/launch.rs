//! The launch file: what `eddy up` flies and how it runs each process. TOML, every key
//! optional; `launch/default.toml` (built in) documents the schema and is the default.
//! Unknown keys and wrong types are refused by serde (the message shows the line), values out
//! of range by [`Launch::validate`] (the message names the key).

use std::fmt::Display;

use eddy_ipc::WaitMode;
use eddy_runtime::realtime::{Sched, DEFAULT_PRIORITY, PRIORITY};
use eddy_runtime::{ClockMode, RtArgs};
use eddy_stack::swap::{SwapPlan, MAX_SHADOW_CYCLES};
use eddy_stack::{ControllerKind, Scenario};
use serde::{Deserialize, Deserializer};

use crate::flight::Record;

/// The built-in launch file.
pub const DEFAULT: &str = include_str!("../../launch/default.toml");

/// A whole launch file.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Launch {
    pub run: RunTable,
    /// `[swap]`: scripted observer swaps and the shadow of every swap.
    pub swap: SwapPlan,
    pub processes: Processes,
}

/// `[run]`: the mission.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunTable {
    pub scenario: String,
    #[serde(deserialize_with = "controller")]
    pub controller: ControllerKind,
    #[serde(deserialize_with = "mode")]
    pub mode: ClockMode,
    pub duration_s: Option<f64>,
    /// What the run records beside its CSV files: `flight.mcap` (the recorder process) or
    /// nothing.
    pub record: Record,
}

impl Default for RunTable {
    fn default() -> Self {
        Self {
            scenario: "vortex".into(),
            controller: ControllerKind::FtesoMpc,
            mode: ClockMode::Lockstep,
            duration_s: None,
            record: Record::Mcap,
        }
    }
}

/// `[processes.*]`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Processes {
    pub simulator: ProcessSpec,
    pub observer: ProcessSpec,
    pub mpc: ProcessSpec,
    /// The latency tool (`eddy latency`); `enabled = false` runs the stack without it.
    pub latency: ProcessSpec,
    /// The flight recorder (`eddy record`), run unless `[run] record = "none"`.
    pub recorder: ProcessSpec,
}

/// How one process is run.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProcessSpec {
    pub enabled: bool,
    pub cpu: Option<usize>,
    /// How a service waits for its inputs (the latency tool always blocks).
    #[serde(deserialize_with = "wait")]
    pub wait: WaitMode,
    /// Scheduling policy: `"other"` (time sharing) or `"fifo"` (SCHED_FIFO).
    #[serde(deserialize_with = "sched")]
    pub sched: Sched,
    /// SCHED_FIFO priority, 1 … 99.
    pub priority: u8,
    /// Lock the process's memory (mlockall).
    pub mlockall: bool,
    /// Refuse to start when a real-time option is not permitted, instead of a warning.
    pub require_rt: bool,
    /// Unset: the role's default, filled in by [`Launch::validate`].
    pub restart: Option<Restart>,
    pub max_restarts: u32,
    pub window_s: f64,
    pub backoff_ms: u64,
    pub args: Vec<String>,
}

impl Default for ProcessSpec {
    fn default() -> Self {
        Self {
            enabled: true,
            cpu: None,
            wait: WaitMode::Deadline,
            sched: Sched::Other,
            priority: DEFAULT_PRIORITY,
            mlockall: false,
            require_rt: false,
            restart: None,
            max_restarts: 3,
            window_s: 60.0,
            backoff_ms: 200,
            args: Vec::new(),
        }
    }
}

/// What happens when a process dies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Restart {
    /// Restart it after a non-zero exit or a signal, within the limits.
    OnFailure,
    Never,
}

/// The processes of a stack.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Simulator,
    Observer,
    Mpc,
    Latency,
    Recorder,
}

impl Role {
    /// In start order: the simulator last, since it waits for the others.
    pub const ALL: [Role; 5] = [Role::Observer, Role::Mpc, Role::Latency, Role::Recorder, Role::Simulator];

    /// The `eddy node` subcommand and the launch table.
    pub fn name(self) -> &'static str {
        match self {
            Self::Simulator => "simulator",
            Self::Observer => "observer",
            Self::Mpc => "mpc",
            Self::Latency => "latency",
            Self::Recorder => "recorder",
        }
    }

    /// The `eddy` verb of a listener's process.
    pub fn verb(self) -> &'static str {
        match self {
            Self::Recorder => "record",
            _ => self.name(),
        }
    }

    fn default_restart(self) -> Restart {
        match self {
            Self::Simulator | Self::Latency | Self::Recorder => Restart::Never,
            Self::Observer | Self::Mpc => Restart::OnFailure,
        }
    }

    /// Whether the run can go on without this process: the listeners (the latency tool, the
    /// recorder).
    pub fn optional(self) -> bool {
        matches!(self, Self::Latency | Self::Recorder)
    }
}

impl Launch {
    /// Parses and validates a launch file.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut launch: Self = toml::from_str(text).map_err(|e| syntax_error(text, &e))?;
        launch.validate()?;
        Ok(launch)
    }

    pub fn spec(&self, role: Role) -> &ProcessSpec {
        match role {
            Role::Simulator => &self.processes.simulator,
            Role::Observer => &self.processes.observer,
            Role::Mpc => &self.processes.mpc,
            Role::Latency => &self.processes.latency,
            Role::Recorder => &self.processes.recorder,
        }
    }

    /// Whether the stack runs `role`.
    pub fn runs(&self, role: Role) -> bool {
        self.spec(role).enabled && (role != Role::Recorder || self.run.record == Record::Mcap)
    }

    /// Checks every value and fills in the roles' default restart policies.
    fn validate(&mut self) -> Result<(), String> {
        let run = &self.run;
        Scenario::load(&run.scenario).map_err(|e| format!("run.scenario = {:?}: {e}", run.scenario))?;
        if let Some(d) = run.duration_s.filter(|d| !(*d > 0.0 && *d <= 1e6)) {
            return Err(format!("run.duration_s = {d}: must be greater than 0 and at most 1e6 s"));
        }
        if !(1..=MAX_SHADOW_CYCLES).contains(&self.swap.shadow_cycles) {
            return Err(format!("swap.shadow_cycles = {}: must be 1 … {MAX_SHADOW_CYCLES}", self.swap.shadow_cycles));
        }
        let p = &mut self.processes;
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let roles = [
            (Role::Simulator, &mut p.simulator),
            (Role::Observer, &mut p.observer),
            (Role::Mpc, &mut p.mpc),
            (Role::Latency, &mut p.latency),
            (Role::Recorder, &mut p.recorder),
        ];
        for (role, spec) in roles {
            spec.validate(role, cores).map_err(|e| format!("processes.{}.{e}", role.name()))?;
        }
        Ok(())
    }
}

impl ProcessSpec {
    /// The real-time options as the process gets them.
    pub fn rt(&self) -> RtArgs {
        RtArgs { sched: self.sched, priority: self.priority, mlockall: self.mlockall, require_rt: self.require_rt }
    }

    /// Checks the spec of `role`; the error starts with the key.
    fn validate(&mut self, role: Role, cores: usize) -> Result<(), String> {
        if !self.enabled && !role.optional() {
            return Err(format!("enabled = false: the stack cannot run without the {}", role.name()));
        }
        if !self.enabled && role == Role::Recorder {
            return Err("enabled = false: say [run] record = \"none\" to run without the recorder".into());
        }
        if let Some(cpu) = self.cpu.filter(|c| *c >= cores) {
            return Err(format!("cpu = {cpu}: this machine has cores 0 … {}", cores - 1));
        }
        if !PRIORITY.contains(&self.priority) {
            return Err(format!("priority = {}: must be {} … {}", self.priority, PRIORITY.start(), PRIORITY.end()));
        }
        if self.sched == Sched::Fifo && self.wait == WaitMode::Spin {
            return Err("sched = \"fifo\" with wait = \"spin\": a real-time process that never blocks starves \
                        its core; use wait = \"block\""
                .into());
        }
        if role.optional() && self.wait == WaitMode::Spin {
            return Err(format!("wait = \"spin\": the {} always blocks (it is off the cycle's path)", role.name()));
        }
        if self.max_restarts > 100 {
            return Err(format!("max_restarts = {}: must be 0 … 100", self.max_restarts));
        }
        if !(self.window_s > 0.0 && self.window_s <= 86_400.0) {
            return Err(format!("window_s = {}: must be greater than 0 and at most 86400 s", self.window_s));
        }
        if self.backoff_ms > 60_000 {
            return Err(format!("backoff_ms = {}: must be 0 … 60000 ms", self.backoff_ms));
        }
        if role.default_restart() == Restart::Never && self.restart == Some(Restart::OnFailure) {
            return Err(format!(
                "restart = \"on-failure\": the {} is never restarted (it records the whole run)",
                role.name()
            ));
        }
        self.restart.get_or_insert(role.default_restart());
        Ok(())
    }
}

/// toml's message (line, column, the line itself, what is wrong), after the table the error
/// is in, so that a key known in several tables is named in full.
fn syntax_error(text: &str, e: &toml::de::Error) -> String {
    let message = e.to_string().trim_end().to_owned();
    let before = e.span().map_or("", |span| &text[..span.start]);
    match before.lines().rev().find_map(|l| l.trim().strip_prefix('[')?.strip_suffix(']')) {
        Some(table) => format!("in [{table}]: {message}"),
        None => message,
    }
}

fn controller<'de, D: Deserializer<'de>>(d: D) -> Result<ControllerKind, D::Error> {
    parse_with(d, str::parse)
}

fn wait<'de, D: Deserializer<'de>>(d: D) -> Result<WaitMode, D::Error> {
    parse_with(d, str::parse)
}

fn sched<'de, D: Deserializer<'de>>(d: D) -> Result<Sched, D::Error> {
    parse_with(d, str::parse)
}

fn mode<'de, D: Deserializer<'de>>(d: D) -> Result<ClockMode, D::Error> {
    parse_with(d, |s| {
        clap::ValueEnum::from_str(s, false).map_err(|_| format!("unknown mode `{s}`: use lockstep or realtime"))
    })
}

/// Deserializes a string and parses it with `parse`; its error becomes serde's, so toml shows
/// it at the value.
fn parse_with<'de, D: Deserializer<'de>, T, E: Display>(
    d: D,
    parse: impl Fn(&str) -> Result<T, E>,
) -> Result<T, D::Error> {
    let s = String::deserialize(d)?;
    parse(&s).map_err(serde::de::Error::custom)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_file_spells_out_the_defaults() {
        let default = Launch::parse(DEFAULT).unwrap();
        assert!(default.processes.latency.enabled);
        assert_eq!(default, Launch::parse("").unwrap());
        assert_eq!(default.run.mode, ClockMode::Lockstep);
        assert_eq!(default.spec(Role::Simulator).restart, Some(Restart::Never));
        assert_eq!(default.spec(Role::Mpc).restart, Some(Restart::OnFailure));
        assert_eq!(default.spec(Role::Latency).restart, Some(Restart::Never));
        assert!(Launch::parse("[processes.latency]\nenabled = false\n").is_ok());
        assert!(default.runs(Role::Recorder));
        assert!(!Launch::parse("[run]\nrecord = \"none\"\n").unwrap().runs(Role::Recorder));
    }

    #[test]
    fn the_readme_points_to_the_built_in_file() {
        let readme = include_str!("../../../../README.md");
        assert!(readme.contains("tools/eddy/launch/default.toml"), "the README's launch file section names the file");
    }

    #[test]
    fn wrong_keys_and_values_are_named() {
        for (text, named) in [
            ("[run]\nscenary = \"vortex\"\n", "scenary"),
            ("[processes.mpc]\nrestart = \"sometimes\"\n", "in [processes.mpc]"),
            ("[processes.mpc]\nrestart = \"sometimes\"\n", "restart = \"sometimes\""),
            ("[run]\ncontroller = \"pid\"\n", "controller = \"pid\""),
            ("[run]\nmode = \"fast\"\n", "mode = \"fast\""),
            ("[processes.observer]\nwindow_s = 0\n", "processes.observer.window_s"),
            ("[processes.mpc]\nmax_restarts = -1\n", "max_restarts = -1"),
            ("[processes.mpc]\nwait = \"busy\"\n", "wait = \"busy\""),
            ("[processes.latency]\nwait = \"spin\"\n", "processes.latency.wait"),
            ("[processes.simulator]\nrestart = \"on-failure\"\n", "processes.simulator.restart"),
            ("[processes.latency]\nrestart = \"on-failure\"\n", "processes.latency.restart"),
            ("[processes.recorder]\nrestart = \"on-failure\"\n", "processes.recorder.restart"),
            ("[processes.recorder]\nenabled = false\n", "processes.recorder.enabled"),
            ("[run]\nrecord = \"bag\"\n", "record = \"bag\""),
            ("[processes.mpc]\nenabled = false\n", "processes.mpc.enabled"),
            ("[run]\nscenario = \"gulf\"\n", "run.scenario"),
            ("[swap]\nat = [\"10:kalman\"]\n", "in [swap]"),
            ("[swap]\nat = [\"-1:leso\"]\n", "\"-1:leso\""),
            ("[swap]\nshadow_cycles = 0\n", "swap.shadow_cycles = 0"),
            ("[processes.mpc]\nsched = \"rr\"\n", "sched = \"rr\""),
            ("[processes.mpc]\nsched = \"rr\"\n", "use other or fifo"),
            ("[processes.mpc]\npriority = 0\n", "processes.mpc.priority = 0: must be 1 … 99"),
            ("[processes.simulator]\npriority = 100\n", "processes.simulator.priority = 100"),
            ("[processes.observer]\npriority = -1\n", "priority = -1"),
            ("[processes.mpc]\nmlockall = \"yes\"\n", "mlockall = \"yes\""),
            ("[processes.mpc]\nrequire_rt = 1\n", "require_rt = 1"),
            ("[processes.mpc]\nsched = \"fifo\"\nwait = \"spin\"\n", "processes.mpc.sched"),
        ] {
            let error = Launch::parse(text).unwrap_err();
            assert!(error.contains(named), "{text:?}: {error}");
        }
    }
}
