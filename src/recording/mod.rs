//! The MCAP archive of a run: every accepted step on per-step protobuf topics, events
//! as `foxglove.Log`, a decimated `foxglove.SceneUpdate` 3D view, the run's metadata and
//! its exact input file as an attachment.
//!
//! Encoding, compression and writing happen on a writer thread fed through a bounded
//! channel, so a run pays only for handing its outputs over; the channel's bound keeps
//! memory bounded when the disk is slower than the model. Where every core already runs
//! a case (a sweep), they happen in the run's own thread instead (`run_writer`): the
//! same records in the same order. Chunks are closed and flushed
//! at least every `flush_interval_s` of simulated time, so a killed run leaves a file
//! that streaming readers read up to the last flush.

use crate::events::Event;
use crate::model::Outputs;
use crate::record::{RecordError, Recorder, StepView};
use crate::records;
use crate::scene::SceneSpec;
use crate::summary::Summary;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;
use writer::{ChunkCompression, Writer};

mod run_writer;
pub mod writer;

use run_writer::RunWriter;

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

/// Chunk compression (also `--compression`'s values). The writer's `ChunkCompression` is
/// this with its level resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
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
    /// Encode and write on a thread of the recording's own (a single run: the second
    /// core overlaps it with the model), or in the run's thread (a sweep whose cases
    /// already keep every core busy).
    pub writer_thread: bool,
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions {
            compression: Compression::Zstd,
            level: None,
            chunk_size_bytes: 1 << 20,
            flush_interval_s: 0.1,
            scene_rate_hz: 50.0,
            writer_thread: true,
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

/// Where the encoding happens.
enum Mode {
    /// On a writer thread fed batches of steps through a bounded channel.
    Thread {
        batch: Batch,
        /// Batches the writer has emptied, for reuse: no allocation (and no fresh pages
        /// to fault in) per batch.
        spare: Receiver<Batch>,
        batch_until_s: f64,
        flush_interval_s: f64,
        tx: Option<SyncSender<Msg>>,
        handle: Option<JoinHandle<Result<WriteStats, RecordError>>>,
    },
    /// In the run's own thread, each step as it comes (`None` once finished).
    Inline(Option<Box<RunWriter>>),
}

/// Writes a run into an MCAP file (a `Recorder`).
pub struct McapRecorder {
    mode: Mode,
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
    /// Creates the file (and its folder) and starts the writer (its thread, if
    /// `opts.writer_thread`). An existing file is refused unless `force`.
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
        let w = Writer::new(
            BufWriter::with_capacity(1 << 16, file),
            "",
            &format!("chutesim {}", env!("CARGO_PKG_VERSION")),
            opts.compression.chunks(opts.level),
            opts.chunk_size_bytes as usize,
        )
        .map_err(|e| io_err(path, "cannot start the file", e))?;
        let mut rw = RunWriter::new(w, &opts, spec, path.to_path_buf())?;
        let w = rw.inner();
        w.metadata(RUN_METADATA, &info.metadata())
            .map_err(|e| io_err(path, "cannot write metadata", e))?;
        let name = Path::new(&info.input_file)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "input.toml".into());
        w.attachment(0, 0, &name, "application/toml", info.input_text.as_bytes())
            .map_err(|e| io_err(path, "cannot write the input attachment", e))?;
        w.flush().map_err(|e| io_err(path, "cannot write", e))?;
        let mode = if opts.writer_thread {
            let (tx, rx) = sync_channel::<Msg>(16);
            let (spare_tx, spare) = sync_channel::<Batch>(16);
            let handle = std::thread::Builder::new()
                .name("mcap-writer".into())
                .spawn(move || writer_loop(rw, rx, spare_tx))
                .map_err(|e| io_err(path, "cannot start the writer thread", e))?;
            Mode::Thread {
                batch: Vec::with_capacity(BATCH),
                spare,
                batch_until_s: opts.flush_interval_s,
                flush_interval_s: opts.flush_interval_s,
                tx: Some(tx),
                handle: Some(handle),
            }
        } else {
            Mode::Inline(Some(Box::new(rw)))
        };
        Ok(McapRecorder {
            mode,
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

    fn stopped(&self) -> Result<(), RecordError> {
        if self.failed {
            Err(io_err(&self.path, "stopped", "an earlier write failed"))
        } else {
            Ok(())
        }
    }

    /// Hands the steps gathered so far to the writer thread (nothing inline).
    fn send_batch(&mut self) -> Result<(), RecordError> {
        let Mode::Thread { batch, spare, .. } = &mut self.mode else {
            return Ok(());
        };
        if batch.is_empty() {
            return Ok(());
        }
        let next = spare
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH));
        let b = std::mem::replace(batch, next);
        self.send(Msg::Steps(b))
    }

    fn send(&mut self, m: Msg) -> Result<(), RecordError> {
        self.stopped()?;
        let Mode::Thread { tx, handle, .. } = &mut self.mode else {
            return Ok(());
        };
        if tx.as_ref().is_some_and(|tx| tx.send(m).is_ok()) {
            return Ok(());
        }
        // The writer stopped: it failed. Collect its error.
        *tx = None;
        let joined = handle.take().map(|h| h.join());
        self.failed = true;
        match joined {
            Some(Ok(Err(e))) => Err(e),
            _ => Err(io_err(&self.path, "writer", "the writer thread stopped")),
        }
    }

    /// Runs `f` on the inline writer; a failure stops the recording.
    fn inline(
        &mut self,
        f: impl FnOnce(&mut RunWriter) -> Result<(), RecordError>,
    ) -> Result<(), RecordError> {
        self.stopped()?;
        let Mode::Inline(Some(w)) = &mut self.mode else {
            return Err(io_err(&self.path, "stopped", "the recording is finished"));
        };
        let r = f(w);
        self.failed = r.is_err();
        r
    }
}

