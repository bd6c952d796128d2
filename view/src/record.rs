//! MCAP recordings of a fleet's samples, and reading them back.
//!
//! One channel per key (the key expression is the topic). Samples on Cairn keys get the schema
//! `cairn.v1.<Message>` with schema encoding `protobuf`, whose data is the contract's
//! `FileDescriptorSet` ([`cairn_proto::FILE_DESCRIPTOR_SET`]), and message encoding
//! `protobuf`: Foxglove and the `mcap` readers decode them without a plugin. Liveliness changes
//! go on the token's key as JSON (`{"alive":true}`) with a JSON schema. A message's log time
//! is its receive time (UNIX nanoseconds); its publish time is the header's stamp when that is
//! UNIX time, else the receive time. The payload is written as received, even if the view
//! rejected it: a recording shows what the fleet saw.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use cairn_proto::MessageKind;
use cairn_proto::keys::{self, Key};

use crate::state::Input;

/// The schema of the liveliness channels.
const ALIVE_SCHEMA: &str =
    r#"{"type":"object","properties":{"alive":{"type":"boolean"}},"required":["alive"]}"#;

/// Name of the liveliness channels' schema.
pub const ALIVE_SCHEMA_NAME: &str = "cairn.view.Liveliness";

/// What went wrong with a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created, written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The MCAP library refused.
    #[error("mcap: {0}")]
    Mcap(#[from] mcap::McapError),
    /// The key is not one a recording has a schema for.
    #[error("key {0:?} is not a Cairn key with one message kind")]
    UnknownKey(String),
    /// A channel of the file is not one this recorder writes.
    #[error("channel {topic:?} has message encoding {encoding:?}, which replay does not read")]
    UnknownChannel {
        /// The topic.
        topic: String,
        /// Its encoding.
        encoding: String,
    },
}

/// Writes samples into an MCAP file; see the module docs.
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    schemas: BTreeMap<MessageKind, u16>,
    alive_schema: Option<u16>,
    channels: BTreeMap<String, u16>,
    sequence: u32,
}

impl<W: Write + Seek> std::fmt::Debug for Recorder<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("channels", &self.channels.len())
            .field("messages", &self.sequence)
            .finish_non_exhaustive()
    }
}

impl Recorder<BufWriter<File>> {
    /// A recording into a new file at `path`.
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Recorder::new(BufWriter::new(file))
    }
}

