//! `chutesim simulate`: one run, its summary, its recordings and live view.

use super::CompressionArgs;
use super::{fail, Failure, Sets};
use crate::config::{self, Source};
use crate::error::Kind;
use crate::record::{Fanout, NullRecorder, Recorder};
use crate::recording::{McapRecorder, RecordOptions, RunInfo};
use crate::scene::SceneSpec;
use crate::{reading, report, sim};
use anyhow::Context;
use clap::Args;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Arguments of `simulate`.
#[derive(Args)]
pub struct SimulateArgs {
    /// Input file (TOML); or give --from.
    // Required unless --from: checked in `simulate` (a bare `--rerun-connect` may have
    // taken the input file as its value).
    config: Option<PathBuf>,
    /// Re-run the run a recording carries (its resolved input).
    #[arg(long, value_name = "RUN.mcap", conflicts_with = "config")]
    from: Option<PathBuf>,
    #[command(flatten)]
    set: Sets,
    /// Print the summary as one JSON object (SI, as recorded).
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    units: super::Units,
    /// A label kept in the recording's metadata (`tag.KEY`), shown by `inspect` and a
    /// column and `--where` key of `runs`: a test id, an article serial, a note
    /// (repeatable).
    #[arg(long = "tag", value_name = "KEY=VALUE")]
    tags: Vec<String>,
    /// Do not write a recording.
    #[arg(long)]
    no_record: bool,
    /// Recording file (default recordings/<input-stem>-<UTC time>.mcap).
    #[arg(short = 'o', long = "output", value_name = "FILE.mcap")]
    output: Option<PathBuf>,
    /// Overwrite an existing recording (and .rrd).
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    compression: CompressionArgs,
    /// Rate of the recorded 3D view, per second of simulated time (0: none).
    #[arg(long, value_name = "HZ", default_value_t = 50.0)]
    scene_rate: f64,
    /// Also save the run for the Rerun viewer in this .rrd file.
    #[arg(long, value_name = "FILE.rrd")]
    rerun_save: Option<PathBuf>,
    /// Stream the run live to a Rerun viewer (default address rerun+http://127.0.0.1:9876/proxy).
    #[arg(
        long,
        value_name = "URL",
        num_args = 0..=1,
        default_missing_value = RERUN_DEFAULT_URL,
        conflicts_with = "rerun_spawn"
    )]
    rerun_connect: Option<String>,
    /// Start a Rerun viewer (the `rerun` executable on PATH) and stream the run to it.
    #[arg(long)]
    rerun_spawn: bool,
    /// Longest wait at the end of the run for a live viewer to take what is still queued.
    #[arg(long, value_name = "DURATION", default_value = "3s", value_parser = humantime::parse_duration)]
    rerun_flush_timeout: std::time::Duration,
}

/// The Rerun viewer's standard local address (`rerun::DEFAULT_CONNECT_URL`; a test
/// checks they agree).
const RERUN_DEFAULT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// The source of a run: an input file, or the resolved input a recording carries.
fn source_of(config: Option<&Path>, from: Option<&Path>) -> Result<(Source, String), Failure> {
    if let Some(mcap) = from {
        let r = reading::Recording::read(mcap).map_err(Failure::of)?;
        if let Some(p) = &r.problem {
            eprintln!(
                "warning: {}: {p}; its run metadata is read as far as it goes",
                mcap.display()
            );
        }
        let m = r.metadata(crate::recording::RUN_METADATA).ok_or_else(|| {
            Failure::input(format!(
                "{}: no chutesim run metadata in this recording",
                mcap.display()
            ))
        })?;
        let text = m.get("resolved_input_toml").cloned().unwrap_or_default();
        let input = m
            .get("input_file")
            .cloned()
            .unwrap_or_else(|| "input".into());
        let name = format!("{} (resolved input from {})", input, mcap.display());
        let src = Source::from_text(&name, text)?;
        return Ok((src, input));
    }
    let path = config.expect("clap requires a config or --from");
    Ok((Source::from_file(path)?, path.display().to_string()))
}

