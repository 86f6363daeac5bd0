//! `chutesim diff A.mcap B.mcap`: how two recorded runs differ (see
//! `chutesim::archive::diff`).

use crate::Failure;
use anyhow::anyhow;
use chutesim::archive::diff;
use chutesim::reading::Recording;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct DiffArgs {
    a: PathBuf,
    b: PathBuf,
    /// Relative tolerance of the traces and summary values.
    #[arg(long, default_value_t = 1e-9)]
    rtol: f64,
    /// Absolute tolerance of the traces (in each field's unit).
    #[arg(long, default_value_t = 1e-12)]
    atol: f64,
    /// Exit 5 when a trace or summary value differs beyond the tolerances (for CI).
    #[arg(long)]
    fail_above: bool,
    /// Print the comparison as JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn diff(a: DiffArgs) -> Result<u8, Failure> {
    if !(a.rtol >= 0.0 && a.atol >= 0.0) {
        return Err(Failure { code: 2, err: anyhow!("--rtol and --atol: expected non-negative numbers") });
    }
    let read = |p: &PathBuf| {
        Recording::read(p).map_err(|e| Failure { code: 2, err: anyhow!("{}: {e}", p.display()) })
    };
    let (ra, rb) = (read(&a.a)?, read(&a.b)?);
    for (r, p) in [(&ra, &a.a), (&rb, &a.b)] {
        if !r.complete {
            eprintln!("warning: {}: incomplete ({}); what could be read is compared", p.display(), r.problem.clone().unwrap_or_default());
        }
    }
    let d = diff::diff(&ra, &rb, a.rtol, a.atol);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&d).unwrap_or_default());
    } else {
        print!("{}", diff::text(&d, &a.a.display().to_string(), &a.b.display().to_string()));
    }
    Ok(if a.fail_above && d.exceeds() { 5 } else { 0 })
}
