//! Helpers of the stack's integration tests (`tests/*.rs`), which start the real processes:
//! `eddy up` and its children.
//!
//! The `eddy` binary. `CARGO_BIN_EXE_eddy` exists only in the tests of the package that
//! owns the binary (eddy-cli), so [`eddy`] builds it instead: on first use it runs
//! `cargo build --workspace --bin eddy` for the profile and target directory this test
//! binary was built with (read off its own path, `<target>/<profile>/deps/<test>`), and then
//! uses `<target>/<profile>/eddy`. The build is a no-op check when the binary is up to date
//! (after `cargo test --workspace`), never a stale binary otherwise. Cargo releases its
//! build lock before it runs tests, so the nested build does not wait on the outer one.
//!
//! Every test takes a [`Run`]: a run name of its own, `t<pid>-<n>`, and a scratch directory;
//! dropping it, also on a panic, kills whatever process still carries `--run <name>` and
//! removes the run's files in /dev/shm, its iceoryx2 root path, its registry entry and the
//! scratch directory.

use std::ffi::OsStr;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use eddy_ipc::{remove_run_files, RunName};
use serde_json::Value;

/// Where `eddy up` keeps its registry entries.
const REGISTRY: &str = "/tmp/eddy/runs";

/// The `eddy` binary of this test's profile, built (or found up to date) on first use.
pub fn eddy() -> &'static Path {
    static EDDY: OnceLock<PathBuf> = OnceLock::new();
    EDDY.get_or_init(|| binary("eddy"))
}

/// Binary `bin` of the workspace (bin names are unique in it) for this test's profile, built (or
/// found up to date) as described above; e.g. a stand-alone service binary (`eddy-mpc`).
pub fn binary(bin: &str) -> PathBuf {
    build(&["--bin", bin]).join(bin)
}

/// Example `name` of the workspace (`examples/`), built (or found up to date) as [`binary`] is.
pub fn example(name: &str) -> PathBuf {
    build(&["--example", name]).join("examples").join(name)
}

/// Runs `cargo build --workspace` for `target` in this test's profile and target directory;
/// returns `<target>/<profile>`.
fn build(target: &[&str]) -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    let profile_dir = exe.parent().and_then(Path::parent).expect("<target>/<profile>/deps/<test>");
    let target_dir = profile_dir.parent().expect("<target>/<profile>");
    let profile = profile_dir.file_name().and_then(OsStr::to_str).expect("profile directory");
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ is in the workspace");
    let mut cargo = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    // `--workspace`, not `-p package`: the features of the dependencies are then unified as in
    // `cargo test --workspace`, so an up-to-date target is a no-op check instead of a rebuild of
    // the package and its dependencies with other features, which the next workspace build
    // would undo again.
    cargo
        .args(["build", "--quiet", "--workspace"])
        .args(target)
        .current_dir(workspace)
        .env("CARGO_TARGET_DIR", target_dir);
    match profile {
        "debug" => {}
        "release" => {
            cargo.arg("--release");
        }
        other => {
            cargo.args(["--profile", other]);
        }
    }
    let status = cargo.status().expect("running cargo build");
    assert!(status.success(), "cargo build --workspace {} failed: {status}", target.join(" "));
    profile_dir.to_owned()
}

/// One run of the stack in a test, cleaned up on drop.
pub struct Run {
    pub name: RunName,
    /// Scratch directory: `out/` for the results, launch files beside it.
    pub dir: PathBuf,
}

impl Run {
    pub fn new() -> Self {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let name = format!("t{}-{}", std::process::id(), NEXT.fetch_add(1, Ordering::Relaxed));
        let name = RunName::new(&name).expect("test run names are valid");
        let dir = Path::new("/tmp/eddy-tests").join(name.as_str());
        let run = Self { name, dir };
        run.clean();
        fs::create_dir_all(&run.dir).expect("creating the scratch directory");
        run
    }

    /// The results directory.
    pub fn out(&self) -> PathBuf {
        self.dir.join("out")
    }

    /// Writes a launch file into the scratch directory and returns its path.
    pub fn launch_file(&self, name: &str, text: &str) -> PathBuf {
        let path = self.dir.join(name);
        fs::write(&path, text).expect("writing a launch file");
        path
    }

    /// `eddy up --run <name> --out <out> <args>`.
    pub fn up(&self, args: &[&str]) -> Command {
        let mut cmd = Command::new(eddy());
        cmd.args(["up", "--run", self.name.as_str(), "--out"]).arg(self.out()).args(args);
        cmd
    }

    /// Starts `eddy up` in the background, its output inherited.
    pub fn spawn_up(&self, args: &[&str]) -> Child {
        self.up(args).stdin(Stdio::null()).spawn().expect("starting eddy up")
    }

    /// `eddy <verb> --run <name> <args>`, run to its end.
    pub fn eddy(&self, verb: &str, args: &[&str]) -> Output {
        Command::new(eddy()).args([verb, "--run", self.name.as_str()]).args(args).output().expect("running eddy")
    }

    /// `eddy status --json` of the run; None while it does not answer.
    pub fn status(&self) -> Option<Value> {
        let output = self.eddy("status", &["--json"]);
        output.status.success().then(|| serde_json::from_slice(&output.stdout).expect("status JSON"))
    }

