//! SDIRK4: Hairer & Wanner's L-stable, stiffly accurate singly diagonally implicit
//! Runge-Kutta method of order 4 with an embedded order-3 solution (*Solving Ordinary
//! Differential Equations II*, 2nd ed., section IV.6, method (6.16), the `sdirk4` code's
//! first coefficient set; `gamma = 1/4`, five stages; the order conditions are checked in
//! `ode::tests`). Each stage is solved by simplified Newton iterations with the matrix
//! `I - h gamma J`, so an inexact Jacobian costs iterations, never accuracy: the
//! difference from `Rodas4`, whose order rests on the Jacobian being exact. With the
//! Jacobian by forward differences on states of kilometres (the positions of a long
//! descent), RODAS's error estimate in phase II stays at the tolerance down to steps of
//! 1e-4 s (`docs/integrators.md`); here the Jacobian is formed once and kept over many
//! steps while the iterations converge fast.
//!
//! The continuous extension is the cubic Hermite interpolant through both ends' values
//! and derivatives (third order, exact at both ends), in `Dense`'s nested form.

use super::rodas4::Lu;
use super::{Accepted, Dense, Eval, Point, StepFailure, Stepper};
use nalgebra::{SMatrix, SVector};

const GAMMA: f64 = 0.25;
/// The strictly lower part of the Butcher matrix, row by row (the diagonal is `GAMMA`).
const A: [[f64; 4]; 5] = [
    [0.0, 0.0, 0.0, 0.0],
    [0.5, 0.0, 0.0, 0.0],
    [17.0 / 50.0, -1.0 / 25.0, 0.0, 0.0],
    [371.0 / 1360.0, -137.0 / 2720.0, 15.0 / 544.0, 0.0],
    [25.0 / 24.0, -49.0 / 48.0, 125.0 / 16.0, -85.0 / 12.0],
];
const C: [f64; 5] = [0.25, 0.75, 11.0 / 20.0, 0.5, 1.0];
/// The embedded order-3 weights (the order-4 weights are the last row: stiffly accurate).
const B_HAT: [f64; 5] = [59.0 / 48.0, -17.0 / 96.0, 225.0 / 32.0, -85.0 / 12.0, 0.0];

/// Newton iterations per stage before the trial is given up.
const MAX_NEWTON: usize = 7;
/// A stage's iterations have converged when the estimated remaining error is below this
/// fraction of the tolerance (Hairer's `fnewt` with `kappa` ~ 0.03).
const NEWTON_TOL: f64 = 0.03;
/// Rate of convergence above which the Jacobian is formed again for the next step.
const THETA_REFRESH: f64 = 0.1;
/// Step-size factor limits and safety (as `Rodas4`).
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 5.0;
const SAFE: f64 = 0.9;

/// SDIRK4 state between steps: the current point, the Jacobian it iterates with and
/// whether that Jacobian was formed at the current point, the factored iteration matrix
/// and the step it was factored for.
#[derive(Clone)]
pub struct Sdirk4<const N: usize> {
    pub p: Point<N>,
    jac: Option<SMatrix<f64, N, N>>,
    jac_fresh: bool,
    /// Whether the last step formed the Jacobian.
    formed: bool,
    lu: Option<(f64, Lu<N>)>,
    /// The largest convergence rate of the last accepted step's iterations.
    theta: f64,
    /// `theta / (1 - theta)` of the last converged stage: the first iteration of the next
    /// stage is tested with it (Hairer's `faccon`, `radau5`/`sdirk4`).
    eta: f64,
}

impl<const N: usize> std::fmt::Debug for Sdirk4<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sdirk4")
            .field("p", &self.p)
            .field("jac_fresh", &self.jac_fresh)
            .field("theta", &self.theta)
            .finish()
    }
}

/// Why one trial step failed.
enum Trial<E> {
    Model(E),
    /// The iterations diverged or did not converge in `MAX_NEWTON`.
    Diverged,
    Singular,
}

impl<const N: usize> Sdirk4<N> {
    /// The Jacobian the iterations use (formed at this or an earlier point).
    pub fn jacobian(&self) -> Option<&SMatrix<f64, N, N>> {
        self.jac.as_ref()
    }

    /// Whether the last step formed the Jacobian.
    pub fn jacobian_formed_last_step(&self) -> bool {
        self.formed
    }

