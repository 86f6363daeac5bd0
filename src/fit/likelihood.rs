//! The fit's objective: the Gaussian likelihood of a log's own samples given a run.
//!
//! The log reads `y_i = s(t_i + c) + e_i`: `s` the run's signal, `c` the clock offset
//! (a fitted parameter), `e` the log's noise, an autoregressive process of order `p`,
//! `e_i = sum_k phi_k e_{i-k} + w_i` with white innovations `w ~ N(0, sigma^2)`. The
//! simulated signal is evaluated at the log's own sample times shifted by the offset
//! (a C1 cubic through the run's accepted steps), never the log resampled: resampling a
//! noisy log averages its noise unevenly between samples, which biases the offset.
//!
//! For fixed `p`, the innovation variance and the coefficients are profiled out
//! (conditional least squares on the residuals), so that the objective
//!
//! ```text
//!     D(theta, c) = (n - p) ln sigma_hat^2(theta, c)        (+ a constant)
//! ```
//!
//! is minus twice the log-likelihood, profiled over the noise. Differences of `D` are
//! likelihood-ratio statistics: the fit's intervals are where `D` rises by the chi-square
//! quantile (`profile`). The order `p` is chosen by BIC on the residuals (up to
//! `MAX_ORDER`), and the offset is profiled for every trial (coarse grid, then Brent).

pub use super::curve::Curve;
use crate::compare::logger::Sampling;
use nalgebra::{DMatrix, DVector};
use std::ops::Range;

/// Highest autoregressive order tried for the noise.
pub const MAX_ORDER: usize = 8;

/// The noise model fitted to residuals: order, coefficients, innovation variance.
#[derive(Debug, Clone, PartialEq)]
pub struct ArFit {
    pub phi: Vec<f64>,
    pub sigma2: f64,
    /// Samples the conditional likelihood uses (n - p).
    pub used: usize,
}

impl ArFit {
    /// Minus twice the log-likelihood, profiled over the noise (up to a constant).
    pub fn deviance(&self) -> f64 {
        self.used as f64 * self.sigma2.max(f64::MIN_POSITIVE).ln()
    }

    /// Lag-1 autocorrelation of the fitted process.
    pub fn rho1(&self) -> f64 {
        autocorrelations(&self.phi, 1)[1]
    }

    /// Variance of the process over that of its innovations (`gamma_0 / sigma^2`).
    pub fn variance_ratio(&self) -> f64 {
        let acf = autocorrelations(&self.phi, self.phi.len());
        let s: f64 = self.phi.iter().zip(&acf[1..]).map(|(p, r)| p * r).sum();
        if s < 1.0 {
            1.0 / (1.0 - s)
        } else {
            f64::INFINITY
        }
    }

    /// Long-run variance over the innovations' (`1 / (1 - sum phi)^2`).
    pub fn long_run_ratio(&self) -> f64 {
        let s: f64 = self.phi.iter().sum();
        1.0 / ((1.0 - s) * (1.0 - s)).max(1e-12)
    }

    /// The innovations of `r` under this model (the first `p` samples dropped).
    pub fn whiten(&self, r: &[f64]) -> Vec<f64> {
        let p = self.phi.len();
        (p..r.len())
            .map(|t| r[t] - (0..p).map(|k| self.phi[k] * r[t - 1 - k]).sum::<f64>())
            .collect()
    }
}

