//! `replay`: check recordings against flight data.
//!
//! Exit codes: 0 success; 1 an output that could not be written; 2 bad input (file,
//! column, flag); 3 a `--fail-above` / `--fail-below` bound crossed; 141 standard
//! output closed by its reader.

use chutesim::compare::args::LogArgs;
use chutesim::compare::report;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "replay",
    version,
    about = "Compare chutesim recordings with flight accelerometer logs"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Align a recording with an accelerometer log and report error metrics.
    Compare {
        /// The recording (MCAP, from `chutesim simulate`).
        recording: PathBuf,
        /// The log (CSV with a header).
        log: PathBuf,
        /// Recorded signal TOPIC.FIELD (default: the forebody accelerometer, deceleration in g).
        #[arg(long)]
        signal: Option<String>,
        #[command(flatten)]
        how: LogArgs,
        /// Write every figure as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Plot both curves and the residual (.svg or .png).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Write the aligned series and residual as MCAP.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Exit 3 when METRIC exceeds VALUE (e.g. nrmse=0.2; repeatable).
        #[arg(long = "fail-above", value_name = "METRIC=VALUE")]
        fail_above: Vec<String>,
        /// Exit 3 when METRIC falls below VALUE (e.g. iso18571.R=0.8; repeatable).
        #[arg(long = "fail-below", value_name = "METRIC=VALUE")]
        fail_below: Vec<String>,
    },
}

fn bad(m: impl std::fmt::Display) -> (u8, String) {
    (2, m.to_string())
}

fn parse_bound(s: &str, flag: &str) -> Result<(String, f64), (u8, String)> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| bad(format!("{flag} {s}: expected METRIC=VALUE")))?;
    let v: f64 = v
        .trim()
        .parse()
        .map_err(|_| bad(format!("{flag} {s}: '{v}' is not a number")))?;
    Ok((k.trim().to_string(), v))
}

fn run(cli: Cli) -> Result<u8, (u8, String)> {
    let Cmd::Compare {
        recording,
        log,
        signal,
        how,
        json,
        plot,
        out,
        fail_above,
        fail_below,
    } = cli.cmd;
    let above: Vec<_> = fail_above
        .iter()
        .map(|s| parse_bound(s, "--fail-above"))
        .collect::<Result<_, _>>()?;
    let below: Vec<_> = fail_below
        .iter()
        .map(|s| parse_bound(s, "--fail-below"))
        .collect::<Result<_, _>>()?;
    let opts = how.options(recording, log, signal).map_err(bad)?;
    let r = report::compare(&opts).map_err(bad)?;
    for (k, _) in above.iter().chain(&below) {
        if report::metric(&r, k).is_none() {
            return Err(bad(format!(
                "unknown metric '{k}' (e.g. rmse, mae, nrmse, max_abs_error, correlation, sprague_geers.C, russell.RC, iso18571.R)"
            )));
        }
    }
    chutesim::out!("{}", report::text(&r));
    if let Some(p) = &r.recording_problem {
        eprintln!("warning: {p}; what it holds was compared");
    }
    if let Some(a) = &r.alignment.advice {
        eprintln!("warning: {a}");
    }
    if let Some(p) = json {
        let text = serde_json::to_string_pretty(&r).map_err(|e| (1, e.to_string()))?;
        std::fs::write(&p, text).map_err(|e| (1, format!("--json {}: {e}", p.display())))?;
    }
    if let Some(p) = plot {
        report::plot(&r, &p).map_err(|e| {
            (
                if e.message.contains("expected a .svg") {
                    2
                } else {
                    1
                },
                e.to_string(),
            )
        })?;
    }
    if let Some(p) = out {
        report::write_mcap(&r, &p).map_err(|e| (1, e.to_string()))?;
    }
    let mut crossed = vec![];
    for (k, v) in &above {
        let m = report::metric(&r, k).unwrap_or(f64::NAN);
        if m.is_nan() || m > *v {
            crossed.push(format!("{k} = {m:.6} is above {v}"));
        }
    }
    for (k, v) in &below {
        let m = report::metric(&r, k).unwrap_or(f64::NAN);
        if m.is_nan() || m < *v {
            crossed.push(format!("{k} = {m:.6} is below {v}"));
        }
    }
    if !crossed.is_empty() {
        for c in &crossed {
            eprintln!("fail: {c}");
        }
        return Ok(3);
    }
    Ok(0)
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(c) => ExitCode::from(chutesim::out::status(c)),
        Err((code, m)) => {
            eprintln!("error: {m}");
            ExitCode::from(code)
        }
    }
}
