//! Flight recorder: every tick's inputs and output, to a file that replays
//! bit-exactly and opens outside this project.
//!
//! Format (little-endian):
//!
//! ```text
//! magic    8 bytes  "SCOOPREC"
//! version  u32      2
//! hlen     u32      length of the JSON header that follows
//! header   hlen bytes of UTF-8 JSON: {"layout_version", "record_size", "mode",
//!          "auto_start", "models": {"meta", "approach", "scoop_toss"} (content hashes)}
//! records  until EOF, each `record_size` (712) bytes:
//!          tick u64 | RobotStateMsg (208) | ObjectsMsg (280) | TeleopMsg (32) | JointCmdMsg (176)
//!          | latency_ns u64 (the tick's latency: state in hand -> command published)
//! ```
//!
//! Version 1 files (704-byte records without the latency) read with a
//! latency of 0.
//!
//! Each message is its `#[repr(C)]` bytes as documented in
//! [`crate::messages`]; e.g. in Python `numpy.fromfile(f, dtype=..., offset=16 + hlen)`
//! with a structured dtype of those fields.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::messages::{JointCmdMsg, LAYOUT_VERSION, ObjectsMsg, RobotStateMsg, TeleopMsg};

/// File magic.
pub const MAGIC: &[u8; 8] = b"SCOOPREC";
/// Format version.
pub const VERSION: u32 = 2;
/// Bytes per record of version 1 (no latency field).
pub const RECORD_SIZE_V1: usize = 8
    + core::mem::size_of::<RobotStateMsg>()
    + core::mem::size_of::<ObjectsMsg>()
    + core::mem::size_of::<TeleopMsg>()
    + core::mem::size_of::<JointCmdMsg>();
/// Bytes per record.
pub const RECORD_SIZE: usize = RECORD_SIZE_V1 + 8;

/// The JSON header.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// [`LAYOUT_VERSION`] of the messages.
    pub layout_version: u32,
    /// [`RECORD_SIZE`].
    pub record_size: usize,
    /// Mode code the controller was configured with.
    pub mode: String,
    /// Whether it stood up by itself.
    pub auto_start: bool,
    /// Content hashes of the models, by role name.
    pub models: std::collections::BTreeMap<String, String>,
    /// Kernels the models ran on (`f32`, `int8`, `bf16`): bf16 runs the f32
    /// files, so the hashes alone do not tell. Empty in recordings made
    /// before the field existed.
    #[serde(default)]
    pub precision: String,
}

impl Header {
    /// A header for this build's layouts ([`LAYOUT_VERSION`],
    /// [`RECORD_SIZE`]).
    pub fn new(
        mode: impl Into<String>,
        auto_start: bool,
        models: std::collections::BTreeMap<String, String>,
        precision: &str,
    ) -> Self {
        Self {
            layout_version: LAYOUT_VERSION,
            record_size: RECORD_SIZE,
            mode: mode.into(),
            auto_start,
            models,
            precision: precision.into(),
        }
    }
}

/// The bytes of a message (its `#[repr(C)]` layout, no padding: the
/// message types derive [`bytemuck::Pod`], which checks that at compile
/// time).
pub fn bytes_of<T: bytemuck::Pod>(v: &T) -> &[u8] {
    bytemuck::bytes_of(v)
}

/// A message from its bytes (`b` must hold at least `size_of::<T>()`;
/// any alignment).
fn from_bytes<T: bytemuck::Pod>(b: &[u8]) -> T {
    bytemuck::pod_read_unaligned(&b[..core::mem::size_of::<T>()])
}

/// One recorded tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    /// Tick index.
    pub tick: u64,
    /// State input.
    pub state: RobotStateMsg,
    /// Objects input.
    pub objects: ObjectsMsg,
    /// Teleop input.
    pub teleop: TeleopMsg,
    /// Command output.
    pub cmd: JointCmdMsg,
    /// The tick's latency, ns: state in hand -> command published (0: not
    /// measured, or a version 1 file).
    pub latency_ns: u64,
}

/// Appends records to a file through a buffer; no allocation per record.
pub struct Recorder {
    out: BufWriter<File>,
}

impl Recorder {
    /// Creates the file and writes the header.
    pub fn create(path: impl AsRef<Path>, header: &Header) -> std::io::Result<Self> {
        let mut out = BufWriter::with_capacity(1 << 16, File::create(path)?);
        let json = serde_json::to_vec(header).map_err(std::io::Error::other)?;
        out.write_all(MAGIC)?;
        out.write_all(&VERSION.to_le_bytes())?;
        out.write_all(&(json.len() as u32).to_le_bytes())?;
        out.write_all(&json)?;
        Ok(Self { out })
    }

    /// Appends one tick.
    pub fn record(&mut self, r: &Record) -> std::io::Result<()> {
        self.out.write_all(&r.tick.to_le_bytes())?;
        self.out.write_all(bytes_of(&r.state))?;
        self.out.write_all(bytes_of(&r.objects))?;
        self.out.write_all(bytes_of(&r.teleop))?;
        self.out.write_all(bytes_of(&r.cmd))?;
        self.out.write_all(&r.latency_ns.to_le_bytes())
    }

