//! Real-time options of a process: the scheduling policy and priority (`SCHED_FIFO`), locking
//! its memory (`mlockall`) and pinning it to a core. Each process applies its own at start,
//! before it opens a port; what the kernel does not permit is a warning that names the limit
//! (or, with `--require-rt`, an error). [`observe`] reads back what a process runs with, from
//! outside it (the supervisor records that in `run.json`). `docs/realtime.md` says how to set
//! the limits on a vehicle computer.

use std::fmt;

use serde::Serialize;

use crate::Fault;

/// Linux capability numbers (`linux/capability.h`).
const CAP_IPC_LOCK: u32 = 14;
const CAP_SYS_NICE: u32 = 23;

/// The scheduling policy of a process.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Sched {
    /// `SCHED_OTHER`: the kernel's time sharing (the default).
    #[default]
    Other,
    /// `SCHED_FIFO`: real-time, runs before every `SCHED_OTHER` thread until it blocks.
    Fifo,
}

impl Sched {
    pub fn name(self) -> &'static str {
        match self {
            Self::Other => "other",
            Self::Fifo => "fifo",
        }
    }
}

impl std::str::FromStr for Sched {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "other" => Ok(Self::Other),
            "fifo" => Ok(Self::Fifo),
            _ => Err(format!("unknown scheduling policy `{s}`: use other or fifo")),
        }
    }
}

/// The lowest and highest `SCHED_FIFO` priority.
pub const PRIORITY: std::ops::RangeInclusive<u8> = 1..=99;
/// The `SCHED_FIFO` priority when none is given.
pub const DEFAULT_PRIORITY: u8 = 50;

/// The real-time options on a process's command line.
#[derive(Clone, Debug, PartialEq, Eq, clap::Args)]
pub struct RtArgs {
    /// Scheduling policy: other (time sharing) or fifo (SCHED_FIFO, real-time)
    #[arg(long, value_enum, default_value = "other")]
    pub sched: Sched,
    /// SCHED_FIFO priority, 1 … 99 (used with --sched fifo)
    #[arg(long, default_value_t = DEFAULT_PRIORITY, value_parser = clap::value_parser!(u8).range(1..=99))]
    pub priority: u8,
    /// Lock all the process's memory, now and future (mlockall), so it never waits on a page
    /// fault
    #[arg(long)]
    pub mlockall: bool,
    /// Exit with an error (code 1) instead of warning when a real-time option is not permitted
    #[arg(long)]
    pub require_rt: bool,
}

impl Default for RtArgs {
    fn default() -> Self {
        Self { sched: Sched::Other, priority: DEFAULT_PRIORITY, mlockall: false, require_rt: false }
    }
}

impl RtArgs {
    /// Applies the options to the calling process (before it starts threads: they inherit
    /// them). What is not permitted is a warning on stderr naming the limit, or with
    /// `require_rt` an error; `who` names the process in both.
    pub fn apply(&self, who: &str) -> Result<(), Fault> {
        let mut refused = Vec::new();
        if self.sched == Sched::Fifo {
            if let Err(why) = permitted_fifo(self.priority).and_then(|()| set_fifo(self.priority)) {
                refused.push(format!("sched = \"fifo\", priority = {}: {why}", self.priority));
            }
        }
        if self.mlockall {
            if let Err(why) = permitted_mlockall().and_then(|()| lock_memory()) {
                refused.push(format!("mlockall = true: {why}"));
            }
        }
        if refused.is_empty() {
            return Ok(());
        }
        let refused = refused.join("; ");
        if self.require_rt {
            return Err(Fault::Runtime(format!(
                "{who}: real-time options not permitted (require_rt = true): {refused}"
            )));
        }
        crate::exit::say(&format!("{who}: warning: running without {refused} (see docs/realtime.md)"));
        Ok(())
    }

    /// Why the options would not be permitted to a process started by this one (rlimits and
    /// capabilities are inherited), each naming its limit; empty if they would be.
    pub fn not_permitted(&self) -> Vec<String> {
        let fifo = (self.sched == Sched::Fifo).then(|| permitted_fifo(self.priority).err()).flatten();
        let lock = self.mlockall.then(|| permitted_mlockall().err()).flatten();
        fifo.into_iter()
            .map(|why| format!("sched = \"fifo\", priority = {}: {why}", self.priority))
            .chain(lock.map(|why| format!("mlockall = true: {why}")))
            .collect()
    }
}

/// `SCHED_FIFO` at `priority` is permitted with `CAP_SYS_NICE`, or up to `RLIMIT_RTPRIO`.
fn permitted_fifo(priority: u8) -> Result<(), String> {
    let limit = rlimit(libc::RLIMIT_RTPRIO);
    if has_capability(CAP_SYS_NICE) || limit.is_some_and(|l| l >= u64::from(priority)) || limit.is_none() {
        return Ok(());
    }
    Err(format!("RLIMIT_RTPRIO is {} (below the priority) and the process lacks CAP_SYS_NICE", Limit(limit)))
}

/// `mlockall(MCL_CURRENT | MCL_FUTURE)` is safe with `CAP_IPC_LOCK` or an unlimited
/// `RLIMIT_MEMLOCK`: under a finite limit every later allocation past it would fail.
fn permitted_mlockall() -> Result<(), String> {
    let limit = rlimit(libc::RLIMIT_MEMLOCK);
    if has_capability(CAP_IPC_LOCK) || limit.is_none() {
        return Ok(());
    }
    Err(format!("RLIMIT_MEMLOCK is {} bytes (not unlimited) and the process lacks CAP_IPC_LOCK", Limit(limit)))
}

