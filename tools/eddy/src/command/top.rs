use std::collections::VecDeque;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context;
use eddy_flight::{Event, Events, Follow};
use eddy_ipc::{Inbox, Payload, RunName, StackSettings, Transport};
use eddy_runtime::Shutdown;
use eddy_shared_types::{monotonic_ns, Command, Cycle, Estimate, Measurement};
use eddy_stack::TelemetryRow;
use ratatui::crossterm::event::{self, Event as Key, KeyCode, KeyModifiers};
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Modifier, Style};
use ratatui::widgets::{Block, List, Paragraph, Row, Table};

use crate::exit::{self, Failure};
use crate::supervisor::control::{self, ProcessStatus, Request, Status};
use crate::supervisor::registry;

/// The window of the rates and compute times.
const WINDOW_NS: u64 = 10_000_000_000;
/// How often the supervisor is asked for its processes, and a --plain line printed.
const EVERY: Duration = Duration::from_secs(1);
/// How often the samples are drained (a listener's inbox holds 64 per publisher).
const DRAIN: Duration = Duration::from_millis(20);
/// Events kept on screen.
const EVENTS: usize = 8;

/// A live view of a running stack (ratatui), or one line per second.
///
/// `eddy top [--run NAME]` attaches to a run of `eddy up` as one more read-only subscriber of
/// its measurement, estimate, command and cycle samples (it never slows the stack: a listener's
/// inbox overwrites its oldest sample) and asks the supervisor once a second for its processes.
/// Per process: role, pid, observer generation, restarts, state, its sample rate and the age
/// of its newest sample, its compute time p50 / p99 / max over the last 10 s (simulator: the
/// cycle, measurement published to command received; observer and MPC: input received to
/// output published) and its misses (simulator: missed deadlines; observer: rejected inputs;
/// MPC: commands without the observer). The vehicle: simulated time, segment, cross-track
/// error, depth, speed and the cross-track RMSE so far (from timeseries.csv); the last events
/// (failsafe and fallback periods, generations, cold starts). q or Esc quits. Without a
/// terminal on stdout, or with --plain, it prints one line per second instead. It ends when
/// the run does.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct TopArgs {
    /// The run to watch [default: the only live one]
    #[arg(long, value_name = "NAME")]
    run: Option<String>,
    /// One line per second, no screen
    #[arg(long)]
    plain: bool,
}

pub fn run(args: &TopArgs) -> Result<(), Failure> {
    let run = registry::pick(args.run.as_deref())?;
    let status = ask(&run).with_context(|| format!("run {run}"))?;
    let shutdown = Shutdown::install().map_err(anyhow::Error::from)?;
    let mut tap = Tap::open(&run, &status)?;
    if args.plain || !std::io::stdout().is_terminal() {
        plain(&run, &mut tap, &shutdown)
    } else {
        screen(&run, &mut tap)
    }
}

fn ask(run: &RunName) -> anyhow::Result<Status> {
    Ok(serde_json::from_value(control::request(run, Request::Status)?)?)
}

fn plain(run: &RunName, tap: &mut Tap, shutdown: &Shutdown) -> Result<(), Failure> {
    let mut next = Instant::now() + EVERY;
    while !shutdown.requested() {
        tap.drain()?;
        if Instant::now() >= next {
            next += EVERY;
            let Ok(status) = ask(run) else { break };
            tap.status = status;
            if writeln!(std::io::stdout(), "{}", tap.line()).is_err() {
                return Ok(()); // whoever read the lines is gone (`| head`)
            }
        }
        std::thread::sleep(DRAIN);
    }
    let _ = writeln!(std::io::stdout(), "run {run} ended");
    Ok(())
}

fn screen(run: &RunName, tap: &mut Tap) -> Result<(), Failure> {
    let mut terminal = ratatui::init();
    let result = (|| -> anyhow::Result<()> {
        let mut next = Instant::now();
        loop {
            tap.drain()?;
            if Instant::now() >= next {
                next += EVERY;
                let Ok(status) = ask(run) else { return Ok(()) };
                tap.status = status;
                terminal.draw(|frame| draw(frame, tap))?;
            }
            if event::poll(DRAIN)? {
                if let Key::Key(key) = event::read()? {
                    let ctrl_c = key.code == KeyCode::Char('c') && key.modifiers.contains(KeyModifiers::CONTROL);
                    if matches!(key.code, KeyCode::Char('q') | KeyCode::Esc) || ctrl_c {
                        return Ok(());
                    }
                }
            }
        }
    })();
    ratatui::restore();
    result?;
    println!("eddy top: run {run}: done");
    Ok(())
}

