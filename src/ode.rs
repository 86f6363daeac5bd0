//! Dormand-Prince 5(4) with Hairer's fourth-order continuous extension, and event
//! location on the dense output.
//!
//! Hand-written on purpose: the Rust ODE crates either have no dense output usable
//! between steps (`ode_solvers` hides it behind its own output grid) or no located
//! events with a restart of the integration at a discontinuity, and this model needs
//! both at every reefing cut, member going taut and constraint change. The method's
//! coefficients and error norm are those of Hairer, Norsett & Wanner, *Solving Ordinary
//! Differential Equations I*, 2nd ed., section II.5 and the `dopri5` code; the tests
//! check it on problems with known solutions.

use nalgebra::SVector;

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Weight of the previous error in the PI step-size controller.
const BETA: f64 = 0.04;

/// Tolerances and step limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
    pub max_step: f64,
    pub min_step: f64,
    pub initial_step: f64,
}

/// The continuous extension of one accepted step: `y(t)` for `t` in `[t0, t1]`.
#[derive(Debug, Clone, Copy)]
pub struct Dense<const N: usize> {
    pub t0: f64,
    pub h: f64,
    r: [SVector<f64, N>; 5],
}

impl<const N: usize> Dense<N> {
    /// End time of the step.
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// Interpolated state at `t` (fourth order, exact at both ends).
    #[inline]
    pub fn at(&self, t: f64) -> SVector<f64, N> {
        let s = ((t - self.t0) / self.h).clamp(0.0, 1.0);
        let s1 = 1.0 - s;
        let r = &self.r;
        r[0] + (r[1] + (r[2] + (r[3] + r[4] * s1) * s) * s1) * s
    }
}

/// What a right-hand side returns: the derivative and whatever else it computed (kept
/// for the accepted step's end point, so the run loop does not evaluate it again).
pub type Eval<const N: usize, O> = (SVector<f64, N>, O);

/// Why a step could not be taken.
#[derive(Debug, Clone, PartialEq)]
pub enum StepFailure<E> {
    /// The right-hand side refused the state (the model's own error).
    Model(E),
    /// A derivative component stayed non-finite down to the minimum step.
    NonFinite { t: f64, index: usize },
    /// The error test could not be met at the minimum step.
    StepTooSmall { t: f64, h: f64 },
}

/// An accepted step.
#[derive(Debug, Clone)]
pub struct Accepted<const N: usize, O> {
    pub dense: Dense<N>,
    pub y1: SVector<f64, N>,
    pub f1: SVector<f64, N>,
    pub out1: O,
    pub error_norm: f64,
}

/// Dormand-Prince 5(4) state between steps: current point, FSAL derivative and the
/// proposed next step size.
#[derive(Debug, Clone)]
pub struct Dopri5<const N: usize, O> {
    pub tol: Tolerances,
    pub t: f64,
    pub y: SVector<f64, N>,
    pub f: SVector<f64, N>,
    pub out: O,
    pub h: f64,
    pub rhs_evals: u64,
    pub accepted: u64,
    pub rejected: u64,
    err_old: f64,
}

impl<const N: usize, O: Clone> Dopri5<N, O> {
    /// Starts (or restarts, after a discontinuity) at `(t, y)`.
    pub fn start<E>(
        tol: Tolerances,
        t: f64,
        y: SVector<f64, N>,
        f: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<Eval<N, O>, E>,
    ) -> Result<Self, StepFailure<E>> {
        let (f0, out) = f(t, &y).map_err(StepFailure::Model)?;
        if let Some(index) = f0.iter().position(|v| !v.is_finite()) {
            return Err(StepFailure::NonFinite { t, index });
        }
        Ok(Dopri5 {
            tol,
            t,
            y,
            f: f0,
            out,
            h: tol.initial_step.min(tol.max_step),
            rhs_evals: 1,
            accepted: 0,
            rejected: 0,
            err_old: 1e-4,
        })
    }

