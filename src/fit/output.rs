//! What a fit reports, assembled from its stages: each parameter with its interval in
//! words and warnings, each case with its offset, noise and verdict.

use super::curvature::Curvature;
use super::profile::{self, Profile};
use super::result::{CaseOut, ParamOut};
use super::verdict::{self, CaseVerdict};
use super::{free, setup, CaseRun, FitResult, Lik, LikPoint, Objective, Problem};

impl Problem {
    /// Each case's verdict at the best point (`at`, offsets `offsets`).
    pub(super) fn verdicts(&self, lik: &Lik, at: &LikPoint, offsets: &[f64]) -> Vec<CaseVerdict> {
        (0..self.cases.len())
            .map(|k| {
                let mut buf = vec![];
                let r = lik.data[k].residuals(&at.runs[k].curve, offsets[k], &mut buf);
                let quiet = setup::quiet_range(&lik.data[k], offsets[k], at.runs[k].curve.start());
                verdict::judge(&r, verdict::noise_floor(&lik.data[k], quiet))
            })
            .collect()
    }

    /// Each parameter at `theta_best` with its interval (from `profiles`); what a reader
    /// must know of it goes to `warnings`.
    pub(super) fn parameters_out(
        &self,
        theta_best: &[f64],
        profiles: &[Option<Profile>],
        warnings: &mut Vec<String>,
    ) -> Vec<ParamOut> {
        let likelihood = self.objective == Objective::Likelihood;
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
        parameters
    }

    /// Each case at the best point: its offset (its interval from `curv`), replay's
    /// metrics of the best and start runs, its noise and verdict.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn cases_out(
        &self,
        lik: &Lik,
        offsets: &[f64],
        curv: Option<&Curvature>,
        best_runs: &[CaseRun],
        start_runs: &[CaseRun],
        verdicts: &[CaseVerdict],
        warnings: &mut Vec<String>,
    ) -> Vec<CaseOut> {
        let likelihood = self.objective == Objective::Likelihood;
        let cases = self
        .cases
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let r = &best_runs[k].report;
            let window = lik.data[k].window;
            let off = offsets[k];
            let sd = curv.and_then(|c| c.offset_sd[k]);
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
                logger_check: None,
            }
        })
        .collect();
        cases
    }

    /// The verdict in words: every case's reason when all explain their logs, else the
    /// reasons of those that do not.
    pub(super) fn verdict_reason(&self, verdicts: &[CaseVerdict]) -> String {
        let explains = verdicts.iter().all(|v| v.explains_log);
        if explains {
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
        }
    }
}

/// The input file with the fitted values written in (`fit --out-config`): the run's
/// text (`src_text`) with the fit's `--set`s (`global`, those not fitted) and each
/// fitted value set in place, each commented with where it came from (the logs, its
/// 95 % interval, whether the log informed it), under a header saying the fit's
/// objective, convergence and verdict and the logs.
pub fn fitted_config(
    prob: &Problem,
    r: &FitResult,
    global: &[String],
    src_text: &str,
) -> Result<String, String> {
    use std::fmt::Write as _;
    let logs: Vec<String> = prob
        .cases
        .iter()
        .map(|c| c.log.display().to_string())
        .collect();
    let mut entries: Vec<(String, toml_edit::Item, String)> = global
        .iter()
        .filter_map(|s| s.split_once('='))
        .filter(|(k, _)| !prob.frees.iter().any(|f| f.path == k.trim()))
        .map(|(k, v)| {
            (
                k.trim().to_string(),
                free::set_item(v.trim()),
                "set by --set for the fit".to_string(),
            )
        })
        .collect();
    let fitted = prob.source_at(0, &r.best_theta)?;
    for (j, f) in prob.frees.iter().enumerate() {
        if f.logger_of.is_some() {
            // The logger's cutoff is not an input of the run.
            continue;
        }
        let par = &r.parameters[j];
        let ci = par.interval_text(&|v| f.show(v));
        let (path, item) = free::fitted_entry(f, par.value_si, &fitted)?;
        let what = if path == f.path {
            String::new()
        } else {
            format!("{} = {}, ", f.path, f.show(par.value_si))
        };
        entries.push((
            path,
            item,
            format!(
                "fitted by chutesim fit to {} ({what}95 % interval {ci}; {})",
                logs.join(", "),
                if par.informed {
                    "informed"
                } else {
                    "NOT informed"
                }
            ),
        ));
    }
    let mut header = String::new();
    let _ = writeln!(
        header,
        "# Fitted by chutesim fit ({} over {}; objective {:.6} -> {:.6}; {}; {}).",
        r.objective.kind,
        r.objective.phase,
        r.objective.start,
        r.objective.end,
        if r.converged {
            "converged"
        } else {
            "NOT converged"
        },
        if r.explains_log {
            "explains the log"
        } else {
            "does NOT explain the log"
        }
    );
    for c in &prob.cases {
        let _ = writeln!(
            header,
            "# Log {}{}",
            c.log.display(),
            if c.sets.is_empty() {
                String::new()
            } else {
                format!(" with --set {}", c.sets.join(" --set "))
            }
        );
    }
    free::write_config(src_text, entries, &header)
}
