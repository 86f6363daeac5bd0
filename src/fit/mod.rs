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
mod curve;
pub mod free;
pub mod likelihood;
pub mod logger_check;
mod output;
mod polish;
pub mod profile;
mod result;
mod runs;
pub(crate) use runs::{Lik, LikPoint};
pub mod search;
mod setup;
pub mod verdict;

use crate::compare::log::FlightLog;
use crate::compare::options::CompareOptions;
use crate::compare::report::Report;
use crate::compare::PolarityChoice;
use crate::compare::{Polarity, SimSignal};
use crate::config::Source;
pub use free::Free;
use likelihood::Curve;
pub use output::fitted_config;
use rayon::prelude::*;
pub use result::{CaseOut, FitResult, ObjectiveOut, ParamOut};
pub use search::{Settings, BAD_POINT};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A fit that cannot be set up or finished.
#[derive(Debug, Clone, thiserror::Error)]
pub enum FitError {
    /// Bad input: a `--free` bound, a log, a case, a flag.
    #[error("{0}")]
    Input(String),
    /// The model would not run where the fit needs it (the start point, the best point
    /// again) or the minimiser failed.
    #[error("{0}")]
    Run(String),
}

impl FitError {
    pub fn input(m: impl Into<String>) -> FitError {
        FitError::Input(m.into())
    }

    pub fn run(m: impl Into<String>) -> FitError {
        FitError::Run(m.into())
    }
}

impl crate::error::HasKind for FitError {
    fn kind(&self) -> crate::error::Kind {
        match self {
            FitError::Input(_) => crate::error::Kind::Input,
            FitError::Run(_) => crate::error::Kind::Failed,
        }
    }
}

display_value_name!(Objective, PhaseChoice);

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
        // Why the first point that could not be scored could not be (for the error when
        // none can).
        let first_failure: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);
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
            .map_err(|e| FitError::run(format!("the run at the start point failed: {e}")))?;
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
                other => {
                    failed.fetch_add(1, Ordering::Relaxed);
                    search::keep_first(&first_failure, other);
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
            return Err(FitError::input(format!(
                "no run of the design could be compared with the log (the first failure: {})",
                search::said(&first_failure)
            )));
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
        let Some(mut best) = locals
            .iter()
            .filter(|l| !l.flat || locals.iter().all(|m| m.flat))
            .min_by(|a, b| a.f.total_cmp(&b.f))
            .cloned()
        else {
            return Err(FitError::input(format!(
                "no local search could start: re-centred on the best design point, none of the {} best design points could be compared with the log (the first failure: {}); check the log's columns and units, and narrow --log-window around the opening",
                pts.len(),
                search::said(&first_failure)
            )));
        };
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
                        FitError::run(format!("the best point does not run again: {e}"))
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
        let (_, start_runs) = self
            .metric(&holds, &start)
            .map_err(|e| FitError::run(format!("the start point does not run again: {e}")))?;
        let at = self
            .likelihood(&lik, &theta_best)
            .map_err(|e| FitError::run(format!("the best point does not run again: {e}")))?;
        // The best runs' reports: at the fitted offsets for the likelihood (the text, the
        // plot and --output show one alignment), aligned as replay aligns otherwise.
        let best_runs = if likelihood {
            self.compare_at_offsets(&holds, &at, &theta_best)
        } else {
            self.metric(&holds, &theta_best).map(|x| x.1)
        }
        .map_err(|e| FitError::run(format!("the best point does not run again: {e}")))?;
        // For the metric objectives, the offset is replay's.
        let offsets: Vec<f64> = if likelihood {
            at.offsets.clone()
        } else {
            best_runs
                .iter()
                .map(|r| r.report.alignment.offset_s)
                .collect()
        };
        let mut verdicts = self.verdicts(&lik, &at, &offsets);
        // A logger nobody named: a low-pass tried beside none (`logger_check`).
        let checks = self.check_loggers(likelihood, &lik, &at, &mut verdicts, &mut notes);
        let explains = verdicts.iter().all(|v| v.explains_log);

        let parameters = self.parameters_out(&theta_best, &profiles, &mut warnings);
        if !likelihood {
            notes.push(format!(
                "no intervals: the {} objective has no noise model (--objective likelihood gives them)",
                self.objective
            ));
        }
        let cases = self.cases_out(
            &lik,
            &offsets,
            curv.as_ref(),
            &best_runs,
            &start_runs,
            &verdicts,
            &mut warnings,
        );
        let mut cases = cases;
        for (c, k) in cases.iter_mut().zip(checks) {
            c.logger_check = k;
        }
        let converged = best.converged;
        let termination = best.termination.clone();
        if failed.load(Ordering::Relaxed) > 0 {
            warnings.push(format!(
                "{} of {} trial runs failed or could not be compared (taken as bad points)",
                failed.load(Ordering::Relaxed),
                evaluations.load(Ordering::Relaxed)
            ));
        }
        let reason = self.verdict_reason(&verdicts);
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
}