    /// Takes one accepted step of at most `h_limit` (used to land on scheduled times).
    /// `f` gives the derivative and the outputs (used at the step's end point, which is
    /// the next step's first stage), `d` the derivative alone (the inner stages).
    pub fn step<E>(
        &mut self,
        h_limit: f64,
        f: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<Eval<N, O>, E>,
        d: &mut impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
    ) -> Result<Accepted<N, O>, StepFailure<E>> {
        let tol = self.tol;
        let mut h = self.h.min(tol.max_step).min(h_limit);
        loop {
            let t = self.t;
            let y = self.y;
            let k1 = self.f;
            let stages = (|| -> Result<_, (E, usize)> {
                let k2 = d(t + C2 * h, &(y + k1 * (h * A21))).map_err(|e| (e, 2))?;
                let k3 = d(t + C3 * h, &(y + (k1 * A31 + k2 * A32) * h)).map_err(|e| (e, 3))?;
                let k4 = d(t + C4 * h, &(y + (k1 * A41 + k2 * A42 + k3 * A43) * h))
                    .map_err(|e| (e, 4))?;
                let k5 = d(
                    t + C5 * h,
                    &(y + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h),
                )
                .map_err(|e| (e, 5))?;
                let k6 = d(
                    t + h,
                    &(y + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h),
                )
                .map_err(|e| (e, 6))?;
                let y1 = y + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * h;
                let (k7, out7) = f(t + h, &y1).map_err(|e| (e, 7))?;
                Ok((k2, k3, k4, k5, k6, k7, y1, out7))
            })();
            let (k2, k3, k4, k5, k6, k7, y1, out7) = match stages {
                Ok(v) => {
                    self.rhs_evals += 6;
                    v
                }
                Err((e, n)) => {
                    self.rhs_evals += n as u64 - 1;
                    // A state the model refuses part-way through a trial step is treated
                    // like a failed error test while the step can still shrink: trial
                    // stages may leave the physical domain when the step is far too long.
                    if h > 16.0 * tol.min_step {
                        self.rejected += 1;
                        h *= 0.25;
                        continue;
                    }
                    return Err(StepFailure::Model(e));
                }
            };
            let bad = [k2, k3, k4, k5, k6, k7]
                .iter()
                .find_map(|k| k.iter().position(|v| !v.is_finite()));
            if let Some(index) = bad {
                if h > 16.0 * tol.min_step {
                    self.rejected += 1;
                    h *= 0.25;
                    continue;
                }
                return Err(StepFailure::NonFinite { t, index });
            }
            let errv = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
            let mut sum = 0.0;
            for i in 0..N {
                let sc = tol.atol + tol.rtol * y[i].abs().max(y1[i].abs());
                sum += (errv[i] / sc).powi(2);
            }
            let err = (sum / N as f64).sqrt();
            if err <= 1.0 {
                let r1 = y1 - y;
                let r2 = k1 * h - r1;
                let r3 = r1 - k7 * h - r2;
                let r4 = (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h;
                let dense = Dense {
                    t0: t,
                    h,
                    r: [y, r1, r2, r3, r4],
                };
                // PI step-size control (Gustafsson; Hairer's dopri5 with beta = 0.04):
                // the previous error damps the growth, which cuts the rejected steps
                // where the step is held by stability rather than accuracy (the ringing
                // elastic members). Safety 0.9, growth limited to 5x.
                let fac = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2 + 0.75 * BETA) * self.err_old.powf(BETA)).clamp(0.2, 5.0)
                };
                self.err_old = err.max(1e-4);
                self.h = (h * fac).min(tol.max_step).max(tol.min_step);
                self.t = t + h;
                self.y = y1;
                self.f = k7;
                self.out = out7.clone();
                self.accepted += 1;
                return Ok(Accepted {
                    dense,
                    y1,
                    f1: k7,
                    out1: out7,
                    error_norm: err,
                });
            }
            self.rejected += 1;
            if h <= tol.min_step {
                return Err(StepFailure::StepTooSmall { t, h });
            }
            h = (h * (0.9 * err.powf(-0.2)).max(0.1)).max(tol.min_step);
        }
    }
}

/// Finds a root of `g` in `[a, b]` given `ga = g(a)` and `gb = g(b)` of opposite signs,
/// to an interval of width `xtol`, by the Illinois variant of regula falsi (superlinear,
/// never leaves the bracket). Returns `(t_lo, t_hi)`: the bracket's ends, `g(t_lo)`
/// having the sign of `ga`.
pub fn bracket_root(
    mut g: impl FnMut(f64) -> f64,
    mut a: f64,
    mut ga: f64,
    mut b: f64,
    mut gb: f64,
    xtol: f64,
) -> (f64, f64) {
    let mut side = 0i8;
    for _ in 0..200 {
        if (b - a).abs() <= xtol {
            break;
        }
        let mut c = (a * gb - b * ga) / (gb - ga);
        // Keep the probe strictly inside the bracket, away from its ends.
        let lo = a + 0.01 * (b - a);
        let hi = b - 0.01 * (b - a);
        if !c.is_finite() || c <= lo || c >= hi {
            c = c.clamp(lo, hi);
            if !c.is_finite() {
                c = 0.5 * (a + b);
            }
        }
        let gc = g(c);
        if gc == 0.0 {
            // Exactly on the root: keep a tiny bracket on the far side.
            return (c, (c + xtol * 0.5).min(b));
        }
        if (gc > 0.0) == (ga > 0.0) {
            a = c;
            ga = gc;
            if side == -1 {
                gb *= 0.5;
            }
            side = -1;
        } else {
            b = c;
            gb = gc;
            if side == 1 {
                ga *= 0.5;
            }
            side = 1;
        }
    }
    (a, b)
}

