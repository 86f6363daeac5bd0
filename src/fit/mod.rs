//! `chutesim fit`: the inputs that explain a flight log. Free parameters (`--free
//! PATH=LO..HI`) are varied within their bounds; each trial simulates without recording.
//!
//! The default objective is the likelihood of the log's own samples (`likelihood`):
//! the run evaluated at the log's sample times shifted by a fitted clock offset, the
//! log's noise an autoregressive process whose order is chosen by BIC. The search is
//! global (`search`: a space-filling design sized to the parameters, then Nelder-Mead
//! from the best distinct design points), the intervals are profile-likelihood
//! intervals (`profile`), the offsets' from the curvature at the optimum, and the
//! verdict (`verdict`) tests the residuals against the noise the log shows before the
//! run starts. `replay compare`'s metrics (`nrmse`, `iso18571`, `peaks`) can be
//! minimised instead; they have no noise model, so they give no interval.
//! Several logs (`--case`) share the parameters: their deviances add.

mod curvature;
pub mod free;
pub mod likelihood;
mod polish;
pub mod profile;
mod result;
pub mod search;
mod setup;
pub mod verdict;

use crate::compare::log::FlightLog;
use crate::compare::report::{compare_with_log, read_log, CompareOptions, PolarityChoice, Report};
use crate::compare::{phase_windows, Polarity, SignalRecorder, SimSignal};
use crate::config::{self, Source};
use crate::sim;
pub use free::Free;
use likelihood::{select_order, CaseData, Curve, MAX_ORDER};
use rayon::prelude::*;
pub use result::{CaseOut, FitResult, ObjectiveOut, ParamOut};
pub use search::{Settings, BAD_POINT};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A fit that cannot be set up or finished; `code` is the exit code (2 bad input, 1 a
/// file that could not be written).
#[derive(Debug, Clone, thiserror::Error)]
#[error("{message}")]
pub struct FitError {
    pub message: String,
    pub code: u8,
}

impl FitError {
    pub fn input(m: impl Into<String>) -> FitError {
        FitError {
            message: m.into(),
            code: 2,
        }
    }
}

/// What is minimised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Minus twice the log-likelihood of the log's samples (noise: AR by BIC), the clock
    /// offset fitted; gives intervals.
    Likelihood,
    /// RMSE over the peak of |measured|, over the aligned window (replay's `nrmse`).
    Nrmse,
    /// 1 - the ISO/TS 18571 overall rating R.
    Iso18571,
    /// Root mean square, over the phases in the window, of the relative difference of
    /// the peaks and of the difference of their times over the phase's length.
    Peaks,
}

/// Which part of the run is compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PhaseChoice {
    /// First motion to full extension.
    Snatch,
    /// Full extension to the last disreef.
    Reefed,
    /// The last disreef to the end.
    FullOpen,
    /// The whole run (or `--window`).
    All,
}

/// One log and the overrides that hold for it alone.
#[derive(Debug, Clone)]
pub struct Case {
    pub log: PathBuf,
    pub sets: Vec<String>,
    src: Source,
    raw: FlightLog,
}

/// How a trial of one case is aligned by replay's comparison (the metric objectives):
/// the sign, and the offset its search starts from (None: aligned as replay aligns).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Hold {
    polarity: PolarityChoice,
    seed_s: Option<f64>,
}

/// Half-width of the clock offset's search around the start's alignment, s (a parameter
/// moves the run's timing by milliseconds; a wide search could lock on another feature
/// of the log). `--search` narrows it.
pub const TRIAL_SEARCH_S: f64 = 0.1;

/// Integrator tolerances of the fit's runs: tighter than the shipped inputs' (1e-8 /
/// 1e-9), so that the objective is smooth in the parameters at the scale of its
/// intervals (docs/fit.md, "Smoothness"). An input with tighter ones keeps its own.
pub const FIT_RTOL: f64 = 1e-9;
pub const FIT_ATOL: f64 = 1e-10;

/// Nelder-Mead's spread tolerance before Levenberg-Marquardt takes over (deviance: far
/// above the objective's roughness, far below the differences between basins).
pub const NM_TOLERANCE: f64 = 0.5;

/// A fit problem: free parameters, cases, how they are compared.
#[derive(Debug, Clone)]
pub struct Problem {
    pub frees: Vec<Free>,
    pub cases: Vec<Case>,
    pub compare: CompareOptions,
    pub objective: Objective,
    pub phase: PhaseChoice,
    /// Integrator tolerances (rtol, atol) of the fit's runs (`FIT_RTOL`, `FIT_ATOL`; an
    /// input with tighter ones keeps its own).
    pub tolerances: (f64, f64),
}