/// One output stream of a process: (arrival, seq, compute ns) over the window, and misses.
#[derive(Default)]
struct Stream {
    recent: VecDeque<(u64, u64, u64)>,
    misses: u64,
}

impl Stream {
    fn push(&mut self, now: u64, seq: u64, compute_ns: u64) {
        self.recent.push_back((now, seq, compute_ns));
        while self.recent.front().is_some_and(|(t, ..)| now.saturating_sub(*t) > WINDOW_NS) {
            self.recent.pop_front();
        }
    }

    /// Samples per second over the window, from their sequence numbers (robust to drops).
    fn rate(&self) -> Option<f64> {
        let (first, last) = (self.recent.front()?, self.recent.back()?);
        let span = last.0.saturating_sub(first.0) as f64 / 1e9;
        (span > 0.0).then(|| last.1.saturating_sub(first.1) as f64 / span)
    }

    fn age_ms(&self, now: u64) -> Option<f64> {
        self.recent.back().map(|(t, ..)| now.saturating_sub(*t) as f64 / 1e6)
    }

    /// p50, p99 and max of the compute times (ms).
    fn compute_ms(&self) -> Option<[f64; 3]> {
        let mut ns: Vec<u64> = self.recent.iter().map(|r| r.2).collect();
        ns.sort_unstable();
        let pick = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize] as f64 / 1e6;
        (!ns.is_empty()).then(|| [pick(0.5), pick(0.99), pick(1.0)])
    }
}

/// What the view has seen of the run.
struct Tap {
    measurements: Inbox<Measurement>,
    estimates: Inbox<Estimate>,
    commands: Inbox<Command>,
    cycles: Inbox<Cycle>,
    /// Kept for the inboxes' lifetime.
    _transport: Transport,
    rows: Follow,
    status: Status,
    /// simulator, observer, mpc
    streams: [Stream; 3],
    row: Option<TelemetryRow>,
    rows_seen: u64,
    sum_e2: f64,
    events: Events,
    found: Vec<Event>,
    last_events: VecDeque<Event>,
}

impl Tap {
    fn open(run: &RunName, status: &Status) -> anyhow::Result<Self> {
        let transport = Transport::new(run)?;
        let settings = StackSettings::listener();
        Ok(Self {
            measurements: transport.inbox(&settings)?,
            estimates: transport.inbox(&settings)?,
            commands: transport.inbox(&settings)?,
            cycles: transport.inbox(&settings)?,
            _transport: transport,
            rows: Follow::new(PathBuf::from(&status.out).join("timeseries.csv"), 1),
            status: status.clone(),
            streams: Default::default(),
            row: None,
            rows_seen: 0,
            sum_e2: 0.0,
            events: Events::default(),
            found: Vec::new(),
            last_events: VecDeque::new(),
        })
    }

    fn drain(&mut self) -> anyhow::Result<()> {
        fn take<T: Payload + Copy>(inbox: &mut Inbox<T>) -> anyhow::Result<Vec<T>> {
            inbox.update_connections()?;
            let mut all = Vec::new();
            inbox.drain(|s| all.push(*s))?;
            Ok(all)
        }
        let now = monotonic_ns();
        take(&mut self.measurements)?; // connected, so the simulator counts this view; unused
        for c in take(&mut self.cycles)? {
            let s = &c.header.stamps;
            let [sim, ..] = &mut self.streams;
            sim.push(now, c.header.seq, s.command_received_ns.saturating_sub(s.measurement_published_ns));
            sim.misses += u64::from(c.has(Cycle::MISSED));
        }
        for e in take(&mut self.estimates)?.into_iter().filter(Estimate::in_charge) {
            let s = &e.header.stamps;
            self.streams[1].push(now, e.header.seq, s.estimate_published_ns.saturating_sub(s.observer_received_ns));
            self.streams[1].misses = e.rejected_inputs;
            self.events.estimate(&e, &mut self.found);
        }
        for c in take(&mut self.commands)? {
            let s = &c.header.stamps;
            self.streams[2].push(now, c.header.seq, s.command_published_ns.saturating_sub(s.mpc_received_ns));
            self.streams[2].misses += u64::from(c.flags & Command::FALLBACK_NO_OBSERVER != 0);
            self.events.command(&c, &mut self.found);
        }
        for line in self.rows.lines().context("reading timeseries.csv")? {
            if let Ok(row) = TelemetryRow::parse(&line) {
                self.events.row(self.rows_seen, &row, &mut self.found);
                self.rows_seen += 1;
                self.sum_e2 += row.cross_track * row.cross_track;
                self.row = Some(row);
            }
        }
        for event in self.found.drain(..) {
            self.last_events.push_back(event);
            if self.last_events.len() > EVENTS {
                self.last_events.pop_front();
            }
        }
        Ok(())
    }

