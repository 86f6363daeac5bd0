//! A run in the Rerun viewer: saved as a `.rrd` file, streamed live to a viewer over
//! gRPC, or both. Everything the MCAP records per step is logged as scalar time series
//! on the `sim_time` timeline under entity paths that mirror the MCAP topics
//! (`/derived/accel_g`, `/forces/line_tension_n`...), sent as columns, one chunk per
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
use crate::events::Severity;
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

/// A viewer's gRPC address.
fn parse_url(url: &str) -> Result<ProxyUri, OptionError> {
    use std::str::FromStr;
    ProxyUri::from_str(url).map_err(|e| {
        bad(format!(
            "--rerun-connect={url}: expected a viewer address like {DEFAULT_CONNECT_URL} ({e})"
        ))
    })
}

/// Whether something accepts TCP connections at the address.
fn probe(uri: &ProxyUri, timeout: Duration) -> Result<(), String> {
    use std::net::{TcpStream, ToSocketAddrs};
    let (host, port) = (uri.origin.host.to_string(), uri.origin.port);
    let host = host
        .trim_start_matches('[')
        .trim_end_matches(']')
        .to_string();
    let addrs: Vec<_> = (host.as_str(), port)
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve {host}:{port}: {e}"))?
        .collect();
    let mut last = format!("{host}:{port} resolves to no address");
    for a in addrs {
        match TcpStream::connect_timeout(&a, timeout) {
            Ok(_) => return Ok(()),
            Err(e) => last = format!("{a}: {e}"),
        }
    }
    Err(last)
}

/// Whether an executable of this name is on PATH.
fn on_path(name: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|d| {
            let p = d.join(name);
            p.is_file()
                && std::fs::metadata(&p).is_ok_and(|m| {
                    use std::os::unix::fs::PermissionsExt;
                    m.permissions().mode() & 0o111 != 0
                })
        })
    })
}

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

/// The SDK's gRPC sink, shared so the worker can ask it whether the viewer is still
/// there (the stream owns its sinks and does not say).
struct Watched(Arc<rerun::sink::GrpcSink>);

impl rerun::sink::LogSink for Watched {
    fn send(&self, msg: rerun::log::LogMsg) {
        self.0.send(msg)
    }
    fn flush_blocking(&self, timeout: Duration) -> Result<(), rerun::sink::SinkFlushError> {
        self.0.flush_blocking(timeout)
    }
    fn default_batcher_config(&self) -> rerun::log::ChunkBatcherConfig {
        self.0.default_batcher_config()
    }
}

/// Why the viewer behind a gRPC sink is gone for good, if it is.
fn gone(sink: &rerun::sink::GrpcSink) -> Option<String> {
    match sink.status() {
        rerun::sink::GrpcSinkConnectionState::Disconnected(r) => Some(match r {
            Ok(()) => "the connection closed".into(),
            Err(e) => e.to_string(),
        }),
        _ => None,
    }
}

fn start(
    kind: Kind,
    rec: RecordingStream,
    grpc: Option<Arc<rerun::sink::GrpcSink>>,
    opts: &ViewerOptions,
    info: &RunInfo,
    spec: &SceneSpec,
) -> Result<Dest, RecordError> {
    // A live worker's queue is bounded by `LIVE_BUDGET_STEPS`; the channel's own bound
    // only caps the number of (possibly small) batches.
    let (tx, rx) = mpsc::sync_channel::<Msg>(match kind {
        Kind::File(_) => FILE_QUEUE,
        Kind::Live(_) => 4096,
    });
    let queued = Arc::new(AtomicUsize::new(0));
    let (done_tx, done) = mpsc::channel();
    let gone_reason = Arc::new(Mutex::new(None));
    let mut w = Worker::new(rec, spec.clone(), opts.scene_rate_hz);
    w.grpc = grpc.map(|g| (g, gone_reason.clone()));
    let run_doc = run_document(info);
    let live = matches!(kind, Kind::Live(_));
    let q = queued.clone();
    let name = match kind {
        Kind::File(_) => "rerun-file",
        Kind::Live(_) => "rerun-live",
    };
    let handle = std::thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            let r = w.run(rx, &q, &run_doc, live);
            let _ = done_tx.send(r);
        })
        .map_err(|e| RecordError {
            what: "rerun".into(),
            message: format!("cannot start the worker thread: {e}"),
        })?;
    Ok(Dest {
        kind,
        tx: Some(tx),
        done,
        handle: Some(handle),
        queued,
        gone: gone_reason,
        warned: false,
        dropped_steps: 0,
        dropped_from_s: None,
    })
}