/// The result of one case at one point, as replay compares it.
#[derive(Debug, Clone)]
pub struct CaseRun {
    pub sim: SimSignal,
    pub report: Report,
    pub objective: f64,
}

/// One simulated run of a case, as the likelihood needs it.
#[derive(Debug, Clone)]
pub struct Simulated {
    pub sim: SimSignal,
    pub curve: Curve,
    /// The flight-path angle (t, gamma), for replay's gravity restoration.
    pub path: (Vec<f64>, Vec<f64>),
}

impl Problem {
    /// Sets up a fit: the input (`base`, overrides applied), `--free` specs, and the
    /// cases (log, its own overrides); the logs are read once here.
    pub fn new(
        base: &Source,
        free_specs: &[String],
        cases: &[(PathBuf, Vec<String>)],
        compare: CompareOptions,
        objective: Objective,
        phase: PhaseChoice,
    ) -> Result<Problem, FitError> {
        if free_specs.is_empty() {
            return Err(FitError::input(
                "nothing to fit: give at least one --free 'PATH=LO..HI'",
            ));
        }
        if cases.is_empty() {
            return Err(FitError::input("no log: give LOG.csv or --case LOG.csv"));
        }
        if phase != PhaseChoice::All && compare.window.is_some() {
            return Err(FitError::input(
                "--window and --phase both choose the compared part of the run: give one",
            ));
        }
        let mut frees: Vec<Free> = vec![];
        for s in free_specs {
            let f = free::parse(s, base)?;
            if frees.iter().any(|g| g.path == f.path) {
                return Err(FitError::input(format!(
                    "--free {s}: '{}' is already free",
                    f.path
                )));
            }
            frees.push(f);
        }
        let mut out = vec![];
        for (log, sets) in cases {
            let mut src = base.clone();
            for s in sets {
                src.set(s)
                    .map_err(|e| FitError::input(format!("--case {}: {e}", log.display())))?;
                if let Some(f) = frees
                    .iter()
                    .find(|f| s.split('=').next().map(str::trim) == Some(&f.path))
                {
                    return Err(FitError::input(format!(
                        "--case {}: --set {s} sets '{}', which is free",
                        log.display(),
                        f.path
                    )));
                }
            }
            config::build(&src)
                .map_err(|e| FitError::input(format!("--case {}: {e}", log.display())))?;
            let mut o = compare.clone();
            o.log = log.clone();
            let raw = read_log(&o, true).map_err(|e| FitError::input(e.message))?;
            out.push(Case {
                log: log.clone(),
                sets: sets.clone(),
                src,
                raw,
            });
        }
        Ok(Problem {
            frees,
            cases: out,
            compare,
            objective,
            phase,
            tolerances: (FIT_RTOL, FIT_ATOL),
        })
    }

    /// The input of case `k` at `theta` (SI values of the free parameters).
    pub fn source_at(&self, k: usize, theta: &[f64]) -> Result<Source, String> {
        let mut s = self.cases[k].src.clone();
        for (f, v) in self.frees.iter().zip(theta) {
            s.set(&f.assignment(*v)).map_err(|e| e.to_string())?;
        }
        Ok(s)
    }

    /// Simulates case `k` at `theta` without recording, at the fit's tolerances: the
    /// accelerometer signal and the curve the log should read (gravity along the path
    /// taken out for a log that had it removed).
    pub fn simulate(&self, k: usize, theta: &[f64]) -> Result<Simulated, String> {
        self.simulate_at(k, theta, Some(self.tolerances))
    }

    /// `simulate` at the tolerances `tol` (None: the input's own).
    fn simulate_at(
        &self,
        k: usize,
        theta: &[f64],
        tol: Option<(f64, f64)>,
    ) -> Result<Simulated, String> {
        let s = self.source_at(k, theta)?;
        let mut p = config::build(&s).map_err(|e| e.to_string())?;
        if let Some((rtol, atol)) = tol {
            p.rtol = p.rtol.min(rtol);
            p.atol = p.atol.min(atol);
        }
        let mut rec = SignalRecorder::default();
        let out = sim::run(&p, &mut rec, None);
        if let Some(e) = out.error {
            return Err(format!("the run failed: {e}"));
        }
        let (sim, (tg, gamma)) = rec.into_signal();
        let v: Vec<f64> = if self.compare.gravity_removed {
            sim.v.iter().zip(&gamma).map(|(v, g)| v - g.sin()).collect()
        } else {
            sim.v.clone()
        };
        Ok(Simulated {
            curve: Curve::new(tg.clone(), v),
            sim,
            path: (tg, gamma),
        })
    }

