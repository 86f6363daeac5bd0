//! The MCAP archive of a run: every accepted step on per-step protobuf topics, events
//! as `foxglove.Log`, a decimated `foxglove.SceneUpdate` 3D view, the run's metadata and
//! its exact input file as an attachment.
//!
//! Encoding, compression and writing happen on a writer thread fed through a bounded
//! channel, so a run pays only for handing its outputs over; the channel's bound keeps
//! memory bounded when the disk is slower than the model. Chunks are closed and flushed
//! at least every `flush_interval_s` of simulated time, so a killed run leaves a file
//! that streaming readers read up to the last flush.

use crate::events::Event;
use crate::foxglove as fg;
use crate::model::Outputs;
use crate::record::{RecordError, Recorder, StepView};
use crate::records;
use crate::scene::{self, SceneSpec};
use crate::summary::Summary;
use prost::Message;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;
use writer::{ChunkCompression, Writer};

pub mod writer;

/// Per-step topics and the message type each carries.
pub const STEP_TOPICS: [(&str, &str); 6] = [
    ("/state", "chutesim.v1.State"),
    ("/forces", "chutesim.v1.Forces"),
    ("/coefficients", "chutesim.v1.Coefficients"),
    ("/geometry", "chutesim.v1.Geometry"),
    ("/derived", "chutesim.v1.Derived"),
    ("/integrator", "chutesim.v1.Diagnostics"),
];
/// Events of the run.
pub const EVENTS_TOPIC: &str = "/events";
/// The 3D view.
pub const SCENE_TOPIC: &str = "/scene";
/// Name of the metadata record describing the run.
pub const RUN_METADATA: &str = "chutesim.run";
/// Name of the metadata record written when the run ends.
pub const SUMMARY_METADATA: &str = "chutesim.summary";

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    Zstd,
    Lz4,
    None,
}

impl Compression {
    /// The default level of each compressor, chosen by measurement (`docs/recording.md`):
    /// zstd's fast level 20 (`--fast=20`) compresses a 23-ft run's chunks at about
    /// 0.86 GB/s on this project's development machine to 79 % of their size, against
    /// 0.45 GB/s and 65 % at the fast level 5 and 0.3 GB/s and 57 % at level 1; only the
    /// fastest levels keep the writer thread within half again of the model on the
    /// second core. lz4 (the frame format) at its default level.
    pub fn default_level(self) -> i32 {
        match self {
            Compression::Zstd => -20,
            Compression::Lz4 | Compression::None => 0,
        }
    }

    /// Whether `level` is one this compressor takes.
    pub fn check_level(self, level: i32) -> Result<(), String> {
        match self {
            Compression::Zstd if (-100..=22).contains(&level) => Ok(()),
            Compression::Zstd => Err(format!(
                "zstd levels run from -100 (fastest) to 22 (smallest), got {level}"
            )),
            Compression::Lz4 if (0..=12).contains(&level) => Ok(()),
            Compression::Lz4 => Err(format!(
                "lz4 levels run from 0 (fastest) to 12 (smallest), got {level}"
            )),
            Compression::None => Err(format!(
                "uncompressed chunks take no level (got {level}); give --compression zstd or lz4"
            )),
        }
    }

    fn chunks(self, level: Option<i32>) -> ChunkCompression {
        let level = level.unwrap_or(self.default_level());
        match self {
            Compression::Zstd => ChunkCompression::Zstd(level),
            Compression::Lz4 => ChunkCompression::Lz4(level.max(0) as u32),
            Compression::None => ChunkCompression::None,
        }
    }
}

/// How the archive is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordOptions {
    pub compression: Compression,
    /// Its level (`None`: the compressor's default, `Compression::default_level`).
    pub level: Option<i32>,
    /// Target uncompressed chunk size.
    pub chunk_size_bytes: u64,
    /// Longest stretch of simulated time between flushes.
    pub flush_interval_s: f64,
    /// Rate of the 3D view in simulated time.
    pub scene_rate_hz: f64,
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions {
            compression: Compression::Zstd,
            level: None,
            chunk_size_bytes: 1 << 20,
            flush_interval_s: 0.1,
            scene_rate_hz: 50.0,
        }
    }
}

/// What the metadata record says about a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunInfo {
    pub command_line: String,
    pub input_file: String,
    /// The input file exactly as read.
    pub input_text: String,
    /// The input with every override applied: enough to run it again.
    pub resolved_toml: String,
    pub overrides: Vec<String>,
    pub params_json: String,
    pub wall_start_utc: String,
    /// Further entries (e.g. what fit a run's inputs).
    pub extra: BTreeMap<String, String>,
}

