//! A run in the Rerun viewer: saved as a `.rrd` file, streamed live to a viewer over
//! gRPC, or both. Everything the MCAP records per step is logged as scalar time series
//! on the `sim_time` timeline under entity paths that mirror the MCAP topics
//! (`/derived/deceleration_g`, `/forces/line_tension_n`...), sent as columns, one chunk per
//! field per batch of steps. The 3D view (`/scene/...`: forebody, suspension lines,
//! canopy mesh, reefing ring, the bag in phase I) is logged at the scene rate by the same
//! clock as the MCAP's `/scene`; events go to `/events` as text log entries; the run's
//! description and its summary are static text documents (`/run`, `/summary`); a default
//! blueprint opens on the accelerometer, load and radius plots, the 3D view and the
//! event log.
//!
//! Each destination has its own worker thread and its own `RecordingStream`, fed
//! through a bounded channel. A file takes every step (the run waits for the disk, as
//! for the MCAP). A live viewer never holds the run up: the SDK's gRPC sink blocks once
//! its queue fills when the viewer is gone and waits without bound when dropped, so
//! - the address is probed before connecting: nobody listening is one warning and the
//!   run goes on without the live view;
//! - the run hands batches over without waiting, within a budget of queued steps (a
//!   live view lags a fast run and catches up); past it, data is dropped with one
//!   warning that says from when;
//! - the worker watches the sink's connection: a viewer gone for good is one warning
//!   when it happens, and nothing more is sent to it;
//! - the final flush is bounded (`flush_timeout`), says what did not arrive, and a
//!   worker stuck in the SDK is left behind rather than joined (the process exit ends
//!   it).

use crate::events::Event;
use crate::fields::Fields;
use crate::model::Outputs;
use crate::record::{RecordError, Recorder, StepView};
use crate::recording::{event_text, RunInfo};
use crate::records;
use crate::scene::{self, SceneClock, SceneSpec};
use crate::summary::Summary;
use rerun::blueprint as bp;
use rerun::{EntityPath, RecordingStream, RecordingStreamBuilder, TimeColumn};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The timeline every entity is logged on: simulated time since first motion.
pub const TIMELINE: &str = "sim_time";
/// Application id of the recordings.
pub const APPLICATION_ID: &str = "chutesim";
/// The viewer's standard local address.
pub const DEFAULT_CONNECT_URL: &str = rerun::DEFAULT_CONNECT_URL;

/// Steps per batch: one chunk per field per batch, so larger batches make fewer,
/// larger chunks. A batch also goes at every event, at the end, and after
/// `LIVE_LATENCY` of wall-clock time so a live viewer keeps up with a slow run.
const BATCH: usize = 2048;
const LIVE_LATENCY: Duration = Duration::from_millis(100);
/// Batches a file's worker may have queued before the run waits for it.
const FILE_QUEUE: usize = 8;
/// Steps a live worker may have queued before the run drops data: a run is much faster
/// than the viewer takes it in, so a live view lags a short run and catches up at the
/// end (within the final flush); this budget (about 150 MB of outputs, several whole
/// 23-ft runs) only runs out when the viewer is gone or a long run outpaces it.
const LIVE_BUDGET_STEPS: usize = 1 << 17;

/// Where the run goes in Rerun.
#[derive(Debug, Clone, Default)]
pub struct ViewerOptions {
    /// Save to this `.rrd` file.
    pub save: Option<PathBuf>,
    /// Overwrite an existing `.rrd`.
    pub force: bool,
    /// Stream to the viewer at this URL (`rerun+http://host:port/proxy`).
    pub connect: Option<String>,
    /// Start a viewer (the `rerun` executable on PATH) and stream to it.
    pub spawn: bool,
    /// Rate of the 3D view per second of simulated time (0: none).
    pub scene_rate_hz: f64,
    /// Longest wait for a live viewer at the end of the run.
    pub flush_timeout: Duration,
    /// How long the address probe waits for a connection.
    pub probe_timeout: Duration,
    /// The recording's name in the viewer.
    pub recording_name: String,
}

/// Warnings go to this callback when they happen (the binary prints them).
pub type Warn = Arc<dyn Fn(&str) + Send + Sync>;

/// Options that cannot be met: a bad URL or no viewer executable (`bad_input`), or a
/// `.rrd` that exists.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct OptionError {
    pub message: String,
    /// The flag's value is wrong (rather than the machine's state).
    pub bad_input: bool,
}

impl crate::error::HasKind for OptionError {
    fn kind(&self) -> crate::error::Kind {
        if self.bad_input {
            crate::error::Kind::Input
        } else {
            crate::error::Kind::Failed
        }
    }
}

