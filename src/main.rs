//! `chutesim`: simulate, check, calibrate and inspect reefed ribbon parachute runs.
//!
//! Exit codes: 0 success; 1 a run that failed part-way (what it recorded is kept) or a
//! file that could not be written or read; 2 bad input (file, field or flag); 3 a
//! calibration anchor outside its tolerance; 4 a fit that did not converge (its best
//! point is still reported and written); 5 `diff --fail-above` with a difference beyond
//! the tolerances; 130 interrupted (the recording is finished); 141 standard output
//! closed by its reader (the command finished its work, `out`).

#[path = "cli/campaign.rs"]
mod campaign;
#[path = "cli/diff.rs"]
mod diff;
#[path = "cli/fit.rs"]
mod fit;
#[path = "cli/runs.rs"]
mod runs;
#[path = "cli/simulate.rs"]
mod simulate;
#[path = "cli/sweep.rs"]
mod sweep;
#[cfg(feature = "rerun")]
#[path = "cli/view.rs"]
mod view;

use anyhow::Context;
use chutesim::config::{self, ConfigError};
use chutesim::recording::Compression;
use chutesim::{calibrate, reading};
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand, ValueEnum};
use simulate::{simulate, SimulateArgs};
use std::path::PathBuf;
use std::process::ExitCode;
use sweep::{sweep, SweepArgs};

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
pub(crate) struct Input {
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

/// How a recording's chunks are compressed (`simulate`, `sweep --record`).
#[derive(Args, Clone, Copy)]
pub(crate) struct CompressionArgs {
    /// Chunk compression of the recording [default: zstd].
    #[arg(long, value_enum)]
    compression: Option<CompressionArg>,
    /// Compression level: zstd -100 to 22 (negative: zstd's fast levels; default -20),
    /// lz4 0 to 12 (3 and up: high compression; default 0). Higher is smaller and slower.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    compression_level: Option<i32>,
}

impl CompressionArgs {
    /// The compressor and its level, the level checked against the compressor (exit 2).
    pub(crate) fn choice(self) -> Result<(Compression, Option<i32>), Failure> {
        let compression = match self.compression {
            None | Some(CompressionArg::Zstd) => Compression::Zstd,
            Some(CompressionArg::Lz4) => Compression::Lz4,
            Some(CompressionArg::None) => Compression::None,
        };
        if let Some(level) = self.compression_level {
            compression.check_level(level).map_err(|e| Failure {
                code: 2,
                err: anyhow::anyhow!("--compression-level: {e}"),
            })?;
        }
        Ok((compression, self.compression_level))
    }

