//! Two runs on one machine do not see each other's samples or files.

mod common;

use common::{receive, run_files, RunGuard};
use eddy_ipc::{RunName, StackSettings, Transport, Waiter};
use eddy_shared_types::Measurement;

#[test]
fn two_runs_do_not_see_each_others_samples() {
    // One run name of the longest allowed length, to show its paths fit.
    let (a, b) = (RunGuard::new("iso-a"), RunGuard::padded("iso-b", RunName::MAX_LEN));
    let settings = StackSettings::default();
    let (ta, tb) = (Transport::new(&a.run).unwrap(), Transport::new(&b.run).unwrap());
    let (mut out_a, mut out_b) =
        (ta.outbox::<Measurement>(&settings).unwrap(), tb.outbox::<Measurement>(&settings).unwrap());
    let (mut in_a, mut in_b) =
        (ta.inbox::<Measurement>(&settings).unwrap(), tb.inbox::<Measurement>(&settings).unwrap());
    let waiter = Waiter::new().unwrap();

    out_a.send(|m| m.header.seq = 1).unwrap();
    out_b.send(|m| m.header.seq = 2).unwrap();
    let seqs = |got: Vec<Measurement>| got.iter().map(|m| m.header.seq).collect::<Vec<_>>();
    assert_eq!(seqs(receive(&waiter, &mut in_a, 1)), [1]);
    assert_eq!(seqs(receive(&waiter, &mut in_b, 1)), [2]);
    assert_eq!(in_a.drain(|_| ()).unwrap() + in_b.drain(|_| ()).unwrap(), 0);

    let (files_a, files_b) = (run_files(&a.run), run_files(&b.run));
    assert!(!files_a.is_empty() && !files_b.is_empty());
    assert!(files_a.iter().all(|f| !files_b.contains(f)));
}