fn bad(message: String) -> OptionError {
    OptionError {
        message,
        bad_input: true,
    }
}

enum Msg {
    Steps(Arc<Vec<(Outputs, records::Diagnostics)>>),
    Event(Event),
    /// The summary, and when a live worker must have flushed.
    Finish(Box<Summary>, Option<Instant>),
}

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    File(PathBuf),
    Live(String),
}

/// How a worker ended.
type Done = Result<(), String>;
/// Where a live worker says why its viewer is gone for good.
type GoneSlot = Arc<Mutex<Option<String>>>;

struct Dest {
    kind: Kind,
    tx: Option<SyncSender<Msg>>,
    done: Receiver<Done>,
    handle: Option<std::thread::JoinHandle<()>>,
    /// Steps handed over and not yet logged by the worker.
    queued: Arc<AtomicUsize>,
    /// Live: set by the worker when the viewer is gone for good (and why).
    gone: GoneSlot,
    /// Live: the one warning was given.
    warned: bool,
    /// Live: steps the worker could not take, and the time of the first.
    dropped_steps: u64,
    dropped_from_s: Option<f64>,
}

/// What a destination got, after `finish`.
#[derive(Debug, Clone, PartialEq)]
pub enum Delivery {
    /// A complete `.rrd` (its size in bytes).
    Saved { path: PathBuf, bytes: u64 },
    /// Everything reached the viewer.
    Streamed { url: String },
    /// Part of the run did not reach the viewer.
    Incomplete { url: String, reason: String },
}

/// Logs a run to Rerun (a `Recorder`).
pub struct RerunRecorder {
    dests: Vec<Dest>,
    batch: Vec<(Outputs, records::Diagnostics)>,
    last_send: Instant,
    flush_timeout: Duration,
    warn: Warn,
    delivered: Vec<Delivery>,
}

type ProxyUri = rerun::external::re_uri::ProxyUri;

mod live;
mod worker;

use live::{gone, on_path, parse_url, probe, start, Watched};
pub use worker::blueprint;
use worker::{run_document, Worker};

impl RerunRecorder {
    /// Checks the options before anything runs: the URL parses, a viewer executable is
    /// there for `spawn`, and the `.rrd` does not exist (without `force`).
    pub fn check(opts: &ViewerOptions) -> Result<(), OptionError> {
        if let Some(url) = &opts.connect {
            parse_url(url)?;
        }
        if opts.spawn && !on_path("rerun") {
            return Err(bad(
                "--rerun-spawn: no `rerun` executable on PATH; install the viewer \
                 (`pip install rerun-sdk==0.36.3` or `cargo install rerun-cli --version 0.36.3 --locked`), \
                 or use --rerun-connect with a running viewer or --rerun-save"
                    .into(),
            ));
        }
        if let Some(p) = &opts.save {
            if !opts.force && p.exists() {
                return Err(OptionError {
                    message: format!(
                        "{}: the file exists; use --force to overwrite it",
                        p.display()
                    ),
                    bad_input: false,
                });
            }
        }
        Ok(())
    }