/// The run's description as a Markdown document.
fn run_document(info: &RunInfo) -> String {
    let m = info.metadata();
    let mut s = String::from("# chutesim run\n\n");
    for k in [
        "version",
        "git_commit",
        "command_line",
        "input_file",
        "input_sha256",
        "wall_clock_start_utc",
    ] {
        if let Some(v) = m.get(k) {
            s.push_str(&format!("- **{k}**: `{v}`\n"));
        }
    }
    if !info.overrides.is_empty() {
        s.push_str("\n## Overrides\n\n");
        for o in &info.overrides {
            s.push_str(&format!("- `{o}`\n"));
        }
    }
    s.push_str("\n## Resolved input\n\n```toml\n");
    s.push_str(&info.resolved_toml);
    s.push_str("\n```\n");
    s
}

/// Builds the chunks of one destination and hands them to its stream.
struct Worker {
    rec: RecordingStream,
    spec: SceneSpec,
    clock: SceneClock,
    paths: [Vec<EntityPath>; 6],
    bag_shown: bool,
    ring_shown: bool,
    /// Live: the sink to watch, and where to say the viewer is gone.
    grpc: Option<(Arc<rerun::sink::GrpcSink>, GoneSlot)>,
}

fn paths_of<M: Fields>(prefix: &str) -> Vec<EntityPath> {
    M::NAMES
        .iter()
        .map(|n| EntityPath::from(format!("{prefix}/{n}")))
        .collect()
}

type Rr<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

impl Worker {
    fn new(rec: RecordingStream, spec: SceneSpec, scene_rate_hz: f64) -> Worker {
        // Entity prefixes are the MCAP topics, in their order.
        let e = crate::recording::STEP_TOPICS.map(|(topic, _)| topic);
        Worker {
            rec,
            spec,
            clock: SceneClock::new(scene_rate_hz),
            paths: [
                paths_of::<records::State>(e[0]),
                paths_of::<records::Forces>(e[1]),
                paths_of::<records::Coefficients>(e[2]),
                paths_of::<records::Geometry>(e[3]),
                paths_of::<records::Derived>(e[4]),
                paths_of::<records::Diagnostics>(e[5]),
            ],
            bag_shown: false,
            ring_shown: false,
            grpc: None,
        }
    }

    /// Whether the viewer is gone for good (said once through the shared slot).
    fn viewer_gone(&self) -> bool {
        let Some((sink, slot)) = &self.grpc else {
            return false;
        };
        let mut slot = slot.lock().unwrap_or_else(|p| p.into_inner());
        if slot.is_none() {
            *slot = gone(sink);
        }
        slot.is_some()
    }

