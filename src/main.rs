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
    Simulate {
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
        /// Overwrite an existing recording.
        #[arg(long)]
        force: bool,
        /// Chunk compression of the recording.
        #[arg(long, value_enum, default_value = "zstd")]
        compression: CompressionArg,
        /// Rate of the recorded 3D view, per second of simulated time (0: none).
        #[arg(long, value_name = "HZ", default_value_t = 50.0)]
        scene_rate: f64,
    },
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
    /// Describe a recording: channels, counts, time span, events, peaks, metadata.
    Inspect {
        /// The recording.
        file: PathBuf,
    },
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
        Cmd::Simulate {
            config,
            from,
            sets,
            json,
            no_record,
            output,
            force,
            compression,
            scene_rate,
        } => simulate(
            config,
            from,
            sets,
            json,
            no_record,
            output,
            force,
            compression,
            scene_rate,
        ),
        Cmd::Check { input } => {
            let (_src, p) = config::load(&input.config, &input.sets)?;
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

#[allow(clippy::too_many_arguments)]
fn simulate(
    config: Option<PathBuf>,
    from: Option<PathBuf>,
    sets: Vec<String>,
    json: bool,
    no_record: bool,
    output: Option<PathBuf>,
    force: bool,
    compression: CompressionArg,
    scene_rate: f64,
) -> Result<u8, Failure> {
    if !(scene_rate >= 0.0 && scene_rate.is_finite()) {
        return Err(Failure {
            code: 2,
            err: anyhow::anyhow!(
                "--scene-rate: expected a rate of 0 or more per second, got {scene_rate}"
            ),
        });
    }
    let (mut src, input_name) = source_of(config.as_deref(), from.as_deref())?;
    for s in &sets {
        src.set(s)?;
    }
    let p = config::build(&src)?;

    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        // SIGINT and SIGTERM end the run at the next step; the recording is finished.
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::Relaxed));
    }

    let mut mcap = if no_record {
        None
    } else {
        let now = std::time::SystemTime::now();
        let stamp = humantime::format_rfc3339_seconds(now).to_string();
        let path = output.unwrap_or_else(|| {
            let compact: String = stamp.chars().filter(|c| *c != ':' && *c != '-').collect();
            PathBuf::from("recordings").join(format!(
                "{}-{}.mcap",
                config::stem(Path::new(&input_name)),
                compact
            ))
        });
        let info = RunInfo {
            command_line: std::env::args().collect::<Vec<_>>().join(" "),
            input_file: input_name.clone(),
            input_text: src.text.clone(),
            resolved_toml: src.resolved_toml(),
            overrides: src.overrides.clone(),
            params_json: serde_json::to_string_pretty(&p).unwrap_or_default(),
            wall_start_utc: stamp,
        };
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
    let mut null = NullRecorder;
    let out = {
        let rec: &mut dyn Recorder = match mcap.as_mut() {
            Some(m) => m,
            None => &mut null,
        };
        let mut fan = Fanout { sinks: vec![rec] };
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