pub fn simulate(args: SimulateArgs) -> Result<u8, Failure> {
    let SimulateArgs {
        config,
        from,
        set: Sets { sets },
        json,
        units,
        tags,
        no_record,
        output,
        force,
        compression,
        scene_rate,
        rerun_save,
        rerun_connect,
        rerun_spawn,
        rerun_flush_timeout,
    } = args;
    // `--rerun-connect FILE.toml` with no input file given: the flag had no address and
    // took the input file as its value.
    let (config, rerun_connect) = match (config, rerun_connect) {
        (None, Some(v)) if from.is_none() && !v.contains("://") && Path::new(&v).is_file() => {
            (Some(PathBuf::from(v)), Some(RERUN_DEFAULT_URL.to_string()))
        }
        other => other,
    };
    if config.is_none() && from.is_none() {
        return Err(Failure::input(
            "give an input file (CONFIG) or --from RUN.mcap",
        ));
    }
    let tags = parse_tags(&tags)?;
    let wants_rerun = rerun_save.is_some() || rerun_connect.is_some() || rerun_spawn;
    if no_record && compression.given() {
        return Err(Failure::input("--compression and --compression-level apply to the recording: drop --no-record or them"));
    }
    let (compression, compression_level) = compression.choice()?;
    if !(scene_rate >= 0.0 && scene_rate.is_finite()) {
        return Err(Failure::input(format!(
            "--scene-rate: expected a rate of 0 or more per second, got {scene_rate}"
        )));
    }
    #[cfg(not(feature = "rerun"))]
    if wants_rerun {
        return Err(Failure::input(format!(
            "--rerun-save/--rerun-connect/--rerun-spawn: this chutesim was built without \
                 the `rerun` feature; rebuild with the default features"
        )));
    }
    let (mut src, input_name) = source_of(config.as_deref(), from.as_deref())?;
    for s in &sets {
        src.set(s)?;
    }
    let p = config::build(&src)?;
    for w in crate::check::radial_ratio_warnings(&p)
        .into_iter()
        .chain(crate::check::descent_warning(&p))
    {
        eprintln!("warning: {w}");
    }
    #[cfg(feature = "rerun")]
    let viewer_opts = crate::viewer::ViewerOptions {
        save: rerun_save,
        force,
        connect: rerun_connect,
        spawn: rerun_spawn,
        scene_rate_hz: scene_rate,
        flush_timeout: rerun_flush_timeout,
        probe_timeout: std::time::Duration::from_millis(500),
        recording_name: config::stem(Path::new(&input_name)),
    };
    #[cfg(not(feature = "rerun"))]
    let _ = (rerun_save, rerun_connect, rerun_spawn, rerun_flush_timeout);
    #[cfg(feature = "rerun")]
    if wants_rerun {
        crate::viewer::RerunRecorder::check(&viewer_opts).map_err(Failure::of)?;
    }

    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        // SIGINT and SIGTERM end the run at the next step; the recording is finished.
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::Relaxed));
    }

    let (info, mut mcap) = open_recording(
        &src,
        &p,
        &input_name,
        tags,
        (!no_record).then_some(output),
        RecordOptions {
            compression,
            level: compression_level,
            scene_rate_hz: scene_rate,
            ..Default::default()
        },
        force,
    )?;
    #[cfg(not(feature = "rerun"))]
    let _ = &info;
    #[cfg(feature = "rerun")]
    let mut viewer = if wants_rerun {
        let warn: crate::viewer::Warn = Arc::new(|m: &str| eprintln!("warning: {m}"));
        Some(
            crate::viewer::RerunRecorder::create(&viewer_opts, &info, SceneSpec::new(&p), warn)
                .map_err(|e| Failure::new(Kind::Failed, e))?,
        )
    } else {
        None
    };
    let mut null = NullRecorder;
    let out = {
        let mut sinks: Vec<&mut dyn Recorder> = vec![];
        if let Some(m) = mcap.as_mut() {
            sinks.push(m);
        }
        #[cfg(feature = "rerun")]
        if let Some(v) = viewer.as_mut().filter(|v| v.is_active()) {
            sinks.push(v);
        }
        if sinks.is_empty() {
            sinks.push(&mut null);
        }
        let mut fan = Fanout { sinks };
        sim::run(&p, &mut fan, Some(&cancel))
    };
    for e in &out.summary.events {
        if e.severity() == crate::events::Severity::Warning {
            eprintln!("warning: {} at {:.6} s: {}", e.name(), e.t_s, e.detail);
        }
    }
    if json {
        crate::outln!(
            "{}",
            serde_json::to_string_pretty(&out.summary)
                .context("serialise summary")
                .map_err(fail(Kind::Failed))?
        );
    } else {
        crate::out!("{}", report::text(&out.summary, units.units));
    }
    if let Some(m) = &mcap {
        match m.stats() {
            Some(s) => eprintln!(
                "recorded {} ({} steps, {} messages, {} bytes)",
                s.path.display(),
                s.steps,
                s.messages,
                s.bytes
            ),
            None => eprintln!("recording {} is incomplete", m.path().display()),
        }
    }
    #[cfg(feature = "rerun")]
    for d in viewer.iter().flat_map(|v| v.delivered()) {
        use crate::viewer::Delivery;
        match d {
            Delivery::Saved { path, bytes } => {
                eprintln!("saved {} for Rerun ({bytes} bytes)", path.display())
            }
            Delivery::Streamed { url } => {
                eprintln!("streamed the run to the Rerun viewer at {url}")
            }
            // Already warned about when it was found.
            Delivery::Incomplete { .. } => {}
        }
    }
    if let Some(e) = out.error {
        return Err(Failure::new(Kind::Failed, e));
    }
    if out.summary.status == crate::summary::Status::Failed {
        // Everything recorded is kept; the run says why the deployment did not happen.
        eprintln!(
            "{}",
            out.summary.error.as_deref().unwrap_or("deployment failed")
        );
        return Ok(super::exit_code(Kind::Failed));
    }
    if out.summary.status == crate::summary::Status::Interrupted {
        eprintln!(
            "interrupted: the run stopped at t = {:.6} s",
            out.summary.end_t_s
        );
        return Ok(super::INTERRUPTED);
    }
    Ok(0)
}

