//! The command line of both binaries: the commands, their shared argument groups, the one
//! failure type and the one table from a failure's kind to an exit code. `chutesim` and
//! `replay` are each a line that calls `chutesim_main` or `replay_main`.
//!
//! Exit codes: the same in both binaries, one table (`EXIT_TABLE`; `exit_code` maps a
//! failure's kind into it; `--help` ends with it and the README shows it, both checked
//! against it by the tests below).

pub mod calibrate;
pub mod campaign;
pub mod check;
pub mod compare;
pub mod diff;
pub mod fit;
pub mod inspect;
pub mod merge;
pub mod runs;
pub mod sensitivity;
pub mod simulate;
pub mod sweep;
#[cfg(feature = "rerun")]
pub mod view;

use crate::config::ConfigError;
use crate::error::{HasKind, Kind};
use crate::recording::Compression;
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// The exit code of a failure of kind `k`: the one table (module docs, README).
pub fn exit_code(k: Kind) -> u8 {
    match k {
        Kind::Failed => 1,
        Kind::Input => 2,
        Kind::Check => 3,
        Kind::NotConverged => 4,
    }
}

/// The one table of exit codes: each code and what it means.
pub const EXIT_TABLE: [(u8, &str); 7] = [
    (0, "success"),
    (1, "a run that failed part-way (its record kept) or a file that could not be read or written"),
    (2, "bad input (named)"),
    (3, "a check asked for did not pass (calibration anchor, --fail-above/--fail-below bound, diff --fail-on-difference)"),
    (4, "a fit that did not converge or does not explain the log"),
    (130, "interrupted"),
    (141, "standard output closed by its reader"),
];

/// The table, as `--help` ends with it (a literal: clap's attribute takes a constant;
/// a test checks it is `EXIT_TABLE` word for word).
const EXIT_CODES: &str = "Exit codes: 0 success; 1 a run that failed part-way (its record kept) or a file that could not be read or written; 2 bad input (named); 3 a check asked for did not pass (calibration anchor, --fail-above/--fail-below bound, diff --fail-on-difference); 4 a fit that did not converge or does not explain the log; 130 interrupted; 141 standard output closed by its reader";

/// The exit code of a run ended by SIGINT or SIGTERM (its recording finished): the
/// shell's 128 + SIGINT. (141, standard output closed by its reader, is `out::status`'s.)
pub const INTERRUPTED: u8 = 130;

/// How a command ended badly: the kind (its exit code) and the error, with its sources.
pub struct Failure {
    pub kind: Kind,
    pub err: anyhow::Error,
}

impl Failure {
    pub fn new(kind: Kind, err: impl Into<anyhow::Error>) -> Failure {
        Failure {
            kind,
            err: err.into(),
        }
    }

    /// Bad input, in words.
    pub fn input(m: impl std::fmt::Display) -> Failure {
        Failure::new(Kind::Input, anyhow::anyhow!("{m}"))
    }

    /// A run, read or write that failed, in words.
    pub fn failed(m: impl std::fmt::Display) -> Failure {
        Failure::new(Kind::Failed, anyhow::anyhow!("{m}"))
    }

    /// A library error, of the kind it says it is.
    pub fn of<E: HasKind + std::error::Error + Send + Sync + 'static>(e: E) -> Failure {
        Failure::new(e.kind(), e)
    }
}

impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Self {
        Failure::of(e)
    }
}

/// A function making a failure of kind `kind` (for `map_err`).
pub fn fail(kind: Kind) -> impl Fn(anyhow::Error) -> Failure {
    move |err| Failure { kind, err }
}

/// Overrides of input values (every command that reads an input file).
#[derive(Args, Clone, Default)]
pub struct Sets {
    /// Override an input value: PATH=VALUE, e.g. 'bag.response_time=0.011 s' (repeatable;
    /// for `fit`, a --set after a --case is that case's alone).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
}

/// An input file and its overrides (`check`, `calibrate`, `sweep`).
#[derive(Args, Clone)]
pub struct Input {
    /// Input file (TOML).
    pub config: PathBuf,
    #[command(flatten)]
    pub set: Sets,
}

/// The units figures are shown in (text tables, CSV columns, plots).
#[derive(Args, Clone, Copy, Default)]
pub struct Units {
    /// Units of the figures shown: si (N, Pa, m, m/s, m^2, kg) or us (lbf, psf, ft,
    /// ft/s, ft^2, lb, slug/ft^3); times in s, decelerations in g and ratios bare in
    /// both. Text tables are rounded to 4 significant digits; CSV and JSON keep full
    /// precision (the unit in each column's name).
    #[arg(long = "units", value_enum, default_value_t = crate::units::System::Si)]
    pub units: crate::units::System,
}

