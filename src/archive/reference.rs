//! Small references of a run that the repository keeps instead of its 8-MB recording:
//! the summary's numbers and, per recorded field, the statistics that do not depend on
//! where the integrator put its steps - the time-weighted mean (trapezoids), the
//! extremes, and the value at every event - checked by `chutesim diff RUN.mcap REF.json`.
//!
//! The tolerance is relative (default 1e-3, with a floor of 1e-6 of each field's range):
//! the C library picks its math routines by CPU (glibc has FMA and non-FMA variants), so
//! results are not bit-identical across machines; a last-bit difference can flip one
//! step-size decision, after which the steps fall elsewhere and the extremes sampled at
//! them move by the local truncation error (~1e-6 relative at the shipped tolerances).
//! Tightening the integrator's tolerance from 1e-8 to 1e-10 moves the 23-ft's values by
//! up to 4 % (the strip rate's peak) and many by 1e-4..1e-3: a change of the model or its
//! numerics is caught, while the machine's last bits are not. Not compared: the counters
//! of the run's own work (steps, evaluations, rejections), the per-step diagnostics (step
//! sizes, error norms), and the constraint solver's residuals (violations and margins of
//! order 1e-6, numerical by construction). Bit-for-bit checks on one machine are
//! `chutesim diff A.mcap B.mcap`'s.

use super::diff::{flatten_json, traces};
use crate::reading::Recording;
use crate::recording::SUMMARY_METADATA;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One field's statistics (NaN - a field not defined there - is written as null).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FieldStats {
    #[serde(deserialize_with = "nan_from_null")]
    pub min: f64,
    #[serde(deserialize_with = "nan_from_null")]
    pub max: f64,
    /// Time-weighted mean over the run (trapezoids between the steps).
    #[serde(deserialize_with = "nan_from_null")]
    pub mean: f64,
    /// The value at each event time (before the event's change).
    #[serde(deserialize_with = "nans_from_nulls")]
    pub at_events: Vec<f64>,
}

/// JSON has no NaN: serde_json writes it as null, and it is read back as NaN.
fn nan_from_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn nans_from_nulls<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|v| v.unwrap_or(f64::NAN))
        .collect())
}

/// A run's reference.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Reference {
    pub input: String,
    pub version: String,
    #[serde(deserialize_with = "events_from_json")]
    pub events: Vec<(String, f64)>,
    pub summary: BTreeMap<String, String>,
    /// `topic.field` -> statistics.
    pub fields: BTreeMap<String, FieldStats>,
}

fn events_from_json<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Vec<(String, f64)>, D::Error> {
    Ok(Vec::<(String, Option<f64>)>::deserialize(d)?
        .into_iter()
        .map(|(n, t)| (n, t.unwrap_or(f64::NAN)))
        .collect())
}

/// A summary value that is a numerical residual of the constraint solver.
fn residual(key: &str) -> bool {
    key.contains("violation") || key.ends_with("_margin_rad")
}

/// Summary keys that count the run's work rather than say what it found.
const COUNTERS: [&str; 3] = ["steps", "rhs_evals", "rejected_steps"];

/// The reference of a recording.
pub fn make(r: &Recording) -> Reference {
    let run = r
        .metadata(crate::recording::RUN_METADATA)
        .cloned()
        .unwrap_or_default();
    let mut summary = BTreeMap::new();
    let mut events = vec![];
    if let Some(j) = r
        .metadata(SUMMARY_METADATA)
        .and_then(|m| m.get("summary_json"))
        .and_then(|j| serde_json::from_str::<serde_json::Value>(j).ok())
    {
        // The integrator's own events (a change of method) are its work, not the run's
        // result: left out with the counters.
        let mut j = j;
        if let Some(ev) = j.get_mut("events").and_then(|e| e.as_array_mut()) {
            ev.retain(|e| e.get("name").and_then(|n| n.as_str()) != Some("integrator_switch"));
        }
        flatten_json("", &j, &mut summary);
        if let Some(ev) = j.get("events").and_then(|e| e.as_array()) {
            for e in ev {
                let t = e.get("t_s").and_then(|t| t.as_f64()).unwrap_or(f64::NAN);
                let name = e
                    .get("name")
                    .and_then(|n| n.as_str())
                    .map(String::from)
                    .unwrap_or_else(|| e.to_string().chars().take(40).collect());
                events.push((name, t));
            }
        }
    }
    summary.retain(|k, _| !COUNTERS.contains(&k.as_str()) && !residual(k));
    let mut fields = BTreeMap::new();
    for (topic, tr) in traces(r) {
        if tr.t.len() < 2 || own_work(&topic) {
            continue;
        }
        for (k, name) in tr.fields.iter().enumerate() {
            let v = &tr.cols[k];
            let (mut lo, mut hi, mut area) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
            for i in 0..v.len() {
                lo = lo.min(v[i]);
                hi = hi.max(v[i]);
                if i > 0 {
                    area += 0.5 * (v[i] + v[i - 1]) * (tr.t[i] - tr.t[i - 1]);
                }
            }
            let span = tr.t[tr.t.len() - 1] - tr.t[0];
            let at_events = events
                .iter()
                .map(|(_, t)| super::diff::at(&tr.t, v, *t, 0))
                .collect();
            fields.insert(
                format!("{topic}.{name}"),
                FieldStats {
                    min: lo,
                    max: hi,
                    mean: if span > 0.0 { area / span } else { v[0] },
                    at_events,
                },
            );
        }
    }
    Reference {
        input: run.get("input_file").cloned().unwrap_or_default(),
        version: run.get("version").cloned().unwrap_or_default(),
        events,
        summary,
        fields,
    }
}