/// `--tag KEY=VALUE` flags as metadata entries `tag.KEY`: a key of letters, digits, `_`
/// and `-`, each given once.
fn parse_tags(tags: &[String]) -> Result<std::collections::BTreeMap<String, String>, Failure> {
    let mut out = std::collections::BTreeMap::new();
    for t in tags {
        let Some((k, v)) = t.split_once('=') else {
            return Err(Failure::input(format!(
                "--tag {t}: expected KEY=VALUE (e.g. test_id=DT-17)"
            )));
        };
        let k = k.trim();
        if k.is_empty()
            || !k
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(Failure::input(format!(
                "--tag {t}: the key '{k}' must be letters, digits, '_' or '-'"
            )));
        }
        if out
            .insert(format!("tag.{k}"), v.trim().to_string())
            .is_some()
        {
            return Err(Failure::input(format!(
                "--tag {t}: the key '{k}' is given twice"
            )));
        }
    }
    Ok(out)
}

/// The run's metadata (its command line, input, overrides, start time and `tags`), and
/// its MCAP recorder unless `output` is None (`--no-record`): at the path given, or
/// `recordings/<input-stem>-<UTC time>.mcap`.
fn open_recording(
    src: &Source,
    p: &crate::params::Params,
    input_name: &str,
    tags: std::collections::BTreeMap<String, String>,
    output: Option<Option<PathBuf>>,
    opts: RecordOptions,
    force: bool,
) -> Result<(RunInfo, Option<McapRecorder>), Failure> {
    let now = std::time::SystemTime::now();
    let stamp = humantime::format_rfc3339_seconds(now).to_string();
    let info = RunInfo {
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
        input_file: input_name.to_string(),
        input_text: src.text.clone(),
        resolved_toml: src.resolved_toml(),
        overrides: src.overrides.clone(),
        params_json: serde_json::to_string_pretty(p).unwrap_or_default(),
        wall_start_utc: stamp.clone(),
        extra: tags,
        ..Default::default()
    };
    let mcap = match output {
        None => None,
        Some(output) => {
            let path = output.unwrap_or_else(|| {
                let compact: String = stamp.chars().filter(|c| *c != ':' && *c != '-').collect();
                PathBuf::from("recordings").join(format!(
                    "{}-{}.mcap",
                    config::stem(Path::new(input_name)),
                    compact
                ))
            });
            Some(
                McapRecorder::create(&path, force, opts, &info, SceneSpec::new(p))
                    .map_err(|e| Failure::new(Kind::Failed, e))?,
            )
        }
    };
    Ok((info, mcap))
}