/// Autocorrelations up to lag `lags` of the AR process `phi` (Yule-Walker, solved for
/// the autocorrelations; lags beyond p by the recursion).
pub fn autocorrelations(phi: &[f64], lags: usize) -> Vec<f64> {
    let p = phi.len();
    let mut rho = vec![0.0; lags.max(p) + 1];
    rho[0] = 1.0;
    if p > 0 {
        // rho_k = sum_j phi_j rho_{|k-j|}, k = 1..p: a linear system in rho_1..rho_p.
        let a = DMatrix::from_fn(p, p, |k, j| {
            let (k, j) = (k + 1, j + 1);
            let mut c = if k == j { 1.0 } else { 0.0 };
            // Terms phi_i rho_{|k-i|} with |k-i| == j.
            for (i, ph) in phi.iter().enumerate().map(|(i, x)| (i + 1, x)) {
                if k.abs_diff(i) == j {
                    c -= ph;
                }
            }
            c
        });
        let b = DVector::from_fn(p, |k, _| phi[k]);
        if let Some(x) = a.lu().solve(&b) {
            for k in 0..p {
                rho[k + 1] = x[k];
            }
        }
        for k in p + 1..rho.len() {
            rho[k] = (0..p).map(|j| phi[j] * rho[k - 1 - j]).sum();
        }
    }
    rho.truncate(lags + 1);
    rho
}

/// Conditional least-squares AR(`p`) fit of `r` on the samples from `skip` on (`skip` >= p,
/// so that fits of several orders can share their samples).
pub fn ar_fit(r: &[f64], p: usize, skip: usize) -> ArFit {
    let n = r.len();
    let skip = skip.max(p).min(n);
    ar_fit_rows(r, p, skip..n)
}

/// Conditional least-squares AR(`p`) fit of `r` on the samples `rows` (each at least
/// `p`, so that its lags are in `r`).
fn ar_fit_rows(r: &[f64], p: usize, rows: impl Iterator<Item = usize> + Clone) -> ArFit {
    let used = rows.clone().count();
    if p == 0 {
        let ss: f64 = rows.map(|t| r[t] * r[t]).sum();
        return ArFit {
            phi: vec![],
            sigma2: ss / used.max(1) as f64,
            used,
        };
    }
    let mut a = DMatrix::<f64>::zeros(p, p);
    let mut b = DVector::<f64>::zeros(p);
    let mut yy = 0.0;
    for t in rows {
        yy += r[t] * r[t];
        for i in 0..p {
            let xi = r[t - 1 - i];
            b[i] += xi * r[t];
            for j in 0..=i {
                a[(i, j)] += xi * r[t - 1 - j];
            }
        }
    }
    for i in 0..p {
        for j in i + 1..p {
            a[(i, j)] = a[(j, i)];
        }
    }
    let phi = a
        .clone()
        .cholesky()
        .map(|c| c.solve(&b))
        .or_else(|| a.lu().solve(&b))
        .unwrap_or_else(|| DVector::zeros(p));
    let sse = (yy - phi.dot(&b)).max(0.0);
    ArFit {
        phi: phi.iter().copied().collect(),
        sigma2: sse / used.max(1) as f64,
        used,
    }
}

