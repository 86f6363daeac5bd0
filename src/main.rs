//! `chutesim`: simulate, check, calibrate and inspect reefed ribbon parachute runs.
//!
//! Exit codes: 0 success; 1 a run that failed part-way (what it recorded is kept) or a
//! file that could not be written or read; 2 bad input (file, field or flag); 3 a
//! calibration anchor outside its tolerance; 130 interrupted (the recording is finished).

use anyhow::Context;
use chutesim::config::{self, ConfigError, Source};
use chutesim::record::{Fanout, NullRecorder, Recorder};
use chutesim::recording::{Compression, McapRecorder, RecordOptions, RunInfo};
use chutesim::scene::SceneSpec;
use chutesim::{calibrate, reading, report, sim};
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "chutesim",
    version,
    about = "Deployment and inflation of reefed ribbon parachutes (McVey & Wolf 1974)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Args, Clone)]
struct Input {
    /// Input file (TOML).
    config: PathBuf,
    /// Override an input value: PATH=VALUE, e.g. 'bag.response_time=0.011 s' (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    sets: Vec<String>,
}

#[derive(Clone, Copy, ValueEnum)]
enum CompressionArg {
    Zstd,
    Lz4,
    None,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a simulation from first motion of the bag to its end condition.
    Simulate(SimulateArgs),
    /// Validate an input file without running it.
    Check {
        #[command(flatten)]
        input: Input,
    },
    /// Run the calibration anchors of an input file and compare each with its target.
    Calibrate {
        #[command(flatten)]
        input: Input,
        /// Print the table as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Run a full-factorial sweep (--vary) or Monte Carlo cases, in parallel.
    Sweep(SweepArgs),
    /// Join shard outputs of a sweep into one table in case order.
    SweepMerge {
        /// Shard outputs (CSV).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        #[arg(short = 'o', long = "output", value_name = "FILE.csv")]
        output: PathBuf,
    },
    /// Describe a recording: channels, counts, time span, events, peaks, metadata.
    Inspect {
        /// The recording.
        file: PathBuf,
    },
}

/// Arguments of `simulate`.
#[derive(Args)]
struct SimulateArgs {
    /// Input file (TOML); or give --from.
    #[arg(required_unless_present = "from")]
    config: Option<PathBuf>,
    /// Re-run the run a recording carries (its resolved input).
    #[arg(long, value_name = "RUN.mcap", conflicts_with = "config")]
    from: Option<PathBuf>,
    /// Override an input value: PATH=VALUE, e.g. 'bag.response_time=0.011 s' (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    sets: Vec<String>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
    /// Do not write a recording.
    #[arg(long)]
    no_record: bool,
    /// Recording file (default recordings/<input-stem>-<UTC time>.mcap).
    #[arg(short = 'o', long = "output", value_name = "FILE.mcap")]
    output: Option<PathBuf>,
    /// Overwrite an existing recording (and .rrd).
    #[arg(long)]
    force: bool,
    /// Chunk compression of the recording.
    #[arg(long, value_enum, default_value = "zstd")]
    compression: CompressionArg,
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
        require_equals = true,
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

/// Arguments of `sweep`.
#[derive(Args)]
struct SweepArgs {
    #[command(flatten)]
    input: Input,
    /// A varied input: PATH=v1,v2,... or PATH=START..STOP:N, values with units (repeatable).
    #[arg(long = "vary", value_name = "PATH=VALUES")]
    vary: Vec<String>,
    /// N random cases from the [[sweep.random]] distributions of the input file.
    #[arg(long, value_name = "N", conflicts_with = "vary")]
    monte_carlo: Option<usize>,
    /// Seed of the Monte Carlo cases.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Result table, one row per case (.csv or .json).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    output: PathBuf,
    /// Keep each case's recording in this folder.
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// Plot a result column against the first varied input, one curve per value of the second (.svg or .png).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Result column to plot.
    #[arg(long, default_value = "snatch_accel_g")]
    plot_y: String,
    /// Run only slice I of N of the case list (job arrays): I/N, 1-based; or `auto`, the
    /// slice from the scheduler: a Slurm array task (SLURM_ARRAY_TASK_ID relative to
    /// SLURM_ARRAY_TASK_MIN, of SLURM_ARRAY_TASK_COUNT) or a Kubernetes Indexed Job
    /// (JOB_COMPLETION_INDEX, of --shard-count).
    #[arg(long, value_name = "I/N|auto")]
    shard: Option<String>,
    /// With --shard auto: the number of shards (a Kubernetes Indexed Job's completions;
    /// checked against SLURM_ARRAY_TASK_COUNT under Slurm).
    #[arg(long, value_name = "N", requires = "shard")]
    shard_count: Option<usize>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// An error with the exit code it calls for.
struct Failure {
    code: u8,
    err: anyhow::Error,
}

impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Self {
        Failure {
            code: 2,
            err: e.into(),
        }
    }
}

fn fail(code: u8) -> impl Fn(anyhow::Error) -> Failure {
    move |err| Failure { code, err }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(f) => {
            eprintln!("error: {:#}", f.err);
            ExitCode::from(f.code)
        }
    }
}

fn run(cli: Cli) -> Result<u8, Failure> {
    match cli.cmd {
        Cmd::Simulate(args) => simulate(args),
        Cmd::Check { input } => {
            let (src, p) = config::load(&input.config, &input.sets)?;
            // The anchors' overrides and the Monte Carlo distributions are part of the
            // input: check them too.
            calibrate::check_anchors(&src)?;
            chutesim::sweep::randoms(&src)?;
            for w in chutesim::check::warnings(&p) {
                eprintln!("warning: {w}");
            }
            println!("{}: ok ({})", input.config.display(), p.name);
            if let Some(f) = chutesim::check::full_open_shape(&p) {
                println!(
                    "steady full-open shape (descent, unstrained): D_p/D_0 = {:.3}, theta_c = {:.1} deg, theta_l = {:.1} deg, R_s/R_0 = {:.3}, L_u = {:.3} m",
                    f.dp_d0,
                    f.theta_c_rad.to_degrees(),
                    f.theta_l_rad.to_degrees(),
                    f.skirt_radius_m / p.nominal_radius_m(),
                    f.uninflated_length_m
                );
            }
            Ok(0)
        }
        Cmd::Calibrate { input, json } => {
            let (src, _p) = config::load(&input.config, &input.sets)?;
            let rows = calibrate::run(&src)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&rows)
                        .context("serialise")
                        .map_err(fail(1))?
                );
            } else {
                print!("{}", calibrate::table(&rows));
            }
            if rows.iter().all(|r| r.pass) {
                Ok(0)
            } else {
                Err(Failure {
                    code: 3,
                    err: anyhow::anyhow!(
                        "{} calibration anchor(s) outside tolerance",
                        rows.iter().filter(|r| !r.pass).count()
                    ),
                })
            }
        }
        Cmd::Sweep(args) => sweep(args),
        Cmd::SweepMerge { inputs, output } => {
            let notes = chutesim::sweep::merge(&inputs, &output).map_err(|e| Failure {
                code: 2,
                err: e.into(),
            })?;
            for n in notes {
                eprintln!("{n}");
            }
            Ok(0)
        }
        Cmd::Inspect { file } => {
            let text = reading::inspect(&file).map_err(|e| Failure {
                code: if matches!(e, reading::ReadError::NotMcap { .. }) {
                    2
                } else {
                    1
                },
                err: e.into(),
            })?;
            print!("{text}");
            Ok(0)
        }
    }
}