    /// Waits until the run has reached cycle `cycle`; returns its status then.
    pub fn wait_for_cycle(&self, cycle: u64, patience: Duration) -> Value {
        let until = Instant::now() + patience;
        loop {
            if let Some(status) = self.status().filter(|s| s["cycle"].as_u64().is_some_and(|c| c >= cycle)) {
                return status;
            }
            assert!(Instant::now() < until, "run {} did not reach cycle {cycle} within {patience:?}", self.name);
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Every file the run has in /dev/shm and below its iceoryx2 root path.
    pub fn files(&self) -> Vec<PathBuf> {
        let prefix = self.name.prefix();
        let mut files: Vec<PathBuf> = fs::read_dir("/dev/shm")
            .expect("listing /dev/shm")
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(&prefix)))
            .collect();
        collect_tree(&self.name.root_path(), &mut files);
        files
    }

    /// Whether the run has an entry in the registry.
    pub fn registered(&self) -> bool {
        Path::new(REGISTRY).join(self.name.as_str()).exists()
    }

    /// The live processes whose command line carries `--run <name>`.
    pub fn processes(&self) -> Vec<i32> {
        let needle = format!("\0--run\0{}\0", self.name);
        let Ok(entries) = fs::read_dir("/proc") else { return Vec::new() };
        entries
            .flatten()
            .filter_map(|e| e.file_name().to_str()?.parse::<i32>().ok())
            .filter(|pid| fs::read(format!("/proc/{pid}/cmdline")).is_ok_and(|c| contains(&c, needle.as_bytes())))
            .filter(|pid| alive(*pid))
            .collect()
    }

    fn clean(&self) {
        for pid in self.processes() {
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
        let until = Instant::now() + Duration::from_secs(2);
        while !self.processes().is_empty() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(10));
        }
        if let Err(e) = remove_run_files(&self.name) {
            eprintln!("teardown of run {}: {e}", self.name);
        }
        let _ = fs::remove_dir_all(Path::new(REGISTRY).join(self.name.as_str()));
        let _ = fs::remove_dir_all(&self.dir);
    }
}

impl Default for Run {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        self.clean();
    }
}

/// Whether process `pid` exists and any of its threads is not a zombie. The thread-group
/// leader turns zombie as soon as it exits, while the process's other threads may still be
/// exiting (a niced thread on a loaded machine waits its turn to run its exit); the process's
/// files, and with them the lock of its iceoryx2 node, are closed only when the last thread is
/// gone, so until then the node is alive (issue 20: the recorder's writer thread).
pub fn alive(pid: i32) -> bool {
    let Ok(tasks) = fs::read_dir(format!("/proc/{pid}/task")) else { return false };
    tasks.flatten().any(|task| fs::read_to_string(task.path().join("stat")).is_ok_and(|stat| !zombie(&stat)))
}

/// Whether a `/proc/.../stat` line is of a zombie (or dead) task. The state follows the
/// command name in parentheses, which may itself hold spaces.
fn zombie(stat: &str) -> bool {
    stat.rsplit_once(')').is_none_or(|(_, rest)| matches!(rest.trim_start().chars().next(), Some('Z' | 'X')))
}

/// Sends `signal` to `pid`.
pub fn signal(pid: i32, signal: libc::c_int) {
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0, "kill({pid}, {signal})");
}

/// The pids of the status reply's processes.
pub fn child_pids(status: &Value) -> Vec<i32> {
    status["processes"]
        .as_array()
        .expect("processes")
        .iter()
        .filter_map(|p| p["pid"].as_i64())
        .map(|p| p as i32)
        .collect()
}

/// Waits until none of `pids` is alive; returns how long that took, or None after `patience`.
pub fn wait_gone(pids: &[i32], patience: Duration) -> Option<Duration> {
    let start = Instant::now();
    while pids.iter().any(|p| alive(*p)) {
        if start.elapsed() > patience {
            return None;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Some(start.elapsed())
}

/// SIGKILLs the supervisor `up` and the processes `children` (`child_pids` of its status), reaps
/// `up` and waits until every one of them is gone.
pub fn sigkill_stack(up: &mut Child, children: &[i32]) {
    let mut pids = children.to_vec();
    pids.push(up.id() as i32);
    for pid in &pids {
        signal(*pid, libc::SIGKILL);
    }
    up.wait().expect("reaping eddy up");
    wait_gone(&pids, Duration::from_secs(5)).expect("killed processes still alive");
}

/// A launch file whose MPC sleeps `ms` per cycle, so a lockstep run lasts long enough to
/// watch and stop it.
pub fn paced_launch(ms: u32) -> String {
    format!("[processes.mpc]\nargs = [\"--inject-delay-ms\", \"{ms}\"]\n")
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    haystack.windows(needle.len()).any(|w| w == needle)
}

fn collect_tree(path: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(path) else { return };
    out.push(path.to_owned());
    for path in entries.flatten().map(|e| e.path()) {
        if path.is_dir() {
            collect_tree(&path, out);
        } else {
            out.push(path);
        }
    }
}
