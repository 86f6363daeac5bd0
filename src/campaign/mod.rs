//! `chutesim campaign`: a test campaign reduced to dispersions and design loads.
//!
//! 1. Every test is fitted (`fit`, likelihood objective, in parallel); a test that does
//!    not converge or does not explain its log stays in `estimates.csv`, flagged, and
//!    out of the dispersions. The fits are kept in `fits.json`, keyed by the digests of
//!    everything they depend on, and reused by a later run of the same campaign.
//! 2. Each free parameter's dispersion is fitted (`dispersion`): the families about a
//!    constant or a trend in a condition, measurement-error aware, chosen by AIC; the
//!    parameters' correlation is carried by a Gaussian copula when enough tests inform
//!    all of them. `dispersions.toml` holds them as `[[sweep.random]]` blocks.
//! 3. The Monte Carlo flies them with the sweep's machinery (`montecarlo.csv`), the
//!    draws read back from `dispersions.toml` itself.
//! 4. `loads` gives each stage's and member's percentiles and the tolerance bound;
//!    `loads.json`, `loads.txt`, `exceedance.svg`, `dispersions.svg`.
//!
//! Everything the campaign read is copied into `DIR/inputs/` with its sha256 in
//! `DIR/manifest.json`; `chutesim campaign DIR/inputs/campaign.toml` repeats it.

pub mod dispersion;
pub mod file;
mod fits;
pub mod loads;
mod mle;
mod montecarlo;
mod output;
mod plot;

use crate::config::ConfigError;
use dispersion::{Fitted, Limit, Location, Sample};
pub use file::Campaign;
pub use fits::fit_tests;
use fits::{fits_key, FitsFile};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a campaign stopped: bad input (exit 2) or a file that could not be written (1).
#[derive(Debug, Clone, thiserror::Error)]
pub enum CampaignError {
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Io(String),
    /// The input file, an override or a test's input (its file, line and field).
    #[error(transparent)]
    Config(#[from] ConfigError),
}

impl crate::error::HasKind for CampaignError {
    fn kind(&self) -> crate::error::Kind {
        match self {
            CampaignError::Input(_) => crate::error::Kind::Input,
            CampaignError::Io(_) => crate::error::Kind::Failed,
            CampaignError::Config(_) => crate::error::Kind::Input,
        }
    }
}

pub(crate) fn io(what: &Path, e: impl std::fmt::Display) -> CampaignError {
    CampaignError::Io(format!("{}: {e}", what.display()))
}

/// One parameter of one test's fit.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ParamEstimate {
    pub path: String,
    pub value_si: f64,
    /// The 95 % profile interval's ends (the bounds where not resolved).
    pub lo_si: f64,
    pub hi_si: f64,
    pub informed: bool,
    pub at_bound: bool,
    pub interval: String,
}

/// One test's fit.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TestEstimate {
    pub name: String,
    pub log: String,
    /// The test's own settings, as written, and their SI values where numeric.
    pub conditions: Vec<(String, String)>,
    pub condition_si: BTreeMap<String, f64>,
    pub params: Vec<ParamEstimate>,
    pub converged: bool,
    pub explains_log: bool,
    pub explains_reason: String,
    pub objective: f64,
    pub offset_s: f64,
    pub noise_order: usize,
    pub evaluations: usize,
    pub wall_time_s: f64,
    pub warnings: Vec<String>,
}

impl TestEstimate {
    /// Whether the fit may enter the dispersions.
    pub fn usable(&self) -> bool {
        self.converged && self.explains_log
    }
}

/// One parameter's dispersion and the tests behind it.
#[derive(Debug, Clone, Serialize)]
pub struct ParamDispersion {
    pub path: String,
    pub location: Location,
    pub condition: Option<String>,
    pub fitted: Fitted,
    pub tests: Vec<String>,
    /// Tests left out, with why.
    pub excluded: Vec<(String, String)>,
    /// The estimates used: (condition SI, value SI, interval SI); a censored one's
    /// value is its limit (`sample.lim` says which).
    pub points: Vec<(f64, f64, [f64; 2])>,
    pub unit: String,
    /// The SI unit of the trend's condition ("" for a ratio or without a trend), from the
    /// unit its tests set it in.
    #[serde(skip)]
    pub condition_unit: String,
    /// The fit's bounds (SI): the Monte Carlo's draws are truncated to them.
    pub bounds_si: [f64; 2],
    /// What the dispersion was fitted to (in the order of `tests`).
    #[serde(skip)]
    pub sample: Sample,
}

