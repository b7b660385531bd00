//! The control socket: one JSON request per connection, one JSON reply, then the connection
//! closes. `{"cmd":"status"}` gets the [`Status`] object, `{"cmd":"down"}` gets `{"ok":true}`,
//! `{"cmd":"swap-observer","kind":"leso"}` gets `{"ok":true,"swap":N}` (the swap is
//! `swaps[N]` of the status from then on); a failure is `{"error":"..."}`. A thread accepts
//! the connections and hands each request to the supervisor's loop, which answers it between
//! two polls.

use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::sync::mpsc::{self, Receiver, Sender};
use std::time::Duration;

use anyhow::{anyhow, Context};
use eddy_ipc::RunName;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use super::registry;
use super::swap::SwapRecord;

/// What a client asks.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "cmd", rename_all = "kebab-case")]
pub enum Request {
    Status,
    Down,
    /// Swap the observer to `kind` (none, leso, fteso); `inject_fault` is passed to the new
    /// observer's `--inject-fault` (testing).
    SwapObserver {
        kind: String,
        #[serde(default)]
        inject_fault: Option<String>,
    },
}

/// The reply to `status`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Status {
    pub run: String,
    pub supervisor_pid: u32,
    pub scenario: String,
    pub controller: String,
    pub mode: String,
    pub elapsed_s: f64,
    /// The newest measurement's cycle index; none before the first.
    pub cycle: Option<u64>,
    /// Cycles the duration allows.
    pub cycles_max: u64,
    pub out: String,
    pub processes: Vec<ProcessStatus>,
    /// The observer swaps so far, in the order they were asked for.
    #[serde(default)]
    pub swaps: Vec<SwapRecord>,
    /// Estimates the supervisor refused to keep as the resume state (NaN, Inf, a foreign
    /// layout, an unknown kind or flag: [`Estimate::malformed`]).
    ///
    /// [`Estimate::malformed`]: eddy_shared_types::Estimate::malformed
    #[serde(default)]
    pub malformed_estimates: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ProcessStatus {
    pub role: String,
    /// None while the process is down.
    pub pid: Option<u32>,
    pub restarts: u32,
    /// "running", "restarting", or how it ended, e.g. "exited 0", "killed by signal 9".
    pub state: String,
    /// The observer's generation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub generation: Option<u32>,
}

/// A request with the way back to its client.
pub type Call = (Request, Sender<Value>);

/// How long a client and the server wait for each other.
const PATIENCE: Duration = Duration::from_secs(2);

/// Serves `listener` on a thread of its own; the requests come out of the returned receiver.
/// Once it is dropped, clients are told the run is shutting down.
pub fn serve(listener: UnixListener) -> Receiver<Call> {
    let (calls, receiver) = mpsc::channel();
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            let reply = answer(&stream, &calls);
            let _ = writeln!(&stream, "{reply}");
        }
    });
    receiver
}

fn answer(stream: &UnixStream, calls: &Sender<Call>) -> Value {
    let mut line = String::new();
    let read = stream.set_read_timeout(Some(PATIENCE)).and_then(|()| BufReader::new(stream).read_line(&mut line));
    if let Err(e) = read {
        return json!({ "error": format!("reading the request: {e}") });
    }
    let request = match serde_json::from_str::<Request>(&line) {
        Ok(request) => request,
        Err(e) => return json!({ "error": format!("bad request {:?}: {e}", line.trim()) }),
    };
    let (reply, replies) = mpsc::channel();
    if calls.send((request, reply)).is_err() {
        return json!({ "error": "the run is shutting down" });
    }
    replies.recv_timeout(PATIENCE).unwrap_or_else(|_| json!({ "error": "the run is shutting down" }))
}

/// Sends `request` to the supervisor of `run` and returns its reply; an error reply is an
/// error.
pub fn request(run: &RunName, request: Request) -> anyhow::Result<Value> {
    let stream = UnixStream::connect(registry::socket(run)).with_context(|| format!("run {run} does not answer"))?;
    stream.set_read_timeout(Some(PATIENCE * 2))?;
    writeln!(&stream, "{}", serde_json::to_string(&request)?)?;
    let mut line = String::new();
    BufReader::new(&stream).read_line(&mut line).with_context(|| format!("run {run}: no reply"))?;
    let reply: Value = serde_json::from_str(&line).with_context(|| format!("run {run}: bad reply {line:?}"))?;
    match reply.get("error").and_then(Value::as_str) {
        Some(error) => Err(anyhow!("run {run}: {error}")),
        None => Ok(reply),
    }
}