    /// Logs what comes until the end of the run, then flushes: a file without a time
    /// limit, a live viewer until the deadline the end of the run set.
    fn run(mut self, rx: Receiver<Msg>, queued: &AtomicUsize, run_doc: &str, live: bool) -> Done {
        let mut flush_by = None;
        let r = (|| -> Rr<()> {
            self.begin(run_doc)?;
            for m in rx.iter() {
                match m {
                    // A viewer that is gone takes nothing more: what comes is let go.
                    Msg::Steps(b) => {
                        if !self.viewer_gone() {
                            self.steps(&b)?;
                        }
                        queued.fetch_sub(b.len(), Ordering::Relaxed);
                    }
                    Msg::Event(e) if !self.viewer_gone() => self.event(&e)?,
                    Msg::Event(_) => {}
                    Msg::Finish(s, by) => {
                        flush_by = by;
                        self.rec.log_static(
                            "summary",
                            &rerun::TextDocument::from_markdown(format!(
                                "```\n{}\n```",
                                crate::report::text(&s)
                            )),
                        )?;
                        break;
                    }
                }
            }
            Ok(())
        })();
        let flushed = match (live, flush_by) {
            (false, _) => self.rec.flush_blocking(),
            (true, by) => self.rec.flush_with_timeout(
                by.map_or(Duration::ZERO, |b| {
                    b.saturating_duration_since(Instant::now())
                })
                .max(Duration::from_millis(1)),
            ),
        };
        r.map_err(|e| e.to_string())?;
        flushed.map_err(|e| format!("flush: {e}"))?;
        // Closing the stream closes the file (its sink's writer is joined on drop).
        drop(self.rec);
        Ok(())
    }

    fn begin(&mut self, run_doc: &str) -> Rr<()> {
        let rec = &self.rec;
        rec.set_log_tick_enabled(false);
        rec.set_log_time_enabled(false);
        rec.send_blueprint_opts(&bp::BlueprintOpts {
            blueprint: blueprint(),
            activation: bp::BlueprintActivation {
                make_active: true,
                make_default: true,
            },
        })?;
        rec.log_static("run", &rerun::TextDocument::from_markdown(run_doc))?;
        rec.log_static("scene", &rerun::ViewCoordinates::FLU())?;
        // The frame moves with the forebody: it stays at the origin. A store-like
        // ellipsoid along x, scaled to the canopy for visibility (as in the MCAP view).
        let r0 = self.spec.nominal_radius_m as f32;
        rec.log_static(
            "scene/forebody",
            &rerun::Ellipsoids3D::from_centers_and_half_sizes(
                [[0.15 * r0, 0.0, 0.0]],
                [[0.15 * r0, 0.04 * r0, 0.04 * r0]],
            )
            .with_colors([rerun::Color::from_rgb(64, 115, 217)])
            .with_fill_mode(rerun::FillMode::Solid),
        )?;
        Ok(())
    }

    fn steps(&mut self, b: &[(Outputs, records::Diagnostics)]) -> Rr<()> {
        let time = TimeColumn::new_duration_secs(TIMELINE, b.iter().map(|(o, _)| o.state.t_s));
        self.topic(0, &time, b.iter().map(|(o, _)| &o.state), b.len())?;
        self.topic(1, &time, b.iter().map(|(o, _)| &o.forces), b.len())?;
        self.topic(2, &time, b.iter().map(|(o, _)| &o.coef), b.len())?;
        self.topic(3, &time, b.iter().map(|(o, _)| &o.geom), b.len())?;
        self.topic(4, &time, b.iter().map(|(o, _)| &o.derived), b.len())?;
        self.topic(5, &time, b.iter().map(|(_, d)| d), b.len())?;
        for (o, _) in b {
            if self.clock.due(o.state.t_s) {
                self.scene(o)?;
            }
        }
        Ok(())
    }