    /// Opens the destinations and starts their workers. A file that cannot be created is
    /// an error; a viewer that cannot be reached is a warning and no live view.
    pub fn create(
        opts: &ViewerOptions,
        info: &RunInfo,
        spec: SceneSpec,
        warn: Warn,
    ) -> Result<RerunRecorder, RecordError> {
        Self::check(opts).map_err(|e| RecordError {
            what: "rerun".into(),
            message: e.message,
        })?;
        let recording_id = format!(
            "{}-{}-{}",
            opts.recording_name,
            info.wall_start_utc,
            std::process::id()
        );
        let builder = || {
            RecordingStreamBuilder::new(APPLICATION_ID)
                .recording_id(recording_id.clone())
                .recording_name(opts.recording_name.clone())
                // A given recording id turns the properties (the name) off; turn them on.
                .send_properties(true)
        };
        let mut dests = vec![];
        if let Some(path) = &opts.save {
            let fail = |what: &str, e: &dyn std::fmt::Display| RecordError {
                what: format!("{} ({what})", path.display()),
                message: e.to_string(),
            };
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| fail("cannot create the folder", &e))?;
            }
            // The SDK's file sink reports a failed open only in its log; open it here
            // first so an unwritable path is an error that names it.
            std::fs::File::create(path).map_err(|e| fail("cannot create", &e))?;
            let rec = builder()
                .save(path)
                .map_err(|e| fail("cannot start the file", &e))?;
            dests.push(start(
                Kind::File(path.clone()),
                rec,
                None,
                opts,
                info,
                &spec,
            )?);
        }
        let mut live = opts.connect.clone();
        if opts.spawn {
            // Wait until the new viewer listens (the SDK's default does not), so the
            // probe below finds it.
            let so = rerun::SpawnOptions {
                wait_for_bind: true,
                ..Default::default()
            };
            match rerun::spawn(&so) {
                Ok(s) => live = Some(format!("rerun+http://127.0.0.1:{}/proxy", s.port)),
                Err(e) => warn(&format!(
                    "--rerun-spawn: could not start the viewer ({e}); the run goes on without it"
                )),
            }
        }
        if let Some(url) = live {
            // Checked above (or made by the spawn).
            let uri = parse_url(&url).map_err(|e| RecordError {
                what: "rerun".into(),
                message: e.message,
            })?;
            match probe(&uri, opts.probe_timeout) {
                Err(e) => warn(&format!(
                    "no Rerun viewer at {url} ({e}); the run goes on without the live view"
                )),
                Ok(()) => {
                    let sink = Arc::new(rerun::sink::GrpcSink::new(uri));
                    let watched: Box<dyn rerun::sink::LogSink> = Box::new(Watched(sink.clone()));
                    let rec = builder()
                        .batcher_config(rerun::log::ChunkBatcherConfig::LOW_LATENCY)
                        .set_sinks(vec![watched])
                        .map_err(|e| RecordError {
                            what: format!("rerun viewer at {url}"),
                            message: e.to_string(),
                        })?;
                    dests.push(start(Kind::Live(url), rec, Some(sink), opts, info, &spec)?);
                }
            }
        }
        Ok(RerunRecorder {
            dests,
            batch: Vec::with_capacity(BATCH),
            last_send: Instant::now(),
            flush_timeout: opts.flush_timeout,
            warn,
            delivered: vec![],
        })
    }

    /// Whether anything is being logged (a live view that could not be reached is not).
    pub fn is_active(&self) -> bool {
        !self.dests.is_empty()
    }

    /// What each destination got (after `finish`).
    pub fn delivered(&self) -> &[Delivery] {
        &self.delivered
    }

    fn send_batch(&mut self) -> Result<(), RecordError> {
        if self.batch.is_empty() {
            return Ok(());
        }
        let b = Arc::new(std::mem::replace(
            &mut self.batch,
            Vec::with_capacity(BATCH),
        ));
        self.last_send = Instant::now();
        let t0 = b[0].0.state.t_s;
        let n = b.len();
        self.send(|| Msg::Steps(b.clone()), Some((t0, n)))
    }

    /// Hands a message to every destination: a file waits for room, a live view drops
    /// what it cannot take now.
    fn send(
        &mut self,
        msg: impl Fn() -> Msg,
        steps: Option<(f64, usize)>,
    ) -> Result<(), RecordError> {
        let n = steps.map_or(0, |s| s.1);
        for d in &mut self.dests {
            let Some(tx) = &d.tx else { continue };
            match &d.kind {
                Kind::File(path) => {
                    d.queued.fetch_add(n, Ordering::Relaxed);
                    if tx.send(msg()).is_err() {
                        d.tx = None;
                        let reason = match d.done.try_recv() {
                            Ok(Err(e)) => e,
                            _ => "the writer stopped".into(),
                        };
                        return Err(RecordError {
                            what: format!("{} (write failed)", path.display()),
                            message: reason,
                        });
                    }
                }
                Kind::Live(url) => {
                    let gone = d.gone.lock().unwrap_or_else(|p| p.into_inner()).clone();
                    let room = d.queued.load(Ordering::Relaxed) + n <= LIVE_BUDGET_STEPS;
                    // Gone for good: no more steps (events and the end still go; the
                    // worker lets them pass).
                    let sent = !(gone.is_some() && steps.is_some()) && room && {
                        d.queued.fetch_add(n, Ordering::Relaxed);
                        match tx.try_send(msg()) {
                            Ok(()) => true,
                            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                                d.queued.fetch_sub(n, Ordering::Relaxed);
                                false
                            }
                        }
                    };
                    if let (false, Some((t, n))) = (sent, steps) {
                        if !d.warned {
                            (self.warn)(&match &gone {
                                Some(why) => format!(
                                    "the Rerun viewer at {url} went away ({why}); the run goes \
                                     on without the live view from t = {t:.4} s; the \
                                     recordings are unaffected"
                                ),
                                None => format!(
                                    "the Rerun viewer at {url} is not taking data (gone, or \
                                     slower than the run): live data from t = {t:.4} s on is \
                                     dropped while it does not; the recordings are unaffected"
                                ),
                            });
                            d.warned = true;
                        }
                        d.dropped_from_s.get_or_insert(t);
                        d.dropped_steps += n as u64;
                    }
                }
            }
        }
        Ok(())
    }
}

