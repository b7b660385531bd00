//! Observer hand-over: two estimate publishers at once both reach the
//! subscriber; one more than the service allows is refused.

mod common;

use common::{receive, RunGuard};
use eddy_ipc::{StackSettings, Transport, Waiter};
use eddy_shared_types::Estimate;
use iceoryx2::port::publisher::PublisherCreateError;

#[test]
fn two_estimate_publishers_reach_the_subscriber_and_a_third_is_refused() {
    let guard = RunGuard::new("handover");
    let settings = StackSettings { max_publishers: 2, ..StackSettings::default() };
    let supervisor = Transport::new(&guard.run).unwrap();
    let _services = supervisor.create_services(&settings).unwrap();

    let mpc = Transport::new(&guard.run).unwrap();
    let mut estimates = mpc.inbox::<Estimate>(&settings).unwrap();
    let waiter = Waiter::new().unwrap();

    let old_observer = Transport::new(&guard.run).unwrap();
    let new_observer = Transport::new(&guard.run).unwrap();
    let mut old = old_observer.outbox::<Estimate>(&settings).unwrap();
    let mut new = new_observer.outbox::<Estimate>(&settings).unwrap();

    let third = Transport::new(&guard.run).unwrap();
    let refused = third.outbox::<Estimate>(&settings).unwrap_err();
    assert_eq!(
        refused.cause::<PublisherCreateError>(),
        Some(&PublisherCreateError::ExceedsMaxSupportedPublishers),
        "{refused}"
    );

    for seq in 10..13 {
        old.send(|e| (e.header.seq, e.header.generation) = (seq, 1)).unwrap();
        new.send(|e| (e.header.seq, e.header.generation) = (seq, 2)).unwrap();
    }
    let mut got: Vec<_> =
        receive(&waiter, &mut estimates, 6).iter().map(|e| (e.header.generation, e.header.seq)).collect();
    // Each publisher has its own queue: the order across them is arbitrary.
    got.sort();
    assert_eq!(got, [(1, 10), (1, 11), (1, 12), (2, 10), (2, 11), (2, 12)]);

    // Once the old observer is gone, its slot is free again.
    drop(old);
    third.outbox::<Estimate>(&settings).unwrap();
}
