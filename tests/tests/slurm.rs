//! Issue 19, item 6: a real cluster. Starts a single-node Slurm on this machine
//! (deploy/slurm/local-cluster.sh: munged, slurmctld and slurmd on localhost), submits
//! deploy/slurm/sweep.sbatch for a sweep of 8 runs of 60 s in 4 array tasks and its merge
//! job, waits for both, and checks that the merged summary is the local `eddy sweep run`'s,
//! byte for byte; then stops the daemons it started. Without Slurm on the machine it says so
//! and passes (`bash .ci/run` installs it; under CI=true a missing Slurm is a failure).

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use eddy_tests::{eddy, Run};

const SWEEP: &str = "name = \"slurm\"\nscenario = \"current30\"\ncontrollers = [\"fteso-mpc\", \"mpc\"]\n\
                     duration_s = 60\n[axes]\ncurrent_direction_deg = [0, 90, 180, 270]\n";

fn workspace() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ is in the workspace")
}

fn local_cluster(verb: &str) -> bool {
    let script = workspace().join("deploy/slurm/local-cluster.sh");
    Command::new("bash").arg(script).arg(verb).status().is_ok_and(|s| s.success())
}

/// Stops the local cluster's daemons when the test ends, also on a panic.
struct Cluster;

impl Drop for Cluster {
    fn drop(&mut self) {
        local_cluster("stop");
    }
}

fn found(program: &str) -> bool {
    Command::new("sh").args(["-c", &format!("command -v {program}")]).output().is_ok_and(|o| o.status.success())
}

/// Everything the jobs wrote to their logs, for a failure's message.
fn logs(out: &Path) -> String {
    let mut text = String::new();
    for e in fs::read_dir(out).into_iter().flatten().flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "out") {
            text += &format!("--- {}\n{}\n", p.display(), fs::read_to_string(&p).unwrap_or_default());
        }
    }
    text
}

#[test]
fn a_slurm_array_job_merges_to_the_local_summary() {
    if !["sbatch", "squeue", "slurmctld", "slurmd", "munged"].iter().all(|p| found(p)) {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have Slurm: .ci/run installs it (deploy/slurm/local-cluster.sh install)"
        );
        eprintln!(
            "SKIPPED: no Slurm on this machine (install it with `deploy/slurm/local-cluster.sh install`, as \
             .ci/run does); the Slurm end-to-end test did not run"
        );
        return;
    }
    assert!(local_cluster("start"), "the local Slurm did not start (see /var/log/slurm/)");
    let _cluster = Cluster;
    let run = Run::new();
    let file = run.launch_file("slurm.toml", SWEEP);
    let (local, cluster): (PathBuf, PathBuf) = (run.dir.join("local"), run.dir.join("cluster"));

    let started = Instant::now();
    let out = Command::new(eddy())
        .args(["sweep", "run"])
        .arg(&file)
        .arg("--out")
        .arg(&local)
        .args(["--jobs", "2", "--quiet"])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .expect("eddy sweep run");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    println!("local: {:.1} s", started.elapsed().as_secs_f64());

    let started = Instant::now();
    let submitted = Command::new("bash")
        .arg(workspace().join("deploy/slurm/sweep.sbatch"))
        .arg(&file)
        .arg(&cluster)
        .arg("4")
        .env("EDDY", eddy())
        .env("CPUS", "1")
        .output()
        .expect("sweep.sbatch");
    let stdout = String::from_utf8_lossy(&submitted.stdout).into_owned();
    assert!(submitted.status.success(), "{stdout}{}", String::from_utf8_lossy(&submitted.stderr));
    let ids: Vec<&str> = stdout.split_whitespace().collect();
    let [_, array, _, merge] = ids[..] else { panic!("sweep.sbatch printed {stdout:?}") };
    let deadline = started + Duration::from_secs(900);
    loop {
        let queue = Command::new("squeue").args(["-h", "-j", &format!("{array},{merge}")]).output().expect("squeue");
        if queue.status.success() && queue.stdout.is_empty() {
            break;
        }
        if Instant::now() > deadline {
            let _ = Command::new("scancel").args([array, merge]).status();
            panic!("the jobs did not end in 900 s:\n{}\n{}", String::from_utf8_lossy(&queue.stdout), logs(&cluster));
        }
        std::thread::sleep(Duration::from_secs(1));
    }
    println!("Slurm, 4 array tasks of 1 CPU and the merge: {:.1} s", started.elapsed().as_secs_f64());
    for name in ["summary.csv", "summary.json", "summary.md", "polar-rmse.png"] {
        let (a, b) = (fs::read(local.join(name)), fs::read(cluster.join(name)));
        assert!(a.is_ok(), "local {name} missing");
        assert!(
            a.as_ref().ok() == b.as_ref().ok(),
            "{name}: the cluster's differs from the local one\n{}",
            logs(&cluster)
        );
    }
    for i in 1..=4 {
        assert!(cluster.join(format!("shard-{i}/runs.jsonl")).is_file(), "shard {i} did not run\n{}", logs(&cluster));
    }
}