impl Recorder for McapRecorder {
    fn step(&mut self, s: StepView<'_>) -> Result<(), RecordError> {
        self.stopped()?;
        let t = s.out.state.t_s;
        match &mut self.mode {
            Mode::Inline(_) => self.inline(|w| w.step(s.out, s.diag)),
            Mode::Thread {
                batch,
                batch_until_s,
                flush_interval_s,
                ..
            } => {
                batch.push((s.out.clone(), *s.diag));
                if batch.len() >= BATCH || t >= *batch_until_s {
                    *batch_until_s = t + *flush_interval_s;
                    self.send_batch()?;
                }
                Ok(())
            }
        }
    }

    fn event(&mut self, e: &Event) -> Result<(), RecordError> {
        if let Mode::Inline(_) = self.mode {
            return self.inline(|w| w.event(e));
        }
        self.send_batch()?;
        self.send(Msg::Event(e.clone()))
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError> {
        if let Mode::Inline(w) = &mut self.mode {
            let w = w.take();
            self.stopped()?;
            let Some(w) = w else {
                return Err(io_err(&self.path, "stopped", "the recording is finished"));
            };
            let r = w.finish(Some(summary));
            self.failed = r.is_err();
            self.stats = Some(r?);
            return Ok(());
        }
        self.send_batch()?;
        self.send(Msg::Finish(Box::new(summary.clone())))?;
        let Mode::Thread { tx, handle, .. } = &mut self.mode else {
            unreachable!("the mode does not change")
        };
        *tx = None;
        match handle.take().map(|h| h.join()) {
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
    /// Best effort only: the writer finishes the file with what it has (without the
    /// summary). `finish` is the way to end a recording.
    fn drop(&mut self) {
        let _ = self.send_batch();
        match &mut self.mode {
            Mode::Inline(w) => {
                if let Some(w) = w.take() {
                    let _ = w.finish(None);
                }
            }
            Mode::Thread { tx, handle, .. } => {
                *tx = None;
                if let Some(h) = handle.take() {
                    let _ = h.join();
                }
            }
        }
    }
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

/// The writer thread: batches of steps and events until the run finishes or drops its
/// end of the channel (then the file is completed with what came).
fn writer_loop(
    mut w: RunWriter,
    rx: Receiver<Msg>,
    spare: SyncSender<Batch>,
) -> Result<WriteStats, RecordError> {
    let mut summary = None;
    for m in rx.iter() {
        match m {
            Msg::Steps(mut batch) => {
                for (o, d) in &batch {
                    w.step(o, d)?;
                }
                // Back to the run for its next batch (dropped if the run has enough).
                batch.clear();
                let _ = spare.try_send(batch);
            }
            Msg::Event(e) => w.event(&e)?,
            Msg::Finish(s) => {
                summary = Some(s);
                break;
            }
        }
    }
    w.finish(summary.as_deref())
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