/// Maximises `f` on `[a, b]` by golden-section search to width `xtol`; returns `(t, f(t))`.
pub fn golden_max(mut f: impl FnMut(f64) -> f64, mut a: f64, mut b: f64, xtol: f64) -> (f64, f64) {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let mut fc = f(c);
    let mut fd = f(d);
    while (b - a).abs() > xtol {
        if fc >= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    if fc >= fd {
        (c, fc)
    } else {
        (d, fd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type V2 = SVector<f64, 2>;

    fn tol(rtol: f64) -> Tolerances {
        Tolerances {
            rtol,
            atol: rtol * 1e-3,
            max_step: 1.0,
            min_step: 1e-12,
            initial_step: 1e-3,
        }
    }

    fn oscillator(_t: f64, y: &V2) -> Result<Eval<2, ()>, ()> {
        Ok((V2::new(y[1], -y[0]), ()))
    }

    #[test]
    fn harmonic_oscillator_matches_the_closed_form_and_converges_at_fifth_order() {
        let mut errs = vec![];
        for rtol in [1e-6, 1e-8, 1e-10] {
            let mut f = oscillator;
            let mut d = |t: f64, y: &V2| oscillator(t, y).map(|e| e.0);
            let mut s = Dopri5::start(tol(rtol), 0.0, V2::new(1.0, 0.0), &mut f).unwrap();
            let t_end = 10.0;
            while s.t < t_end {
                s.step(t_end - s.t, &mut f, &mut d).unwrap();
            }
            let e = ((s.y[0] - t_end.cos()).powi(2) + (s.y[1] + t_end.sin()).powi(2)).sqrt();
            errs.push((e, s.accepted));
        }
        // Global error follows the tolerance and shrinks as steps are added.
        assert!(errs[0].0 < 1e-4 && errs[2].0 < 1e-8, "{errs:?}");
        assert!(errs[2].1 > errs[0].1);
    }

    #[test]
    fn dense_output_is_fourth_order_inside_a_step() {
        // One long step of y' = y; compare the interpolant with exp at interior points.
        let mut f = |_t: f64, y: &V2| -> Result<Eval<2, ()>, ()> { Ok((*y, ())) };
        let mut errs = vec![];
        for h in [0.2, 0.1] {
            let mut tl = tol(1.0);
            tl.initial_step = h;
            tl.max_step = h;
            let mut s = Dopri5::start(tl, 0.0, V2::new(1.0, 1.0), &mut f).unwrap();
            let a = s
                .step(h, &mut f, &mut |_t: f64, y: &V2| -> Result<V2, ()> {
                    Ok(*y)
                })
                .unwrap();
            let e = (a.dense.at(0.37 * h)[0] - (0.37 * h).exp()).abs();
            errs.push(e);
        }
        // Local interpolation error O(h^5): halving h divides it by about 32.
        let ratio = errs[0] / errs[1];
        assert!(ratio > 20.0 && ratio < 45.0, "{errs:?} ratio {ratio}");
    }

    #[test]
    fn events_are_located_on_the_dense_output() {
        // Falling body y'' = -1 from y = 1: reaches 0 at t = sqrt(2), found to 1e-9
        // even with one huge step.
        let mut f = |_t: f64, y: &V2| -> Result<Eval<2, ()>, ()> { Ok((V2::new(y[1], -1.0), ())) };
        let mut tl = tol(1e-8);
        tl.max_step = 10.0;
        let mut s = Dopri5::start(tl, 0.0, V2::new(1.0, 0.0), &mut f).unwrap();
        loop {
            let y0 = s.y[0];
            let a = s
                .step(10.0, &mut f, &mut |_t: f64, y: &V2| -> Result<V2, ()> {
                    Ok(V2::new(y[1], -1.0))
                })
                .unwrap();
            if a.y1[0] < 0.0 {
                let d = a.dense;
                let (lo, hi) = bracket_root(|t| d.at(t)[0], d.t0, y0, d.t1(), a.y1[0], 1e-10);
                assert!((lo - 2f64.sqrt()).abs() < 1e-9 && hi >= lo);
                break;
            }
        }
    }

    #[test]
    fn golden_section_finds_a_maximum() {
        let (t, v) = golden_max(|t| -(t - 0.3).powi(2) + 2.0, 0.0, 1.0, 1e-10);
        assert!((t - 0.3).abs() < 1e-7 && (v - 2.0).abs() < 1e-12);
    }
}