    /// Whether either flag was given.
    pub(crate) fn given(self) -> bool {
        self.compression.is_some() || self.compression_level.is_some()
    }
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
    /// Find the input values that best explain a flight log (or several).
    Fit(fit::FitArgs),
    /// Run a full-factorial sweep (--vary) or Monte Carlo cases, in parallel.
    Sweep(SweepArgs),
    /// Reduce a test campaign to dispersions and design loads: fit every test, fit the
    /// parameters' dispersions, fly them in a Monte Carlo, give the loads at a stated
    /// confidence.
    Campaign(campaign::CampaignArgs),
    /// List the recorded runs under folders (default recordings/), filter (--where) and
    /// sort them.
    Runs(runs::RunsArgs),
    /// How two recorded runs differ: inputs, program, summaries, traces.
    Diff(diff::DiffArgs),
    /// Join shard outputs of a sweep into one table in case order.
    SweepMerge {
        /// Shard outputs (CSV).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        #[arg(short = 'o', long = "output", value_name = "FILE.csv")]
        output: PathBuf,
    },
    /// Open a recording in the Rerun viewer from what it holds (or --save an .rrd).
    #[cfg(feature = "rerun")]
    View(view::ViewArgs),
    /// Open a recording in the Rerun viewer (this build has no `rerun` feature).
    #[cfg(not(feature = "rerun"))]
    View {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// Describe a recording: channels, counts, time span, events, peaks, metadata.
    Inspect {
        /// The recording.
        file: PathBuf,
    },
}

/// An error with the exit code it calls for.
pub(crate) struct Failure {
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

pub(crate) fn fail(code: u8) -> impl Fn(anyhow::Error) -> Failure {
    move |err| Failure { code, err }
}

fn main() -> ExitCode {
    // The matches are kept: `fit` reads the order of its --set and --case flags.
    let matches = Cli::command().get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    match run(cli, &matches) {
        Ok(code) => ExitCode::from(chutesim::out::status(code)),
        Err(f) => {
            eprintln!("error: {:#}", f.err);
            ExitCode::from(f.code)
        }
    }
}

fn run(cli: Cli, matches: &clap::ArgMatches) -> Result<u8, Failure> {
    match cli.cmd {
        Cmd::Fit(args) => fit::fit(
            args,
            matches.subcommand_matches("fit").expect("the fit subcommand"),
        ),
        Cmd::Simulate(args) => simulate(args),
        Cmd::Check { input } => {
            let (src, p) = config::load(&input.config, &input.sets)?;
            // The anchors' overrides and the Monte Carlo distributions are part of the
            // input: check them too.
            calibrate::check_anchors(&src)?;
            chutesim::sweep::draws(&src)?;
            for w in chutesim::check::warnings(&p) {
                eprintln!("warning: {w}");
            }
            chutesim::outln!("{}: ok ({})", input.config.display(), p.name);
            // The sizes as the model uses them (derived or relative ones resolved).
            chutesim::outln!(
                "canopy: D_0 = {:.4} m, gore length {:.4} m, vent radius {:.4} m, lines {:.4} m; initial radii R_s0 = {:.4} m, R_c0 = {:.4} m; skirt floor {:.4} m, crown limit {:.4} m",
                p.nominal_diameter_m,
                p.gore_length_m,
                p.vent_radius_m,
                p.line_length_m,
                p.initial_skirt_radius_m,
                p.initial_canopy_radius_m,
                p.min_skirt_radius_m,
                p.min_uninflated_length_m
            );
            chutesim::outln!("deployment: {}", p.deployment_description());
            if let Some(f) = chutesim::check::full_open_shape(&p) {
                chutesim::outln!(
                    "steady full-open shape (descent, unstrained): D_p/D_0 = {:.3}, theta_c = {:.1} deg, theta_l = {:.1} deg, R_s/R_0 = {:.3}, L_u = {:.3} m",
                    f.dp_d0,
                    f.theta_c_rad.to_degrees(),
                    f.theta_l_rad.to_degrees(),
                    f.skirt_radius_m / p.nominal_radius_m(),
                    f.uninflated_length_m
                );
            }
            if let Some(a) = chutesim::check::steady_drag_area_m2(&p) {
                chutesim::outln!(
                    "steady full-open drag area: {a:.4} m^2 (C_D {:.3} on the projected area; what canopy.drag_area sizes the canopy to)",
                    p.cd_line.at(p.porosity)
                );
            }
            Ok(0)
        }
        Cmd::Calibrate { input, json } => {
            let (src, _p) = config::load(&input.config, &input.sets)?;
            let rows = calibrate::run(&src)?;
            if json {
                chutesim::outln!(
                    "{}",
                    serde_json::to_string_pretty(&rows)
                        .context("serialise")
                        .map_err(fail(1))?
                );
            } else {
                chutesim::out!("{}", calibrate::table(&rows));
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
        Cmd::Campaign(args) => campaign::campaign(args),
        Cmd::Runs(args) => runs::runs(args),
        Cmd::Diff(args) => diff::diff(args),
        #[cfg(feature = "rerun")]
        Cmd::View(args) => view::view(args),
        #[cfg(not(feature = "rerun"))]
        Cmd::View { .. } => Err(Failure {
            code: 2,
            err: anyhow::anyhow!(
                "view: this chutesim was built without the `rerun` feature; rebuild with the default features"
            ),
        }),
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
            chutesim::out!("{text}");
            Ok(0)
        }
    }
}