/// The parameters' dependence.
#[derive(Debug, Clone, Serialize)]
pub struct Dependence {
    /// Carried into the Monte Carlo (a copula) or assumed independent.
    pub carried: bool,
    pub reason: String,
    pub tests: usize,
    /// Correlation of the normal scores, with 95 % intervals (Fisher's z).
    pub correlation: Vec<Vec<f64>>,
    pub ci95: Vec<Vec<[f64; 2]>>,
}

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    pub out: PathBuf,
    /// Fit again even where `fits.json` holds the same campaign's fits.
    pub refit: bool,
    /// Replaces the campaign's Monte Carlo case count.
    pub cases: Option<usize>,
    /// Fly only slice (I, N) of the Monte Carlo (1-based), into
    /// `montecarlo-shard-I-of-N.csv`, the fits reused from `fits.json`.
    pub shard: Option<(usize, usize)>,
    /// Stop after the dispersions (the fits and `dispersions.toml`: what the shards of a
    /// job array need first).
    pub no_monte_carlo: bool,
    /// Rows of the sensitivity study of the stages' loads after the Monte Carlo (0:
    /// none).
    pub sensitivity_samples: usize,
    pub command_line: String,
}

/// What a campaign came to.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub estimates: Vec<TestEstimate>,
    pub dispersions: Vec<ParamDispersion>,
    pub dependence: Dependence,
    /// The loads (None: a shard's run, or `no_monte_carlo`).
    pub loads: Option<montecarlo::Loads>,
    /// What the Monte Carlo did, in words.
    pub monte_carlo: String,
    pub warnings: Vec<String>,
    pub reused_fits: bool,
    pub fit_time_s: f64,
    pub mc_time_s: f64,
    /// What drives each stage's load (`montecarlo::sensitivity`), when computed.
    pub sensitivity: Option<crate::sensitivity::output::Study>,
}

/// Correlations are carried when this many tests inform every parameter.
pub const MIN_CORRELATION_TESTS: usize = 10;

/// z of a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

