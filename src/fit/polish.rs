//! The last part of the likelihood's local search: Levenberg-Marquardt on the whitened
//! residuals, in the free parameters (unit box) and the clock offsets together. Near
//! the optimum the deviance is a sum of squares of nearly linear residuals, where
//! Nelder-Mead needs hundreds of runs to shrink its simplex down a narrow, correlated
//! valley and Levenberg-Marquardt a handful of Jacobians. Each trial step is accepted
//! on the objective itself (offsets and noise profiled again), so the step can only
//! lower it; a bound is held by projection.

use super::search::Local;
use super::{Lik, Problem};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// A Gauss-Newton gain no step can realise below this is the objective's roughness, not
/// a better point (deviance; the intervals' threshold is 3.84, docs/fit.md).
const ROUGH_GAIN: f64 = 0.5;
/// The probe steps that confirm a minimum where the Gauss-Newton model is poor (unit box).
const PROBE_U: f64 = 1e-4;

/// Levenberg-Marquardt from `u0` (a point Nelder-Mead reached): converged when a step
/// lowers the objective by less than `tolerance` and the model predicts no more.
/// `objective(u)` is the fit's objective; `count(n)` is told of runs made for Jacobians.
pub(crate) fn polish(
    prob: &Problem,
    lik: &Lik,
    u0: &[f64],
    objective: &(dyn Fn(&[f64]) -> f64 + Sync),
    count: &(dyn Fn(usize) + Sync),
    tolerance: f64,
    max_iter: usize,
    fixed: &[bool],
) -> Local {
    let held = |j: usize| fixed.get(j).copied().unwrap_or(false);
    let p = u0.len();
    let nc = prob.cases.len();
    let mut u = u0.to_vec();
    let mut f = objective(&u);
    let mut lambda = 1e-3;
    let mut converged = false;
    let mut why = String::from("iteration limit");
    for _ in 0..max_iter {
        let Ok(at) = prob.likelihood(lik, &prob.theta_of(&u)) else {
            why = "the run at the current point failed".into();
            break;
        };
        count(nc);
        let (e0, cols) = super::curvature::jacobian(prob, lik, &u, &at, fixed);
        count((0..p).filter(|&j| !held(j)).count() * 2 * nc);
        let m = e0.len();
        let q = cols.len();
        let jac = DMatrix::from_fn(m, q, |i, c| cols[c][i]);
        let jtj = jac.transpose() * &jac;
        let g = jac.transpose() * DVector::from_column_slice(&e0);
        let ss0: f64 = e0.iter().map(|x| x * x).sum();
        // What a full Gauss-Newton step would still gain (the deviance's fall, g'A^-1 g
        // for the sum of squares): nothing worth a step, converged.
        // A parameter on a bound that the step would push out of it is held there, and
        // a direction the residuals barely see (a plateau: its column is the objective's
        // roughness) gains nothing: both leave the system.
        let norms: Vec<f64> = (0..q).map(|i| jtj[(i, i)].sqrt()).collect();
        let big = norms.iter().cloned().fold(0.0, f64::max);
        let mut free: Vec<usize> = (0..q).filter(|&i| norms[i] > 1e-6 * big).collect();
        let gain = loop {
            let k = free.len();
            if k == 0 {
                break 0.0;
            }
            let a = DMatrix::from_fn(k, k, |x, y| jtj[(free[x], free[y])]);
            let b = DVector::from_fn(k, |x, _| g[free[x]]);
            let Ok(inv) = a.pseudo_inverse(1e-12) else {
                break f64::INFINITY;
            };
            let d = -(&inv * &b);
            let out: Vec<usize> = (0..k)
                .filter(|&x| {
                    let i = free[x];
                    i < p && ((u[i] <= 1e-12 && d[x] < 0.0) || (u[i] >= 1.0 - 1e-12 && d[x] > 0.0))
                })
                .collect();
            if out.is_empty() {
                break b.dot(&(&inv * &b)) / ss0.max(1e-300) * m as f64;
            }
            free = (0..k)
                .filter(|x| !out.contains(x))
                .map(|x| free[x])
                .collect();
        };
        if gain < tolerance {
            converged = true;
            why = format!(
                "Levenberg-Marquardt: a Gauss-Newton step would lower the objective by {gain:.1e} (< {tolerance:.0e})"
            );
            break;
        }
        let mut accepted = false;
        for _ in 0..8 {
            let mut a = jtj.clone();
            for i in 0..q {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(delta) = a.clone().cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let v: Vec<f64> = (0..p)
                .map(|j| {
                    if held(j) {
                        u[j]
                    } else {
                        (u[j] + delta[j]).clamp(0.0, 1.0)
                    }
                })
                .collect();
            let step: f64 = (0..p).map(|j| (v[j] - u[j]).abs()).fold(0.0, f64::max);
            // Predicted fall of the sum of squares, as a fall of the deviance.
            let pred = -(2.0 * g.dot(&delta) + delta.dot(&(&jtj * &delta)));
            let pred_dev = pred / ss0.max(1e-300) * m as f64;
            if step < 1e-9 {
                converged = true;
                why = "Levenberg-Marquardt: step below 1e-9 of the bounds".into();
                accepted = true;
                break;
            }
            let fv = objective(&v);
            if fv < f {
                let fall = f - fv;
                u = v;
                f = fv;
                lambda = (lambda / 3.0).max(1e-9);
                accepted = true;
                if fall < tolerance && pred_dev < 10.0 * tolerance {
                    converged = true;
                    why = format!(
                        "Levenberg-Marquardt: the last step lowered the objective by {fall:.2e} (< {tolerance:.0e})"
                    );
                }
                break;
            }
            if pred_dev.abs() < tolerance {
                converged = true;
                why = format!(
                    "Levenberg-Marquardt: no step lowers the objective and the model predicts less than {tolerance:.0e}"
                );
                accepted = true;
                break;
            }
            lambda *= 4.0;
        }
        if converged {
            break;
        }
        if !accepted {
            // Every damped step was refused. At the objective's roughness, a full step
            // that would gain little means the optimum; otherwise the linear model is
            // poor (large residuals: a misfit), and the point is a minimum when no small
            // step along any parameter lowers the objective (2p runs).
            converged = gain < ROUGH_GAIN;
            if converged {
                why = format!(
                    "Levenberg-Marquardt: no step lowers the objective; a Gauss-Newton step would gain {gain:.1e} (below {ROUGH_GAIN})"
                );
            } else {
                let probes: Vec<Vec<f64>> = (0..p)
                    .filter(|&j| !held(j))
                    .flat_map(|j| {
                        [1.0, -1.0].map(|sgn| {
                            let mut v = u.clone();
                            v[j] = (v[j] + sgn * PROBE_U).clamp(0.0, 1.0);
                            v
                        })
                    })
                    .filter(|v| v != &u)
                    .collect();
                let fs: Vec<f64> = probes.par_iter().map(|v| objective(v)).collect();
                let (i, fb) = fs
                    .iter()
                    .copied()
                    .enumerate()
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap_or((0, f64::INFINITY));
                if fb < f - tolerance {
                    // Not a minimum: go on from the better probe.
                    u = probes[i].clone();
                    f = fb;
                    lambda = 1e-3;
                    continue;
                }
                converged = true;
                why = format!(
                    "Levenberg-Marquardt: no step lowers the objective, nor a step of {PROBE_U:.0e} of the bounds along any parameter (the Gauss-Newton model, which would gain {gain:.1e}, is poor here)"
                );
            }
            break;
        }
    }
    Local {
        u,
        f,
        converged,
        termination: why,
        flat: false,
        first_converged: true,
    }
}