    fn stream(&self, role: &str) -> Option<&Stream> {
        match role {
            "simulator" => Some(&self.streams[0]),
            "observer" => Some(&self.streams[1]),
            "mpc" => Some(&self.streams[2]),
            _ => None,
        }
    }

    /// `t 12.3 s, segment 2, e_y 0.41 m, depth 15.0 m, speed 2.60 m/s, RMSE 0.45 m`.
    fn vehicle(&self) -> String {
        let Some(r) = &self.row else { return "no telemetry row yet".into() };
        let speed = (r.nu[0] * r.nu[0] + r.nu[1] * r.nu[1] + r.nu[2] * r.nu[2]).sqrt();
        let rmse = (self.sum_e2 / self.rows_seen.max(1) as f64).sqrt();
        format!(
            "t {:.1} s, segment {}, e_y {:.2} m, depth {:.1} m, speed {speed:.2} m/s, RMSE {rmse:.2} m",
            r.t, r.segment, r.cross_track, r.eta[2]
        )
    }

    /// The cells of process `p`: role, pid, gen, restarts, state, rate, age, p50, p99, max, misses.
    fn cells(&self, p: &ProcessStatus, now: u64) -> [String; 11] {
        let dash = || "-".to_owned();
        let s = self.stream(&p.role);
        let compute = s.and_then(Stream::compute_ms);
        let ms = |i: usize| compute.map_or_else(dash, |c| format!("{:.2}", c[i]));
        [
            p.role.clone(),
            p.pid.map_or_else(dash, |v| v.to_string()),
            p.generation.map_or_else(dash, |v| v.to_string()),
            p.restarts.to_string(),
            p.state.clone(),
            s.and_then(Stream::rate).map_or_else(dash, |r| format!("{r:.1}")),
            s.and_then(|s| s.age_ms(now)).map_or_else(dash, |a| format!("{a:.0}")),
            ms(0),
            ms(1),
            ms(2),
            s.map_or_else(dash, |s| s.misses.to_string()),
        ]
    }

    /// The --plain line: the vehicle, then per process role, rate, age, p99 and misses.
    fn line(&self) -> String {
        let now = monotonic_ns();
        let mut line = format!("{} | {}", self.status.run, self.vehicle());
        for p in &self.status.processes {
            let c = self.cells(p, now);
            line += &format!(" | {} pid {} {}", c[0], c[1], c[4]);
            if self.stream(&p.role).is_some() {
                line += &format!(" {} Hz age {} ms p99 {} ms misses {}", c[5], c[6], c[8], c[10]);
            }
        }
        line
    }
}

const HEADER: [&str; 11] =
    ["role", "pid", "gen", "restarts", "state", "rate Hz", "age ms", "p50 ms", "p99 ms", "max ms", "misses"];

fn draw(frame: &mut ratatui::Frame, tap: &Tap) {
    let status = &tap.status;
    let [title, table, vehicle, events] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(status.processes.len() as u16 + 3),
        Constraint::Length(3),
        Constraint::Min(3),
    ])
    .areas(frame.area());
    let progress = status.cycle.map_or(0, |c| c + 1);
    frame.render_widget(
        Paragraph::new(format!(
            "eddy top: run {} ({} / {}, {}), cycle {progress} of {}, up {:.0} s; q quits",
            status.run, status.scenario, status.controller, status.mode, status.cycles_max, status.elapsed_s
        ))
        .style(Style::new().add_modifier(Modifier::BOLD)),
        title,
    );
    let now = monotonic_ns();
    let rows = status.processes.iter().map(|p| Row::new(tap.cells(p, now)));
    let widths = [9, 8, 4, 8, 18, 8, 7, 7, 7, 7, 7].map(Constraint::Length);
    let header = Row::new(HEADER).style(Style::new().add_modifier(Modifier::BOLD));
    let block = Block::bordered().title(" processes (compute over the last 10 s) ");
    frame.render_widget(Table::new(rows, widths).header(header).block(block), table);
    frame.render_widget(Paragraph::new(tap.vehicle()).block(Block::bordered().title(" vehicle ")), vehicle);
    let lines = tap.last_events.iter().rev().map(|e| format!("t {:>7.2} s  {}", e.t, e.message));
    frame.render_widget(List::new(lines).block(Block::bordered().title(" last events ")), events);
}