/// A topic of the run's own work (per-step diagnostics, the integrator's counters and
/// step sizes): not compared (see the module's doc).
fn own_work(topic: &str) -> bool {
    topic.contains("diagnostics") || topic == "/integrator"
}

/// What differs between a run's reference and the kept one, beyond `rtol` (each line
/// names the event, summary value or field statistic).
pub fn compare(run: &Reference, kept: &Reference, rtol: f64) -> Vec<String> {
    let mut out = vec![];
    let close = |a: f64, b: f64, floor: f64| {
        (a.is_nan() && b.is_nan()) || (a - b).abs() <= rtol * a.abs().max(b.abs()) + floor
    };
    if run.events.len() != kept.events.len()
        || run.events.iter().zip(&kept.events).any(|(a, b)| a.0 != b.0)
    {
        out.push(format!(
            "events: {} now, {} in the reference ({})",
            run.events.len(),
            kept.events.len(),
            run.events
                .iter()
                .map(|e| e.0.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    for (a, b) in run.events.iter().zip(&kept.events) {
        if a.0 == b.0 && !close(a.1, b.1, 1e-9) {
            out.push(format!(
                "event {} at {:.9} s, {:.9} s in the reference",
                a.0, a.1, b.1
            ));
        }
    }
    let keys: std::collections::BTreeSet<&String> =
        run.summary.keys().chain(kept.summary.keys()).collect();
    for k in keys {
        match (run.summary.get(k), kept.summary.get(k)) {
            (Some(a), Some(b)) if a == b => {}
            (Some(a), Some(b)) => match (a.parse::<f64>(), b.parse::<f64>()) {
                (Ok(x), Ok(y)) if close(x, y, 1e-12) => {}
                _ => out.push(format!("summary {k}: {a}, {b} in the reference")),
            },
            (a, b) => out.push(format!(
                "summary {k}: {}, {} in the reference",
                a.map_or("(none)", |s| s.as_str()),
                b.map_or("(none)", |s| s.as_str())
            )),
        }
    }
    for (k, b) in &kept.fields {
        if own_work(k.split('.').next().unwrap_or("")) {
            continue;
        }
        let Some(a) = run.fields.get(k) else {
            out.push(format!("field {k}: not recorded"));
            continue;
        };
        let floor = 1e-6 * (b.max - b.min).abs().max(f64::MIN_POSITIVE);
        for (what, x, y) in [
            ("min", a.min, b.min),
            ("max", a.max, b.max),
            ("mean", a.mean, b.mean),
        ] {
            if !close(x, y, floor) {
                out.push(format!("field {k}: {what} {x:e}, {y:e} in the reference"));
            }
        }
        for (i, (x, y)) in a.at_events.iter().zip(&b.at_events).enumerate() {
            if !close(*x, *y, floor) {
                let ev = kept.events.get(i).map_or("?", |e| e.0.as_str());
                out.push(format!(
                    "field {k}: at event {i} ({ev}) {x:e}, {y:e} in the reference"
                ));
            }
        }
    }
    for k in run.fields.keys() {
        if !kept.fields.contains_key(k) {
            out.push(format!("field {k}: recorded now, not in the reference"));
        }
    }
    out
}
