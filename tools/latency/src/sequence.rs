//! Sequence accounting of one sample stream: which cycles arrived, which came twice, which
//! came after a later one, and which never came.

use std::collections::HashSet;

/// How a sample's `seq` relates to the ones before it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrival {
    /// Newer than every `seq` so far.
    InOrder,
    /// New, but older than one already seen.
    OutOfOrder,
    /// Seen before.
    Duplicate,
}

/// The `seq`s of one stream seen so far. A cycle between the first and the newest `seq` that
/// never arrived is lost.
#[derive(Clone, Debug, Default)]
pub struct SeqAccount {
    seen: HashSet<u64>,
    first: Option<u64>,
    newest: Option<u64>,
    duplicates: u64,
    out_of_order: u64,
}

impl SeqAccount {
    /// Files `seq` and says how it arrived.
    pub fn observe(&mut self, seq: u64) -> Arrival {
        if !self.seen.insert(seq) {
            self.duplicates += 1;
            return Arrival::Duplicate;
        }
        self.expect_from(seq);
        if self.newest.is_some_and(|n| seq < n) {
            self.out_of_order += 1;
            return Arrival::OutOfOrder;
        }
        self.newest = Some(seq);
        Arrival::InOrder
    }

    /// Declares that the stream should hold every cycle from `seq` on (e.g. its measurement was
    /// seen), so a missing one before the first arrival counts as lost too.
    pub fn expect_from(&mut self, seq: u64) {
        self.first = Some(self.first.map_or(seq, |f| f.min(seq)));
    }

    /// The newest `seq` received, if any.
    pub fn newest(&self) -> Option<u64> {
        self.newest
    }

    pub fn contains(&self, seq: u64) -> bool {
        self.seen.contains(&seq)
    }

    /// Distinct `seq`s received.
    pub fn received(&self) -> u64 {
        self.seen.len() as u64
    }

    /// Cycles from the first expected to the newest received that never arrived.
    pub fn lost(&self) -> u64 {
        match (self.first, self.newest) {
            (Some(first), Some(newest)) if newest >= first => newest - first + 1 - self.received(),
            _ => 0,
        }
    }

    pub fn duplicates(&self) -> u64 {
        self.duplicates
    }

    pub fn out_of_order(&self) -> u64 {
        self.out_of_order
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Arrival::*;

    #[test]
    fn counts_gaps_repeats_and_late_arrivals() {
        let mut account = SeqAccount::default();
        let arrivals: Vec<Arrival> = [3, 4, 7, 5, 5, 8, 2].into_iter().map(|s| account.observe(s)).collect();
        assert_eq!(arrivals, [InOrder, InOrder, InOrder, OutOfOrder, Duplicate, InOrder, OutOfOrder]);
        // 2..=8 expected; 6 never came.
        assert_eq!((account.received(), account.lost()), (6, 1));
        assert_eq!((account.duplicates(), account.out_of_order()), (1, 2));
    }

    #[test]
    fn expected_cycles_before_the_first_arrival_are_lost() {
        let mut account = SeqAccount::default();
        account.expect_from(10);
        assert_eq!(account.lost(), 0);
        account.observe(12);
        account.observe(13);
        assert_eq!(account.lost(), 2);
        assert!(account.contains(12) && !account.contains(11));
    }
}
