//! Calibration anchors: reported facts an input file should reproduce, kept in the input
//! file itself (`[[calibration.anchor]]`), each re-run by `chutesim calibrate FILE`.
//!
//! An anchor applies overrides to the file, runs it, reads one quantity of the summary
//! (a dotted path into the JSON summary, e.g. `snatch.deceleration_g`), optionally divides it
//! by the same quantity of a second run (`relative_to`), and compares the result with
//! `target` +- `tolerance` (relative) or with a `range = [lo, hi]`.

use crate::config::{self, ConfigError, Source};
use crate::record::NullRecorder;
use crate::sim;
use serde::Serialize;
use std::fmt::Write;

/// One anchor's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct AnchorResult {
    pub name: String,
    pub source: String,
    pub quantity: String,
    pub lo: f64,
    pub hi: f64,
    pub model: f64,
    pub pass: bool,
}

fn anchor_err(src: &Source, i: usize, msg: impl Into<String>) -> ConfigError {
    src.error(&format!("calibration.anchor[{i}]"), msg)
}

fn quantity_of(
    src: &Source,
    sets: &[String],
    quantity: &str,
    i: usize,
) -> Result<f64, ConfigError> {
    let mut s = src.clone();
    for a in sets {
        s.set(a)?;
    }
    let p = config::build(&s)?;
    let out = sim::run(&p, &mut NullRecorder, None);
    if let Some(e) = out.error {
        return Err(anchor_err(src, i, format!("the run failed: {e}")));
    }
    let json = serde_json::to_value(&out.summary).unwrap_or_default();
    let mut v = &json;
    for k in quantity.split('.') {
        v = match k.parse::<usize>() {
            Ok(n) => v.get(n),
            Err(_) => v.get(k),
        }
        .ok_or_else(|| anchor_err(src, i, format!("the summary has no quantity '{quantity}'")))?;
    }
    v.as_f64()
        .ok_or_else(|| anchor_err(src, i, format!("'{quantity}' is not a number in this run")))
}

/// Checks that every anchor's overrides (`set`, `relative_to`) make a valid input: a
/// misspelt path or a value of the wrong dimension names the anchor's field and line.
pub fn check_anchors(src: &Source) -> Result<(), ConfigError> {
    let anchors = config::read(src)?.calibration.anchor;
    for (i, a) in anchors.iter().enumerate() {
        let lists = [
            ("set", Some(&a.set)),
            ("relative_to", a.relative_to.as_ref()),
        ];
        for (key, list) in lists {
            let Some(list) = list else { continue };
            let mut s = src.clone();
            let field = format!("calibration.anchor[{i}].{key}");
            let bad = |e: ConfigError| src.error(&field, format!("{e}"));
            for a in list {
                s.set(a).map_err(bad)?;
            }
            config::build(&s).map_err(bad)?;
        }
    }
    Ok(())
}

/// Runs every anchor of the source's `[[calibration.anchor]]` list (read and checked
/// with the rest of the file: an unknown key in an anchor is an error, not the base case).
pub fn run(src: &Source) -> Result<Vec<AnchorResult>, ConfigError> {
    // The whole input must be valid, anchors included.
    config::build(src)?;
    check_anchors(src)?;
    let anchors = config::read(src)?.calibration.anchor;
    if anchors.is_empty() {
        return Err(src.error(
            "calibration.anchor",
            "this file has no [[calibration.anchor]] entries",
        ));
    }
    let mut rows = vec![];
    for (i, a) in anchors.iter().enumerate() {
        let (lo, hi) = match (a.target, a.tolerance, a.range) {
            (Some(x), Some(tol), None) => (x * (1.0 - tol), x * (1.0 + tol)),
            (None, None, Some([lo, hi])) => (lo, hi),
            _ => {
                return Err(anchor_err(
                    src,
                    i,
                    "give either target and tolerance, or range = [lo, hi]",
                ))
            }
        };
        let mut model = quantity_of(src, &a.set, &a.quantity, i)?;
        if let Some(rel) = &a.relative_to {
            model /= quantity_of(src, rel, &a.quantity, i)?;
        }
        rows.push(AnchorResult {
            name: a.name.clone().unwrap_or_else(|| "unnamed".into()),
            source: a.source.clone().unwrap_or_default(),
            quantity: a.quantity.clone(),
            lo,
            hi,
            pass: model >= lo && model <= hi,
            model,
        });
    }
    Ok(rows)
}

/// The anchors as a text table.
pub fn table(rows: &[AnchorResult]) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{:<52} {:>10} {:>10} {:>10}  result",
        "anchor", "low", "high", "model"
    );
    for r in rows {
        let _ = writeln!(
            o,
            "{:<52} {:>10.4} {:>10.4} {:>10.4}  {}",
            r.name,
            r.lo,
            r.hi,
            r.model,
            if r.pass { "ok" } else { "OUTSIDE" }
        );
    }
    o
}
