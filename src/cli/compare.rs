//! `replay compare` (also `chutesim compare`): a recording against a flight log.

use super::Failure;
use crate::compare::args::LogArgs;
use crate::compare::report;
use crate::error::Kind;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct CompareArgs {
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
}

/// `METRIC=VALUE` of the flag `flag`.
fn parse_bound(s: &str, flag: &str) -> Result<(String, f64), Failure> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| Failure::input(format!("{flag} {s}: expected METRIC=VALUE")))?;
    let v: f64 = v
        .trim()
        .parse()
        .map_err(|_| Failure::input(format!("{flag} {s}: '{v}' is not a number")))?;
    Ok((k.trim().to_string(), v))
}

pub fn compare(args: CompareArgs) -> Result<u8, Failure> {
    let CompareArgs {
        recording,
        log,
        signal,
        how,
        json,
        plot,
        out,
        fail_above,
        fail_below,
    } = args;
    let above: Vec<_> = fail_above
        .iter()
        .map(|s| parse_bound(s, "--fail-above"))
        .collect::<Result<_, _>>()?;
    let below: Vec<_> = fail_below
        .iter()
        .map(|s| parse_bound(s, "--fail-below"))
        .collect::<Result<_, _>>()?;
    let opts = how
        .options(recording, log, signal)
        .map_err(Failure::input)?;
    let r = report::compare(&opts).map_err(Failure::of)?;
    for (k, _) in above.iter().chain(&below) {
        if report::metric(&r, k).is_none() {
            return Err(Failure::input(format!(
                "unknown metric '{k}' (e.g. rmse, mae, nrmse, max_abs_error, correlation, sprague_geers.C, russell.RC, iso18571.R)"
            )));
        }
    }
    crate::out!("{}", report::text(&r));
    if let Some(p) = &r.recording_problem {
        eprintln!("warning: {p}; what it holds was compared");
    }
    if let Some(a) = &r.alignment.advice {
        eprintln!("warning: {a}");
    }
    if let Some(p) = json {
        let text = serde_json::to_string_pretty(&r)
            .map_err(|e| Failure::new(Kind::Failed, anyhow::anyhow!("--json: {e}")))?;
        std::fs::write(&p, text).map_err(|e| {
            Failure::new(Kind::Failed, anyhow::anyhow!("--json {}: {e}", p.display()))
        })?;
    }
    if let Some(p) = plot {
        report::plot(&r, &p).map_err(Failure::of)?;
    }
    if let Some(p) = out {
        report::write_mcap(&r, &p).map_err(Failure::of)?;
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
    if crossed.is_empty() {
        return Ok(0);
    }
    for c in &crossed {
        eprintln!("fail: {c}");
    }
    Ok(super::exit_code(Kind::Check))
}
