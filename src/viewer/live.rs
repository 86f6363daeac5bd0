//! The live viewer's connection: the address, the probe before connecting, the
//! watched gRPC sink, and starting a worker for a destination.

use super::*;

/// A viewer's gRPC address.
pub(super) fn parse_url(url: &str) -> Result<ProxyUri, OptionError> {
    use std::str::FromStr;
    ProxyUri::from_str(url).map_err(|e| {
        bad(format!(
            "--rerun-connect={url}: expected a viewer address like {DEFAULT_CONNECT_URL} ({e})"
        ))
    })
}

/// Whether something accepts TCP connections at the address.
pub(super) fn probe(uri: &ProxyUri, timeout: Duration) -> Result<(), String> {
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
pub(super) fn on_path(name: &str) -> bool {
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

/// The SDK's gRPC sink, shared so the worker can ask it whether the viewer is still
/// there (the stream owns its sinks and does not say).
pub(super) struct Watched(pub(super) Arc<rerun::sink::GrpcSink>);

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
pub(super) fn gone(sink: &rerun::sink::GrpcSink) -> Option<String> {
    match sink.status() {
        rerun::sink::GrpcSinkConnectionState::Disconnected(r) => Some(match r {
            Ok(()) => "the connection closed".into(),
            Err(e) => e.to_string(),
        }),
        _ => None,
    }
}

pub(super) fn start(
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