    fn topic<'a, M: Fields + 'a>(
        &self,
        i: usize,
        time: &TimeColumn,
        msgs: impl Iterator<Item = &'a M>,
        n: usize,
    ) -> Rr<()> {
        let mut cols = vec![Vec::with_capacity(n); M::NAMES.len()];
        for m in msgs {
            m.push_columns(&mut cols);
        }
        for (path, col) in self.paths[i].iter().zip(cols) {
            self.rec.send_columns(
                path.clone(),
                [time.clone()],
                rerun::Scalars::new(col).columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    }

    fn scene(&mut self, o: &Outputs) -> Rr<()> {
        let rec = &self.rec;
        rec.set_duration_secs(TIMELINE, o.state.t_s);
        let f = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32];
        let segs = scene::line_segments(&self.spec, o);
        rec.log(
            "scene/lines",
            &rerun::LineStrips3D::new(segs.iter().map(|s| [f(s[0]), f(s[1])]))
                .with_colors([rerun::Color::from_rgb(180, 180, 180)]),
        )?;
        let r0 = self.spec.nominal_radius_m as f32;
        if o.state.phase == 1 {
            let x = (o.state.bag_position_m - o.state.forebody_position_m) as f32;
            let d = 0.03 * r0;
            rec.log(
                "scene/bag",
                &rerun::Ellipsoids3D::from_centers_and_half_sizes([[x, 0.0, 0.0]], [[d, d, d]])
                    .with_colors([rerun::Color::from_rgb(230, 153, 26)])
                    .with_fill_mode(rerun::FillMode::Solid),
            )?;
            self.bag_shown = true;
        } else if self.bag_shown {
            rec.log("scene/bag", &rerun::Ellipsoids3D::clear_fields())?;
            self.bag_shown = false;
        }
        if let Some(m) = scene::canopy_mesh(&self.spec, o) {
            rec.log(
                "scene/canopy",
                &rerun::Mesh3D::new(m.vertices.iter().map(|v| f(*v)))
                    .with_triangle_indices(
                        m.triangles
                            .iter()
                            .map(|t| rerun::TriangleIndices((*t).into())),
                    )
                    .with_albedo_factor(rerun::Rgba32::from_unmultiplied_rgba(242, 115, 26, 217)),
            )?;
        }
        match scene::reefing_ring(&self.spec, o) {
            Some(mut pts) => {
                pts.push(pts[0]);
                rec.log(
                    "scene/reefing_ring",
                    &rerun::LineStrips3D::new([pts.into_iter().map(f).collect::<Vec<_>>()])
                        .with_colors([rerun::Color::from_rgb(217, 26, 26)])
                        .with_radii([rerun::Radius::new_ui_points(2.0)]),
                )?;
                self.ring_shown = true;
            }
            None if self.ring_shown => {
                rec.log("scene/reefing_ring", &rerun::LineStrips3D::clear_fields())?;
                self.ring_shown = false;
            }
            None => {}
        }
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Rr<()> {
        self.rec.set_duration_secs(TIMELINE, e.t_s);
        let level = match e.severity() {
            Severity::Error => rerun::TextLogLevel::ERROR,
            Severity::Warning => rerun::TextLogLevel::WARN,
            Severity::Info => rerun::TextLogLevel::INFO,
        };
        self.rec.log(
            "events",
            &rerun::TextLog::new(event_text(e)).with_level(level),
        )?;
        Ok(())
    }
}

/// The layout a viewer opens on: accelerometer, loads and radii on the left, the 3D
/// view above the event log on the right.
pub fn blueprint() -> bp::Blueprint {
    let plots = bp::Vertical::new([
        bp::TimeSeriesView::new("Accelerometer (g)")
            .with_contents(["/derived/accel_g"])
            .into(),
        bp::TimeSeriesView::new("Loads (N)")
            .with_contents([
                "/derived/parachute_load_n",
                "/forces/line_tension_n",
                "/forces/radial_tension_n",
                "/forces/reef_radial_n",
            ])
            .into(),
        bp::TimeSeriesView::new("Radii R/R0")
            .with_contents([
                "/geometry/skirt_radius_ratio",
                "/geometry/canopy_radius_ratio",
            ])
            .into(),
    ]);
    let right = bp::Vertical::new([
        bp::Spatial3DView::new("System")
            .with_origin("/scene")
            .into(),
        bp::TextLogView::new("Events")
            .with_contents(["/events"])
            .into(),
    ]);
    bp::Blueprint::new(bp::Horizontal::new([plots.into(), right.into()]))
        .with_time_panel(bp::TimePanel::new().with_timeline(TIMELINE))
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