/// Each free parameter's dispersion from the estimates.
pub fn disperse(
    c: &Campaign,
    est: &[TestEstimate],
    warnings: &mut Vec<String>,
) -> Result<Vec<ParamDispersion>, CampaignError> {
    let mut out = vec![];
    for (j, f) in c.frees.iter().enumerate() {
        let (mut x, mut s, mut s_log, mut cs, mut lim) = (vec![], vec![], vec![], vec![], vec![]);
        let (mut names, mut excluded, mut points) = (vec![], vec![], vec![]);
        for t in est {
            let p = &t.params[j];
            let why = if !t.converged {
                Some("the fit did not converge".to_string())
            } else if !t.explains_log {
                Some(format!(
                    "the fit does not explain its log ({})",
                    t.explains_reason
                ))
            } else if !p.informed
                && !matches!(p.interval.as_str(), "upper limit only" | "lower limit only")
            {
                Some(format!("the log does not inform it ({})", p.interval))
            } else {
                None
            };
            if let Some(w) = why {
                warnings.push(format!("{}: test '{}' left out: {w}", f.path, t.name));
                excluded.push((t.name.clone(), w));
                continue;
            }
            let cond = match &f.condition {
                Some(cp) => *t.condition_si.get(cp).ok_or_else(|| {
                    CampaignError::Input(format!("test '{}': no value of {cp}", t.name))
                })?,
                None => 0.0,
            };
            // A side the log does not resolve: the estimate says only "below" (or
            // "above") the resolved end, and enters the likelihood as censored there.
            let (value, l) = match p.interval.as_str() {
                "upper limit only" if !p.informed => (p.hi_si, Limit::Below(p.hi_si)),
                "lower limit only" if !p.informed => (p.lo_si, Limit::Above(p.lo_si)),
                _ => (p.value_si, Limit::Observed),
            };
            if l != Limit::Observed {
                warnings.push(format!(
                    "{}: test '{}' enters as censored: its log says only that the value lies {} {} ({})",
                    f.path,
                    t.name,
                    if matches!(l, Limit::Below(_)) { "below" } else { "above" },
                    value,
                    p.interval
                ));
            }
            x.push(value);
            s.push((p.hi_si - p.lo_si) / (2.0 * Z95));
            s_log.push(if p.lo_si > 0.0 {
                (p.hi_si.ln() - p.lo_si.ln()) / (2.0 * Z95)
            } else {
                f64::NAN
            });
            cs.push(cond);
            lim.push(l);
            names.push(t.name.clone());
            points.push((cond, value, [p.lo_si, p.hi_si]));
        }
        let observed = lim.iter().filter(|l| **l == Limit::Observed).count();
        if observed < file::MIN_USABLE {
            return Err(CampaignError::Input(c.src.error("test", format!(
                "{observed} usable test(s) resolve {} on both sides ({} more censored, {} left out: {}): the dispersion needs at least {}",
                f.path, x.len() - observed, excluded.len(),
                excluded.iter().map(|(n, w)| format!("{n}: {w}")).collect::<Vec<_>>().join("; "),
                file::MIN_USABLE
            )).to_string()));
        }
        let sample = Sample {
            x,
            s,
            s_log,
            c: cs,
            lim,
        };
        let fitted = dispersion::disperse(
            &sample,
            f.location,
            &f.families,
            c.seed.wrapping_add(j as u64 * 7919),
        );
        if fitted.candidates.is_empty() {
            warnings.push(format!("{}: {}", f.path, fitted.method));
        }
        let free = crate::fit::free::parse(&f.spec, &c.base)
            .map_err(|e| CampaignError::Input(e.to_string()))?;
        let condition_unit = f
            .condition
            .as_ref()
            .and_then(|cp| {
                est.iter()
                    .flat_map(|t| &t.conditions)
                    .find(|(p, _)| p == cp)
                    .and_then(|(_, v)| crate::units::parse_quantity(v.trim_matches('"')).ok())
                    .filter(|q| q.has_unit)
                    .map(|q| q.dim.si_unit())
            })
            .unwrap_or_default();
        out.push(ParamDispersion {
            path: f.path.clone(),
            location: f.location,
            condition: f.condition.clone(),
            condition_unit,
            fitted,
            tests: names,
            excluded,
            points,
            unit: free.si_unit(),
            bounds_si: [free.lo, free.hi],
            sample,
        });
    }
    Ok(out)
}

/// The parameters' correlation (normal scores of the tests that inform all of them).
pub fn dependence(est: &[TestEstimate], disp: &[ParamDispersion]) -> Dependence {
    let p = disp.len();
    let common: Vec<&TestEstimate> = est
        .iter()
        .filter(|t| {
            disp.iter().all(|d| {
                d.tests
                    .iter()
                    .position(|n| *n == t.name)
                    .is_some_and(|i| d.sample.lim[i] == Limit::Observed)
            })
        })
        .collect();
    let n = common.len();
    let identity: Vec<Vec<f64>> = (0..p)
        .map(|a| (0..p).map(|b| f64::from(u8::from(a == b))).collect())
        .collect();
    let none = |reason: String| Dependence {
        carried: false,
        reason,
        tests: n,
        correlation: identity.clone(),
        ci95: vec![vec![[f64::NAN; 2]; p]; p],
    };
    if p < 2 {
        return none("one free parameter".into());
    }
    let scores: Vec<Vec<f64>> = disp
        .iter()
        .map(|d| {
            let k: Vec<usize> = common
                .iter()
                .map(|t| d.tests.iter().position(|n| *n == t.name).expect("common"))
                .collect();
            let s = d.sample.subset(&k);
            dispersion::normal_scores(&d.fitted.model, &s)
        })
        .collect();
    let mut r = identity.clone();
    let mut ci = vec![vec![[1.0, 1.0]; p]; p];
    if n >= 4 {
        for a in 0..p {
            for b in 0..p {
                if a != b {
                    let (rr, c) = dispersion::correlation(&scores[a], &scores[b]);
                    r[a][b] = rr;
                    ci[a][b] = c;
                }
            }
        }
    }
    if n < MIN_CORRELATION_TESTS {
        let mut d = none(format!(
            "{n} tests inform every parameter, fewer than the {MIN_CORRELATION_TESTS} a correlation is carried from: the parameters are assumed independent"
        ));
        if n >= 4 {
            d.correlation = r;
            d.ci95 = ci;
        }
        return d;
    }
    let m = nalgebra::DMatrix::from_fn(p, p, |a, b| r[a][b]);
    if nalgebra::Cholesky::new(m).is_none() {
        return Dependence {
            correlation: r,
            ci95: ci,
            ..none("the estimated correlation matrix is not positive definite: the parameters are assumed independent".into())
        };
    }
    Dependence {
        carried: true,
        reason: format!("estimated from the normal scores of the {n} tests that inform every parameter; carried by a Gaussian copula"),
        tests: n,
        correlation: r,
        ci95: ci,
    }
}