    fn form_jacobian<E>(
        &mut self,
        d: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
    ) -> Result<(), StepFailure<E>> {
        let (t, y, f0) = (self.p.t, self.p.y, self.p.f);
        let mut jac = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            let delta = (f64::EPSILON * y[j].abs().max(1e-5)).sqrt();
            let mut yp = y;
            yp[j] += delta;
            self.p.counts.rhs_evals += 1;
            let col = match d(t, &yp) {
                Ok(fp) => (fp - f0) / delta,
                Err(_) => {
                    yp[j] = y[j] - delta;
                    self.p.counts.rhs_evals += 1;
                    (f0 - d(t, &yp).map_err(StepFailure::Model)?) / delta
                }
            };
            if let Some(i) = col.iter().position(|v| !v.is_finite()) {
                return Err(StepFailure::NonFinite { t, index: i });
            }
            jac.set_column(j, &col);
        }
        self.jac = Some(jac);
        self.jac_fresh = true;
        self.formed = true;
        self.lu = None;
        Ok(())
    }

    /// The factored `I - h gamma J` for step `h` (factored again when `h` changed).
    fn iteration_matrix(&mut self, h: f64) -> Option<&Lu<N>> {
        if !matches!(self.lu, Some((hh, _)) if hh == h) {
            let jac = self.jac.as_ref()?;
            let m = SMatrix::<f64, N, N>::identity() - jac * (h * GAMMA);
            self.lu = Lu::new(m).map(|lu| (h, lu));
        }
        self.lu.as_ref().map(|(_, lu)| lu)
    }

    /// The weighted RMS norm the error test uses, of `v` at the state scale of `y`.
    fn norm(&self, y: &SVector<f64, N>, v: &SVector<f64, N>) -> f64 {
        self.p.error_norm(y, y, v)
    }

    /// One trial of step `h` from the current point: the stage derivatives and the
    /// largest convergence rate of the iterations.
    #[allow(clippy::type_complexity)]
    fn trial<E>(
        &mut self,
        h: f64,
        d: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
    ) -> Result<([SVector<f64, N>; 5], f64), Trial<E>> {
        let (t, y, f0) = (self.p.t, self.p.y, self.p.f);
        let lu = match self.iteration_matrix(h) {
            Some(lu) => lu.clone(),
            None => return Err(Trial::Singular),
        };
        let hg = h * GAMMA;
        let mut k = [SVector::<f64, N>::zeros(); 5];
        let mut theta_max: f64 = 0.0;
        let mut evals = 0u64;
        let mut eta = self.eta;
        let result = (|| {
            for i in 0..5 {
                // z_i = h sum_j a_ij k_j + h gamma f(y + z_i); s = h sum_j a_ij k_j.
                let mut s = SVector::<f64, N>::zeros();
                for j in 0..i {
                    s += k[j] * (h * A[i][j]);
                }
                // Start from the explicit part plus the last stage's slope (the first
                // stage from the point's own derivative).
                let mut z = s + if i == 0 { f0 } else { k[i - 1] } * hg;
                let mut prev: Option<f64> = None;
                let eta_first = self.eta.max(f64::EPSILON).powf(0.8);
                let mut converged = false;
                for _ in 0..MAX_NEWTON {
                    evals += 1;
                    let fz = d(t + C[i] * h, &(y + z)).map_err(Trial::Model)?;
                    let dz = lu.solve(s + fz * hg - z);
                    if dz.iter().any(|v| !v.is_finite()) {
                        return Err(Trial::Diverged);
                    }
                    z += dz;
                    let n = self.norm(&y, &dz);
                    let done = match prev {
                        None => eta_first * n <= NEWTON_TOL,
                        Some(np) => {
                            let theta = n / np;
                            theta_max = theta_max.max(theta);
                            if theta >= 0.99 {
                                return Err(Trial::Diverged);
                            }
                            eta = theta / (1.0 - theta);
                            eta * n <= NEWTON_TOL
                        }
                    };
                    prev = Some(n);
                    if done || n == 0.0 {
                        converged = true;
                        break;
                    }
                }
                if !converged {
                    return Err(Trial::Diverged);
                }
                // The stage's derivative from its converged increment (Hairer's form: no
                // further evaluation, and no amplification of the iteration's residual).
                k[i] = (z - s) / hg;
            }
            Ok(())
        })();
        self.p.counts.rhs_evals += evals;
        if result.is_ok() {
            self.eta = eta;
        }
        result.map(|()| (k, theta_max))
    }
}

impl<const N: usize, O: Clone> Stepper<N, O> for Sdirk4<N> {
    fn at(p: Point<N>) -> Self {
        Sdirk4 {
            p,
            jac: None,
            jac_fresh: false,
            formed: false,
            lu: None,
            theta: 0.0,
            eta: 1.0,
        }
    }

    /// Keeps the Jacobian across a discontinuity (no longer at the current point: the
    /// first iterations that converge slowly form it again).
    fn restart<E>(
        &mut self,
        t: f64,
        y: SVector<f64, N>,
        f: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<Eval<N, O>, E>,
    ) -> Result<O, StepFailure<E>> {
        let h = self.p.h;
        let (p, out) = Point::start(self.p.tol, t, y, f)?;
        self.p = p;
        self.p.h = h;
        self.jac_fresh = false;
        self.eta = 1.0;
        Ok(out)
    }