    /// Flushes buffered records to the file.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// I/O.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// Not a recording or another version.
    #[error("not a scoop-toss flight recording (bad magic or version {0})")]
    Format(u32),
    /// Header JSON unreadable.
    #[error("bad recording header: {0}")]
    Header(String),
    /// Recorded with other message layouts.
    #[error(
        "recording has layout version {found} / record size {size}, this build reads {LAYOUT_VERSION} / {RECORD_SIZE}"
    )]
    Layout {
        /// Layout version in the file.
        found: u32,
        /// Record size in the file.
        size: usize,
    },
}

/// Reads a whole recording. A trailing partial record (the process died
/// mid-write) is dropped; everything before it is kept.
pub fn read(path: impl AsRef<Path>) -> Result<(Header, Vec<Record>), RecordingError> {
    let mut f = BufReader::new(File::open(path)?);
    let mut fixed = [0u8; 16];
    f.read_exact(&mut fixed)?;
    let version = u32::from_le_bytes(fixed[8..12].try_into().expect("4 bytes"));
    if &fixed[..8] != MAGIC || !(1..=VERSION).contains(&version) {
        return Err(RecordingError::Format(version));
    }
    let record_size = if version == 1 { RECORD_SIZE_V1 } else { RECORD_SIZE };
    let hlen = u32::from_le_bytes(fixed[12..16].try_into().expect("4 bytes")) as usize;
    if hlen > 1 << 20 {
        return Err(RecordingError::Header(format!("header length {hlen} is implausible")));
    }
    let mut json = vec![0u8; hlen];
    f.read_exact(&mut json)?;
    let header: Header = serde_json::from_slice(&json).map_err(|e| RecordingError::Header(e.to_string()))?;
    if header.layout_version != LAYOUT_VERSION || header.record_size != record_size {
        return Err(RecordingError::Layout { found: header.layout_version, size: header.record_size });
    }
    let mut data = Vec::new();
    f.read_to_end(&mut data)?;
    let records = data
        .chunks_exact(record_size)
        .map(|b| {
            let (s, o, t) =
                (8, 8 + size_of::<RobotStateMsg>(), 8 + size_of::<RobotStateMsg>() + size_of::<ObjectsMsg>());
            let c = t + size_of::<TeleopMsg>();
            Record {
                tick: u64::from_le_bytes(b[..8].try_into().expect("8 bytes")),
                state: from_bytes(&b[s..]),
                objects: from_bytes(&b[o..]),
                teleop: from_bytes(&b[t..]),
                cmd: from_bytes(&b[c..]),
                latency_ns: b
                    .get(RECORD_SIZE_V1..RECORD_SIZE)
                    .map_or(0, |l| u64::from_le_bytes(l.try_into().expect("8 bytes"))),
            }
        })
        .collect();
    Ok((header, records))
}

use core::mem::size_of;

#[cfg(test)]
mod tests {
    use super::*;

    fn record(tick: u64) -> Record {
        let mut cmd = JointCmdMsg::ZERO;
        cmd.state_sequence = tick;
        Record {
            tick,
            state: RobotStateMsg::ZERO,
            objects: ObjectsMsg::EMPTY,
            teleop: TeleopMsg::IDLE,
            cmd,
            latency_ns: 25_000 + tick,
        }
    }

    #[test]
    fn records_read_back_with_their_latency() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.rec");
        let mut r = Recorder::create(&path, &Header::new("auto", true, Default::default(), "int8")).unwrap();
        for t in 1..=3 {
            r.record(&record(t)).unwrap();
        }
        r.flush().unwrap();
        let (h, back) = read(&path).unwrap();
        assert_eq!(h.record_size, RECORD_SIZE);
        assert_eq!(back, (1..=3).map(record).collect::<Vec<_>>());
    }

    #[test]
    fn a_version_1_recording_reads_with_no_latency() {
        // Version 1: the same header and records without the latency field.
        let header = Header { record_size: RECORD_SIZE_V1, ..Header::new("auto", true, Default::default(), "f32") };
        let json = serde_json::to_vec(&header).unwrap();
        let mut bytes = MAGIC.to_vec();
        bytes.extend(1u32.to_le_bytes());
        bytes.extend((json.len() as u32).to_le_bytes());
        bytes.extend(&json);
        for t in 1..=2u64 {
            let r = record(t);
            bytes.extend(t.to_le_bytes());
            bytes.extend(bytes_of(&r.state));
            bytes.extend(bytes_of(&r.objects));
            bytes.extend(bytes_of(&r.teleop));
            bytes.extend(bytes_of(&r.cmd));
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v1.rec");
        std::fs::write(&path, bytes).unwrap();
        let (_, back) = read(&path).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[1], Record { latency_ns: 0, ..record(2) });
        let mut bad = std::fs::read(&path).unwrap();
        bad[8] = 3;
        std::fs::write(&path, bad).unwrap();
        assert!(matches!(read(&path), Err(RecordingError::Format(3))));
    }
}