    /// The compared window of a run, by `--phase` (None: the whole run).
    fn window(&self, sim: &SimSignal) -> Result<Option<(f64, f64)>, String> {
        let w = phase_windows(sim);
        let pick = |pred: &dyn Fn(&str) -> bool, what: &str| {
            let sel: Vec<_> = w.iter().filter(|x| pred(&x.0)).collect();
            match (sel.first(), sel.last()) {
                (Some(a), Some(b)) => Ok(Some((a.1, b.2))),
                _ => Err(format!("the run has no {what} phase")),
            }
        };
        match self.phase {
            PhaseChoice::All => Ok(self.compare.window),
            PhaseChoice::Snatch => pick(&|n| n == "snatch", "snatch"),
            PhaseChoice::Reefed => pick(&|n| n.starts_with("reefed stage"), "reefed"),
            PhaseChoice::FullOpen => pick(&|n| n == "full open", "full-open"),
        }
    }

    /// Runs case `k` at `theta` and compares it as replay does (alignment searched near
    /// `hold`'s seed, or as replay aligns when it has none).
    fn run_case(&self, k: usize, theta: &[f64], hold: &Hold) -> Result<CaseRun, String> {
        let s = self.simulate(k, theta)?;
        self.compare_run(k, s.sim, s.path, hold)
    }

    fn compare_run(
        &self,
        k: usize,
        sim: SimSignal,
        path: (Vec<f64>, Vec<f64>),
        hold: &Hold,
    ) -> Result<CaseRun, String> {
        let mut o = self.compare.clone();
        o.log = self.cases[k].log.clone();
        o.polarity = hold.polarity;
        match hold.seed_s {
            None => o.window = self.compare.window,
            Some(seed) => {
                o.window = self.window(&sim)?;
                o.seed_offset_s = Some(seed);
                o.search_s = TRIAL_SEARCH_S.min(self.compare.search_s);
            }
        }
        let path = o.gravity_removed.then_some(path);
        let report =
            compare_with_log(&o, sim.clone(), path, &self.cases[k].raw).map_err(|e| e.message)?;
        let objective = self.score(&report);
        if !objective.is_finite() {
            return Err("the objective is not a number (a flat curve?)".into());
        }
        Ok(CaseRun {
            sim,
            report,
            objective,
        })
    }

    /// A metric objective of one comparison.
    fn score(&self, r: &Report) -> f64 {
        match self.objective {
            Objective::Likelihood | Objective::Nrmse => r.metrics.nrmse,
            Objective::Iso18571 => 1.0 - r.metrics.iso18571.R,
            Objective::Peaks => {
                let terms: Vec<f64> = r
                    .peaks
                    .iter()
                    .filter(|p| {
                        p.relative_difference.is_finite() && p.time_difference_s.is_finite()
                    })
                    .map(|p| {
                        let len = (p.t1_s - p.t0_s).max(1e-9);
                        p.relative_difference.powi(2) + (p.time_difference_s / len).powi(2)
                    })
                    .collect();
                if terms.is_empty() {
                    f64::NAN
                } else {
                    (terms.iter().sum::<f64>() / terms.len() as f64).sqrt()
                }
            }
        }
    }

    pub(crate) fn theta_of(&self, u: &[f64]) -> Vec<f64> {
        self.frees
            .iter()
            .zip(u)
            .map(|(f, &x)| f.lo + (f.hi - f.lo) * x.clamp(0.0, 1.0))
            .collect()
    }

    pub(crate) fn u_of(&self, theta: &[f64]) -> Vec<f64> {
        self.frees
            .iter()
            .zip(theta)
            .map(|(f, &x)| (x - f.lo) / (f.hi - f.lo))
            .collect()
    }
}

/// The likelihood's state: each case's data and noise order.
#[derive(Debug, Clone)]
pub(crate) struct Lik {
    pub data: Vec<CaseData>,
    pub orders: Vec<usize>,
    /// Integrator tolerances of the runs (None: the input's own, for the design, where
    /// the objective's differences are far above the roughness they leave).
    pub tolerances: Option<(f64, f64)>,
}