    fn step<E>(
        &mut self,
        h_limit: f64,
        f: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<Eval<N, O>, E>,
        d: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
    ) -> Result<Accepted<N, O>, StepFailure<E>> {
        let tol = self.p.tol;
        let (t, y, f0) = (self.p.t, self.p.y, self.p.f);
        self.formed = false;
        if self.jac.is_none() || self.theta > THETA_REFRESH {
            self.form_jacobian(d)?;
        }
        let mut h = self.p.h.min(tol.max_step).min(h_limit);
        let mut rejected_here = false;
        loop {
            let failed = |h: f64| h <= 16.0 * tol.min_step;
            let (k, theta) = match self.trial(h, d) {
                Ok(v) => v,
                Err(e) => {
                    // A trial the model refuses, or iterations that do not converge: with a
                    // Jacobian of an earlier point, form it here and try the same step again;
                    // with a fresh one, shrink the step.
                    if matches!(e, Trial::Diverged) && !self.jac_fresh {
                        self.form_jacobian(d)?;
                        continue;
                    }
                    if !failed(h) {
                        self.p.counts.rejected += 1;
                        rejected_here = true;
                        h *= 0.25;
                        continue;
                    }
                    return Err(match e {
                        Trial::Model(e) => StepFailure::Model(e),
                        Trial::Diverged | Trial::Singular => StepFailure::StepTooSmall { t, h },
                    });
                }
            };
            let mut y1 = y;
            let mut y_hat = y;
            for j in 0..5 {
                y1 += k[j] * (h * A_LAST[j]);
                y_hat += k[j] * (h * B_HAT[j]);
            }
            // The error estimate filtered through the iteration matrix (Shampine's
            // filter, as in Hairer's codes): a stiff component's estimate is damped as the
            // method damps the component itself, so the estimate of an L-stable method
            // does not hold its step to the stiff mode.
            let raw = y1 - y_hat;
            let est = match self.iteration_matrix(h) {
                Some(lu) => lu.solve(raw),
                None => raw,
            };
            let err = self.p.error_norm(&y, &y1, &est);
            let fac = if err == 0.0 {
                FAC_MAX
            } else {
                (SAFE * err.powf(-0.25)).clamp(FAC_MIN, FAC_MAX)
            };
            if err.is_finite() && err <= 1.0 {
                let (f1, out1) = match f(t + h, &y1) {
                    Ok(v) => v,
                    Err(_) if !failed(h) => {
                        self.p.counts.rejected += 1;
                        rejected_here = true;
                        h *= 0.25;
                        continue;
                    }
                    Err(e) => return Err(StepFailure::Model(e)),
                };
                self.p.counts.rhs_evals += 1;
                if let Some(index) = f1.iter().position(|v| !v.is_finite()) {
                    if !failed(h) {
                        self.p.counts.rejected += 1;
                        rejected_here = true;
                        h *= 0.25;
                        continue;
                    }
                    return Err(StepFailure::NonFinite { t, index });
                }
                let mut h_new = h * fac;
                if rejected_here {
                    h_new = h_new.min(h);
                }
                self.theta = theta;
                self.jac_fresh = false;
                // The cubic Hermite interpolant, in `Dense`'s nested form with r4 = 0.
                let r1 = y1 - y;
                let r2 = f0 * h - r1;
                let r3 = r1 - f1 * h - r2;
                let dense = Dense {
                    t0: t,
                    h,
                    r: [y, r1, r2, r3, SVector::zeros()],
                };
                return Ok(self.p.accept(dense, (y1, f1, out1), err, h_new));
            }
            self.p.counts.rejected += 1;
            rejected_here = true;
            if h <= tol.min_step {
                return Err(StepFailure::StepTooSmall { t, h });
            }
            h = (h * if err.is_finite() { fac.min(1.0) } else { 0.25 }).max(tol.min_step);
        }
    }

    fn point(&self) -> &Point<N> {
        &self.p
    }
    fn point_mut(&mut self) -> &mut Point<N> {
        &mut self.p
    }
}

/// The order-4 weights: the last row of the Butcher matrix, with `GAMMA` on its diagonal.
const A_LAST: [f64; 5] = [A[4][0], A[4][1], A[4][2], A[4][3], GAMMA];

#[cfg(test)]
pub(super) const TABLEAU: ([[f64; 4]; 5], [f64; 5], [f64; 5], [f64; 5], f64) =
    (A, C, A_LAST, B_HAT, GAMMA);