/// How a recording's chunks are compressed (`simulate`, `sweep --record`).
#[derive(Args, Clone, Copy)]
pub struct CompressionArgs {
    /// Chunk compression of the recording [default: zstd].
    #[arg(long, value_enum)]
    compression: Option<Compression>,
    /// Compression level: zstd -100 to 22 (negative: zstd's fast levels; default -20),
    /// lz4 0 to 12 (3 and up: high compression; default 0). Higher is smaller and slower.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    compression_level: Option<i32>,
}

impl CompressionArgs {
    /// The compressor and its level, the level checked against the compressor.
    pub fn choice(self) -> Result<(Compression, Option<i32>), Failure> {
        let compression = self.compression.unwrap_or(Compression::Zstd);
        if let Some(level) = self.compression_level {
            compression
                .check_level(level)
                .map_err(|e| Failure::input(format!("--compression-level: {e}")))?;
        }
        Ok((compression, self.compression_level))
    }

    /// Whether either flag was given.
    pub fn given(self) -> bool {
        self.compression.is_some() || self.compression_level.is_some()
    }
}

/// Parallel work: the worker threads and the slice of the cases (`sweep`, `campaign`).
#[derive(Args, Clone)]
pub struct Parallel {
    /// Run only slice I of N of the cases (job arrays): I/N, 1-based; or `auto`, the
    /// slice from the scheduler: a Slurm array task (SLURM_ARRAY_TASK_ID relative to
    /// SLURM_ARRAY_TASK_MIN, of SLURM_ARRAY_TASK_COUNT) or a Kubernetes Indexed Job
    /// (JOB_COMPLETION_INDEX, of --shard-count).
    #[arg(long, value_name = "I/N|auto")]
    pub shard: Option<String>,
    /// With --shard auto: the number of shards (a Kubernetes Indexed Job's completions;
    /// checked against SLURM_ARRAY_TASK_COUNT under Slurm).
    #[arg(long, value_name = "N", requires = "shard")]
    pub shard_count: Option<usize>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

impl Parallel {
    /// Sets the worker threads, if given.
    pub fn start_threads(&self) -> Result<(), Failure> {
        if let Some(t) = self.threads {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build_global()
                .map_err(|e| Failure::input(format!("--threads: {e}")))?;
        }
        Ok(())
    }

    /// The shard (I, N), 1-based, if one was asked for; `auto` says where it came from.
    pub fn shard(&self) -> Result<Option<(usize, usize)>, Failure> {
        let Some(spec) = &self.shard else {
            return Ok(None);
        };
        let s = crate::sweep::parse_shard(spec, self.shard_count, &|k| std::env::var(k).ok())
            .map_err(Failure::of)?;
        if spec == "auto" {
            eprintln!(
                "shard {} of {} (from the scheduler's environment)",
                s.0, s.1
            );
        }
        Ok(Some(s))
    }
}

#[derive(Parser)]
#[command(
    name = "chutesim",
    version,
    about = "Deployment and inflation of reefed ribbon parachutes (McVey & Wolf 1974)",
    after_help = EXIT_CODES
)]
struct Chutesim {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a simulation from first motion of the bag to its end condition.
    Simulate(simulate::SimulateArgs),
    /// Validate an input file without running it.
    Check(check::CheckArgs),
    /// Run the calibration anchors of an input file and compare each with its target.
    Calibrate(calibrate::CalibrateArgs),
    /// Find the input values that best explain a flight log (or several).
    Fit(fit::FitArgs),
    /// Run a full-factorial sweep (--vary) or Monte Carlo cases, in parallel.
    Sweep(sweep::SweepArgs),
    /// Reduce a test campaign to dispersions and design loads: fit every test, fit the
    /// parameters' dispersions, fly them in a Monte Carlo, give the loads at a stated
    /// confidence.
    Campaign(campaign::CampaignArgs),
    /// Which dispersed inputs drive the loads: Sobol' indices, Morris screening or
    /// Shapley effects (correlated inputs) of the run table's figures.
    Sensitivity(sensitivity::SensitivityArgs),
    /// List the recorded runs under folders (default recordings/), filter (--where) and
    /// sort them.
    Runs(runs::RunsArgs),
    /// How two recorded runs differ: inputs, program, summaries, traces.
    Diff(diff::DiffArgs),
    /// Align a recording with an accelerometer log and report error metrics (the same as
    /// `replay compare`).
    Compare(compare::CompareArgs),
    /// Join shard outputs of a sweep into one table in case order.
    SweepMerge(merge::MergeArgs),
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
    Inspect(inspect::InspectArgs),
}

