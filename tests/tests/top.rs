//! Issue 20, item 4: `eddy top` on a realtime stack run. Under tmux (a terminal: send-keys,
//! capture-pane) the screen lists the three services with rates within 5 % of 20 Hz, and q
//! quits; without a terminal, and with --plain, it prints one line per second. Without tmux the
//! screen test says so and passes without checking (`.ci/run` installs tmux).

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use eddy_tests::{eddy, Run};

const SERVICES: [&str; 3] = ["simulator", "observer", "mpc"];

/// Starts a realtime run of `seconds` and waits until it has flown 3 s.
fn realtime(run: &Run, seconds: &str) -> std::process::Child {
    let up = run.spawn_up(&["--mode", "realtime", "--scenario", "current30", "--duration", seconds, "--quiet"]);
    run.wait_for_cycle(60, Duration::from_secs(60));
    up
}

fn stop(run: &Run, mut up: std::process::Child) {
    let down = run.eddy("down", &[]);
    assert!(down.status.success(), "{}", String::from_utf8_lossy(&down.stderr));
    assert!(up.wait().expect("waiting for eddy up").success());
}

/// The rate column of `role`'s row on the screen, if it has one.
fn rate(screen: &str, role: &str) -> Option<f64> {
    let row = screen.lines().find_map(|l| {
        let cells: Vec<&str> = l.split(|c: char| c.is_whitespace() || c == '│').filter(|c| !c.is_empty()).collect();
        (cells.first() == Some(&role)).then_some(cells)
    })?;
    row.get(5)?.parse().ok()
}

#[test]
fn the_screen_shows_the_services_at_20_hz_under_tmux() {
    if !Command::new("tmux").arg("-V").output().is_ok_and(|o| o.status.success()) {
        eprintln!("SKIPPED: no tmux (apt-get install tmux)");
        return;
    }
    let run = Run::new();
    let up = realtime(&run, "40");
    let socket = format!("eddy-{}", run.name);
    let tmux = |args: &[&str]| Command::new("tmux").args(["-L", &socket]).args(args).output().expect("tmux");
    let command = format!("{} top --run {}", eddy().display(), run.name);
    let started = tmux(&["new-session", "-d", "-s", "top", "-x", "130", "-y", "40", &command]);
    assert!(started.status.success(), "{}", String::from_utf8_lossy(&started.stderr));
    let until = Instant::now() + Duration::from_secs(30);
    let mut screen = String::new();
    // Rates over a window of at least 5 s.
    std::thread::sleep(Duration::from_secs(6));
    while Instant::now() < until {
        screen = String::from_utf8_lossy(&tmux(&["capture-pane", "-p", "-t", "top"]).stdout).into_owned();
        if SERVICES.iter().all(|s| rate(&screen, s).is_some()) {
            break;
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    for service in SERVICES {
        let hz = rate(&screen, service).unwrap_or_else(|| panic!("no rate of the {service}:\n{screen}"));
        assert!((hz - 20.0).abs() <= 1.0, "{service}: {hz} Hz\n{screen}");
    }
    assert!(screen.contains("vehicle") && screen.contains("RMSE"), "{screen}");
    tmux(&["send-keys", "-t", "top", "q"]);
    let gone = Instant::now() + Duration::from_secs(5);
    while tmux(&["has-session", "-t", "top"]).status.success() && Instant::now() < gone {
        std::thread::sleep(Duration::from_millis(100));
    }
    let left = tmux(&["has-session", "-t", "top"]).status.success();
    tmux(&["kill-server"]);
    assert!(!left, "q did not quit eddy top");
    stop(&run, up);
}

#[test]
fn without_a_terminal_or_with_plain_it_prints_a_line_a_second() {
    let run = Run::new();
    let up = realtime(&run, "30");
    for args in [&["--plain"][..], &[]] {
        let mut top = Command::new(eddy())
            .args(["top", "--run", run.name.as_str()])
            .args(args)
            .stdout(Stdio::piped())
            .spawn()
            .expect("starting eddy top");
        let started = Instant::now();
        let lines: Vec<String> =
            BufReader::new(top.stdout.take().unwrap()).lines().map_while(Result::ok).take(4).collect();
        let took = started.elapsed();
        let _ = top.kill();
        let _ = top.wait();
        assert_eq!(lines.len(), 4, "{args:?}: {lines:?}");
        assert!(took >= Duration::from_millis(2500), "{args:?}: 4 lines in {took:?}");
        let last = &lines[3];
        for service in SERVICES {
            assert!(last.contains(&format!("| {service} pid ")), "{args:?}: {last}");
        }
        assert!(last.contains(" Hz ") && last.contains("RMSE"), "{args:?}: {last}");
    }
    stop(&run, up);
}
