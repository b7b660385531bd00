//! Issue 7, item 5: every binary documents its exit codes, one per fault class, in `--help`;
//! issue 18, item 4: one table for `eddy` and its services, the same codes everywhere.

use std::process::Command;

use std::path::Path;

use eddy_tests::{binary, eddy};

/// The table's codes: 0 success … 7 peer lost.
const ALL: [&str; 8] = ["0", "1", "2", "3", "4", "5", "6", "7"];

fn help(exe: &Path, args: &[&str]) -> String {
    let output = Command::new(exe).args(args).arg("--help").output().expect("running --help");
    assert!(output.status.success(), "{} {args:?} --help: {}", exe.display(), String::from_utf8_lossy(&output.stderr));
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn assert_codes(args: &[&str], codes: &[&str]) {
    assert_codes_of(eddy(), args, codes);
}

fn assert_codes_of(exe: &Path, args: &[&str], codes: &[&str]) {
    let text = help(exe, args);
    let table = text
        .split_once("Exit codes:")
        .map(|(_, t)| t)
        .unwrap_or_else(|| panic!("{} {args:?} --help has no exit codes:\n{text}", exe.display()));
    for code in codes {
        assert!(
            table.lines().any(|l| l.trim_start().starts_with(&format!("{code}  "))),
            "{} {args:?} --help lacks exit code {code}:\n{table}",
            exe.display()
        );
    }
}

#[test]
fn the_cli_verbs_list_their_exit_codes() {
    for verb in [
        &[][..],
        &["up"],
        &["status"],
        &["down"],
        &["clean"],
        &["swap-observer"],
        &["latency"],
        &["latency", "report"],
        &["record"],
        &["export"],
        &["replay"],
        &["top"],
        &["mission"],
        &["maneuver"],
        &["compare"],
        &["sweep"],
        &["sweep", "list"],
        &["sweep", "run"],
        &["sweep", "merge"],
        &["config"],
        &["config", "show"],
    ] {
        assert_codes(verb, &ALL);
    }
}

#[test]
fn the_nodes_list_their_exit_codes() {
    for node in [&["node"][..], &["node", "simulator"], &["node", "observer"], &["node", "mpc"]] {
        assert_codes(node, &ALL);
    }
}

#[test]
fn the_stand_alone_service_binaries_list_their_exit_codes() {
    for bin in ["eddy-simulator", "eddy-observer", "eddy-mpc"] {
        assert_codes_of(&binary(bin), &[], &ALL);
    }
}
