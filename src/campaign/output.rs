//! The campaign's files before its Monte Carlo: the copies of its inputs and their
//! digests, `estimates.csv` and `dispersions.toml` (the Monte Carlo's and the loads' are
//! `montecarlo`).

use super::{io, Campaign, CampaignError, Dependence, ParamDispersion, TestEstimate};
use crate::config::file::TrendSpace;
use crate::dist::Family;
use std::fmt::Write as _;
use std::path::Path;

fn sha256(bytes: &[u8]) -> String {
    use sha2::Digest;
    format!("{:x}", sha2::Sha256::digest(bytes))
}

/// A file name safe in a folder ("t01" from "t 01/").
fn safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Copies the campaign file, the input and every log into `DIR/inputs/` (the copy of
/// the campaign file pointing at the copies) and writes `DIR/manifest.json` with each
/// original's path, sha256 and size, the program and the command line.
pub fn copy_inputs(c: &Campaign, dir: &Path, command_line: &str) -> Result<(), CampaignError> {
    let inputs = dir.join("inputs");
    std::fs::create_dir_all(inputs.join("input")).map_err(|e| io(&inputs, e))?;
    std::fs::create_dir_all(inputs.join("logs")).map_err(|e| io(&inputs, e))?;
    let mut files = vec![];
    let mut doc: toml_edit::DocumentMut = c.src.text.parse().map_err(|e| io(&c.path, e))?;
    let mut copy = |role: &str, from: &Path, to: &str| -> Result<(), CampaignError> {
        let bytes = std::fs::read(from).map_err(|e| io(from, e))?;
        let dest = inputs.join(to);
        std::fs::write(&dest, &bytes).map_err(|e| io(&dest, e))?;
        files.push(serde_json::json!({
            "role": role,
            "original": from.display().to_string(),
            "copy": format!("inputs/{to}"),
            "sha256": sha256(&bytes),
            "bytes": bytes.len(),
        }));
        Ok(())
    };
    let input_name = format!(
        "input/{}",
        safe(
            &c.input
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or("input.toml".into())
        )
    );
    copy("input", &c.input, &input_name)?;
    doc["input"] = toml_edit::value(input_name);
    for (k, t) in c.tests.iter().enumerate() {
        let name = format!(
            "logs/{}-{}",
            safe(&t.name),
            safe(
                &t.log
                    .file_name()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or("log.csv".into())
            )
        );
        copy(&format!("log of test {}", t.name), &t.log, &name)?;
        if let Some(tests) = doc.get_mut("test").and_then(|x| x.as_array_of_tables_mut()) {
            if let Some(tt) = tests.get_mut(k) {
                tt["log"] = toml_edit::value(name);
            }
        }
    }
    let text = doc.to_string();
    let camp = inputs.join("campaign.toml");
    std::fs::write(&camp, &text).map_err(|e| io(&camp, e))?;
    files.insert(
        0,
        serde_json::json!({
            "role": "campaign file",
            "original": c.path.display().to_string(),
            "copy": "inputs/campaign.toml (its input and log paths point at the copies)",
            "sha256": sha256(c.src.text.as_bytes()),
            "bytes": c.src.text.len(),
        }),
    );
    let manifest = serde_json::json!({
        "program": "chutesim",
        "version": env!("CARGO_PKG_VERSION"),
        "git_commit": crate::GIT_COMMIT,
        "command_line": command_line,
        "started_utc": humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
        "repeat_with": format!("chutesim campaign {}/inputs/campaign.toml --out DIR", dir.display()),
        "files": files,
    });
    let path = dir.join("manifest.json");
    std::fs::write(
        &path,
        serde_json::to_string_pretty(&manifest).unwrap_or_default(),
    )
    .map_err(|e| io(&path, e))
}

/// `estimates.csv`: one row per test; its conditions; per parameter its value, interval
/// (SI), flags and whether the dispersion used it; the fit's objective and verdict.
pub fn write_estimates(
    c: &Campaign,
    est: &[TestEstimate],
    disp: &[ParamDispersion],
    path: &Path,
) -> Result<(), CampaignError> {
    let mut conds: Vec<String> = vec![];
    for t in est {
        for (p, _) in &t.conditions {
            if !conds.contains(p) {
                conds.push(p.clone());
            }
        }
    }
    let mut w = csv::Writer::from_path(path).map_err(|e| io(path, e))?;
    let mut h = vec!["test".to_string(), "log".to_string()];
    h.extend(conds.iter().cloned());
    for f in &c.frees {
        for suffix in [
            "",
            "_lo",
            "_hi",
            "_interval",
            "_informed",
            "_at_bound",
            "_used",
        ] {
            h.push(format!("{}{suffix}", f.path));
        }
    }
    h.extend(
        [
            "objective",
            "converged",
            "explains_log",
            "explains_reason",
            "offset_s",
            "noise_order",
            "evaluations",
            "wall_time_s",
        ]
        .map(String::from),
    );
    w.write_record(&h).map_err(|e| io(path, e))?;
    for t in est {
        let mut r = vec![t.name.clone(), t.log.clone()];
        for p in &conds {
            r.push(
                t.conditions
                    .iter()
                    .find(|(k, _)| k == p)
                    .map_or(String::new(), |(_, v)| v.clone()),
            );
        }
        for (j, p) in t.params.iter().enumerate() {
            let used = disp.get(j).is_some_and(|d| d.tests.contains(&t.name));
            r.extend([
                format!("{}", p.value_si),
                format!("{}", p.lo_si),
                format!("{}", p.hi_si),
                p.interval.clone(),
                p.informed.to_string(),
                p.at_bound.to_string(),
                used.to_string(),
            ]);
        }
        r.extend([
            format!("{}", t.objective),
            t.converged.to_string(),
            t.explains_log.to_string(),
            t.explains_reason.clone(),
            format!("{}", t.offset_s),
            t.noise_order.to_string(),
            t.evaluations.to_string(),
            format!("{:.2}", t.wall_time_s),
        ]);
        w.write_record(&r).map_err(|e| io(path, e))?;
    }
    w.flush().map_err(|e| io(path, e))
}

/// A quantity for the TOML file: the SI value with its unit.
pub(super) fn q(v: f64, unit: &str) -> String {
    if unit.is_empty() {
        format!("{v}")
    } else {
        format!("{v} {unit}")
    }
}

/// `dispersions.toml`: a `[[sweep.random]]` block per parameter (truncated to the
/// fit's bounds where the family is unbounded), a `[[sweep.copula]]` when the
/// correlation is carried, each with comments naming the campaign and its tests.
pub fn write_dispersions(
    c: &Campaign,
    disp: &[ParamDispersion],
    dep: &Dependence,
    path: &Path,
) -> Result<(), CampaignError> {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# Dispersions of the campaign {} (chutesim campaign {}),",
        c.path.display(),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(o, "# fitted to the estimates of its tests. Fly them with");
    let _ = writeln!(
        o,
        "#   chutesim sweep INPUT --monte-carlo N --random {} -o cases.csv",
        path.display()
    );
    for d in disp {
        let f = &d.fitted;
        let m = &f.model;
        let unit = &d.unit;
        let _ = writeln!(o);
        let what = match (&d.condition, d.location) {
            (Some(cond), super::Location::Trend { space }) => format!(
                "{} about a trend in {cond} ({})",
                f.family.name(),
                if space == TrendSpace::Log {
                    "a power law: a line in log space"
                } else {
                    "a line"
                }
            ),
            _ => format!("{} (constant)", f.family.name()),
        };
        let _ = writeln!(
            o,
            "# {}: {what}; {} tests: {}.",
            d.path,
            f.n,
            d.tests.join(", ")
        );
        if !d.excluded.is_empty() {
            let _ = writeln!(
                o,
                "#   left out: {}.",
                d.excluded
                    .iter()
                    .map(|(n, w)| format!("{n} ({w})"))
                    .collect::<Vec<_>>()
                    .join("; ")
            );
        }
        let _ = writeln!(o, "#   {}.", f.method);
        for cand in &f.candidates {
            let _ = writeln!(
                o,
                "#   {:<10} AIC {:>10}  Anderson-Darling {:>7} (bootstrap p {}){}",
                cand.family.name(),
                if cand.aic.is_finite() {
                    format!("{:.2}", cand.aic)
                } else {
                    "-".into()
                },
                if cand.anderson_darling.is_finite() {
                    format!("{:.3}", cand.anderson_darling)
                } else {
                    "-".into()
                },
                if cand.ad_p_value.is_finite() {
                    format!("{:.3}", cand.ad_p_value)
                } else {
                    "-".into()
                },
                if cand.note.is_empty() {
                    String::new()
                } else {
                    format!("  {}", cand.note)
                }
            );
        }
        for e in &f.estimates {
            let _ = writeln!(
                o,
                "#   {} = {} (95 % {} .. {})",
                e.name,
                sig(e.value),
                sig(e.ci95[0]),
                sig(e.ci95[1])
            );
        }
        let _ = writeln!(o, "[[sweep.random]]");
        let _ = writeln!(o, "path = {:?}", d.path);
        let _ = writeln!(o, "distribution = {:?}", f.family.name());
        let trend = matches!(d.location, super::Location::Trend { .. });
        let [lo, hi] = d.bounds_si;
        match (f.family, trend) {
            (Family::Normal, false) => {
                let _ = writeln!(
                    o,
                    "mean = {:?}\nsd = {:?}",
                    q(m.line[0], unit),
                    q(m.scatter[0], unit)
                );
            }
            (Family::Normal, true) => {
                let _ = writeln!(o, "sd = {:?}", q(m.scatter[0], unit));
            }
            (Family::Lognormal, false) => {
                let _ = writeln!(
                    o,
                    "median = {:?}\nlog_sd = {}",
                    q(m.line[0], unit),
                    m.scatter[0]
                );
            }
            (Family::Lognormal, true) => {
                let _ = writeln!(o, "log_sd = {}", m.scatter[0]);
            }
            (Family::Uniform, false) => {
                let (a, b) = m.at(0.0).support();
                let _ = writeln!(o, "min = {:?}\nmax = {:?}", q(a, unit), q(b, unit));
            }
            (Family::Uniform, true) => {
                let _ = writeln!(o, "half_width = {:?}", q(m.scatter[0], unit));
            }
            (Family::Triangular, false) => {
                let (a, b) = m.at(0.0).support();
                let _ = writeln!(
                    o,
                    "min = {:?}\nmode = {:?}\nmax = {:?}",
                    q(a, unit),
                    q(m.line[0], unit),
                    q(b, unit)
                );
            }
            (Family::Triangular, true) => {
                let _ = writeln!(
                    o,
                    "below = {:?}\nabove = {:?}",
                    q(m.scatter[0], unit),
                    q(m.scatter[1], unit)
                );
            }
        }
        let defines_bounds = !trend && matches!(f.family, Family::Uniform | Family::Triangular);
        if !defines_bounds {
            let _ = writeln!(o, "# Draws are truncated to the fit's bounds.");
            let _ = writeln!(o, "min = {:?}\nmax = {:?}", q(lo, unit), q(hi, unit));
        }
        if let (Some(cond), super::Location::Trend { space }) = (&d.condition, d.location) {
            let cs: Vec<f64> = d.points.iter().map(|p| p.0).collect();
            let (c1, c2) = (
                cs.iter().cloned().fold(f64::INFINITY, f64::min),
                cs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            );
            let cunit = condition_unit(c, cond);
            let _ = writeln!(
                o,
                "trend = {{ condition = {cond:?}, space = {:?}, through = [[{:?}, {:?}], [{:?}, {:?}]] }}",
                if space == TrendSpace::Log { "log" } else { "linear" },
                q(c1, &cunit),
                q(m.loc(c1), unit),
                q(c2, &cunit),
                q(m.loc(c2), unit)
            );
        }
    }
    if dep.carried {
        let _ = writeln!(o);
        let _ = writeln!(o, "# Correlation of the parameters: {}.", dep.reason);
        let _ = writeln!(o, "[[sweep.copula]]");
        let _ = writeln!(
            o,
            "paths = [{}]",
            disp.iter()
                .map(|d| format!("{:?}", d.path))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let rows: Vec<String> = dep
            .correlation
            .iter()
            .map(|r| {
                format!(
                    "[{}]",
                    r.iter()
                        .map(|v| format!("{v:?}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })
            .collect();
        let _ = writeln!(o, "correlation = [{}]", rows.join(", "));
    } else if disp.len() > 1 {
        let _ = writeln!(o, "\n# No copula: {}.", dep.reason);
    }
    std::fs::write(path, o).map_err(|e| io(path, e))
}

/// The SI unit of a condition (from a test's value of it).
fn condition_unit(c: &Campaign, cond: &str) -> String {
    c.tests
        .iter()
        .flat_map(|t| t.set.iter())
        .filter_map(|a| a.split_once('='))
        .find(|(p, _)| p.trim() == cond)
        .and_then(|(_, v)| crate::units::parse_quantity(v.trim().trim_matches('"')).ok())
        .map_or(String::new(), |q| q.dim.si_unit())
}

pub(super) fn sig(v: f64) -> String {
    crate::recording::significant(v, 5)
}