/// UNIX seconds as MCAP nanoseconds (0 for times before 1970 or not finite).
fn nanos(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9) as u64
    } else {
        0
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// A recording into `w`. Chunks are not compressed (no C libraries to build; Foxglove reads
    /// uncompressed chunks).
    pub fn new(w: W) -> Result<Self, RecordError> {
        let writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("cairn-view ", env!("CARGO_PKG_VERSION")))
            .create(w)?;
        Ok(Recorder {
            writer,
            schemas: BTreeMap::new(),
            alive_schema: None,
            channels: BTreeMap::new(),
            sequence: 0,
        })
    }

    fn channel(&mut self, key: &str) -> Result<u16, RecordError> {
        if let Some(&id) = self.channels.get(key) {
            return Ok(id);
        }
        let parsed = keys::parse(key).map_err(|_| RecordError::UnknownKey(key.to_owned()))?;
        let (schema, encoding) = match (&parsed, parsed.payloads()) {
            (Key::RobotAlive { .. } | Key::CoordinatorAlive { .. }, _) => {
                let id = match self.alive_schema {
                    Some(id) => id,
                    None => {
                        let id = self.writer.add_schema(
                            ALIVE_SCHEMA_NAME,
                            "jsonschema",
                            ALIVE_SCHEMA.as_bytes(),
                        )?;
                        self.alive_schema = Some(id);
                        id
                    }
                };
                (id, "json")
            }
            (_, [kind]) => {
                let id = match self.schemas.get(kind) {
                    Some(&id) => id,
                    None => {
                        let id = self.writer.add_schema(
                            &kind.full_name(),
                            "protobuf",
                            cairn_proto::FILE_DESCRIPTOR_SET,
                        )?;
                        self.schemas.insert(*kind, id);
                        id
                    }
                };
                (id, "protobuf")
            }
            _ => return Err(RecordError::UnknownKey(key.to_owned())),
        };
        let id = self
            .writer
            .add_channel(schema, key, encoding, &BTreeMap::new())?;
        self.channels.insert(key.to_owned(), id);
        Ok(id)
    }

    fn write(
        &mut self,
        key: &str,
        time: f64,
        publish: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let channel_id = self.channel(key)?;
        self.sequence = self.sequence.wrapping_add(1);
        let log_time = nanos(time);
        self.writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id,
                sequence: self.sequence,
                log_time,
                publish_time: if publish == 0 { log_time } else { publish },
            },
            data,
        )?;
        Ok(())
    }

    /// Records one input (ticks are not recorded: replay makes its own).
    pub fn record(&mut self, input: &Input) -> Result<(), RecordError> {
        match input {
            Input::Sample { key, payload, time } => {
                // The header's stamp is UNIX time outside the simulator; sim seconds are small.
                let stamp = keys::parse(key)
                    .ok()
                    .and_then(|k| k.payloads().first().copied())
                    .and_then(|kind| cairn_proto::probe(kind, payload).ok())
                    .map_or(0.0, |h| h.stamp);
                let publish = if stamp > 1e9 { nanos(stamp) } else { 0 };
                self.write(key, *time, publish, payload)
            }
            Input::Alive { key, alive, time } => {
                let json = if *alive {
                    &br#"{"alive":true}"#[..]
                } else {
                    &br#"{"alive":false}"#[..]
                };
                self.write(key, *time, 0, json)
            }
            Input::Tick { .. } => Ok(()),
        }
    }

    /// Messages written so far.
    pub fn messages(&self) -> u32 {
        self.sequence
    }

    /// Writes the summary and index, and flushes.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.writer.finish()?;
        Ok(())
    }
}

/// A recorder on its own thread, so that disk writes never hold up the view; see
/// [`spawn_writer`].
#[derive(Debug)]
pub struct WriterHandle {
    tx: std::sync::mpsc::SyncSender<Input>,
    thread: std::thread::JoinHandle<Result<u32, RecordError>>,
}

impl WriterHandle {
    /// Where to send what is to be recorded (bounded: [`crate::RECORD_QUEUE`]).
    pub fn sender(&self) -> std::sync::mpsc::SyncSender<Input> {
        self.tx.clone()
    }

    /// Closes the queue, lets the thread write what is left and the file's summary; returns
    /// the messages written. Every other sender must be dropped first.
    pub fn finish(self) -> Result<u32, RecordError> {
        drop(self.tx);
        self.thread.join().unwrap_or_else(|_| {
            Err(RecordError::Io {
                path: "recording".into(),
                source: std::io::Error::other("the recorder thread panicked"),
            })
        })
    }
}

/// Starts a recorder thread writing to a new file at `path`. A sample it cannot record (a key
/// outside the contract) is counted as `dropped.record.unknown_key`; a write error ends the
/// recording (logged, and returned by [`WriterHandle::finish`]).
pub fn spawn_writer(
    path: &Path,
    counters: cairn_transport::Counters,
) -> Result<WriterHandle, RecordError> {
    let mut recorder = Recorder::create(path)?;
    let (tx, rx) = std::sync::mpsc::sync_channel::<Input>(crate::RECORD_QUEUE);
    let thread = std::thread::Builder::new()
        .name("cairn-view-record".into())
        .spawn(move || {
            for input in rx {
                match recorder.record(&input) {
                    Ok(()) => {}
                    Err(RecordError::UnknownKey(_)) => {
                        counters.incr("dropped.record.unknown_key");
                    }
                    Err(e) => {
                        tracing::error!("recording stopped: {e}");
                        return Err(e);
                    }
                }
            }
            let n = recorder.messages();
            recorder.finish()?;
            Ok(n)
        })
        .map_err(|source| RecordError::Io {
            path: path.display().to_string(),
            source,
        })?;
    Ok(WriterHandle { tx, thread })
}

