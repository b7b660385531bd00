//! The simulator's loop: it owns the clock, so it paces the cycles itself (in realtime on
//! absolute deadlines), publishes each measurement, waits for the cycle's command through the
//! common input screen, applies it and records the period.

use std::time::{Duration, Instant};

use eddy_ipc::{Inbox, Outbox, StackSettings, Waiter};
use eddy_runtime::service::Published;
use eddy_runtime::{ClockMode, Fault, Shutdown, POLL};
use eddy_shared_types::{monotonic_ns, Command, Cycle, Estimate, Measurement};

use crate::recorder::{Recorder, RunSummary};
use crate::{Args, FLAG_FAILSAFE, FLAG_FALLBACK};

struct Ports {
    measurements: Outbox<Measurement>,
    commands: Inbox<Command>,
    cycles: Outbox<Cycle>,
    /// Lockstep with scripted swaps: the estimates, for the new observers' announcements.
    announcements: Option<Inbox<Estimate>>,
    waiter: Waiter,
}

pub fn run(args: &Args) -> Result<(), Fault> {
    let shutdown = Shutdown::install()?;
    let config = args.node.mission_config()?;
    let mut stage = config.simulator_stage().map_err(|e| Fault::Config(e.to_string()))?;
    let transport = args.node.transport("simulator")?;
    let settings = StackSettings::default();
    let mut ports = Ports {
        measurements: transport.outbox(&settings).map_err(Fault::transport)?,
        commands: transport.inbox(&settings).map_err(Fault::transport)?,
        cycles: transport.outbox(&settings).map_err(Fault::transport)?,
        announcements: match (args.node.mode, args.swap_step.is_empty()) {
            (ClockMode::Lockstep, false) => Some(transport.inbox(&settings).map_err(Fault::transport)?),
            _ => None,
        },
        waiter: args.node.waiter()?,
    };
    let mut recorder = Recorder::create(&args.out, args.node.mode)?;
    wait_for_peers(&ports, args, &shutdown)?;
    let ts = Duration::from_secs_f64(config.plant.ts);
    let epoch = Instant::now() + ts;
    let mut failsafe = Failsafe::new(args.failsafe_hold);
    while !shutdown.requested() && !stage.complete() && stage.step_count() < config.max_steps() {
        let k = stage.step_count();
        if args.node.mode == ClockMode::Realtime {
            sleep_until(epoch + ts * k as u32);
        } else if args.swap_step.contains(&k) {
            await_swap(&mut ports, args, k, &shutdown)?;
        }
        let mut m = stage.measure();
        m.stamp_published(monotonic_ns());
        ports.measurements.send(|out| *out = m).map_err(Fault::transport)?;
        let deadline = match args.node.mode {
            ClockMode::Lockstep => Instant::now() + Duration::from_millis(args.command_timeout_ms),
            ClockMode::Realtime => epoch + ts * (k as u32 + 1),
        };
        let received = await_command(&mut ports, k, deadline, &shutdown, &mut recorder)?;
        if received.is_none() && shutdown.requested() {
            break; // stopped while waiting: this cycle was never flown, so it is not recorded
        }
        let (command, flags) = failsafe.choose(received);
        let row = stage.apply(&command, flags);
        let cycle = cycle_record(&m, received.as_ref(), args.node.mode);
        ports.cycles.send(|out| *out = cycle).map_err(Fault::transport)?;
        recorder.record(&row, received.as_ref(), cycle.missed())?;
    }
    let summary = RunSummary {
        completed: stage.complete(),
        steps: stage.step_count(),
        mode: args.node.mode.name(),
        failsafe_cycles: failsafe.cycles,
        metrics: stage.metrics(),
        ..recorder.summary()
    };
    recorder.finish(&summary)
}