/// The exit status of a command's result; a failure is printed with its sources.
fn finish(r: Result<u8, Failure>) -> ExitCode {
    match r {
        Ok(code) => ExitCode::from(crate::out::status(code)),
        Err(f) => {
            eprintln!("error: {:#}", f.err);
            ExitCode::from(exit_code(f.kind))
        }
    }
}

/// `chutesim`.
pub fn chutesim_main() -> ExitCode {
    // The matches are kept: `fit` reads the order of its --set and --case flags.
    let matches = Chutesim::command().get_matches();
    let cli = match Chutesim::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    finish(match cli.cmd {
        Cmd::Fit(args) => fit::fit(
            args,
            matches.subcommand_matches("fit").expect("the fit subcommand"),
        ),
        Cmd::Simulate(args) => simulate::simulate(args),
        Cmd::Check(args) => check::check(args),
        Cmd::Calibrate(args) => calibrate::calibrate(args),
        Cmd::Sweep(args) => sweep::sweep(args),
        Cmd::Campaign(args) => campaign::campaign(args),
        Cmd::Sensitivity(args) => sensitivity::sensitivity(args),
        Cmd::Runs(args) => runs::runs(args),
        Cmd::Diff(args) => diff::diff(args),
        Cmd::Compare(args) => compare::compare(args),
        Cmd::SweepMerge(args) => merge::merge(args),
        #[cfg(feature = "rerun")]
        Cmd::View(args) => view::view(args),
        #[cfg(not(feature = "rerun"))]
        Cmd::View { .. } => Err(Failure::input(
            "view: this chutesim was built without the `rerun` feature; rebuild with the default features",
        )),
        Cmd::Inspect(args) => inspect::inspect(args),
    })
}

#[derive(Parser)]
#[command(
    name = "replay",
    version,
    about = "Compare chutesim recordings with flight accelerometer logs",
    after_help = EXIT_CODES
)]
struct Replay {
    #[command(subcommand)]
    cmd: ReplayCmd,
}

#[derive(Subcommand)]
enum ReplayCmd {
    /// Align a recording with an accelerometer log and report error metrics.
    Compare(compare::CompareArgs),
}

/// `replay`.
pub fn replay_main() -> ExitCode {
    let ReplayCmd::Compare(args) = Replay::parse().cmd;
    finish(compare::compare(args))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table in `--help` says what `exit_code` does.
    #[test]
    fn the_help_table_and_exit_code_agree() {
        for (k, code) in [
            (Kind::Failed, 1),
            (Kind::Input, 2),
            (Kind::Check, 3),
            (Kind::NotConverged, 4),
        ] {
            assert_eq!(exit_code(k), code);
            assert!(EXIT_CODES.contains(&format!("; {code} ")), "{code}");
        }
        assert!(EXIT_CODES.contains(&format!("; {INTERRUPTED} interrupted")));
        // The help's text is the table, word for word.
        let table: Vec<String> = EXIT_TABLE.iter().map(|(c, m)| format!("{c} {m}")).collect();
        assert_eq!(EXIT_CODES, format!("Exit codes: {}", table.join("; ")));
        // The README's table has a row for each code and no other, each of the table's
        // meaning (its first words, before any parenthesis).
        let readme = include_str!("../../README.md");
        let at = readme.find("### Exit codes").expect("the README's table");
        let rows: Vec<&str> = readme[at..]
            .lines()
            .skip_while(|l| !l.starts_with("| 0 |"))
            .take_while(|l| l.starts_with('|'))
            .collect();
        assert_eq!(rows.len(), EXIT_TABLE.len(), "{rows:?}");
        for ((code, meaning), row) in EXIT_TABLE.iter().zip(&rows) {
            assert!(row.starts_with(&format!("| {code} |")), "{row}");
            let head = meaning.split(" (").next().unwrap();
            let words: Vec<&str> = head.split_whitespace().take(4).collect();
            assert!(
                row.contains(&words.join(" ")),
                "README row {row} against '{meaning}'"
            );
        }
        Chutesim::command().debug_assert();
        Replay::command().debug_assert();
    }
}