impl RunInfo {
    /// The metadata map written to the file.
    pub fn metadata(&self) -> BTreeMap<String, String> {
        use sha2::Digest;
        let sha = sha2::Sha256::digest(self.input_text.as_bytes());
        let hex: String = sha.iter().map(|b| format!("{b:02x}")).collect();
        let mut m = self.extra.clone();
        m.extend::<[(String, String); 11]>([
            ("program".into(), "chutesim".into()),
            ("version".into(), env!("CARGO_PKG_VERSION").into()),
            (
                "git_commit".into(),
                if crate::GIT_COMMIT.is_empty() {
                    "unknown".into()
                } else {
                    crate::GIT_COMMIT.into()
                },
            ),
            ("command_line".into(), self.command_line.clone()),
            ("input_file".into(), self.input_file.clone()),
            ("input_sha256".into(), hex),
            ("overrides".into(), self.overrides.join("\n")),
            ("resolved_input_toml".into(), self.resolved_toml.clone()),
            ("params_json".into(), self.params_json.clone()),
            ("wall_clock_start_utc".into(), self.wall_start_utc.clone()),
            (
                "time_base".into(),
                "log and publish times are simulated time in ns since first motion".into(),
            ),
        ]);
        m
    }
}

/// What the writer wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WriteStats {
    pub path: PathBuf,
    pub bytes: u64,
    pub messages: u64,
    pub steps: u64,
}

type Batch = Vec<(Outputs, records::Diagnostics)>;

enum Msg {
    Steps(Batch),
    Event(Event),
    Finish(Box<Summary>),
}

/// Steps handed to the writer at once: one hand-over (and thread wake-up) per batch, not
/// per step. A batch also goes when an event comes, and every flush interval.
const BATCH: usize = 256;

/// Writes a run into an MCAP file (a `Recorder`).
pub struct McapRecorder {
    batch: Batch,
    /// Batches the writer has emptied, for reuse: no allocation (and no fresh pages to
    /// fault in) per batch.
    spare: Receiver<Batch>,
    batch_until_s: f64,
    flush_interval_s: f64,
    tx: Option<SyncSender<Msg>>,
    handle: Option<JoinHandle<Result<WriteStats, RecordError>>>,
    path: PathBuf,
    failed: bool,
    stats: Option<WriteStats>,
}

fn io_err(path: &Path, what: &str, e: impl std::fmt::Display) -> RecordError {
    RecordError {
        what: format!("{} ({what})", path.display()),
        message: e.to_string(),
    }
}

impl McapRecorder {
    /// Creates the file (and its folder) and starts the writer. An existing file is
    /// refused unless `force`.
    pub fn create(
        path: &Path,
        force: bool,
        opts: RecordOptions,
        info: &RunInfo,
        spec: SceneSpec,
    ) -> Result<McapRecorder, RecordError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| io_err(dir, "cannot create the folder", e))?;
        }
        let file = if force {
            File::create(path)
        } else {
            std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(path)
        }
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                io_err(
                    path,
                    "exists",
                    "the file exists; use --force to overwrite it",
                )
            } else {
                io_err(path, "cannot create", e)
            }
        })?;
        let mut w = Writer::new(
            BufWriter::with_capacity(1 << 16, file),
            "",
            &format!("chutesim {}", env!("CARGO_PKG_VERSION")),
            opts.compression.chunks(opts.level),
            opts.chunk_size_bytes as usize,
        )
        .map_err(|e| io_err(path, "cannot start the file", e))?;
        let channels =
            add_channels(&mut w).map_err(|e| io_err(path, "cannot write the header", e))?;
        w.metadata(RUN_METADATA, &info.metadata())
            .map_err(|e| io_err(path, "cannot write metadata", e))?;
        let name = Path::new(&info.input_file)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "input.toml".into());
        w.attachment(0, 0, &name, "application/toml", info.input_text.as_bytes())
            .map_err(|e| io_err(path, "cannot write the input attachment", e))?;
        w.flush().map_err(|e| io_err(path, "cannot write", e))?;
        let (tx, rx) = sync_channel::<Msg>(16);
        let (spare_tx, spare) = sync_channel::<Batch>(16);
        let p = path.to_path_buf();
        let handle = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || writer_loop(w, channels, rx, spare_tx, opts, spec, p))
            .map_err(|e| io_err(path, "cannot start the writer thread", e))?;
        Ok(McapRecorder {
            batch: Vec::with_capacity(BATCH),
            spare,
            batch_until_s: opts.flush_interval_s,
            flush_interval_s: opts.flush_interval_s,
            tx: Some(tx),
            handle: Some(handle),
            path: path.to_path_buf(),
            failed: false,
            stats: None,
        })
    }

    /// Where the file is.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What was written (after `finish`).
    pub fn stats(&self) -> Option<&WriteStats> {
        self.stats.as_ref()
    }

    fn send_batch(&mut self) -> Result<(), RecordError> {
        if self.batch.is_empty() {
            return Ok(());
        }
        let next = self
            .spare
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH));
        let b = std::mem::replace(&mut self.batch, next);
        self.send(Msg::Steps(b))
    }

    fn send(&mut self, m: Msg) -> Result<(), RecordError> {
        if self.failed {
            return Err(io_err(&self.path, "stopped", "an earlier write failed"));
        }
        let ok = self.tx.as_ref().is_some_and(|tx| tx.send(m).is_ok());
        if ok {
            return Ok(());
        }
        // The writer stopped: it failed. Collect its error.
        self.failed = true;
        self.tx = None;
        match self.handle.take().map(|h| h.join()) {
            Some(Ok(Err(e))) => Err(e),
            _ => Err(io_err(&self.path, "writer", "the writer thread stopped")),
        }
    }
}