/// Waits until the observer and the MPC (and any listener the supervisor asked for) subscribe.
fn wait_for_peers(ports: &Ports, args: &Args, shutdown: &Shutdown) -> Result<(), Fault> {
    let until = Instant::now() + Duration::from_secs_f64(args.startup_timeout_s);
    while ports.measurements.subscribers() < args.subscribers || ports.commands.publishers() < 1 {
        if shutdown.requested() {
            return Ok(());
        }
        if Instant::now() > until {
            return Err(Fault::PeerLost(format!(
                "after {} s: {} of {} measurement subscribers, {} command publishers",
                args.startup_timeout_s,
                ports.measurements.subscribers(),
                args.subscribers,
                ports.commands.publishers()
            )));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// Waits until the new observer of the swap at cycle `k` announces the cycle it takes over at
/// (after `k`), or gives up after `--startup-timeout-s` (the supervisor then reports the swap
/// abandoned).
fn await_swap(ports: &mut Ports, args: &Args, k: u64, shutdown: &Shutdown) -> Result<(), Fault> {
    let Some(inbox) = ports.announcements.as_mut() else { return Ok(()) };
    let until = Instant::now() + Duration::from_secs_f64(args.startup_timeout_s);
    let mut announced = false;
    while !announced && !shutdown.requested() {
        if Instant::now() > until {
            eddy_runtime::exit::say(&format!(
                "simulator: no new observer announced itself for the swap at cycle {k}; flying on"
            ));
            break;
        }
        inbox.update_connections().map_err(Fault::transport)?;
        inbox
            .drain(|e| announced |= e.flags & Estimate::TAKEOVER != 0 && e.header.seq >= k)
            .map_err(Fault::transport)?;
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(())
}

/// Command k if it arrives, valid, before `deadline`. Commands of other cycles are dropped and
/// invalid ones rejected; both are counted by the recorder. The deadline is hard: a command
/// found after it (it came while the simulator was waking up at the deadline) is late, and the
/// period is flown as missed, so that the simulator's misses and the latency tool's (a full
/// cycle longer than the period) are the same cycles.
fn await_command(
    ports: &mut Ports,
    k: u64,
    deadline: Instant,
    shutdown: &Shutdown,
    recorder: &mut Recorder,
) -> Result<Option<Command>, Fault> {
    loop {
        let mut found = None;
        ports.commands.drain(|c| recorder.screen(c, k, &mut found)).map_err(Fault::transport)?;
        let now = Instant::now();
        if let Some(mut c) = found {
            c.header.stamps.command_received_ns = monotonic_ns();
            return Ok((now <= deadline).then_some(c));
        }
        if now >= deadline || shutdown.requested() {
            return Ok(None);
        }
        ports.commands.update_connections().map_err(Fault::transport)?;
        ports.waiter.wait(&[&ports.commands], (deadline - now).min(POLL)).map_err(Fault::transport)?;
    }
}

/// The record of cycle `m.header.seq`: the received command's header (all six stamps), or the
/// measurement's with the failsafe flags when no command came in time.
fn cycle_record(m: &Measurement, received: Option<&Command>, mode: ClockMode) -> Cycle {
    let realtime = mode == ClockMode::Realtime;
    let (header, flags) = match received {
        Some(c) => (c.header, 0),
        None => (m.header, Cycle::FAILSAFE | if realtime { Cycle::MISSED } else { 0 }),
    };
    Cycle { header, flags: flags | if realtime { Cycle::REALTIME } else { 0 }, reserved: 0 }
}

/// The failsafe: hold the last good command for `hold` cycles, then fins zero, thrust off.
struct Failsafe {
    hold: u32,
    last: Command,
    missing: u32,
    cycles: u64,
}

impl Failsafe {
    fn new(hold: u32) -> Self {
        Self { hold, last: Command::default(), missing: 0, cycles: 0 }
    }

    fn choose(&mut self, received: Option<Command>) -> (Command, u32) {
        match received {
            Some(c) => {
                self.missing = 0;
                self.last = c;
                let flags = if c.flags & Command::FALLBACK_NO_OBSERVER != 0 { FLAG_FALLBACK } else { 0 };
                (c, flags)
            }
            None => {
                self.missing += 1;
                self.cycles += 1;
                if self.missing > self.hold {
                    self.last.u_c = [0.0; 3];
                }
                (self.last, FLAG_FAILSAFE)
            }
        }
    }
}

fn sleep_until(t: Instant) {
    let now = Instant::now();
    if t > now {
        std::thread::sleep(t - now);
    }
}
