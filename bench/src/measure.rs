//! The laps: the simulator sends a measurement, waits for it to come back around the ring and
//! records the lap from its stamps; the children pass every sample on.

use std::time::Duration;

use anyhow::bail;
use eddy_shared_types::{monotonic_ns, Header};
use hdrhistogram::Histogram;
use serde::Serialize;

use crate::link::Link;
use crate::topology::{Role, Topology, STOP};

/// Laps sent before recording starts: connections, page faults, caches.
pub const WARMUP: u64 = 500;
/// How long the simulator waits for a lap before it counts it lost and sends the next.
const LAP_TIMEOUT: Duration = Duration::from_millis(200);
/// How long a child waits for a sample before it gives up.
const CHILD_PATIENCE: Duration = Duration::from_secs(10);

/// What one benchmark measured, µs.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Laps {
    pub recorded: u64,
    /// Laps that never came back (only while the ports connect, if at all).
    pub lost: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

/// Sends laps until `rounds` came back after the warm-up, then the stop sample, and waits for
/// that to come back too.
pub fn laps(link: &mut dyn Link, topology: Topology, rounds: u64) -> anyhow::Result<Laps> {
    let mut histogram = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).expect("valid bounds");
    let (mut seq, mut lost) = (0, 0);
    while histogram.len() < rounds {
        let mut header = Header { seq, ..Header::default() };
        header.stamps.measurement_published_ns = monotonic_ns();
        link.send(&header)?;
        match lap(link, seq)? {
            Some(back) if seq >= WARMUP => histogram.saturating_record(topology.lap().span(&back.stamps).unwrap_or(0)),
            Some(_) => {}
            None => lost += 1,
        }
        seq += 1;
    }
    link.send(&Header { seq: STOP, ..Header::default() })?;
    lap(link, STOP)?; // the children have passed it on and can exit
    let us = |ns: u64| ns as f64 / 1e3;
    Ok(Laps {
        recorded: histogram.len(),
        lost,
        p50_us: us(histogram.value_at_quantile(0.5)),
        p99_us: us(histogram.value_at_quantile(0.99)),
        max_us: us(histogram.max()),
    })
}

/// Lap `seq` once it is back and stamped, `None` after the timeout; older laps are dropped.
fn lap(link: &mut dyn Link, seq: u64) -> anyhow::Result<Option<Header>> {
    while let Some(mut header) = link.receive(LAP_TIMEOUT)? {
        if header.seq == seq {
            Role::Simulator.stamp(&mut header);
            return Ok(Some(header));
        }
    }
    Ok(None)
}

/// A child's loop: stamps every sample and passes it on, until the stop sample has passed
/// (or nothing came for [`CHILD_PATIENCE`]: the simulator is gone).
pub fn pass_on(link: &mut dyn Link, role: Role) -> anyhow::Result<()> {
    loop {
        let Some(mut header) = link.receive(CHILD_PATIENCE)? else {
            bail!("{role:?}: no sample for {CHILD_PATIENCE:?}")
        };
        role.stamp(&mut header);
        link.send(&header)?;
        if header.seq == STOP {
            return Ok(());
        }
    }
}