/// Runs the whole campaign into `opts.out`. `progress(stage, done, total)` reports
/// the tests fitted and the cases flown.
pub fn run(
    c: &Campaign,
    opts: &RunOptions,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
) -> Result<Outcome, CampaignError> {
    let dir = &opts.out;
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    output::copy_inputs(c, dir, &opts.command_line)?;
    let mut warnings = vec![];
    let t0 = std::time::Instant::now();
    let key = fits_key(c)?;
    let fits_path = dir.join("fits.json");
    let cached = if opts.refit {
        None
    } else {
        std::fs::read_to_string(&fits_path)
            .ok()
            .and_then(|t| serde_json::from_str::<FitsFile>(&t).ok())
            .filter(|f| f.key == key)
    };
    let reused = cached.is_some();
    if opts.shard.is_some() && !reused {
        return Err(CampaignError::Input(format!(
            "--shard: {} holds no fits of this campaign; fit first (once, not in every task): chutesim campaign {} --out {} --no-monte-carlo",
            fits_path.display(),
            c.path.display(),
            dir.display()
        )));
    }
    let estimates = match cached {
        Some(f) => f.tests,
        None => {
            let n = c.tests.len();
            let count = std::sync::atomic::AtomicUsize::new(0);
            progress("tests fitted", 0, n);
            let est = fit_tests(c, &|| {
                let k = count.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress("tests fitted", k, n);
            })?;
            let text = serde_json::to_string_pretty(&FitsFile {
                key,
                tests: est.clone(),
            })
            .map_err(|e| io(&fits_path, e))?;
            std::fs::write(&fits_path, text).map_err(|e| io(&fits_path, e))?;
            est
        }
    };
    let fit_time_s = t0.elapsed().as_secs_f64();
    // The fits' warnings, each once with the tests it came from.
    let mut seen: Vec<(String, Vec<String>)> = vec![];
    for t in &estimates {
        for w in &t.warnings {
            match seen.iter_mut().find(|(x, _)| x == w) {
                Some((_, names)) => names.push(t.name.clone()),
                None => seen.push((w.clone(), vec![t.name.clone()])),
            }
        }
    }
    for (w, names) in seen {
        warnings.push(format!(
            "test{} {}: {w}",
            if names.len() > 1 { "s" } else { "" },
            names.join(", ")
        ));
    }
    let disp = match disperse(c, &estimates, &mut warnings) {
        Ok(d) => d,
        Err(e) => {
            // The table is written whatever the dispersions come to.
            output::write_estimates(c, &estimates, &[], &dir.join("estimates.csv"))?;
            return Err(e);
        }
    };
    output::write_estimates(c, &estimates, &disp, &dir.join("estimates.csv"))?;
    let dep = dependence(&estimates, &disp);
    if !dep.carried && disp.len() > 1 {
        warnings.push(dep.reason.clone());
    }
    let disp_path = dir.join("dispersions.toml");
    output::write_dispersions(c, &disp, &dep, &disp_path)?;
    let t1 = std::time::Instant::now();
    let cases = opts.cases.unwrap_or(c.cases);
    let table = dir.join("montecarlo.csv");
    let (loads, said) = if opts.no_monte_carlo {
        (None, "not flown (--no-monte-carlo)".to_string())
    } else if let Some((i, n)) = opts.shard {
        let r = (cases * (i - 1) / n)..(cases * i / n);
        let out = dir.join(format!("montecarlo-shard-{i}-of-{n}.csv"));
        let said = format!(
            "shard {i} of {n}: cases {}..{} -> {}",
            r.start,
            r.end,
            out.display()
        );
        montecarlo::fly(c, &disp_path, cases, r, &out, progress)?;
        (None, said)
    } else {
        // A complete set of this Monte Carlo's shards is merged rather than flown again.
        let said = match complete_shards(c, &disp_path, cases, dir)? {
            Some(files) => {
                let notes = crate::sweep::merge(&files, &table).map_err(|e| io(&table, e))?;
                warnings.extend(notes.into_iter().filter(|n| n.starts_with("warning")));
                format!("merged from {} shards", files.len())
            }
            None => {
                montecarlo::fly(c, &disp_path, cases, 0..cases, &table, progress)?;
                format!("{cases} cases flown")
            }
        };
        (
            Some(montecarlo::loads_from_table(c, &table, &mut warnings)?),
            said,
        )
    };
    let mc_time_s = t1.elapsed().as_secs_f64();
    let sensitivity = if loads.is_some() && opts.sensitivity_samples > 0 {
        montecarlo::sensitivity(
            c,
            &disp_path,
            opts.sensitivity_samples,
            &mut warnings,
            progress,
        )?
    } else {
        None
    };
    plot::dispersions(&disp, &dir.join("dispersions.svg"))?;
    if let Some(l) = &loads {
        plot::exceedance(l, &dir.join("exceedance.svg"))?;
    }
    let outcome = Outcome {
        estimates,
        dispersions: disp,
        dependence: dep,
        loads,
        monte_carlo: said,
        warnings,
        reused_fits: reused,
        fit_time_s,
        mc_time_s,
        sensitivity,
    };
    if outcome.loads.is_none() {
        return Ok(outcome);
    }
    montecarlo::write_loads(c, &outcome, dir)?;
    Ok(outcome)
}

