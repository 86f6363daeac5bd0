//! Calibration anchors: reported facts an input file should reproduce, kept in the input
//! file itself (`[[calibration.anchor]]`), each re-run by `chutesim calibrate FILE`.
//!
//! An anchor applies overrides to the file, runs it, reads one quantity of the summary
//! (a dotted path into the JSON summary, e.g. `snatch.accel_g`), optionally divides it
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
    ConfigError {
        file: src.file.clone(),
        line: None,
        path: format!("calibration.anchor[{i}]"),
        message: msg.into(),
    }
}

fn strings(
    src: &Source,
    i: usize,
    v: Option<&toml::Value>,
    key: &str,
) -> Result<Vec<String>, ConfigError> {
    match v {
        None => Ok(vec![]),
        Some(toml::Value::Array(a)) => a
            .iter()
            .map(|x| {
                x.as_str().map(str::to_string).ok_or_else(|| {
                    anchor_err(src, i, format!("{key}: expected strings PATH=VALUE"))
                })
            })
            .collect(),
        Some(_) => Err(anchor_err(
            src,
            i,
            format!("{key}: expected a list of PATH=VALUE strings"),
        )),
    }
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

/// Runs every anchor of the source's `[[calibration.anchor]]` list.
pub fn run(src: &Source) -> Result<Vec<AnchorResult>, ConfigError> {
    let anchors = match src.table.get("calibration").and_then(|c| c.get("anchor")) {
        Some(toml::Value::Array(a)) => a.clone(),
        _ => {
            return Err(ConfigError {
                file: src.file.clone(),
                line: None,
                path: "calibration.anchor".into(),
                message: "this file has no [[calibration.anchor]] entries".into(),
            })
        }
    };
    let mut rows = vec![];
    for (i, a) in anchors.iter().enumerate() {
        let t = a
            .as_table()
            .ok_or_else(|| anchor_err(src, i, "expected a table"))?;
        let name = t
            .get("name")
            .and_then(|v| v.as_str())
            .unwrap_or("unnamed")
            .to_string();
        let source = t
            .get("source")
            .and_then(|v| v.as_str())
            .unwrap_or("")
            .to_string();
        let quantity = t
            .get("quantity")
            .and_then(|v| v.as_str())
            .ok_or_else(|| {
                anchor_err(
                    src,
                    i,
                    "missing 'quantity' (a summary path such as snatch.accel_g)",
                )
            })?
            .to_string();
        let sets = strings(src, i, t.get("set"), "set")?;
        let rel = strings(src, i, t.get("relative_to"), "relative_to")?;
        let num = |k: &str| {
            t.get(k)
                .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
        };
        let (lo, hi) = match (num("target"), num("tolerance"), t.get("range")) {
            (Some(x), Some(tol), None) => (x * (1.0 - tol), x * (1.0 + tol)),
            (None, None, Some(toml::Value::Array(r))) if r.len() == 2 => {
                let f = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64));
                match (f(&r[0]), f(&r[1])) {
                    (Some(a), Some(b)) if a <= b => (a, b),
                    _ => {
                        return Err(anchor_err(
                            src,
                            i,
                            "range must be [lo, hi] numbers with lo <= hi",
                        ))
                    }
                }
            }
            _ => {
                return Err(anchor_err(
                    src,
                    i,
                    "give either target and tolerance, or range = [lo, hi]",
                ))
            }
        };
        let mut model = quantity_of(src, &sets, &quantity, i)?;
        if t.contains_key("relative_to") {
            model /= quantity_of(src, &rel, &quantity, i)?;
        }
        rows.push(AnchorResult {
            name,
            source,
            quantity,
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