fn set_fifo(priority: u8) -> Result<(), String> {
    let param = libc::sched_param { sched_priority: i32::from(priority) };
    // SAFETY: `param` is a valid sched_param; pid 0 is the calling thread.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(format!("sched_setscheduler: {}", std::io::Error::last_os_error()))
    }
}

fn lock_memory() -> Result<(), String> {
    // SAFETY: mlockall takes only flags.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc == 0 {
        Ok(())
    } else {
        Err(format!("mlockall: {}", std::io::Error::last_os_error()))
    }
}

/// The soft limit; `None` for unlimited.
fn rlimit(resource: libc::__rlimit_resource_t) -> Option<u64> {
    let mut r = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: `r` is a valid, writable rlimit.
    let rc = unsafe { libc::getrlimit(resource, &mut r) };
    if rc != 0 || r.rlim_cur == libc::RLIM_INFINITY {
        return (rc != 0).then_some(0);
    }
    Some(r.rlim_cur)
}

/// A limit as `ulimit` shows it.
struct Limit(Option<u64>);

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(n) => write!(f, "{n}"),
            None => f.write_str("unlimited"),
        }
    }
}

/// Whether the calling process has capability `cap` in its effective set.
fn has_capability(cap: u32) -> bool {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("CapEff:"))
        .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
        .is_some_and(|bits| bits & (1 << cap) != 0)
}

/// What a process runs with, read from outside it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Applied {
    pub sched: String,
    pub priority: i32,
    /// The cores it may run on.
    pub cpus: Vec<usize>,
    /// Memory locked (`VmLck` of `/proc/<pid>/status`), kB: all of it after `mlockall`.
    pub locked_kb: u64,
}

/// What process `pid` runs with; `None` if it is gone.
pub fn observe(pid: u32) -> Option<Applied> {
    let pid = pid as libc::pid_t;
    // SAFETY: plain queries of another process; errors are returned as -1.
    let policy = unsafe { libc::sched_getscheduler(pid) };
    let mut param = libc::sched_param { sched_priority: 0 };
    // SAFETY: `param` is a valid, writable sched_param.
    let rc = unsafe { libc::sched_getparam(pid, &mut param) };
    // SAFETY: an all-zero cpu_set_t is a valid empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: `set` is a valid, writable cpu_set_t of the size passed.
    let affinity = unsafe { libc::sched_getaffinity(pid, size_of::<libc::cpu_set_t>(), &mut set) };
    if policy < 0 || rc != 0 || affinity != 0 {
        return None;
    }
    let sched = match policy {
        libc::SCHED_OTHER => "other".to_owned(),
        libc::SCHED_FIFO => "fifo".to_owned(),
        libc::SCHED_RR => "rr".to_owned(),
        libc::SCHED_BATCH => "batch".to_owned(),
        libc::SCHED_IDLE => "idle".to_owned(),
        other => format!("policy {other}"),
    };
    // SAFETY: CPU_ISSET reads the set within its size.
    let cpus = (0..libc::CPU_SETSIZE as usize).filter(|&c| unsafe { libc::CPU_ISSET(c, &set) }).collect();
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let locked_kb = status
        .lines()
        .find_map(|l| l.strip_prefix("VmLck:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0);
    Some(Applied { sched, priority: param.sched_priority, cpus, locked_kb })
}

/// The CPU a process has used since it started, read from outside it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CpuUse {
    /// User and system time (s).
    pub cpu_s: f64,
    /// Since it started (s).
    pub life_s: f64,
    /// `cpu_s / life_s`: the share of one core, in percent.
    pub core_percent: f64,
}

/// What process `pid` has used (`/proc/<pid>/stat`); `None` if it is gone.
pub fn cpu_use(pid: u32) -> Option<CpuUse> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name, which may hold spaces: state is field 3 of proc(5).
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let field = |n: usize| fields.get(n - 3).and_then(|f| f.parse::<f64>().ok());
    // SAFETY: a plain query.
    let tick = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    let uptime: f64 = std::fs::read_to_string("/proc/uptime").ok()?.split_whitespace().next()?.parse().ok()?;
    let cpu_s = (field(14)? + field(15)?) / tick;
    let life_s = uptime - field(22)? / tick;
    let core_percent = if life_s > 0.0 { 100.0 * cpu_s / life_s } else { 0.0 };
    Some(CpuUse { cpu_s, life_s, core_percent })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_policy_names_parse_and_others_are_refused() {
        assert_eq!("fifo".parse::<Sched>(), Ok(Sched::Fifo));
        assert_eq!("other".parse::<Sched>(), Ok(Sched::Other));
        assert!("rr".parse::<Sched>().unwrap_err().contains("use other or fifo"));
    }

    #[test]
    fn a_process_reads_back_as_it_runs() {
        let me = observe(std::process::id()).expect("this process");
        assert!(!me.cpus.is_empty());
        assert!(["other", "fifo", "rr", "batch", "idle"].contains(&me.sched.as_str()), "{me:?}");
    }

    #[test]
    fn a_busy_process_reads_its_cpu_time() {
        let before = cpu_use(std::process::id()).expect("this process");
        let start = std::time::Instant::now();
        let mut x = 0u64;
        while start.elapsed() < std::time::Duration::from_millis(300) {
            x = std::hint::black_box(x.wrapping_add(1));
        }
        let after = cpu_use(std::process::id()).expect("this process");
        assert!(after.cpu_s - before.cpu_s >= 0.1, "{before:?} {after:?}");
        assert!(after.life_s >= after.cpu_s / 64.0 && after.core_percent > 0.0, "{after:?}");
    }

    #[test]
    fn the_default_needs_no_permission() {
        assert!(RtArgs::default().not_permitted().is_empty());
        assert!(RtArgs::default().apply("test").is_ok());
    }
}
