//! Helpers shared by the integration tests: a unique run per test that is
//! removed even when the test panics, a look at the run's files, and the
//! test binary re-running itself as a child process.

#![allow(dead_code)] // each test binary uses a different part

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use std::{env, fs};

use eddy_ipc::{remove_run_files, Inbox, Payload, RunName, Waiter};

/// How long a test waits for a sample before it gives up.
pub const PATIENCE: Duration = Duration::from_secs(5);

/// Names the child role a re-run test binary plays.
const ROLE_VAR: &str = "EDDY_IPC_TEST_ROLE";
/// Names the run a child joins.
const RUN_VAR: &str = "EDDY_IPC_TEST_RUN";
/// What a child prints once its ports exist.
const READY: &str = "EDDY-IPC-CHILD-READY";

/// A run of its own for one test; its files are removed on drop, so also
/// when the test panics. Declare it first so it is dropped last, after the
/// transports of the test.
pub struct RunGuard {
    pub run: RunName,
}

impl RunGuard {
    /// `<tag>-<pid>`, padded with `x` to `len` characters if asked to.
    pub fn new(tag: &str) -> Self {
        Self::padded(tag, 0)
    }

    pub fn padded(tag: &str, len: usize) -> Self {
        let name = format!("{tag}-{}", std::process::id());
        let name = format!("{name:x<len$}");
        let run = RunName::new(&name).expect("test run names are valid");
        remove_run_files(&run).expect("removing files of an earlier test run");
        Self { run }
    }
}

impl Drop for RunGuard {
    fn drop(&mut self) {
        if let Err(e) = remove_run_files(&self.run) {
            eprintln!("teardown of run {}: {e}", self.run);
        }
    }
}

/// Waits on `inbox` until `n` samples arrived (or [`PATIENCE`] ran out)
/// and returns what arrived.
pub fn receive<T: Payload + Copy>(waiter: &Waiter, inbox: &mut Inbox<T>, n: usize) -> Vec<T> {
    let start = Instant::now();
    let mut got = Vec::new();
    while got.len() < n && start.elapsed() < PATIENCE {
        waiter.wait(&[&*inbox], PATIENCE / 10).unwrap();
        inbox.drain(|s| got.push(*s)).unwrap();
    }
    got
}

/// Every file of `run`, as `/dev/shm/...` and paths below its root path.
pub fn run_files(run: &RunName) -> Vec<String> {
    let mut files: Vec<String> = fs::read_dir("/dev/shm")
        .expect("listing /dev/shm")
        .map(|e| e.expect("reading /dev/shm").path())
        .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(&run.prefix())))
        .map(|p| p.display().to_string())
        .collect();
    collect_tree(&run.root_path(), &mut files);
    files.sort();
    files
}

fn collect_tree(path: &Path, out: &mut Vec<String>) {
    let Ok(entries) = fs::read_dir(path) else {
        return;
    };
    out.push(format!("{}/", path.display()));
    for entry in entries {
        let path = entry.expect("reading a run directory").path();
        if path.is_dir() {
            collect_tree(&path, out);
        } else {
            out.push(path.display().to_string());
        }
    }
}

/// In a re-run child: the role it was started for and its run.
pub fn child_role() -> Option<(String, RunName)> {
    let role = env::var(ROLE_VAR).ok()?;
    let run = RunName::new(&env::var(RUN_VAR).expect("child without a run")).unwrap();
    Some((role, run))
}

/// Re-runs test `test` of this binary as a child playing `role` in `run`,
/// and returns once the child called [`child_ready`].
pub fn spawn_child(test: &str, role: &str, run: &RunName) -> Child {
    let mut child = Command::new(env::current_exe().expect("test binary path"))
        .args([test, "--exact", "--include-ignored", "--nocapture"])
        .env(ROLE_VAR, role)
        .env(RUN_VAR, run.as_str())
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawning the child");
    let mut lines = BufReader::new(child.stdout.take().expect("child stdout")).lines();
    let ready = lines.any(|line| line.is_ok_and(|l| l.contains(READY)));
    assert!(ready, "child {role} exited before it was ready");
    // Keep reading, so the child never writes into a closed pipe.
    std::thread::spawn(move || lines.for_each(|line| eprintln!("child: {line:?}")));
    child
}

/// Tells the parent that the child's ports exist.
pub fn child_ready() {
    println!("{READY}");
}