impl Recorder for McapRecorder {
    fn step(&mut self, s: StepView<'_>) -> Result<(), RecordError> {
        if self.failed {
            return Err(io_err(&self.path, "stopped", "an earlier write failed"));
        }
        let t = s.out.state.t_s;
        self.batch.push((s.out.clone(), *s.diag));
        if self.batch.len() >= BATCH || t >= self.batch_until_s {
            self.batch_until_s = t + self.flush_interval_s;
            self.send_batch()?;
        }
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), RecordError> {
        self.send_batch()?;
        self.send(Msg::Event(e.clone()))
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError> {
        self.send_batch()?;
        self.send(Msg::Finish(Box::new(summary.clone())))?;
        self.tx = None;
        match self.handle.take().map(|h| h.join()) {
            Some(Ok(Ok(stats))) => {
                self.stats = Some(stats);
                Ok(())
            }
            Some(Ok(Err(e))) => Err(e),
            _ => Err(io_err(&self.path, "writer", "the writer thread panicked")),
        }
    }
}

impl Drop for McapRecorder {
    /// Best effort only: closing the channel makes the writer finish the file with what
    /// it has. `finish` is the way to end a recording.
    fn drop(&mut self) {
        let _ = self.send_batch();
        self.tx = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

struct Channels {
    step: [u16; 6],
    events: u16,
    scene: u16,
}

fn add_channels<W: std::io::Write>(w: &mut Writer<W>) -> std::io::Result<Channels> {
    let mut schema_ids = BTreeMap::new();
    let mut schema = |w: &mut Writer<W>, name: &str| -> std::io::Result<u16> {
        if let Some(id) = schema_ids.get(name) {
            return Ok(*id);
        }
        let id = w.add_schema(name, "protobuf", crate::DESCRIPTOR_SET)?;
        schema_ids.insert(name.to_string(), id);
        Ok(id)
    };
    let mut step = [0u16; 6];
    for (i, (topic, ty)) in STEP_TOPICS.iter().enumerate() {
        let sid = schema(w, ty)?;
        step[i] = w.add_channel(sid, topic, "protobuf")?;
    }
    let sid = schema(w, "foxglove.Log")?;
    let events = w.add_channel(sid, EVENTS_TOPIC, "protobuf")?;
    let sid = schema(w, "foxglove.SceneUpdate")?;
    let scene = w.add_channel(sid, SCENE_TOPIC, "protobuf")?;
    Ok(Channels {
        step,
        events,
        scene,
    })
}

/// Simulated seconds to nanoseconds since first motion.
pub fn to_ns(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

fn timestamp(t: f64) -> prost_types::Timestamp {
    let ns = to_ns(t);
    prost_types::Timestamp {
        seconds: (ns / 1_000_000_000) as i64,
        nanos: (ns % 1_000_000_000) as i32,
    }
}

/// Event text as the event log shows it.
pub fn event_text(e: &Event) -> String {
    let mut s = e.name().to_string();
    if !e.detail.is_empty() {
        s.push_str(": ");
        s.push_str(&e.detail);
    }
    for (k, v) in &e.values {
        s.push_str(&format!(" {k}={}", significant(*v, 6)));
    }
    s
}

/// `v` to `digits` significant digits, trailing zeros dropped (exponent form outside
/// 1e-4..1e7).
pub fn significant(v: f64, digits: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..7).contains(&mag) {
        return format!("{:.*e}", digits.saturating_sub(1), v);
    }
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn writer_loop(
    mut w: Writer<BufWriter<File>>,
    ch: Channels,
    rx: Receiver<Msg>,
    spare: SyncSender<Batch>,
    opts: RecordOptions,
    spec: SceneSpec,
    path: PathBuf,
) -> Result<WriteStats, RecordError> {
    let mut seq = [0u32; 8];
    let mut last_ns = [None::<u64>; 8];
    let mut stats = WriteStats {
        path: path.clone(),
        ..Default::default()
    };
    let mut next_flush = opts.flush_interval_s;
    let mut scene_clock = scene::SceneClock::new(opts.scene_rate_hz);
    let err = |e: std::io::Error| io_err(&path, "write failed", e);
    // One clock for every record; times on a channel strictly increase (a step shorter
    // than 1 ns after a restart is moved on by 1 ns).
    let mut put = |w: &mut Writer<BufWriter<File>>,
                   slot: usize,
                   id: u16,
                   t: f64,
                   stats: &mut WriteStats,
                   encode: &dyn Fn(&mut Vec<u8>)| {
        let mut ns = to_ns(t);
        if let Some(l) = last_ns[slot] {
            if ns <= l && slot < 6 {
                ns = l + 1;
            }
        }
        last_ns[slot] = Some(ns);
        seq[slot] += 1;
        stats.messages += 1;
        w.message(id, seq[slot], ns, ns, encode)
    };
    let mut summary = None;
    for m in rx.iter() {
        match m {
            Msg::Steps(mut batch) => {
                for (o, d) in &batch {
                    let t = o.state.t_s;
                    // Straight into the chunk, from the plain records (no protobuf
                    // structs built first, no length pass), in `STEP_TOPICS` order.
                    let encoders: [&dyn Fn(&mut Vec<u8>); 6] = [
                        &|b| o.state.encode_protobuf(b),
                        &|b| o.forces.encode_protobuf(b),
                        &|b| o.coef.encode_protobuf(b),
                        &|b| o.geom.encode_protobuf(b),
                        &|b| o.derived.encode_protobuf(b),
                        &|b| d.encode_protobuf(b),
                    ];
                    for (i, encode) in encoders.into_iter().enumerate() {
                        put(&mut w, i, ch.step[i], t, &mut stats, encode).map_err(err)?;
                    }
                    stats.steps += 1;
                    if scene_clock.due(t) {
                        let u = scene::scene_update(&spec, o, timestamp(t));
                        put(&mut w, 7, ch.scene, t, &mut stats, &|b| u.encode_raw(b))
                            .map_err(err)?;
                    }
                    if t >= next_flush {
                        w.flush().map_err(err)?;
                        next_flush = t + opts.flush_interval_s;
                    }
                }
                // Back to the run for its next batch (dropped if the run has enough).
                batch.clear();
                let _ = spare.try_send(batch);
            }
            Msg::Event(e) => {
                let level = match e.severity() {
                    crate::events::Severity::Error => fg::log::Level::Error,
                    crate::events::Severity::Warning => fg::log::Level::Warning,
                    crate::events::Severity::Info => fg::log::Level::Info,
                };
                let log = fg::Log {
                    timestamp: Some(timestamp(e.t_s)),
                    level: level as i32,
                    message: event_text(&e),
                    name: e.name().into(),
                    file: String::new(),
                    line: 0,
                };
                put(&mut w, 6, ch.events, e.t_s, &mut stats, &|b| {
                    log.encode_raw(b)
                })
                .map_err(err)?;
            }
            Msg::Finish(s) => {
                summary = Some(s);
                break;
            }
        }
    }
    if let Some(s) = summary {
        let json = serde_json::to_string(&*s).unwrap_or_default();
        w.metadata(
            SUMMARY_METADATA,
            &BTreeMap::from([("summary_json".to_string(), json)]),
        )
        .map_err(err)?;
    }
    let mut inner = w.finish().map_err(err)?;
    use std::io::Write;
    inner
        .flush()
        .map_err(|e| io_err(&path, "write failed", e))?;
    stats.bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    Ok(stats)
}

#[cfg(test)]
mod significant_tests {
    use super::significant;

    #[test]
    fn event_values_print_to_six_significant_digits() {
        assert_eq!(significant(6.644640000000001, 6), "6.64464");
        assert_eq!(significant(206262.61, 6), "206263");
        assert_eq!(significant(0.00645123456, 6), "0.00645123");
        assert_eq!(significant(-32.30259, 6), "-32.3026");
        assert_eq!(significant(2.0, 6), "2");
        assert_eq!(significant(1.5e-9, 6), "1.50000e-9");
        assert_eq!(significant(0.0, 6), "0");
    }
}

#[cfg(test)]
mod encoding_tests;
