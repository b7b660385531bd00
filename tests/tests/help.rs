//! Issue 7, item 5: every binary documents its exit codes, one per fault class, in `--help`.

use std::process::Command;

use eddy_tests::eddy;

fn help(args: &[&str]) -> String {
    let output = Command::new(eddy()).args(args).arg("--help").output().expect("running eddy --help");
    assert!(output.status.success(), "{args:?} --help: {}", String::from_utf8_lossy(&output.stderr));
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn assert_codes(args: &[&str], codes: &[&str]) {
    let text = help(args);
    let table = text.split_once("Exit codes:").map(|(_, t)| t).unwrap_or_else(|| panic!("eddy {args:?} --help has no exit codes:\n{text}"));
    for code in codes {
        assert!(table.lines().any(|l| l.trim_start().starts_with(&format!("{code}  "))), "eddy {args:?} --help lacks exit code {code}:\n{table}");
    }
}

#[test]
fn the_cli_verbs_list_their_exit_codes() {
    for verb in [&[][..], &["up"], &["status"], &["down"], &["swap-observer"], &["latency"], &["mission"], &["maneuver"], &["compare"]] {
        assert_codes(verb, &["0", "1", "2", "3", "4", "5"]);
    }
}

#[test]
fn the_nodes_list_their_exit_codes() {
    for node in [&["node"][..], &["node", "simulator"], &["node", "observer"], &["node", "mpc"]] {
        assert_codes(node, &["0", "1", "2", "4", "5", "6"]);
    }
}
