//! `flight.mcap` read back: its metadata and its samples, decoded to the bit (for `eddy
//! replay` and the tests). A file whose writer was killed reads up to its last whole chunk.

use std::path::Path;

use eddy_shared_types::{Command, Cycle, Estimate, Measurement};
use mcap::read::{LinearReader, Options};
use mcap::records::Record;
use mcap::MessageStream;

use crate::json;
use crate::writer::{Metadata, Topic};

/// A recorded flight.
#[derive(Debug, Default)]
pub struct Flight {
    pub metadata: Metadata,
    /// In file order (the order they were recorded), with their log times.
    pub measurements: Vec<Measurement>,
    pub estimates: Vec<Estimate>,
    pub commands: Vec<Command>,
    pub cycles: Vec<Cycle>,
    /// The `/eddy/telemetry` messages as JSON.
    pub telemetry: Vec<serde_json::Value>,
    /// Messages on a topic eddy does not know, or that did not decode.
    pub undecoded: u64,
    /// Why reading stopped early (a file cut short), if it did.
    pub truncated: Option<String>,
}

impl Flight {
    /// Reads `path` whole.
    pub fn read(path: &Path) -> Result<Self, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Self::parse(&bytes).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Reads an MCAP file in memory.
    pub fn parse(bytes: &[u8]) -> Result<Self, String> {
        let mut flight = Self::default();
        let options = Options::IgnoreEndMagic.into();
        for record in LinearReader::new_with_options(bytes, options).map_err(|e| e.to_string())? {
            match record {
                Ok(Record::Metadata(m)) => {
                    flight.metadata.insert(m.name, m.metadata);
                }
                Ok(_) => {}
                Err(e) => {
                    flight.truncated = Some(e.to_string());
                    break;
                }
            }
        }
        for message in MessageStream::new_with_options(bytes, options).map_err(|e| e.to_string())? {
            let message = match message {
                Ok(m) => m,
                Err(e) => {
                    flight.truncated.get_or_insert(e.to_string());
                    break;
                }
            };
            if flight.add(&message.channel.topic, &message.data).is_err() {
                flight.undecoded += 1;
            }
        }
        Ok(flight)
    }

    fn add(&mut self, topic: &str, data: &[u8]) -> Result<(), String> {
        match Topic::ALL.into_iter().find(|t| t.name() == topic) {
            Some(Topic::Measurement) => self.measurements.push(json::decode(data)?),
            Some(Topic::Estimate) => self.estimates.push(json::decode(data)?),
            Some(Topic::Command) => self.commands.push(json::decode(data)?),
            Some(Topic::Cycle) => self.cycles.push(json::decode(data)?),
            Some(Topic::Telemetry) => self.telemetry.push(serde_json::from_slice(data).map_err(|e| e.to_string())?),
            Some(Topic::Events) => {}
            None => return Err(format!("unknown topic {topic}")),
        }
        Ok(())
    }

    /// A metadata value: `record.key`.
    pub fn meta(&self, record: &str, key: &str) -> Option<&str> {
        self.metadata.get(record)?.get(key).map(String::as_str)
    }
}