/// The order of `r`'s noise by BIC, `n ln sigma^2 + p ln n` on a common sample set.
pub fn select_order(r: &[f64], max: usize) -> usize {
    let max = max.min(r.len() / 20);
    let n = (r.len() - max) as f64;
    (0..=max)
        .map(|p| {
            let f = ar_fit(r, p, max);
            (
                p,
                n * f.sigma2.max(f64::MIN_POSITIVE).ln() + p as f64 * n.ln(),
            )
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |x| x.0)
}

/// One log as the likelihood sees it: its samples (sign applied, in g; on a uniform grid
/// when filtered), the compared ones, and the search window of its clock offset.
#[derive(Debug, Clone)]
pub struct CaseData {
    pub t: Vec<f64>,
    pub y: Vec<f64>,
    /// The compared samples (held fixed while the parameters move, so that the
    /// objective does not jump as samples enter or leave a moving window).
    pub idx: Range<usize>,
    /// Samples evaluated for a filtered model (`idx` with room for the filter's start).
    pub span: Range<usize>,
    /// SAE J211 filter class applied to the model on the log's grid, and its step.
    pub filter: Option<(u32, f64)>,
    /// The log itself was filtered (on its uniform grid).
    pub log_filtered: bool,
    /// Where the offset is searched.
    pub window: (f64, f64),
    /// Grid step of the offset's coarse search (half the log's median step).
    pub step: f64,
    /// Each sample is the model's mean over this period around its time (the log's
    /// median sample period): a sensor's anti-aliasing or an integrating converter. A
    /// run's signal steps at some events (the bag's release); a point sample of a step
    /// makes the likelihood jump as a parameter moves the step across a sample time,
    /// an average over the period makes it continuous (so does an anti-alias filter).
    pub width: f64,
    /// How the logger takes a sample: at its time, or the mean over `width`.
    pub sampling: Sampling,
    /// Each sample of `t` on the sensor's rail (+1 upper, -1 lower, in the sign of
    /// `y`; empty: none): censored, its likelihood that of being at or beyond the rail.
    pub clip: Vec<i8>,
}

/// Residuals of one case at one offset.
impl CaseData {
    /// The model as the logger samples it at the sorted times `x`, into `out`.
    fn sampled(&self, curve: &Curve, x: impl Iterator<Item = f64>, out: &mut Vec<f64>) {
        match self.sampling {
            Sampling::Point => curve.eval_sorted(x, out),
            Sampling::Mean => curve.mean_sorted(x, self.width, out),
        }
    }

    /// `model(t_i + offset) - y_i` over the compared samples, with those of a clipped
    /// log's rail (censored) as they come (`model - rail`).
    fn raw_residuals(&self, curve: &Curve, offset: f64, buf: &mut Vec<f64>) -> Vec<f64> {
        match self.filter {
            None => {
                self.sampled(
                    curve,
                    self.t[self.idx.clone()].iter().map(|t| t + offset),
                    buf,
                );
                buf.iter()
                    .zip(&self.y[self.idx.clone()])
                    .map(|(m, y)| m - y)
                    .collect()
            }
            Some((class, dt)) => {
                self.sampled(
                    curve,
                    self.t[self.span.clone()].iter().map(|t| t + offset),
                    buf,
                );
                let f =
                    crate::compare::cfc::cfc_filter(buf, dt, class).unwrap_or_else(|_| buf.clone());
                let a = self.idx.start - self.span.start;
                f[a..a + self.idx.len()]
                    .iter()
                    .zip(&self.y[self.idx.clone()])
                    .map(|(m, y)| m - y)
                    .collect()
            }
        }
    }

    /// The rail of each compared sample (empty when none is on it).
    fn compared_clip(&self) -> &[i8] {
        if self.clip.is_empty() {
            &[]
        } else {
            &self.clip[self.idx.clone()]
        }
    }

    /// `model(t_i + offset) - y_i` over the compared samples; a censored sample's is 0
    /// (it carries no value to fit: the residual-based steps, the noise order and the
    /// verdict take it as missing).
    pub fn residuals(&self, curve: &Curve, offset: f64, buf: &mut Vec<f64>) -> Vec<f64> {
        let mut r = self.raw_residuals(curve, offset, buf);
        for (x, c) in r.iter_mut().zip(self.compared_clip()) {
            if *c != 0 {
                *x = 0.0;
            }
        }
        r
    }

    /// The deviance at `offset` with noise order `p`.
    pub fn deviance_at(&self, curve: &Curve, offset: f64, p: usize, buf: &mut Vec<f64>) -> f64 {
        let r = self.raw_residuals(curve, offset, buf);
        let clip = self.compared_clip();
        if clip.iter().all(|c| *c == 0) {
            return ar_fit(&r, p, p).deviance();
        }
        censored_deviance(&r, clip, p)
    }

    /// The offset that minimises the deviance (order `p`) within the window: a coarse
    /// grid of the sum of squares (every few samples), then Brent's method around its
    /// best node. Returns (offset, deviance).
    pub fn best_offset(&self, curve: &Curve, p: usize) -> (f64, f64) {
        let mut buf = vec![];
        let (lo, hi) = self.window;
        let nodes = (((hi - lo) / self.step).ceil() as usize).max(1);
        let stride = (self.idx.len() / 400).max(1);
        // Every few compared samples, the model unfiltered (a filtered model moves its
        // minimum by far less than a node): only the node nearest the minimum is wanted.
        let coarse = |c: f64, buf: &mut Vec<f64>| -> f64 {
            let ts = self.t[self.idx.clone()].iter().step_by(stride);
            self.sampled(curve, ts.map(|t| t + c), buf);
            let free =
                |i: usize| self.clip.is_empty() || self.clip[self.idx.start + i * stride] == 0;
            buf.iter()
                .zip(self.y[self.idx.clone()].iter().step_by(stride))
                .enumerate()
                .filter(|(i, _)| free(*i))
                .map(|(_, (m, y))| (m - y) * (m - y))
                .sum::<f64>()
        };
        let mut best = (lo, f64::INFINITY);
        for k in 0..=nodes {
            let c = lo + (hi - lo) * k as f64 / nodes as f64;
            let f = coarse(c, &mut buf);
            if f < best.1 {
                best = (c, f);
            }
        }
        // The deviance at nine points across the node's neighbours (it can have more
        // than one dip there), then Brent's method about the best of them.
        let (a, b) = ((best.0 - self.step).max(lo), (best.0 + self.step).min(hi));
        if b <= a {
            return (a, self.deviance_at(curve, a, p, &mut buf));
        }
        let k = 8;
        let fine = (0..=k)
            .map(|i| {
                let c = a + (b - a) * i as f64 / k as f64;
                (c, self.deviance_at(curve, c, p, &mut buf))
            })
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .expect("nine points");
        let h = (b - a) / k as f64;
        let (a, b) = ((fine.0 - h).max(lo), (fine.0 + h).min(hi));
        let r = brent(|c| self.deviance_at(curve, c, p, &mut buf), a, b, 1e-7);
        if r.1 <= fine.1 {
            r
        } else {
            fine
        }
    }
}

/// ln Phi(x), the standard normal's log-cdf, accurate far into the lower tail.
pub fn ln_norm_cdf(x: f64) -> f64 {
    if x > -20.0 {
        (0.5 * statrs::function::erf::erfc(-x / std::f64::consts::SQRT_2)).ln()
    } else {
        // Mills' ratio: Phi(x) = phi(x) / -x (1 - 1/x^2 + 3/x^4 - ...).
        let x2 = x * x;
        -0.5 * x2 - (-x).ln() - 0.5 * (2.0 * std::f64::consts::PI).ln()
            + (1.0 - 1.0 / x2 + 3.0 / (x2 * x2)).ln()
    }
}

/// Minus twice the log-likelihood of residuals `r` (model - sample) of which those with
/// `clip != 0` are censored at the sensor's rail: the free samples' AR(`p`) Gaussian
/// likelihood (conditional on the free samples before them: rows whose lags reach a
/// censored sample are left out), each censored sample's probability of reading at or
/// beyond the rail under the noise's marginal distribution, `Phi(+-r / sigma_m)`
/// (Tobit). The innovation variance is profiled numerically (the censored terms depend
/// on it); without censored samples this is `ArFit::deviance`.
pub fn censored_deviance(r: &[f64], clip: &[i8], p: usize) -> f64 {
    let n = r.len();
    let ok = |t: usize| clip[t] == 0;
    let fit = ar_fit_rows(r, p, (p..n).filter(|&t| (t - p..=t).all(ok)));
    let used = fit.used;
    let ss = (fit.sigma2 * used as f64).max(f64::MIN_POSITIVE);
    let ratio = fit.variance_ratio().min(1e6);
    let censored: Vec<f64> = r
        .iter()
        .zip(clip)
        .filter(|(_, c)| **c != 0)
        .map(|(x, c)| *c as f64 * x)
        .collect();
    let d = |ln_s2: f64| -> f64 {
        let s2 = ln_s2.exp();
        let sm = (s2 * ratio).sqrt();
        used as f64 * ln_s2 + ss / s2
            - used as f64
            - 2.0 * censored.iter().map(|z| ln_norm_cdf(z / sm)).sum::<f64>()
    };
    let c = fit.sigma2.max(f64::MIN_POSITIVE).ln();
    brent(d, c - 8.0, c + 8.0, 1e-10).1
}

/// Brent's minimisation of `f` on [a, b] to absolute tolerance `tol` (golden sections
/// with parabolic steps). Hand-written: it runs inside every evaluation of the fit's
/// objective, on a closure that borrows scratch space, which argmin's solver state and
/// its `CostFunction` trait (shared `&self`) would make us clone per call.
pub fn brent(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, tol: f64) -> (f64, f64) {
    const CG: f64 = 0.381_966_011_250_105_1;
    let (mut a, mut b) = (a.min(b), a.max(b));
    let mut x = a + CG * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = f(x);
    let (mut fw, mut fv) = (fx, fx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..100 {
        let xm = 0.5 * (a + b);
        let tol1 = tol + 1e-10 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            if p.abs() < (0.5 * q * e).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = if xm >= x { tol1 } else { -tol1 };
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= xm { a - x } else { b - x };
            d = CG * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        let fu = f(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    // The ends are candidates too (a minimum on the window's edge).
    for end in [a, b] {
        let fe = f(end);
        if fe < fx {
            (x, fx) = (end, fe);
        }
    }
    (x, fx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ar_fit_recovers_a_known_process() {
        // AR(2) with phi = (0.6, -0.3), unit innovations, from a fixed generator.
        let mut s = 12345u64;
        let mut g = || {
            let mut u = || {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64
            };
            let (a, b) = (u().max(1e-300), u());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        };
        let mut x = vec![0.0f64; 40_000];
        for t in 2..x.len() {
            x[t] = 0.6 * x[t - 1] - 0.3 * x[t - 2] + g();
        }
        let f = ar_fit(&x, 2, 2);
        assert!(
            (f.phi[0] - 0.6).abs() < 0.02 && (f.phi[1] + 0.3).abs() < 0.02,
            "{:?}",
            f.phi
        );
        assert!((f.sigma2 - 1.0).abs() < 0.03);
        assert_eq!(select_order(&x, MAX_ORDER), 2);
        // The fitted process's lag-1 autocorrelation: phi1 / (1 - phi2) = 0.4615.
        let r1 = autocorrelations(&[0.6, -0.3], 1)[1];
        assert!((r1 - 0.6 / 1.3).abs() < 1e-12);
        // Variance ratio of AR(1): 1 / (1 - phi^2).
        let a1 = ArFit {
            phi: vec![0.8],
            sigma2: 1.0,
            used: 1,
        };
        assert!((a1.variance_ratio() - 1.0 / 0.36).abs() < 1e-9);
    }

    #[test]
    fn the_censored_deviance_without_censored_samples_is_the_gaussian_one() {
        // Profiling sigma numerically lands where the closed form does.
        let r: Vec<f64> = (0..500)
            .map(|i| ((i * 7919) % 1000) as f64 / 1000.0 - 0.5)
            .collect();
        for p in [0, 1, 3] {
            let want = ar_fit(&r, p, p).deviance();
            let got = censored_deviance(&r, &vec![0; r.len()], p);
            assert!(
                (got - want).abs() < 1e-6 * want.abs().max(1.0),
                "{p}: {got} {want}"
            );
        }
    }

    #[test]
    fn brent_finds_a_minimum_and_the_edge() {
        let (x, f) = brent(|x| (x - 0.3).powi(2) + 1.0, 0.0, 1.0, 1e-9);
        assert!((x - 0.3).abs() < 1e-7 && (f - 1.0).abs() < 1e-12);
        let (x, _) = brent(|x| x, 0.2, 1.0, 1e-9);
        assert_eq!(x, 0.2);
    }
}