/// A point evaluated by the likelihood: total deviance, each case's offset and deviance.
#[derive(Debug, Clone)]
pub(crate) struct LikPoint {
    pub deviance: f64,
    pub offsets: Vec<f64>,
    pub runs: Vec<Simulated>,
}

impl Problem {
    /// The likelihood at `theta`: each case simulated, its offset profiled.
    pub(crate) fn likelihood(&self, lik: &Lik, theta: &[f64]) -> Result<LikPoint, String> {
        let per: Vec<Result<(f64, f64, Simulated), String>> = (0..self.cases.len())
            .into_par_iter()
            .map(|k| {
                let s = self
                    .simulate_at(k, theta, lik.tolerances)
                    .map_err(|e| format!("{}: {e}", self.cases[k].log.display()))?;
                let (off, dev) = lik.data[k].best_offset(&s.curve, lik.orders[k]);
                Ok((off, dev, s))
            })
            .collect();
        let mut out = LikPoint {
            deviance: 0.0,
            offsets: vec![],
            runs: vec![],
        };
        for r in per {
            let (off, dev, s) = r?;
            out.deviance += dev;
            out.offsets.push(off);
            out.runs.push(s);
        }
        Ok(out)
    }

    /// The metric objective at `theta` (root mean square over the cases).
    fn metric(&self, holds: &[Hold], theta: &[f64]) -> Result<(f64, Vec<CaseRun>), String> {
        let runs: Vec<Result<CaseRun, String>> = (0..self.cases.len())
            .into_par_iter()
            .map(|k| {
                self.run_case(k, theta, &holds[k])
                    .map_err(|e| format!("{}: {e}", self.cases[k].log.display()))
            })
            .collect();
        let runs: Vec<CaseRun> = runs.into_iter().collect::<Result<_, _>>()?;
        let ms = runs.iter().map(|r| r.objective.powi(2)).sum::<f64>() / runs.len() as f64;
        Ok((ms.sqrt(), runs))
    }

