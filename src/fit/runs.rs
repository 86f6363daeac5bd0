//! How a fit runs a case: the input at a point, the run at the fit's tolerances, replay's
//! comparison of it (the metric objectives), the likelihood of every case at a point.

use super::likelihood::{select_order, CaseData, Curve, MAX_ORDER};
use super::{
    free, Case, CaseRun, FitError, Free, Hold, Objective, PhaseChoice, Problem, Simulated,
    FIT_ATOL, FIT_RTOL, TRIAL_SEARCH_S,
};
use crate::compare::logger::{self, AntiAlias, AntiAliasSpec};
use crate::compare::options::CompareOptions;
use crate::compare::report::read_log;
use crate::compare::report::{compare_with_log, Report};
use crate::compare::PolarityChoice;
use crate::compare::{phase_windows, Polarity, SignalRecorder, SimSignal};
use crate::config::{self, Source};
use crate::sim;
use rayon::prelude::*;
use std::path::PathBuf;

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
            let raw = read_log(&o, true).map_err(|e| FitError::input(e.to_string()))?;
            out.push(Case {
                log: log.clone(),
                sets: sets.clone(),
                src,
                raw,
            });
        }
        if let AntiAliasSpec::Fit { .. } = compare.anti_alias {
            for (k, c) in out.iter().enumerate() {
                frees.push(Free::cutoff(k, &c.log, 1.0 / c.raw.median_dt_s));
            }
        }
        if let AntiAliasSpec::Given(a) = compare.anti_alias {
            for c in &out {
                a.below_nyquist(c.raw.median_dt_s, &c.log.display().to_string())
                    .map_err(FitError::input)?;
            }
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
        for (f, v) in self
            .frees
            .iter()
            .zip(theta)
            .filter(|(f, _)| f.logger_of.is_none())
        {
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
    pub(super) fn simulate_at(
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
        let mut curve = Curve::new(tg.clone(), v);
        if let Some(f) = self.anti_alias_of(k, theta) {
            let h = logger::grid_step(&f, self.cases[k].raw.median_dt_s);
            curve = curve.through(&f, h)?;
        }
        Ok(Simulated {
            curve,
            sim,
            path: (tg, gamma),
        })
    }

    /// Case `k`'s anti-alias filter at `theta`: the given one, the family with the
    /// fitted cutoff, or none.
    pub(crate) fn anti_alias_of(&self, k: usize, theta: &[f64]) -> Option<AntiAlias> {
        match self.compare.anti_alias {
            AntiAliasSpec::None => None,
            AntiAliasSpec::Given(a) => Some(a),
            AntiAliasSpec::Fit { kind, order } => self
                .frees
                .iter()
                .zip(theta)
                .find(|(f, _)| f.logger_of == Some(k))
                .map(|(_, &cutoff_hz)| AntiAlias {
                    kind,
                    order,
                    cutoff_hz,
                }),
        }
    }

    /// The compared window of a run, by `--phase` (None: the whole run).
    pub(super) fn window(&self, sim: &SimSignal) -> Result<Option<(f64, f64)>, String> {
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
    pub(super) fn run_case(&self, k: usize, theta: &[f64], hold: &Hold) -> Result<CaseRun, String> {
        let s = self.simulate(k, theta)?;
        self.compare_run(k, s.sim, s.path, hold, None, self.anti_alias_of(k, theta))
    }

    /// Compares a run of case `k` as replay does: aligned near `hold`'s seed, or at
    /// `offset` when given (the fitted one: the report then shows the fit's alignment).
    pub(super) fn compare_run(
        &self,
        k: usize,
        sim: SimSignal,
        path: (Vec<f64>, Vec<f64>),
        hold: &Hold,
        offset: Option<f64>,
        filter: Option<AntiAlias>,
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
        if offset.is_some() {
            o.offset_s = offset;
        }
        // The comparison takes the case's logger with the cutoff of this point.
        if let AntiAliasSpec::Fit { .. } = o.anti_alias {
            o.anti_alias = filter.map_or(AntiAliasSpec::None, AntiAliasSpec::Given);
        }
        let path = o.gravity_removed.then_some(path);
        let report = compare_with_log(&o, sim.clone(), path, &self.cases[k].raw)
            .map_err(|e| e.to_string())?;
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
    pub(super) fn score(&self, r: &Report) -> f64 {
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

    /// The best point's runs compared at the fitted offsets (the likelihood's), so that
    /// the report and plot of each case show the alignment the fit found.
    pub(super) fn compare_at_offsets(
        &self,
        holds: &[Hold],
        at: &LikPoint,
        theta: &[f64],
    ) -> Result<Vec<CaseRun>, String> {
        (0..self.cases.len())
            .into_par_iter()
            .map(|k| {
                let s = &at.runs[k];
                let filter = self.anti_alias_of(k, theta);
                self.compare_run(
                    k,
                    s.sim.clone(),
                    s.path.clone(),
                    &holds[k],
                    Some(at.offsets[k]),
                    filter,
                )
                .map_err(|e| format!("{}: {e}", self.cases[k].log.display()))
            })
            .collect()
    }

    /// The metric objective at `theta` (root mean square over the cases).
    pub(super) fn metric(
        &self,
        holds: &[Hold],
        theta: &[f64],
    ) -> Result<(f64, Vec<CaseRun>), String> {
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
    pub(super) fn orders_at(&self, lik: &Lik, at: &LikPoint) -> Vec<usize> {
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
