//! The campaign's Monte Carlo and what it gives: its cases (the dispersions read back
//! from `dispersions.toml` plus its own draws), the flight into `montecarlo.csv`, the
//! loads per stage and member with their tolerance bounds, `loads.json` / `loads.txt`.

use super::loads::{self, LoadStats};
use super::output::{q, sig};
use super::{io, Campaign, CampaignError, Outcome};
use crate::sweep::{self, Cases, Sink, SweepId};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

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
    let (src, draws) = draws(c, disp_path)?;
    Ok((src, Cases::monte_carlo_draws(n, c.seed, draws)))
}

/// The Monte Carlo's input and what its cases draw: the fitted dispersions and the
/// campaign's own `[monte_carlo]` draws.
pub fn draws(
    c: &Campaign,
    disp_path: &Path,
) -> Result<(crate::config::Source, sweep::Draws), CampaignError> {
    let src = c.mc_source()?;
    let mut draws = sweep::random::read_file(disp_path, &src)?;
    let own = sweep::random::parse(&c.mc_random, &c.mc_copula, "monte_carlo", &c.src, &src)?;
    draws.extend(own, &c.src.file)?;
    draws.resolve_conditions(&src)?;
    Ok((src, draws))
}

/// What drives each stage's design load: Sobol' indices of the stages' peak loads over
/// the Monte Carlo's draws (Shapley effects when a copula correlates them), `samples`
/// rows (Sobol: rounded up to a power of two) with 999 bootstrap resamples. None, with
/// the reason in `warnings`, where the draws allow no study (fewer than two, a trend on
/// a drawn input).
pub fn sensitivity(
    c: &Campaign,
    disp_path: &Path,
    samples: usize,
    warnings: &mut Vec<String>,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
) -> Result<Option<crate::sensitivity::output::Study>, CampaignError> {
    use crate::sensitivity::{Design, Method, Settings, Space};
    let (src, draws) = draws(c, disp_path)?;
    let space = match Space::new(&draws) {
        Ok(s) if s.len() >= 2 => s,
        Ok(s) => {
            warnings.push(format!(
                "sensitivity not computed: {} dispersed input(s) (it shares a load's variance among at least 2)",
                s.len()
            ));
            return Ok(None);
        }
        Err(e) => {
            warnings.push(format!("sensitivity not computed: {e}"));
            return Ok(None);
        }
    };
    let method = if space.independent() {
        Method::Sobol
    } else {
        Method::Shapley
    };
    let settings = Settings {
        method,
        samples: match method {
            Method::Sobol => samples.max(16).next_power_of_two(),
            _ => samples.max(2),
        },
        bootstrap: 999,
        seed: c.seed,
        trajectories: 0,
        levels: 4,
        permutations: 24,
        outer: 1,
        inner: 3,
    };
    let design = Design::new(&space, &settings).map_err(|e| CampaignError::Input(e.to_string()))?;
    let p = crate::config::build(&src)?;
    let stages = p.stages.len() + 1;
    let cases = design.cases();
    let header = sweep::header(&cases, stages);
    let figures: Vec<(String, usize)> = crate::figures::peak_load_columns(stages)
        .into_iter()
        .filter_map(|name| header.iter().position(|h| *h == name).map(|i| (name, i)))
        .collect();
    let total = design.runs.len();
    let mut cells = vec![vec![]; total];
    let mut done = 0;
    progress("sensitivity runs", 0, total);
    crate::sensitivity::run_cells(
        &src,
        &cases,
        0..total,
        stages,
        |i, row| -> Result<(), CampaignError> {
            cells[i] = row;
            done += 1;
            progress("sensitivity runs", done, total);
            Ok(())
        },
    )?;
    Ok(Some(design.study(&header, &cells, &figures)))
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
    // In SI: the campaign reads its table back by the SI names.
    let shown = sweep::Columns::new(&header, cases.columns.len(), crate::units::System::Si);
    let mut sink =
        Sink::create(out, &shown, &SweepId::new(&src, &cases)).map_err(|e| io(out, e))?;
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
        if !crate::summary::Status::cell_is_ok(&r[status]) {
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
        "sensitivity": o.sensitivity.as_ref().map(|s| s.json()),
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
