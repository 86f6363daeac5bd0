//! The campaign's files: the copies of its inputs and their digests, `estimates.csv`,
//! `dispersions.toml`, the Monte Carlo (`montecarlo.csv`) and `loads.json` /
//! `loads.txt`.

use super::loads::{self, LoadStats};
use super::{io, Campaign, CampaignError, Dependence, Outcome, ParamDispersion, TestEstimate};
use crate::config::file::TrendSpace;
use crate::dist::Family;
use crate::sweep::{self, Cases, Sink, SweepId};
use serde::Serialize;
use std::collections::BTreeMap;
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
fn q(v: f64, unit: &str) -> String {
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

fn sig(v: f64) -> String {
    crate::recording::significant(v, 5)
}

/// One stage's or member's loads.
#[derive(Debug, Clone, Serialize)]
pub struct LoadRow {
    pub name: String,
    #[serde(flatten)]
    pub stats: LoadStats,
    /// For a member: its rated strength and design factor, and the margin of safety at
    /// the tolerance bound, `rated / (factor x bound) - 1`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rated_strength_n: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design_factor: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin_of_safety_at_bound: Option<f64>,
}

/// The Monte Carlo's loads.
#[derive(Debug, Clone, Serialize)]
pub struct Loads {
    pub cases: usize,
    pub ok_cases: usize,
    pub failed_cases: usize,
    pub failures: BTreeMap<String, usize>,
    pub stages: Vec<LoadRow>,
    pub members: Vec<LoadRow>,
    pub bound_method: String,
    /// Each stage's peak loads of the ok cases, sorted (for the exceedance plot).
    #[serde(skip)]
    pub samples: Vec<(String, Vec<f64>)>,
}

/// The Monte Carlo's cases: the dispersions (read back from `disp_path`, so that what
/// is flown is what was written) and the Monte Carlo's own draws, over its input.
pub fn cases(
    c: &Campaign,
    disp_path: &Path,
    n: usize,
) -> Result<(crate::config::Source, Cases), CampaignError> {
    let src = c.mc_source()?;
    let mut draws = sweep::random::read_file(disp_path, &src)?;
    let own = sweep::random::parse(&c.mc_random, &c.mc_copula, "monte_carlo", &c.src, &src)?;
    draws.extend(own, &c.src.file)?;
    draws.resolve_conditions(&src)?;
    Ok((src, Cases::monte_carlo_draws(n, c.seed, draws)))
}

/// Flies cases `range` of the Monte Carlo into the table `out` (the sweep's columns and
/// identity).
pub fn fly(
    c: &Campaign,
    disp_path: &Path,
    n: usize,
    range: std::ops::Range<usize>,
    out: &Path,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
) -> Result<(), CampaignError> {
    let (src, cases) = cases(c, disp_path, n)?;
    let p = crate::config::build(&src)?;
    let stages = p.stages.len() + 1;
    let header = sweep::header(&cases, stages);
    let mut sink =
        Sink::create(out, &header, &SweepId::new(&src, &cases)).map_err(|e| io(out, e))?;
    let (total, mut done) = (range.len(), 0usize);
    progress("cases flown", 0, total);
    sweep::run_cases(&src, &cases, range, stages, &mut sink, None, |_| {
        done += 1;
        progress("cases flown", done, total);
    })
    .map_err(|e| io(out, e))?;
    sink.finish().map_err(|e| io(out, e))
}

/// The identity cells every row of this Monte Carlo's table ends with.
pub fn identity(c: &Campaign, disp_path: &Path, n: usize) -> Result<Vec<String>, CampaignError> {
    let (src, cases) = cases(c, disp_path, n)?;
    Ok(SweepId::new(&src, &cases).0.to_vec())
}

/// The loads of a Monte Carlo's table (`montecarlo.csv`, flown or merged from shards):
/// each stage's and member's peaks over the ok cases.
pub fn loads_from_table(
    c: &Campaign,
    table: &Path,
    warnings: &mut Vec<String>,
) -> Result<Loads, CampaignError> {
    let src = c.mc_source()?;
    let p = crate::config::build(&src)?;
    let stages = p.stages.len() + 1;
    let mut stage_names = vec!["snatch".to_string()];
    stage_names.extend((1..stages).map(|k| format!("stage{k}")));
    stage_names.push("full_open".into());
    let mut member_names = vec!["suspension_line".to_string(), "radial".to_string()];
    member_names.extend((1..stages).map(|k| format!("reefing_line_{k}")));
    let mut rd = csv::Reader::from_path(table).map_err(|e| io(table, e))?;
    let h = rd.headers().map_err(|e| io(table, e))?.clone();
    let col = |name: &str| -> Result<usize, CampaignError> {
        h.iter()
            .position(|x| x == name)
            .ok_or_else(|| io(table, format!("no column {name}")))
    };
    let (status, reason) = (col("status")?, col("reason")?);
    let sc: Vec<usize> = stage_names
        .iter()
        .map(|s| col(&format!("{s}_peak_load_n")))
        .collect::<Result<_, _>>()?;
    let mc: Vec<usize> = member_names
        .iter()
        .map(|m| col(&format!("{m}_peak_tension_n")))
        .collect::<Result<_, _>>()?;
    let mut st: Vec<Vec<f64>> = vec![vec![]; stage_names.len()];
    let mut mb: Vec<Vec<f64>> = vec![vec![]; member_names.len()];
    let (mut ok, mut n) = (0usize, 0usize);
    let mut failures: BTreeMap<String, usize> = BTreeMap::new();
    for r in rd.records() {
        let r = r.map_err(|e| io(table, e))?;
        n += 1;
        if &r[status] != "ok" {
            *failures
                .entry(format!(
                    "{}: {}",
                    &r[status],
                    r[reason].lines().next().unwrap_or("")
                ))
                .or_default() += 1;
            continue;
        }
        ok += 1;
        for (k, &i) in sc.iter().enumerate() {
            if let Ok(v) = r[i].parse::<f64>() {
                st[k].push(v);
            }
        }
        for (k, &i) in mc.iter().enumerate() {
            if let Ok(v) = r[i].parse::<f64>() {
                mb[k].push(v);
            }
        }
    }
    let failed = n - ok;
    if failed > 0 {
        warnings.push(format!(
            "{failed} of {n} Monte Carlo cases did not finish ok and are not in the loads ({}); the percentiles are of the {ok} that did",
            failures.iter().map(|(k, v)| format!("{v} x {k}")).collect::<Vec<_>>().join("; ")
        ));
    }
    let need = loads::cases_needed(loads::DESIGN_PERCENTILE / 100.0, loads::CONFIDENCE);
    if ok < need {
        warnings.push(format!(
            "{ok} ok cases: the {}th percentile's {:.0} % tolerance bound needs at least {need}",
            loads::DESIGN_PERCENTILE,
            100.0 * loads::CONFIDENCE
        ));
    }
    let members_spec: Vec<&crate::params::Member> = {
        let mut v = vec![&p.lines, &p.radials];
        v.extend(p.stages.iter().map(|s| &s.line));
        v
    };
    let stage_rows: Vec<LoadRow> = stage_names
        .iter()
        .zip(&st)
        .filter(|(_, v)| !v.is_empty())
        .map(|(name, v)| LoadRow {
            name: name.clone(),
            stats: loads::stats(v),
            rated_strength_n: None,
            design_factor: None,
            margin_of_safety_at_bound: None,
        })
        .collect();
    let member_rows = member_names
        .iter()
        .zip(&mb)
        .zip(&members_spec)
        .filter(|((_, v), _)| !v.is_empty())
        .map(|((name, v), m)| {
            let stats = loads::stats(v);
            let ms = stats.upper_bound_n.map(|b| m.margin_of_safety(b));
            LoadRow {
                name: name.clone(),
                stats,
                rated_strength_n: Some(m.rated_strength_n),
                design_factor: Some(m.design_factor),
                margin_of_safety_at_bound: ms,
            }
        })
        .collect();
    let mut samples: Vec<(String, Vec<f64>)> = stage_names
        .into_iter()
        .zip(st)
        .filter(|(_, v)| !v.is_empty())
        .collect();
    for (_, v) in &mut samples {
        v.sort_by(f64::total_cmp);
    }
    Ok(Loads {
        cases: n,
        ok_cases: ok,
        failed_cases: failed,
        failures,
        stages: stage_rows,
        members: member_rows,
        bound_method: format!(
            "distribution-free upper tolerance bound by order statistics: the smallest order statistic X_(r) of the ok cases with P(Binomial(N, {p}) <= r - 1) >= {}, so that it lies above the {}th percentile with at least that confidence (needs N >= {need})",
            loads::CONFIDENCE,
            loads::DESIGN_PERCENTILE,
            p = loads::DESIGN_PERCENTILE / 100.0
        ),
        samples,
    })
}

/// `loads.json` (the loads, the dispersions and the dependence) and `loads.txt`.
pub fn write_loads(c: &Campaign, o: &Outcome, dir: &Path) -> Result<(), CampaignError> {
    let Some(loads) = &o.loads else { return Ok(()) };
    let json = serde_json::json!({
        "campaign": c.path.display().to_string(),
        "input": c.input.display().to_string(),
        "monte_carlo": { "cases": loads.cases, "ok_cases": loads.ok_cases, "failed_cases": loads.failed_cases, "failures": loads.failures, "seed": c.seed, "set": c.mc_set },
        "percentile": loads::DESIGN_PERCENTILE,
        "confidence": loads::CONFIDENCE,
        "bound_method": loads.bound_method,
        "stages": loads.stages.iter().map(|r| { let mut v = serde_json::to_value(r).unwrap_or_default(); if let Some(m) = v.as_object_mut() { m.insert("stage".into(), serde_json::json!(r.name)); m.remove("name"); } v }).collect::<Vec<_>>(),
        "members": loads.members.iter().map(|r| { let mut v = serde_json::to_value(r).unwrap_or_default(); if let Some(m) = v.as_object_mut() { m.insert("member".into(), serde_json::json!(r.name)); m.remove("name"); } v }).collect::<Vec<_>>(),
        "dispersions": o.dispersions,
        "dependence": o.dependence,
        "warnings": o.warnings,
    });
    let p = dir.join("loads.json");
    std::fs::write(&p, serde_json::to_string_pretty(&json).unwrap_or_default())
        .map_err(|e| io(&p, e))?;
    let p = dir.join("loads.txt");
    std::fs::write(&p, text(c, o)).map_err(|e| io(&p, e))
}

/// The loads as a table (also printed).
pub fn text(c: &Campaign, o: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "campaign {}: {} tests, {} usable; Monte Carlo: {}{}, seed {}",
        c.path.display(),
        o.estimates.len(),
        o.estimates.iter().filter(|t| t.usable()).count(),
        o.monte_carlo,
        o.loads.as_ref().map_or(String::new(), |l| format!(
            " ({} of {} ok)",
            l.ok_cases, l.cases
        )),
        c.seed
    );
    for d in &o.dispersions {
        let show = |v: f64| {
            q(
                crate::recording::significant(v, 5).parse().unwrap_or(v),
                &d.unit,
            )
        };
        let dist = match &d.condition {
            Some(cond) => {
                let cs: Vec<f64> = d.points.iter().map(|p| p.0).collect();
                let (c1, c2) = (
                    cs.iter().cloned().fold(f64::INFINITY, f64::min),
                    cs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
                );
                format!(
                    "{} about a trend in {cond}: {} .. {} over the tested {} .. {}",
                    d.fitted.family.name(),
                    show(d.fitted.model.loc(c1)),
                    show(d.fitted.model.loc(c2)),
                    sig(c1),
                    sig(c2)
                )
            }
            None => d.fitted.model.at(0.0).describe(&show),
        };
        let _ = writeln!(s, "  {}: {dist} ({} tests)", d.path, d.fitted.n);
        for e in d
            .fitted
            .estimates
            .iter()
            .filter(|e| !e.name.starts_with("location"))
        {
            let _ = writeln!(
                s,
                "      {} {} (95 % {} .. {})",
                e.name,
                sig(e.value),
                sig(e.ci95[0]),
                sig(e.ci95[1])
            );
        }
    }
    let _ = writeln!(s, "  dependence: {}", o.dependence.reason);
    let Some(l) = &o.loads else { return s };
    let _ = writeln!(
        s,
        "\n  {:<18} {:>11} {:>11} {:>11} {:>11} {:>11} {:>13} {:>9}",
        "peak load (N)", "mean", "p50", "p90", "p99", "p99.865", "bound (90 %)", "MS"
    );
    for r in l.stages.iter().chain(&l.members) {
        let p = |k: &str| {
            r.stats
                .percentiles
                .get(k)
                .map_or("-".into(), |v| format!("{v:.0}"))
        };
        let _ = writeln!(
            s,
            "  {:<18} {:>11.0} {:>11} {:>11} {:>11} {:>11} {:>13} {:>9}",
            r.name,
            r.stats.mean_n,
            p("50"),
            p("90"),
            p("99"),
            p("99.865"),
            r.stats
                .upper_bound_n
                .map_or("too few".into(), |v| format!("{v:.0}")),
            r.margin_of_safety_at_bound
                .map_or(String::new(), |m| format!("{m:+.3}"))
        );
    }
    let _ = writeln!(
        s,
        "  (stages: forebody load; members: one member's tension; MS at the bound)"
    );
    s
}