    /// Runs the fit. `progress(evaluations, best objective)` is called after each
    /// evaluation (from any thread).
    pub fn fit(
        &self,
        settings: &Settings,
        progress: &(dyn Fn(usize, f64) + Sync),
    ) -> Result<FitResult, FitError> {
        let t_wall = std::time::Instant::now();
        let p = self.frees.len();
        let start: Vec<f64> = self.frees.iter().map(|f| f.start).collect();
        let mut warnings: Vec<String> = self
            .frees
            .iter()
            .filter_map(|f| f.start_note.clone())
            .collect();
        let mut notes: Vec<String> = vec![];
        // The start, aligned as replay aligns (its sign and offset seed everything after).
        let auto: Vec<Hold> = vec![
            Hold {
                polarity: self.compare.polarity,
                seed_s: None
            };
            self.cases.len()
        ];
        let (_, aligned) = self.metric(&auto, &start).map_err(|e| {
            FitError::input(format!(
                "the run at the start point cannot be compared: {e}"
            ))
        })?;
        let holds: Vec<Hold> = aligned
            .iter()
            .zip(&self.cases)
            .map(|(r, c)| {
                if let Some(a) = &r.report.alignment.advice {
                    warnings.push(format!("{}: at the start point {a}", c.log.display()));
                }
                Hold {
                    polarity: match r.report.alignment.polarity {
                        Polarity::Inverted => PolarityChoice::Inverted,
                        Polarity::AsLogged => PolarityChoice::AsLogged,
                    },
                    seed_s: Some(r.report.alignment.offset_s),
                }
            })
            .collect();
        for (r, c) in aligned.iter().zip(&self.cases) {
            if let Some(seed) = &r.report.alignment.seed {
                notes.push(format!("{}: aligned from {seed}", c.log.display()));
            }
        }
        let evaluations = AtomicUsize::new(0);
        let failed = AtomicUsize::new(0);
        let best_seen = std::sync::Mutex::new(f64::INFINITY);
        let tick = |f: f64| {
            let n = evaluations.fetch_add(1, Ordering::Relaxed) + 1;
            let mut b = best_seen.lock().expect("best");
            if f < *b {
                *b = f;
            }
            progress(n, *b);
        };
        let likelihood = self.objective == Objective::Likelihood;

        // The likelihood's data from the start run and its alignment.
        let start_sims: Vec<Simulated> = (0..self.cases.len())
            .map(|k| self.simulate(k, &start))
            .collect::<Result<_, _>>()
            .map_err(|e| FitError::input(format!("the run at the start point failed: {e}")))?;
        let mut lik = self
            .prepare(
                &start_sims,
                &aligned
                    .iter()
                    .map(|r| r.report.alignment.offset_s)
                    .collect::<Vec<_>>(),
                &holds,
                None,
            )
            .map_err(FitError::input)?;

        // The objective on the unit box.
        let objective_at = |lik: &Lik, u: &[f64]| -> f64 {
            let theta = self.theta_of(u);
            let f = if likelihood {
                self.likelihood(lik, &theta).map(|x| x.deviance)
            } else {
                self.metric(&holds, &theta).map(|x| x.0)
            };
            let f = match f {
                Ok(f) if f.is_finite() => f,
                _ => {
                    failed.fetch_add(1, Ordering::Relaxed);
                    BAD_POINT
                }
            };
            tick(f);
            f
        };

        // 1. The design: white noise, offsets searched in the start's window, the
        // input's own tolerances.
        lik.tolerances = None;
        let n_design = search::design_size(p, settings);
        let mut pts = search::design(p, n_design, settings.seed);
        let u_start = self.u_of(&start);
        pts.push(u_start.clone());
        let f_design = {
            let g = |u: &[f64]| objective_at(&lik, u);
            let cost = search::Cost::new(&g);
            cost.eval_many(&pts)
        };
        // (The design's value at the start is on other data: the start is scored again at the end.)
        let mut stages: Vec<(String, usize)> = vec![];
        let mark = |name: &str, stages: &mut Vec<(String, usize)>| {
            let now = evaluations.load(Ordering::Relaxed);
            let before: usize = stages.iter().map(|x| x.1).sum();
            stages.push((name.to_string(), now - before));
        };
        mark("design", &mut stages);
        let i_best = (0..pts.len())
            .min_by(|&a, &b| f_design[a].total_cmp(&f_design[b]))
            .expect("design");
        if f_design[i_best] >= BAD_POINT {
            return Err(FitError::input(
                "no run of the design could be compared with the log",
            ));
        }

        // 2. Re-centred on the best design point: its window and offsets; the noise's
        // order by BIC on its residuals.
        if likelihood {
            let at = self
                .likelihood(&lik, &self.theta_of(&pts[i_best]))
                .map_err(FitError::input)?;
            lik = self
                .prepare(&at.runs, &at.offsets, &holds, Some(&lik))
                .map_err(FitError::input)?;
            lik.orders = self.orders_at(&lik, &at);
        }
        lik.tolerances = Some(self.tolerances);

        // 3. Local searches from the best distinct design points (the best few re-scored
        // on the re-centred data).
        let g = |u: &[f64]| objective_at(&lik, u);
        let cost = search::Cost::new(&g);
        let firsts = search::distinct_starts(&pts, &f_design, 2 * search::STARTS + 2);
        let cand: Vec<Vec<f64>> = firsts.iter().map(|&i| pts[i].clone()).collect();
        let f_now = cost.eval_many(&cand);
        let pts = cand;
        let starts = search::distinct_starts(&pts, &f_now, search::STARTS);
        // Nelder-Mead, then (the likelihood) Levenberg-Marquardt to the optimum.
        let count = |n: usize| {
            for _ in 0..n {
                tick(f64::INFINITY);
            }
        };
        let local = |cost: &search::Cost,
                     lik: &Lik,
                     u0: &[f64],
                     step: f64|
         -> Result<search::Local, FitError> {
            if !likelihood {
                return search::nelder_mead(cost, u0, step, settings.tolerance, settings.max_iter);
            }
            let nm = search::nelder_mead(
                cost,
                u0,
                step,
                settings.tolerance.max(NM_TOLERANCE),
                settings.max_iter,
            )?;
            if nm.flat {
                return Ok(nm);
            }
            let g = |u: &[f64]| objective_at(lik, u);
            let lm = polish::polish(
                self,
                lik,
                &nm.u,
                &g,
                &count,
                settings.tolerance,
                settings.max_iter as usize,
                &[],
            );
            Ok(search::Local {
                converged: nm.converged && lm.converged,
                first_converged: nm.converged,
                termination: format!("Nelder-Mead {}; {}", nm.termination, lm.termination),
                ..lm
            })
        };
        let mut locals: Vec<search::Local> = vec![];
        for &i in &starts {
            let l = local(&cost, &lik, &pts[i], 0.1)?;
            if l.flat {
                notes.push(format!(
                    "the design point {} lies on a plateau (the objective does not change around it): left for the next start",
                    self.show_point(&self.theta_of(&pts[i]))
                ));
            }
            locals.push(l);
        }
        let mut best = locals
            .iter()
            .filter(|l| !l.flat || locals.iter().all(|m| m.flat))
            .min_by(|a, b| a.f.total_cmp(&b.f))
            .cloned()
            .expect("a start");
        drop(cost);

        mark("local searches", &mut stages);
        // 4. The noise's order again at the optimum; once more from there if it moved.
        if likelihood {
            let at = self
                .likelihood(&lik, &self.theta_of(&best.u))
                .map_err(FitError::input)?;
            let orders = self.orders_at(&lik, &at);
            if orders != lik.orders {
                lik.orders = orders;
                let g = |u: &[f64]| objective_at(&lik, u);
                let lm = polish::polish(
                    self,
                    &lik,
                    &best.u,
                    &g,
                    &count,
                    settings.tolerance,
                    settings.max_iter as usize,
                    &[],
                );
                best = search::Local {
                    converged: best.first_converged && lm.converged,
                    first_converged: best.first_converged,
                    termination: format!(
                        "{}; noise order changed: {}",
                        best.termination, lm.termination
                    ),
                    ..lm
                };
            }
        }

        mark("noise order", &mut stages);
        // 5. Intervals: profiles of the likelihood (restarted once if a profile finds a
        // lower point than the search did).
        let mut profiles: Vec<Option<profile::Profile>> = vec![None; p];
        let mut curv = None;
        if likelihood {
            for attempt in 0..2 {
                let at = self
                    .likelihood(&lik, &self.theta_of(&best.u))
                    .map_err(|e| {
                        FitError::input(format!("the best point does not run again: {e}"))
                    })?;
                let c = curvature::at(self, &lik, &best.u, &at);
                let g = |u: &[f64]| objective_at(&lik, u);
                let ps: Vec<profile::Profile> = (0..p)
                    .into_par_iter()
                    .map(|j| {
                        // The first step out: where a quadratic profile would cross.
                        let step = c.sd_u.get(j).copied().flatten().map_or(0.02, |s| {
                            (profile::threshold_95().sqrt() * s).clamp(1e-3, 0.1)
                        });
                        let (slope, inner_sd) = c.conditional(j);
                        // Two or more others: Levenberg-Marquardt with j held.
                        let held: Vec<bool> = (0..p).map(|i| i == j).collect();
                        let inner = |u0: &[f64]| -> (f64, Vec<f64>) {
                            let l = polish::polish(self, &lik, u0, &g, &count, 0.05, 20, &held);
                            (l.f, l.u)
                        };
                        profile::profile(
                            &g,
                            Some(&inner),
                            j,
                            &best.u,
                            best.f,
                            &profile::ProfileSettings {
                                slope,
                                inner_sd,
                                step,
                                inner_tolerance: 1e-2,
                                inner_iter: 150,
                                inner_xtol: 1e-4,
                                refine: 16,
                                xtol: 2e-4,
                            },
                        )
                    })
                    .collect();
                let lower = ps
                    .iter()
                    .filter_map(|x| x.better.clone())
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                match lower {
                    Some((fb, ub)) if attempt == 0 => {
                        notes.push(format!(
                            "a profile found a lower objective ({fb:.3} below {:.3}) at {}: the search went on from there",
                            best.f,
                            self.show_point(&self.theta_of(&ub))
                        ));
                        let g = |u: &[f64]| objective_at(&lik, u);
                        let cost = search::Cost::new(&g);
                        best = local(&cost, &lik, &ub, 0.02)?;
                    }
                    _ => {
                        profiles = ps.into_iter().map(Some).collect();
                        curv = Some(c);
                        break;
                    }
                }
            }
        }

        mark("profiles", &mut stages);
        // 6. The best point once more: runs, offsets, residuals, verdict; the start's
        // objective on the same footing as the best's (the final data and noise order).
        let f_start = objective_at(&lik, &u_start);
        let theta_best = self.theta_of(&best.u);
        let (_, best_runs) = self
            .metric(&holds, &theta_best)
            .map_err(|e| FitError::input(format!("the best point does not run again: {e}")))?;
        let (_, start_runs) = self
            .metric(&holds, &start)
            .map_err(|e| FitError::input(format!("the start point does not run again: {e}")))?;
        let at = self
            .likelihood(&lik, &theta_best)
            .map_err(|e| FitError::input(format!("the best point does not run again: {e}")))?;
        // For the metric objectives, the offset is replay's.
        let offsets: Vec<f64> = if likelihood {
            at.offsets.clone()
        } else {
            best_runs
                .iter()
                .map(|r| r.report.alignment.offset_s)
                .collect()
        };
        let verdicts: Vec<verdict::CaseVerdict> = (0..self.cases.len())
            .map(|k| {
                let mut buf = vec![];
                let r = lik.data[k].residuals(&at.runs[k].curve, offsets[k], &mut buf);
                let quiet = setup::quiet_range(&lik.data[k], offsets[k], at.runs[k].curve.start());
                verdict::judge(&r, verdict::noise_floor(&lik.data[k], quiet))
            })
            .collect();
        let explains = verdicts.iter().all(|v| v.explains_log);

        let mut parameters = vec![];
        for (j, f) in self.frees.iter().enumerate() {
            let v = theta_best[j];
            let tol = 1e-6 * (f.hi - f.lo);
            let at_bound = v - f.lo < tol || f.hi - v < tol;
            let (ci, resolved, kind, sd) = match &profiles[j] {
                Some(pr) => {
                    let lo = f.lo + (f.hi - f.lo) * pr.lo.u;
                    let hi = f.lo + (f.hi - f.lo) * pr.hi.u;
                    let kind = match (pr.lo.resolved, pr.hi.resolved) {
                        (true, true) => "two-sided",
                        (true, false) => "lower limit only",
                        (false, true) => "upper limit only",
                        (false, false) => "unbounded",
                    };
                    let sd = (pr.lo.resolved && pr.hi.resolved)
                        .then(|| (hi - lo) / (2.0 * profile::threshold_95().sqrt()));
                    (Some([lo, hi]), [pr.lo.resolved, pr.hi.resolved], kind, sd)
                }
                None => (None, [false, false], "not computed", None),
            };
            let informed = resolved[0] && resolved[1];
            if at_bound {
                warnings.push(format!(
                    "{}: the best value {} lies on a bound: the log may want it beyond [{}, {}]",
                    f.path,
                    f.show(v),
                    f.show(f.lo),
                    f.show(f.hi)
                ));
            }
            if likelihood {
                match kind {
                    "lower limit only" => warnings.push(format!(
                        "{}: the log resolves it only from below: above {} (95 %), not resolved up to the bound {}",
                        f.path,
                        f.show(ci.expect("interval")[0]),
                        f.show(f.hi)
                    )),
                    "upper limit only" => warnings.push(format!(
                        "{}: the log resolves it only from above: below {} (95 %), not resolved down to the bound {}",
                        f.path,
                        f.show(ci.expect("interval")[1]),
                        f.show(f.lo)
                    )),
                    "unbounded" => warnings.push(format!(
                        "{}: the log does not inform it: every value in its bounds explains the log as well (95 %)",
                        f.path
                    )),
                    _ => {}
                }
            }
            parameters.push(ParamOut {
                path: f.path.clone(),
                value_si: v,
                unit: f.si_unit(),
                value: f.show(v),
                start_si: f.start,
                bounds_si: [f.lo, f.hi],
                ci95_si: ci,
                ci95_resolved: resolved,
                interval: kind.to_string(),
                sd_si: sd,
                informed,
                at_bound,
            });
        }
        if !likelihood {
            notes.push(format!(
                "no intervals: the {:?} objective has no noise model (--objective likelihood gives them)",
                self.objective
            ));
        }
        let cases = self
            .cases
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let r = &best_runs[k].report;
                let window = lik.data[k].window;
                let off = offsets[k];
                let sd = curv.as_ref().and_then(|c: &curvature::Curvature| c.offset_sd[k]);
                let edge = likelihood
                    && window.1 > window.0
                    && (off - window.0 < 0.5 * lik.data[k].step || window.1 - off < 0.5 * lik.data[k].step);
                if edge {
                    warnings.push(format!(
                        "{}: the clock offset {off:+.6} s lies on the edge of its search window [{:+.6}, {:+.6}] s: the alignment may be wrong (give --offset, or widen --search)",
                        c.log.display(),
                        window.0,
                        window.1
                    ));
                }
                CaseOut {
                    log: c.log.display().to_string(),
                    sets: c.sets.clone(),
                    offset_s: off,
                    offset_sd_s: sd,
                    offset_ci95_s: sd.map(|s| [off - 1.959_963_984_540_054 * s, off + 1.959_963_984_540_054 * s]),
                    offset_window_s: [window.0, window.1],
                    offset_at_bound: edge,
                    polarity: r.alignment.polarity,
                    correlation: r.alignment.correlation,
                    objective_start: start_runs[k].objective,
                    objective_end: best_runs[k].objective,
                    nrmse_end: r.metrics.nrmse,
                    window_s: {
                        let d = &lik.data[k];
                        [d.t[d.idx.start] + off, d.t[d.idx.end - 1] + off]
                    },
                    noise_order: lik.orders[k],
                    verdict: verdicts[k].clone(),
                }
            })
            .collect();
        let converged = best.converged;
        let termination = best.termination.clone();
        if failed.load(Ordering::Relaxed) > 0 {
            warnings.push(format!(
                "{} of {} trial runs failed or could not be compared (taken as bad points)",
                failed.load(Ordering::Relaxed),
                evaluations.load(Ordering::Relaxed)
            ));
        }
        let reason = if explains {
            verdicts
                .iter()
                .map(|v| v.reason.clone())
                .collect::<Vec<_>>()
                .join("; ")
        } else {
            verdicts
                .iter()
                .zip(&self.cases)
                .filter(|(v, _)| !v.explains_log)
                .map(|(v, c)| format!("{}: {}", c.log.display(), v.reason))
                .collect::<Vec<_>>()
                .join("; ")
        };
        Ok(FitResult {
            parameters,
            objective: ObjectiveOut {
                kind: self.objective,
                phase: self.phase,
                start: f_start,
                end: best.f,
            },
            evaluations: evaluations.load(Ordering::Relaxed),
            failed_evaluations: failed.load(Ordering::Relaxed),
            wall_time_s: t_wall.elapsed().as_secs_f64(),
            converged,
            termination,
            explains_log: explains,
            explains_reason: reason,
            correlation: curv
                .map(|c| c.correlation)
                .unwrap_or_else(|| vec![vec![None; p]; p]),
            design_points: n_design,
            evaluations_by_stage: stages,
            starts: starts.len(),
            cases,
            warnings,
            notes,
            start_runs,
            best_runs,
            best_theta: theta_best,
        })
    }

    /// The likelihood's deviance at each of `points` (SI values of the free parameters),
    /// each case's offset profiled, with noise of order `order` in every case; the data
    /// as the fit's start sets them up (for studies of the objective's shape).
    pub fn deviances(
        &self,
        points: &[Vec<f64>],
        order: usize,
    ) -> Result<Vec<(f64, Vec<f64>)>, FitError> {
        let start: Vec<f64> = self.frees.iter().map(|f| f.start).collect();
        let auto: Vec<Hold> = vec![
            Hold {
                polarity: self.compare.polarity,
                seed_s: None
            };
            self.cases.len()
        ];
        let (_, aligned) = self.metric(&auto, &start).map_err(FitError::input)?;
        let holds: Vec<Hold> = aligned
            .iter()
            .map(|r| Hold {
                polarity: match r.report.alignment.polarity {
                    Polarity::Inverted => PolarityChoice::Inverted,
                    Polarity::AsLogged => PolarityChoice::AsLogged,
                },
                seed_s: Some(r.report.alignment.offset_s),
            })
            .collect();
        let sims: Vec<Simulated> = (0..self.cases.len())
            .map(|k| self.simulate(k, &start))
            .collect::<Result<_, _>>()
            .map_err(FitError::input)?;
        let offs: Vec<f64> = aligned
            .iter()
            .map(|r| r.report.alignment.offset_s)
            .collect();
        let mut lik = self
            .prepare(&sims, &offs, &holds, None)
            .map_err(FitError::input)?;
        lik.orders = vec![order; self.cases.len()];
        points
            .par_iter()
            .map(|th| {
                self.likelihood(&lik, th)
                    .map(|x| (x.deviance, x.offsets))
                    .map_err(FitError::input)
            })
            .collect()
    }

    /// The noise order of each case by BIC on its residuals at `at`.
    fn orders_at(&self, lik: &Lik, at: &LikPoint) -> Vec<usize> {
        (0..self.cases.len())
            .map(|k| {
                let mut buf = vec![];
                let r = lik.data[k].residuals(&at.runs[k].curve, at.offsets[k], &mut buf);
                select_order(&r, MAX_ORDER)
            })
            .collect()
    }

    /// `theta` as `path=value, ...` in the bounds' units.
    pub fn show_point(&self, theta: &[f64]) -> String {
        self.frees
            .iter()
            .zip(theta)
            .map(|(f, v)| format!("{}={}", f.path, f.show(*v)))
            .collect::<Vec<_>>()
            .join(", ")
    }
}
