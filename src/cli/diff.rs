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
    /// A recording.
    a: PathBuf,
    /// Another recording, or a reference of one (.json, from --write-reference): then
    /// the summary, events and per-field statistics are compared.
    #[arg(required_unless_present = "write_reference")]
    b: Option<PathBuf>,
    /// Write A's reference (its summary, events, and per field the time-weighted mean,
    /// extremes and values at the events) to this .json instead of comparing.
    #[arg(long, value_name = "REF.json")]
    write_reference: Option<PathBuf>,
    /// Relative tolerance (default 1e-9 between recordings, 1e-3 against a reference:
    /// see `chutesim::archive::reference` for why).
    #[arg(long)]
    rtol: Option<f64>,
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
    use chutesim::archive::reference;
    let bad = |m: String| Failure {
        code: 2,
        err: anyhow!(m),
    };
    if !(a.rtol.unwrap_or(0.0) >= 0.0 && a.atol >= 0.0) {
        return Err(bad(
            "--rtol and --atol: expected non-negative numbers".into()
        ));
    }
    // A cut or damaged file is compared for what it holds, with the reason said.
    let read = |p: &PathBuf| {
        let r = Recording::read(p).map_err(|e| Failure {
            code: 2,
            err: anyhow!("{}: {e}", p.display()),
        })?;
        if !r.complete {
            eprintln!(
                "warning: {}: incomplete ({}); what could be read is compared",
                p.display(),
                r.problem.clone().unwrap_or_default()
            );
        }
        Ok::<_, Failure>(r)
    };
    let ra = read(&a.a)?;
    if let Some(out) = &a.write_reference {
        let r = reference::make(&ra);
        std::fs::write(
            out,
            serde_json::to_string_pretty(&r).unwrap_or_default() + "\n",
        )
        .map_err(|e| Failure {
            code: 1,
            err: anyhow!("{}: {e}", out.display()),
        })?;
        eprintln!(
            "{}: the reference of {} ({} fields, {} events)",
            out.display(),
            a.a.display(),
            r.fields.len(),
            r.events.len()
        );
        return Ok(0);
    }
    let b = a.b.clone().expect("required");
    if b.extension().is_some_and(|x| x == "json") {
        let text = std::fs::read_to_string(&b).map_err(|e| bad(format!("{}: {e}", b.display())))?;
        let kept: reference::Reference = serde_json::from_str(&text).map_err(|e| {
            bad(format!(
                "{}: not a reference of a run (made by --write-reference): {e}",
                b.display()
            ))
        })?;
        let rtol = a.rtol.unwrap_or(1e-3);
        let d = reference::compare(&reference::make(&ra), &kept, rtol);
        if d.is_empty() {
            chutesim::outln!("{} matches the reference {} within rtol {rtol} ({} fields, {} events, the summary)", a.a.display(), b.display(), kept.fields.len(), kept.events.len());
            return Ok(0);
        }
        chutesim::outln!(
            "{} differs from the reference {} beyond rtol {rtol} in {} place(s):",
            a.a.display(),
            b.display(),
            d.len()
        );
        for l in d.iter().take(100) {
            chutesim::outln!("  {l}");
        }
        return Ok(if a.fail_above { 5 } else { 0 });
    }
    let rb = read(&b)?;
    let rtol = a.rtol.unwrap_or(1e-9);
    let d = diff::diff(&ra, &rb, rtol, a.atol);
    if a.json {
        chutesim::outln!("{}", serde_json::to_string_pretty(&d).unwrap_or_default());
    } else {
        chutesim::out!(
            "{}",
            diff::text(&d, &a.a.display().to_string(), &b.display().to_string())
        );
    }
    Ok(if a.fail_above && d.exceeds() { 5 } else { 0 })
}
