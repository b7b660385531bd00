//! The two transports under test, behind one [`Link`]: a process receives the samples of its
//! inbound type and sends those of its outbound type, either over eddy-ipc (iceoryx2 shared
//! memory, woken by its event service) or over Unix-domain stream sockets carrying the
//! samples' bytes (woken by a blocking read).

use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use eddy_ipc::{Inbox, Outbox, Payload, RunName, StackSettings, Transport, Waiter};
use eddy_shared_types::{Command, Estimate, Header, Measurement};

use crate::topology::{Role, Topology};

/// How long a process waits for its peer's socket to appear.
const CONNECT_PATIENCE: Duration = Duration::from_secs(10);

/// Which transport a benchmark uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Iceoryx2,
    Uds,
}

impl Kind {
    pub const ALL: [Kind; 2] = [Kind::Iceoryx2, Kind::Uds];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Iceoryx2 => "iceoryx2",
            Kind::Uds => "uds",
        }
    }

    pub fn parse(name: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// One process's ends of the ring.
pub trait Link {
    /// Sends a sample of the outbound type with `header`.
    fn send(&mut self, header: &Header) -> anyhow::Result<()>;
    /// The header of the next inbound sample, `None` if none came within `timeout`.
    fn receive(&mut self, timeout: Duration) -> anyhow::Result<Option<Header>>;
}

/// The link of `role` in `topology` on `run`: for sockets, the directory `dir` holds one
/// listening socket per role.
pub fn open(kind: Kind, role: Role, topology: Topology, run: &RunName, dir: &Path) -> anyhow::Result<Box<dyn Link>> {
    fn typed<In: Payload, Out: Payload>(
        kind: Kind,
        role: Role,
        topology: Topology,
        run: &RunName,
        dir: &Path,
    ) -> anyhow::Result<Box<dyn Link>> {
        Ok(match kind {
            Kind::Iceoryx2 => Box::new(IpcLink::<In, Out>::new(run)?),
            Kind::Uds => Box::new(UdsLink::<In, Out>::new(dir, role, topology.next(role))?),
        })
    }
    match role {
        Role::Simulator => typed::<Command, Measurement>(kind, role, topology, run, dir),
        Role::Echo => typed::<Measurement, Command>(kind, role, topology, run, dir),
        Role::Observer => typed::<Measurement, Estimate>(kind, role, topology, run, dir),
        Role::Mpc => typed::<Estimate, Command>(kind, role, topology, run, dir),
    }
}

/// eddy-ipc: an inbox, an outbox and a waiter, as the stack's nodes use them.
struct IpcLink<In: Payload, Out: Payload> {
    inbox: Inbox<In>,
    outbox: Outbox<Out>,
    waiter: Waiter,
    received: VecDeque<Header>,
    _transport: Transport,
}

impl<In: Payload, Out: Payload> IpcLink<In, Out> {
    fn new(run: &RunName) -> anyhow::Result<Self> {
        let transport = Transport::new(run)?;
        let settings = StackSettings::default();
        Ok(Self {
            inbox: transport.inbox(&settings)?,
            outbox: transport.outbox(&settings)?,
            waiter: Waiter::new()?,
            received: VecDeque::new(),
            _transport: transport,
        })
    }
}

impl<In: Payload, Out: Payload> Link for IpcLink<In, Out> {
    fn send(&mut self, header: &Header) -> anyhow::Result<()> {
        Ok(self.outbox.send(|out| *out.header_mut() = *header)?)
    }

    fn receive(&mut self, timeout: Duration) -> anyhow::Result<Option<Header>> {
        let until = Instant::now() + timeout;
        while self.received.is_empty() {
            self.inbox.drain(|s| self.received.push_back(*s.header()))?;
            let left = until.saturating_duration_since(Instant::now());
            if !self.received.is_empty() || left.is_zero() {
                break;
            }
            self.waiter.wait(&[&self.inbox], left)?;
        }
        Ok(self.received.pop_front())
    }
}

/// Unix-domain stream sockets: reads whole `In` samples from the peer before it, writes whole
/// `Out` samples to the one after it. A stream loses nothing, so `receive` simply blocks.
struct UdsLink<In, Out> {
    rx: UnixStream,
    tx: UnixStream,
    _types: std::marker::PhantomData<(In, Out)>,
}

fn socket(dir: &Path, role: Role) -> PathBuf {
    dir.join(format!("{}.sock", role.name()))
}

impl<In: Payload, Out: Payload> UdsLink<In, Out> {
    /// Listens on this role's socket, connects to the next role's, then accepts the previous.
    fn new(dir: &Path, role: Role, next: Role) -> anyhow::Result<Self> {
        let listener = UnixListener::bind(socket(dir, role)).with_context(|| format!("binding {role:?}'s socket"))?;
        let start = Instant::now();
        let tx = loop {
            match UnixStream::connect(socket(dir, next)) {
                Ok(stream) => break stream,
                Err(e) if start.elapsed() > CONNECT_PATIENCE => {
                    return Err(e).context(format!("connecting to {next:?}"))
                }
                Err(_) => std::thread::sleep(Duration::from_millis(2)),
            }
        };
        let (rx, _) = listener.accept()?;
        Ok(Self { rx, tx, _types: std::marker::PhantomData })
    }
}

impl<In: Payload, Out: Payload> Link for UdsLink<In, Out> {
    fn send(&mut self, header: &Header) -> anyhow::Result<()> {
        let mut sample = Out::default();
        *sample.header_mut() = *header;
        // SAFETY: the samples are #[repr(C)] structs of u32/u64/f64 without padding (their
        // layouts are asserted in eddy-shared-types), so all their bytes are initialised.
        let bytes = unsafe { std::slice::from_raw_parts((&sample as *const Out).cast::<u8>(), size_of::<Out>()) };
        Ok(self.tx.write_all(bytes)?)
    }

    fn receive(&mut self, _timeout: Duration) -> anyhow::Result<Option<Header>> {
        let mut sample = In::default();
        // SAFETY: as in `send`; moreover every byte pattern is a valid value of these fields.
        let bytes = unsafe { std::slice::from_raw_parts_mut((&mut sample as *mut In).cast::<u8>(), size_of::<In>()) };
        match self.rx.read_exact(bytes) {
            Ok(()) => Ok(Some(*sample.header())),
            Err(e) if e.kind() == ErrorKind::UnexpectedEof => bail!("the peer closed its socket"),
            Err(e) => Err(e.into()),
        }
    }
}