/// The source of a run: an input file, or the resolved input a recording carries.
fn source_of(config: Option<&Path>, from: Option<&Path>) -> Result<(Source, String), Failure> {
    if let Some(mcap) = from {
        let r = reading::Recording::read(mcap).map_err(|e| Failure {
            code: 2,
            err: e.into(),
        })?;
        let m = r
            .metadata(chutesim::recording::RUN_METADATA)
            .ok_or_else(|| Failure {
                code: 2,
                err: anyhow::anyhow!(
                    "{}: no chutesim run metadata in this recording",
                    mcap.display()
                ),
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

fn simulate(args: SimulateArgs) -> Result<u8, Failure> {
    let SimulateArgs {
        config,
        from,
        sets,
        json,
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
    let wants_rerun = rerun_save.is_some() || rerun_connect.is_some() || rerun_spawn;
    if !(scene_rate >= 0.0 && scene_rate.is_finite()) {
        return Err(Failure {
            code: 2,
            err: anyhow::anyhow!(
                "--scene-rate: expected a rate of 0 or more per second, got {scene_rate}"
            ),
        });
    }
    #[cfg(not(feature = "rerun"))]
    if wants_rerun {
        return Err(Failure {
            code: 2,
            err: anyhow::anyhow!(
                "--rerun-save/--rerun-connect/--rerun-spawn: this chutesim was built without \
                 the `rerun` feature; rebuild with the default features"
            ),
        });
    }
    let (mut src, input_name) = source_of(config.as_deref(), from.as_deref())?;
    for s in &sets {
        src.set(s)?;
    }
    let p = config::build(&src)?;
    #[cfg(feature = "rerun")]
    let viewer_opts = chutesim::viewer::ViewerOptions {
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
        chutesim::viewer::RerunRecorder::check(&viewer_opts).map_err(|e| Failure {
            code: if e.bad_input { 2 } else { 1 },
            err: e.into(),
        })?;
    }

    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        // SIGINT and SIGTERM end the run at the next step; the recording is finished.
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::Relaxed));
    }

    let now = std::time::SystemTime::now();
    let stamp = humantime::format_rfc3339_seconds(now).to_string();
    let info = RunInfo {
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
        input_file: input_name.clone(),
        input_text: src.text.clone(),
        resolved_toml: src.resolved_toml(),
        overrides: src.overrides.clone(),
        params_json: serde_json::to_string_pretty(&p).unwrap_or_default(),
        wall_start_utc: stamp.clone(),
    };
    let mut mcap = if no_record {
        None
    } else {
        let path = output.unwrap_or_else(|| {
            let compact: String = stamp.chars().filter(|c| *c != ':' && *c != '-').collect();
            PathBuf::from("recordings").join(format!(
                "{}-{}.mcap",
                config::stem(Path::new(&input_name)),
                compact
            ))
        });
        let opts = RecordOptions {
            compression: match compression {
                CompressionArg::Zstd => Compression::Zstd,
                CompressionArg::Lz4 => Compression::Lz4,
                CompressionArg::None => Compression::None,
            },
            scene_rate_hz: scene_rate,
            ..Default::default()
        };
        Some(
            McapRecorder::create(&path, force, opts, &info, SceneSpec::new(&p)).map_err(|e| {
                Failure {
                    code: 1,
                    err: e.into(),
                }
            })?,
        )
    };
    #[cfg(feature = "rerun")]
    let mut viewer = if wants_rerun {
        let warn: chutesim::viewer::Warn = Arc::new(|m: &str| eprintln!("warning: {m}"));
        Some(
            chutesim::viewer::RerunRecorder::create(&viewer_opts, &info, SceneSpec::new(&p), warn)
                .map_err(|e| Failure {
                    code: 1,
                    err: e.into(),
                })?,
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
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&out.summary)
                .context("serialise summary")
                .map_err(fail(1))?
        );
    } else {
        print!("{}", report::text(&out.summary));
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
        use chutesim::viewer::Delivery;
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
        return Err(Failure {
            code: 1,
            err: e.into(),
        });
    }
    if out.summary.status == "interrupted" {
        eprintln!(
            "interrupted: the run stopped at t = {:.6} s",
            out.summary.end_t_s
        );
        return Ok(130);
    }
    Ok(0)
}

fn sweep(args: SweepArgs) -> Result<u8, Failure> {
    let SweepArgs {
        input,
        vary,
        monte_carlo,
        seed,
        output,
        record,
        plot,
        plot_y,
        shard,
        shard_count,
        threads,
    } = args;
    use chutesim::sweep::{self as sw, Cases, Sink};
    let bad = |m: String| Failure {
        code: 2,
        err: anyhow::anyhow!(m),
    };
    let (src, p) = config::load(&input.config, &input.sets)?;
    let cases = match monte_carlo {
        Some(n) => {
            let r = sw::randoms(&src)?;
            if r.is_empty() {
                return Err(bad(format!(
                    "{}: --monte-carlo needs [[sweep.random]] entries in the input file",
                    input.config.display()
                )));
            }
            Cases::monte_carlo(n, seed, r)
        }
        None => {
            if vary.is_empty() {
                return Err(bad(
                    "give --vary PATH=VALUES (repeatable) or --monte-carlo N".into(),
                ));
            }
            let axes = vary
                .iter()
                .map(|v| sw::parse_axis(v))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| bad(e.0))?;
            // Each value must be accepted by the input on its own: a typo in a path is
            // refused before any case runs (a bad value for one case is that case's error).
            for a in &axes {
                let mut s = src.clone();
                s.set(&format!("{}={}", a.path, a.values[0]))?;
                if let Err(e) = config::build(&s) {
                    if e.path == a.path && e.message.starts_with("unknown field") {
                        return Err(e.into());
                    }
                }
            }
            Cases::factorial(axes)
        }
    };
    let range = match &shard {
        None => 0..cases.count,
        Some(spec) => {
            let (i, n) = sw::parse_shard(spec, shard_count, &|k| std::env::var(k).ok())
                .map_err(|e| bad(e.0))?;
            if spec == "auto" {
                eprintln!("shard {i} of {n} (from the scheduler's environment)");
            }
            cases.shard(i, n)
        }
    };
    if let Some(t) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .map_err(|e| bad(format!("--threads: {e}")))?;
    }
    if let Some(d) = &record {
        std::fs::create_dir_all(d).map_err(|e| Failure {
            code: 1,
            err: anyhow::anyhow!("{}: cannot create: {e}", d.display()),
        })?;
    }
    let stages = p.stages.len() + 1;
    let header = sw::header(&cases, stages);
    let y_col = header.iter().position(|h| *h == plot_y).ok_or_else(|| {
        bad(format!(
            "--plot-y {plot_y}: not a result column ({})",
            header.join(", ")
        ))
    })?;
    let id = sw::SweepId::new(&src, &cases);
    let mut sink = Sink::create(&output, &header, &id).map_err(|e| Failure {
        code: 2,
        err: e.into(),
    })?;
    let bar = indicatif::ProgressBar::new(range.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {per_sec}, eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut points: Vec<(f64, String, f64)> = vec![];
    let num = |s: &str| -> f64 {
        let end = s
            .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
            .unwrap_or(s.len());
        s[..end].parse().unwrap_or(f64::NAN)
    };
    let t0 = std::time::Instant::now();
    let (n, failed) = sw::run_cases(
        &src,
        &cases,
        range,
        stages,
        &mut sink,
        record.as_deref(),
        |r| {
            bar.inc(1);
            if plot.is_some() {
                let x = r.inputs.first().map_or(f64::NAN, |v| num(v));
                let series = r.inputs.get(1).cloned().unwrap_or_default();
                // The plotted column as written to the table.
                let y = sw::row_cells(r, stages)
                    .get(y_col)
                    .and_then(|c| c.parse::<f64>().ok());
                points.push((x, series, y.unwrap_or(f64::NAN)));
            }
        },
    )
    .map_err(|e| Failure {
        code: 1,
        err: e.into(),
    })?;
    bar.finish_and_clear();
    sink.finish().map_err(|e| Failure {
        code: 1,
        err: e.into(),
    })?;
    let dt = t0.elapsed().as_secs_f64();
    eprintln!(
        "{n} cases ({failed} not ok) in {dt:.2} s ({:.1} cases/s) -> {}",
        n as f64 / dt,
        output.display()
    );
    if let Some(pl) = plot {
        // The x axis in the unit its values are written in.
        let first = cases
            .case(0)
            .first()
            .map(|a| a.1.clone())
            .unwrap_or_default();
        let unit = first
            .trim_start_matches(|c: char| {
                c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')
            })
            .trim()
            .to_string();
        let xl = match cases.columns.first() {
            Some(c) if !unit.is_empty() => format!("{c} ({unit})"),
            Some(c) => c.clone(),
            None => String::new(),
        };
        let sl = cases.columns.get(1).cloned().unwrap_or_default();
        sw::plot(&points, &xl, &sl, &plot_y, &pl).map_err(|e| Failure {
            code: 1,
            err: e.into(),
        })?;
    }
    Ok(0)
}
