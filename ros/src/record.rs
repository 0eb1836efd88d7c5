//! Recording of the published topics into an MCAP file in rosbag2's layout: profile `ros2`,
//! one schema per message type (encoding `ros2msg`, the `.msg` definition with its
//! dependencies, [`demeter_msgs::schema`]) and one channel per topic (message encoding
//! `cdr`). Each message is the same CDR (little-endian, with the 4-byte encapsulation
//! header) that DDS carries, so `ros2 bag play`, Foxglove and the MCAP ROS 2 readers can
//! decode it without our code.

use demeter_msgs::RosMessage;
use demeter_msgs::schema;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// Error while recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// the file could not be created
    #[error("cannot create {0}: {1}")]
    Create(String, std::io::Error),
    /// the MCAP writer failed
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// a message did not encode
    #[error("CDR encoding: {0}")]
    Cdr(String),
    /// no definition is known for a type
    #[error("no .msg definition for {0}")]
    NoSchema(String),
}

/// A channel of the recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channel(u16);

/// An open recording.
pub struct Recorder {
    writer: mcap::Writer<BufWriter<File>>,
    schemas: BTreeMap<String, u16>,
    sequence: BTreeMap<u16, u32>,
    /// messages written
    pub messages: u64,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("messages", &self.messages)
            .finish()
    }
}

/// The CDR bytes of a message as ROS 2 sends them: the encapsulation header for
/// little-endian plain CDR (`00 01 00 00`) and the body.
pub fn cdr_bytes<M: serde::Serialize>(msg: &M) -> Result<Vec<u8>, RecordError> {
    let body = cdr_encoding::to_vec::<M, byteorder::LittleEndian>(msg)
        .map_err(|e| RecordError::Cdr(e.to_string()))?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

impl Recorder {
    /// Creates `path`.
    pub fn create(path: &Path) -> Result<Recorder, RecordError> {
        let f =
            File::create(path).map_err(|e| RecordError::Create(path.display().to_string(), e))?;
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("demeter-ros ", env!("CARGO_PKG_VERSION")))
            .compression(None)
            .create(BufWriter::new(f))?;
        Ok(Recorder {
            writer,
            schemas: BTreeMap::new(),
            sequence: BTreeMap::new(),
            messages: 0,
        })
    }

    /// Adds a channel for `topic` carrying `M`; `qos` is the offered QoS profile in rosbag2's
    /// YAML form (kept as channel metadata, as rosbag2 does).
    pub fn channel<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: &str,
    ) -> Result<Channel, RecordError> {
        let full = format!("{}/{}", M::PACKAGE, M::NAME);
        let id = match self.schemas.get(&full) {
            Some(&id) => id,
            None => {
                let def = schema::full_definition(&full)
                    .ok_or_else(|| RecordError::NoSchema(full.clone()))?;
                let name = format!("{}/msg/{}", M::PACKAGE, M::NAME);
                let id = self.writer.add_schema(&name, "ros2msg", def.as_bytes())?;
                self.schemas.insert(full, id);
                id
            }
        };
        let mut meta = BTreeMap::new();
        meta.insert("offered_qos_profiles".to_string(), qos.to_string());
        let ch = self.writer.add_channel(id, topic, "cdr", &meta)?;
        Ok(Channel(ch))
    }

    /// Writes one message: `log_time` is the wall-clock time it was published [ns since the
    /// Unix epoch], `publish_time` its simulation stamp [ns].
    pub fn write<M: serde::Serialize>(
        &mut self,
        ch: Channel,
        msg: &M,
        log_time: u64,
        publish_time: u64,
    ) -> Result<(), RecordError> {
        let data = cdr_bytes(msg)?;
        let seq = self.sequence.entry(ch.0).or_insert(0);
        *seq = seq.wrapping_add(1);
        self.writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch.0,
                sequence: *seq,
                log_time,
                publish_time,
            },
            &data,
        )?;
        self.messages += 1;
        Ok(())
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<u64, RecordError> {
        self.writer.finish()?;
        Ok(self.messages)
    }
}
