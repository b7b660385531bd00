//! Who passes samples to whom: one hop (simulator ⇄ echo) or the stack's three-process ring
//! (simulator → observer → MPC → simulator), and what each role stamps.

use eddy_latency::Stage;
use eddy_shared_types::{monotonic_ns, Header};

/// A process of a benchmark; the simulator is the measuring parent, the others its children.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Sends measurements, receives commands.
    Simulator,
    /// One hop: receives a measurement and answers with a command.
    Echo,
    /// Receives measurements, sends estimates.
    Observer,
    /// Receives estimates, sends commands.
    Mpc,
}

/// The ring of roles one lap passes through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topology {
    /// Simulator → echo → simulator: one measured hop (measurement published → received).
    Hop,
    /// Simulator → observer → MPC → simulator: the stack's cycle.
    Ring,
}

/// `seq` of the sample that tells the children to stop after passing it on.
pub const STOP: u64 = u64::MAX;

impl Role {
    pub const CHILDREN: [Role; 3] = [Role::Echo, Role::Observer, Role::Mpc];

    /// The child role called `name`.
    pub fn child(name: &str) -> Option<Role> {
        Role::CHILDREN.into_iter().find(|r| r.name() == name)
    }

    pub fn name(self) -> &'static str {
        match self {
            Role::Simulator => "simulator",
            Role::Echo => "echo",
            Role::Observer => "observer",
            Role::Mpc => "mpc",
        }
    }

    /// Writes this role's stamps into the header of a sample it received and passes on.
    pub fn stamp(self, header: &mut Header) {
        let s = &mut header.stamps;
        match self {
            Role::Simulator => s.command_received_ns = monotonic_ns(),
            Role::Echo => s.observer_received_ns = monotonic_ns(),
            Role::Observer => {
                s.observer_received_ns = monotonic_ns();
                s.estimate_published_ns = monotonic_ns();
            }
            Role::Mpc => {
                s.mpc_received_ns = monotonic_ns();
                s.command_published_ns = monotonic_ns();
            }
        }
    }
}

impl Topology {
    pub const ALL: [Topology; 2] = [Topology::Hop, Topology::Ring];

    pub fn parse(name: &str) -> Option<Topology> {
        Topology::ALL.into_iter().find(|t| t.name() == name)
    }

    pub fn name(self) -> &'static str {
        match self {
            Topology::Hop => "hop",
            Topology::Ring => "ring",
        }
    }

    /// The roles in lap order, the simulator first.
    pub fn roles(self) -> &'static [Role] {
        match self {
            Topology::Hop => &[Role::Simulator, Role::Echo],
            Topology::Ring => &[Role::Simulator, Role::Observer, Role::Mpc],
        }
    }

    /// The role `role` passes its samples to.
    pub fn next(self, role: Role) -> Role {
        let roles = self.roles();
        let at = roles.iter().position(|&r| r == role).expect("the role belongs to the topology");
        roles[(at + 1) % roles.len()]
    }

    /// The stage the simulator measures of a finished lap: the hop (measurement published →
    /// echo received, stamped as the observer's receipt) or the full ring (measurement
    /// published → command received).
    pub fn lap(self) -> Stage {
        match self {
            Topology::Hop => Stage::SimToObserver,
            Topology::Ring => Stage::Cycle,
        }
    }
}