impl Recorder for RerunRecorder {
    fn step(&mut self, s: StepView<'_>) -> Result<(), RecordError> {
        self.batch.push((s.out.clone(), *s.diag));
        let n = self.batch.len();
        if n >= BATCH || (n % 64 == 0 && self.last_send.elapsed() >= LIVE_LATENCY) {
            self.send_batch()?;
        }
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), RecordError> {
        self.send_batch()?;
        self.send(|| Msg::Event(e.clone()), None)
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError> {
        let sent = self.send_batch();
        let flush_by = Instant::now() + self.flush_timeout;
        let end = self.send(
            || Msg::Finish(Box::new(summary.clone()), Some(flush_by)),
            None,
        );
        // The worker's own flush ends by `flush_by`; a little more for it to report.
        let deadline = flush_by + Duration::from_millis(500);
        let mut first_err = sent.and(end).err();
        for mut d in std::mem::take(&mut self.dests) {
            let finish_sent = d.tx.take().is_some();
            match d.kind.clone() {
                Kind::File(path) => {
                    // The worker flushes and closes the file, then reports.
                    let r = d
                        .done
                        .recv()
                        .unwrap_or_else(|_| Err("the writer stopped".into()));
                    if let Some(h) = d.handle.take() {
                        let _ = h.join();
                    }
                    match r {
                        Ok(()) => self.delivered.push(Delivery::Saved {
                            bytes: std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0),
                            path,
                        }),
                        Err(e) => {
                            first_err.get_or_insert(RecordError {
                                what: format!("{} (write failed)", path.display()),
                                message: e,
                            });
                        }
                    }
                }
                Kind::Live(url) => {
                    let wait = deadline.saturating_duration_since(Instant::now());
                    let r = if finish_sent {
                        match d.done.recv_timeout(wait) {
                            Ok(r) => r,
                            Err(_) => Err(format!(
                                "the final flush did not end within {:.0} s",
                                self.flush_timeout.as_secs_f64()
                            )),
                        }
                    } else {
                        Err("the end of the run could not be handed over".into())
                    };
                    let mut reasons = vec![];
                    if d.dropped_steps > 0 {
                        reasons.push(format!(
                            "{} steps from t = {:.4} s on were dropped",
                            d.dropped_steps,
                            d.dropped_from_s.unwrap_or(f64::NAN)
                        ));
                    }
                    if let Err(e) = r {
                        reasons.push(e);
                    } else if let Some(h) = d.handle.take() {
                        let _ = h.join();
                    }
                    // A worker still inside the SDK is left behind (not joined): the
                    // gRPC sink's drop waits without bound for a viewer that is gone.
                    if reasons.is_empty() {
                        self.delivered.push(Delivery::Streamed { url });
                    } else {
                        let reason = reasons.join("; ");
                        // One warning per viewer: none here if one was given mid-run.
                        if !d.warned {
                            (self.warn)(&format!(
                                "the Rerun viewer at {url} did not get the whole run: {reason}"
                            ));
                        }
                        self.delivered.push(Delivery::Incomplete { url, reason });
                    }
                }
            }
        }
        first_err.map_or(Ok(()), Err)
    }
}

impl Drop for RerunRecorder {
    /// Best effort only: a file's worker closes it with what it has when the channel
    /// closes; live workers are not waited for. `finish` is the way to end a recording.
    fn drop(&mut self) {
        let _ = self.send_batch();
        for d in &mut self.dests {
            d.tx = None;
            if matches!(d.kind, Kind::File(_)) {
                if let Some(h) = d.handle.take() {
                    let _ = h.join();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_parse_and_the_default_is_the_viewers() {
        // The binary's flag default spells this out (it builds without the SDK too).
        assert_eq!(DEFAULT_CONNECT_URL, "rerun+http://127.0.0.1:9876/proxy");
        let u = parse_url("rerun+http://10.1.2.3:9999/proxy").unwrap();
        assert_eq!(
            (u.origin.host.to_string(), u.origin.port),
            ("10.1.2.3".to_string(), 9999)
        );
        for bad in ["not a url", "http://", "rerun+http://host:notaport/proxy"] {
            let e = parse_url(bad).unwrap_err();
            assert!(e.bad_input && e.message.contains(bad), "{}", e.message);
        }
        // Nobody listening: the probe says so, at once.
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let t0 = Instant::now();
        let uri = parse_url(&format!("rerun+http://127.0.0.1:{port}/proxy")).unwrap();
        assert!(probe(&uri, Duration::from_millis(500)).is_err());
        assert!(t0.elapsed() < Duration::from_millis(500));
    }
}