/// The inputs of a recording, in log-time order (the order they were received).
pub fn read_inputs(bytes: &[u8]) -> Result<Vec<Input>, RecordError> {
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(bytes)? {
        let m = m?;
        let time = m.log_time as f64 * 1e-9;
        let key = m.channel.topic.clone();
        match m.channel.message_encoding.as_str() {
            "protobuf" => out.push(Input::Sample {
                key,
                payload: m.data.into_owned(),
                time,
            }),
            "json" => {
                let alive = m.data.as_ref() == br#"{"alive":true}"#;
                out.push(Input::Alive { key, alive, time });
            }
            other => {
                return Err(RecordError::UnknownChannel {
                    topic: key,
                    encoding: other.to_owned(),
                });
            }
        }
    }
    // A recorder writes in receive order; a file merged from several is sorted here.
    out.sort_by(|a, b| input_time(a).total_cmp(&input_time(b)));
    Ok(out)
}

/// Reads a recording file.
pub fn read_file(path: &Path) -> Result<Vec<Input>, RecordError> {
    let bytes = std::fs::read(path).map_err(|source| RecordError::Io {
        path: path.display().to_string(),
        source,
    })?;
    read_inputs(&bytes)
}

/// An input's time, UNIX seconds.
pub fn input_time(i: &Input) -> f64 {
    match i {
        Input::Sample { time, .. } | Input::Alive { time, .. } | Input::Tick { time } => *time,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use cairn_proto::samples;

    #[test]
    fn a_recording_reads_back_as_its_inputs() {
        let odom = cairn_proto::encode(&samples::odometry());
        let inputs = vec![
            Input::Alive {
                key: "cairn/f/alive/robot/7".into(),
                alive: true,
                time: 1_700_000_000.0,
            },
            Input::Sample {
                key: "cairn/f/robot/7/odom".into(),
                payload: odom.clone(),
                time: 1_700_000_000.5,
            },
            Input::Tick {
                time: 1_700_000_001.0,
            },
            Input::Sample {
                key: "cairn/f/robot/7/odom".into(),
                payload: vec![0xff, 0x00],
                time: 1_700_000_001.5,
            },
        ];
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut r = Recorder::new(&mut buf).unwrap();
        for i in &inputs {
            r.record(i).unwrap();
        }
        assert_eq!(r.messages(), 3);
        assert!(matches!(
            r.record(&Input::Sample {
                key: "elsewhere/x".into(),
                payload: vec![],
                time: 1.0
            }),
            Err(RecordError::UnknownKey(_))
        ));
        r.finish().unwrap();
        let back = read_inputs(buf.get_ref()).unwrap();
        let want: Vec<Input> = inputs
            .into_iter()
            .filter(|i| !matches!(i, Input::Tick { .. }))
            .collect();
        assert_eq!(back.len(), want.len());
        for (b, w) in back.iter().zip(&want) {
            assert!(
                (input_time(b) - input_time(w)).abs() < 1e-6,
                "{b:?} vs {w:?}"
            );
            match (b, w) {
                (
                    Input::Sample { key, payload, .. },
                    Input::Sample {
                        key: k2,
                        payload: p2,
                        ..
                    },
                ) => assert_eq!((key, payload), (k2, p2)),
                (
                    Input::Alive { key, alive, .. },
                    Input::Alive {
                        key: k2, alive: a2, ..
                    },
                ) => {
                    assert_eq!((key, alive), (k2, a2))
                }
                _ => panic!("{b:?} vs {w:?}"),
            }
        }
        // The schema of every protobuf channel is the contract's descriptor set.
        let summary = mcap::Summary::read(buf.get_ref()).unwrap().unwrap();
        let odom_channel = summary
            .channels
            .values()
            .find(|c| c.topic == "cairn/f/robot/7/odom")
            .unwrap();
        let schema = odom_channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, "cairn.v1.Odometry");
        assert_eq!(schema.encoding, "protobuf");
        assert_eq!(&schema.data[..], cairn_proto::FILE_DESCRIPTOR_SET);
    }
}
