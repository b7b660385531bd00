//! Swap windows: the cycles around each observer hand-over (a swap, or a restart), each with
//! its worst cycle. A hand-over is the first cycle whose command carries a newer observer
//! generation than the cycles before; its window runs from [`BEFORE`] cycles before it (the
//! new observer's start and its shadow) to [`AFTER`] cycles after it (the old one's exit).

use std::collections::VecDeque;

use crate::recorder::WorstCycle;

/// Cycles of a window before its hand-over (2 s at 50 ms).
pub const BEFORE: u64 = 40;
/// Cycles of a window after its hand-over (1 s at 50 ms).
pub const AFTER: u64 = 20;

/// One hand-over and the cycles around it.
#[derive(Clone, Debug, PartialEq)]
pub struct SwapWindow {
    /// The first cycle of the new generation, and its simulated time.
    pub seq: u64,
    pub sim_time_s: f64,
    pub from_generation: u32,
    pub to_generation: u32,
    /// The window's cycles, `seq − BEFORE` … `seq + AFTER`.
    pub first: u64,
    pub last: u64,
    /// Cycles of the window recorded, and of those the missed ones.
    pub cycles: u64,
    pub misses: u64,
    pub worst: Option<WorstCycle>,
}

/// A closed cycle as a window sees it: its `seq`, whether it missed its deadline, and its
/// measured length if it has one (a cycle without a command has none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closed {
    pub seq: u64,
    pub missed: bool,
    pub measured: Option<WorstCycle>,
}

impl SwapWindow {
    fn add(&mut self, c: &Closed) {
        if (self.first..=self.last).contains(&c.seq) {
            self.cycles += 1;
            self.misses += u64::from(c.missed);
            if let Some(m) = c.measured.filter(|m| self.worst.is_none_or(|w| (m.missed, m.ns) > (w.missed, w.ns))) {
                self.worst = Some(m);
            }
        }
    }
}

/// Finds the hand-overs among the closed cycles and keeps each window's worst cycle.
#[derive(Clone, Debug, Default)]
pub struct SwapWindows {
    generation: u32,
    /// The last [`BEFORE`] closed cycles, for the window of a hand-over found later.
    recent: VecDeque<Closed>,
    windows: Vec<SwapWindow>,
}

impl SwapWindows {
    /// A closed cycle, and the generation of the observer its command used (0: no command,
    /// which says nothing about the generation).
    pub fn cycle(&mut self, c: Closed, generation: u32, sim_time_s: f64) {
        if generation > self.generation {
            if self.generation > 0 {
                self.open(c.seq, sim_time_s, generation);
            }
            self.generation = generation;
        }
        for w in self.windows.iter_mut().filter(|w| c.seq <= w.last) {
            w.add(&c);
        }
        if self.recent.len() == BEFORE as usize {
            self.recent.pop_front();
        }
        self.recent.push_back(c);
    }

    fn open(&mut self, seq: u64, sim_time_s: f64, generation: u32) {
        let mut w = SwapWindow {
            seq,
            sim_time_s,
            from_generation: self.generation,
            to_generation: generation,
            first: seq.saturating_sub(BEFORE),
            last: seq + AFTER,
            cycles: 0,
            misses: 0,
            worst: None,
        };
        for r in &self.recent {
            w.add(r);
        }
        self.windows.push(w);
    }

    pub fn finish(self) -> Vec<SwapWindow> {
        self.windows
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Stage;

    fn cycle(seq: u64, us: u64) -> Closed {
        let measured = (us > 0).then_some(WorstCycle {
            seq,
            sim_time_s: seq as f64 * 0.05,
            stage: Stage::Cycle,
            ns: us * 1000,
            missed: false,
        });
        Closed { seq, missed: us == 0, measured }
    }

    #[test]
    fn each_hand_over_gets_the_worst_cycle_around_it() {
        let mut windows = SwapWindows::default();
        for seq in 0..300 {
            let generation = if seq < 100 {
                1
            } else if seq < 200 {
                2
            } else {
                3
            };
            let us = match seq {
                50 => 900,      // before the first window
                90 => 800,      // inside it, before the hand-over
                215 => 700,     // inside the second, after the hand-over
                190 | 210 => 0, // without a command: missed
                _ => 100,
            };
            windows.cycle(cycle(seq, us), if seq == 150 { 0 } else { generation }, seq as f64 * 0.05);
        }
        let w = windows.finish();
        assert_eq!(w.len(), 2);
        assert_eq!((w[0].seq, w[0].from_generation, w[0].to_generation, w[0].first, w[0].last), (100, 1, 2, 60, 120));
        assert_eq!(w[0].cycles, 61);
        assert_eq!(w[0].worst.map(|c| c.seq), Some(90));
        assert_eq!(
            (w[1].seq, w[1].to_generation, w[1].worst.map(|c| c.seq), w[1].misses, w[1].cycles),
            (200, 3, Some(215), 2, 61)
        );
    }
}