/// The shard tables `montecarlo-shard-I-of-N.csv` in `dir` that make up this Monte
/// Carlo (every I of one N, each of this campaign's sweep identity), if there are.
fn complete_shards(
    c: &Campaign,
    disp_path: &Path,
    cases: usize,
    dir: &Path,
) -> Result<Option<Vec<PathBuf>>, CampaignError> {
    let mut by_n: BTreeMap<usize, Vec<(usize, PathBuf)>> = BTreeMap::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Ok(None);
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name
            .strip_prefix("montecarlo-shard-")
            .and_then(|r| r.strip_suffix(".csv"))
        else {
            continue;
        };
        if let Some((i, n)) = rest.split_once("-of-") {
            if let (Ok(i), Ok(n)) = (i.parse::<usize>(), n.parse::<usize>()) {
                by_n.entry(n).or_default().push((i, e.path()));
            }
        }
    }
    let id = montecarlo::identity(c, disp_path, cases)?;
    for (n, mut files) in by_n.into_iter().rev() {
        files.sort();
        if files.len() != n || files.iter().enumerate().any(|(k, f)| f.0 != k + 1) {
            continue;
        }
        // Of this Monte Carlo: the identity cells end the first row.
        let same = files.iter().all(|(_, f)| {
            csv::Reader::from_path(f)
                .ok()
                .and_then(|mut r| r.records().next().and_then(|x| x.ok()))
                .is_some_and(|row| {
                    let cells: Vec<&str> = row.iter().collect();
                    cells.len() >= id.len()
                        && cells[cells.len() - id.len()..]
                            .iter()
                            .zip(&id)
                            .all(|(a, b)| a == b)
                })
        });
        if same {
            return Ok(Some(files.into_iter().map(|f| f.1).collect()));
        }
    }
    Ok(None)
}

/// The loads and dispersions as a table (what `loads.txt` holds).
pub fn output_text(c: &Campaign, o: &Outcome) -> String {
    let mut t = montecarlo::text(c, o);
    if let Some(s) = &o.sensitivity {
        t.push_str("\nwhat drives each stage's load (docs/sensitivity.md): ");
        t.push_str(&s.text());
    }
    t
}
