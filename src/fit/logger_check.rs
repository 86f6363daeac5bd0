//! A logger nobody named: a fit told of no anti-alias filter also tries one (a 2-pole
//! Butterworth low-pass, what `--anti-alias fit` fits), its cutoff fitted with the
//! parameters held at their best, and says so when it explains the log better by a
//! likelihood-ratio test.
//!
//! The test: `D_none - D_filtered` against the chi-square(1) quantile at `LR_LEVEL`.
//! With the parameters held, `D_filtered` can only be above the joint optimum's, so the
//! statistic is a lower bound of the joint one: when it rejects "no filter", a joint fit
//! would reject it too. The cost is bounded: `GRID` cutoffs and a Brent refinement of at
//! most `REFINE` evaluations per case, each a filtering of the best run's curve and an
//! offset profile - no run of the model.

use super::likelihood::brent;
use super::{Lik, LikPoint, Problem};
use crate::compare::logger::{self, AntiAlias, FilterKind};
use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The test's level.
pub const LR_LEVEL: f64 = 0.05;
/// Cutoffs tried on a log scale between the bounds of `--anti-alias fit`'s cutoff.
const GRID: usize = 12;
/// Most evaluations of the refinement.
const REFINE: usize = 20;
/// The family tried (the commonest analog anti-alias filter; `--anti-alias fit`'s).
const KIND: FilterKind = FilterKind::Butterworth;
const ORDER: usize = 2;

/// What the check found for one log.
#[derive(Debug, Clone, Serialize)]
pub struct LoggerCheck {
    pub kind: FilterKind,
    pub order: usize,
    /// The cutoff that explains the log best with the parameters held, Hz.
    pub cutoff_hz: f64,
    /// The deviance without a filter and with it (each with its offset profiled).
    pub deviance_unfiltered: f64,
    pub deviance_filtered: f64,
    /// `deviance_unfiltered - deviance_filtered`.
    pub likelihood_ratio: f64,
    /// The chi-square(1) quantile it is tested against.
    pub threshold: f64,
    pub p_value: f64,
    /// The filter explains the log better (the test rejects "no filter").
    pub filtered: bool,
    pub evaluations: usize,
    pub wall_time_s: f64,
}

impl LoggerCheck {
    /// The flag that tells the fit of the filter found.
    pub fn flag(&self) -> String {
        format!(
            "--anti-alias {}:{}:{}Hz",
            self.kind,
            self.order,
            crate::recording::significant(self.cutoff_hz, 3)
        )
    }

    /// The finding in words, for a note or a verdict.
    pub fn text(&self) -> String {
        format!(
            "a {}-pole {} low-pass at {:.1} Hz on the logger explains the log better than none (likelihood ratio {:.2} above {:.2}, p = {:.2e}, the parameters held at their best): the fit assumed no filter; give {} (or --anti-alias fit to fit its cutoff with the rest)",
            self.order,
            self.kind,
            self.cutoff_hz,
            self.likelihood_ratio,
            self.threshold,
            self.p_value,
            self.flag()
        )
    }
}

impl Problem {
    /// With the likelihood and no `--anti-alias`: the check of each case at the best
    /// point `at`, said in the notes; a case where a filter explains the log better gets
    /// a verdict that says so (None per case otherwise).
    pub(super) fn check_loggers(
        &self,
        likelihood: bool,
        lik: &Lik,
        at: &LikPoint,
        verdicts: &mut [super::verdict::CaseVerdict],
        notes: &mut Vec<String>,
    ) -> Vec<Option<LoggerCheck>> {
        if !likelihood || self.compare.anti_alias != logger::AntiAliasSpec::None {
            return vec![None; self.cases.len()];
        }
        let c = self.logger_checks(lik, at);
        let secs: f64 = c.iter().map(|c| c.wall_time_s).sum();
        let n: usize = c.iter().map(|c| c.evaluations).sum();
        notes.push(format!(
            "the logger checked for an unnamed low-pass filter ({n} evaluations, {secs:.2} s; no run of the model)"
        ));
        for (v, c) in verdicts.iter_mut().zip(&c) {
            if c.filtered {
                v.reason = if v.explains_log {
                    c.text()
                } else {
                    format!("{}; and {}", v.reason, c.text())
                };
                v.explains_log = false;
            }
        }
        c.into_iter().map(Some).collect()
    }

    /// The check for each case at the best point `at` (its unfiltered runs).
    pub(super) fn logger_checks(&self, lik: &Lik, at: &LikPoint) -> Vec<LoggerCheck> {
        let chi = ChiSquared::new(1.0).expect("one degree of freedom");
        let threshold = chi.inverse_cdf(1.0 - LR_LEVEL);
        (0..self.cases.len())
            .map(|k| {
                let clock = std::time::Instant::now();
                let d = &lik.data[k];
                let p = lik.orders[k];
                let curve = &at.runs[k].curve;
                let period = self.cases[k].raw.median_dt_s;
                let rate = 1.0 / period;
                let mut evaluations = 1;
                let d_none = d.best_offset(curve, p).1;
                let mut deviance = |ln_fc: f64| -> f64 {
                    evaluations += 1;
                    let f = AntiAlias {
                        kind: KIND,
                        order: ORDER,
                        cutoff_hz: ln_fc.exp(),
                    };
                    let h = logger::grid_step(&f, period);
                    match curve.through(&f, h) {
                        Ok(c) => {
                            let v = d.best_offset(&c, p).1;
                            if v.is_finite() {
                                v
                            } else {
                                f64::INFINITY
                            }
                        }
                        Err(_) => f64::INFINITY,
                    }
                };
                let (lo, hi) = ((0.02 * rate).ln(), (0.45 * rate).ln());
                let step = (hi - lo) / (GRID - 1) as f64;
                let grid: Vec<(f64, f64)> = (0..GRID)
                    .map(|i| {
                        let x = lo + i as f64 * step;
                        (x, deviance(x))
                    })
                    .collect();
                let i = (0..GRID)
                    .min_by(|&a, &b| grid[a].1.total_cmp(&grid[b].1))
                    .unwrap_or(0);
                let (a, b) = (grid[i.saturating_sub(1)].0, grid[(i + 1).min(GRID - 1)].0);
                // Brent to a tolerance that its evaluations stay within REFINE: a
                // bracket of two grid steps, golden sections shrink it by 0.618 each.
                let tol = 2.0 * step * 0.618f64.powi(REFINE as i32 - 4);
                let (mut x, mut f) = brent(&mut deviance, a, b, tol);
                if grid[i].1 < f {
                    (x, f) = grid[i];
                }
                let lr = (d_none - f).max(0.0);
                LoggerCheck {
                    kind: KIND,
                    order: ORDER,
                    cutoff_hz: x.exp(),
                    deviance_unfiltered: d_none,
                    deviance_filtered: f,
                    likelihood_ratio: lr,
                    threshold,
                    p_value: 1.0 - chi.cdf(lr),
                    filtered: lr > threshold,
                    evaluations,
                    wall_time_s: clock.elapsed().as_secs_f64(),
                }
            })
            .collect()
    }
}
