//! `chutesim`: simulate, check and calibrate reefed ribbon parachute deployments.
//!
//! Exit codes: 0 success; 1 a run that failed part-way (what it recorded is kept);
//! 2 bad input (file, field or flag); 3 a calibration anchor outside its tolerance.

use anyhow::Context;
use chutesim::config::{self, ConfigError};
use chutesim::record::NullRecorder;
use chutesim::{calibrate, report, sim};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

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

#[derive(Subcommand)]
enum Cmd {
    /// Run a simulation from first motion of the bag to its end condition.
    Simulate {
        #[command(flatten)]
        input: Input,
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
        /// Do not write a recording.
        #[arg(long)]
        no_record: bool,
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.err);
            ExitCode::from(f.code)
        }
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.cmd {
        Cmd::Simulate {
            input,
            json,
            no_record,
        } => {
            let (_src, p) = config::load(&input.config, &input.sets)?;
            let _ = no_record;
            let mut rec = NullRecorder;
            let out = sim::run(&p, &mut rec, None);
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&out.summary)
                        .context("serialise summary")
                        .map_err(fail1)?
                );
            } else {
                print!("{}", report::text(&out.summary));
            }
            match out.error {
                None => Ok(()),
                Some(e) => Err(Failure {
                    code: 1,
                    err: e.into(),
                }),
            }
        }
        Cmd::Check { input } => {
            let (_src, p) = config::load(&input.config, &input.sets)?;
            for w in chutesim::check::warnings(&p) {
                eprintln!("warning: {w}");
            }
            println!("{}: ok ({})", input.config.display(), p.name);
            if let Some(f) = chutesim::check::full_open_shape(&p) {
                println!(
                    "full-open equilibrium (unstrained): D_p/D_0 = {:.3}, theta_c = {:.1} deg, theta_l = {:.1} deg, R_s/R_0 = {:.3}, L_u = {:.3} m",
                    f.dp_d0,
                    f.theta_c_rad.to_degrees(),
                    f.theta_l_rad.to_degrees(),
                    f.skirt_radius_m / p.nominal_radius_m(),
                    f.uninflated_length_m
                );
            }
            Ok(())
        }
        Cmd::Calibrate { input, json } => {
            let (src, _p) = config::load(&input.config, &input.sets)?;
            let rows = calibrate::run(&src)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&rows)
                        .context("serialise")
                        .map_err(fail1)?
                );
            } else {
                print!("{}", calibrate::table(&rows));
            }
            if rows.iter().all(|r| r.pass) {
                Ok(())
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
    }
}

fn fail1(e: anyhow::Error) -> Failure {
    Failure { code: 1, err: e }
}
