//! Does the best run explain the log? The residuals at the optimum against the log's
//! own noise, estimated from the log alone (not from the residuals, which would take
//! any misfit for noise).
//!
//! The noise floor is the stretch of log before the run's first motion (up to
//! `QUIET_MAX_S` of it, detrended by a straight line): its variance and its lag-1
//! autocorrelation. A log with too little of it falls back on the second differences of
//! the compared samples (a robust MAD estimate, which assumes white noise and a signal
//! smooth at the sampling rate), and says so. Three one-sided tests at `ALPHA` each:
//! - magnitude: the residuals' mean square against the floor's variance, on the log
//!   scale with the sampling variance of both for a process of that autocorrelation
//!   (`Var(ln s^2) = 2 (1 + rho^2) / (n (1 - rho^2))`);
//! - structure: the residuals' lag-1 autocorrelation against the floor's (a misfit is
//!   smooth, so it raises it: a model off by a curve reads as rho near 1), with
//!   `Var(rho_hat) = (1 - rho^2) / n` for each;
//! - bias: the residuals' mean against its standard error under the floor's
//!   autocorrelation (long-run variance `(1 + rho) / (1 - rho)` times the variance).

use super::likelihood::{ar_fit, select_order, CaseData, MAX_ORDER};
use serde::Serialize;
use std::ops::Range;

/// Longest stretch of log before first motion taken for the noise floor, s.
pub const QUIET_MAX_S: f64 = 1.0;
/// Fewest samples for a floor from the quiet stretch.
pub const QUIET_MIN_SAMPLES: usize = 50;
/// Level of each test (three tests: a run that explains its log fails one with
/// probability about 0.3 %).
pub const ALPHA: f64 = 0.001;

/// The log's own noise.
#[derive(Debug, Clone, Serialize)]
pub struct NoiseFloor {
    /// Where it was estimated.
    pub source: String,
    pub samples: usize,
    /// Standard deviation of the noise, in the log's unit (g).
    pub rms: f64,
    pub lag1_autocorrelation: f64,
    /// Noise order chosen by BIC for the floor (0: white).
    pub order: usize,
}

/// The residuals' own noise model (what the likelihood fits to them): its level beside
/// the log's floor, which the verdict judges by. On a real log the two differ by what
/// the run does not reproduce (the opening's vibration, a misfit).
#[derive(Debug, Clone, Serialize)]
pub struct ResidualNoise {
    /// AR order by BIC.
    pub order: usize,
    /// The process's standard deviation (g): the innovations' times the AR variance
    /// ratio.
    pub rms: f64,
    pub lag1_autocorrelation: f64,
}

impl ResidualNoise {
    /// The model of `r`'s noise, by BIC up to `MAX_ORDER`.
    pub fn of(r: &[f64]) -> ResidualNoise {
        let order = select_order(r, MAX_ORDER);
        let f = ar_fit(r, order, order);
        let ratio = f.variance_ratio();
        ResidualNoise {
            order,
            rms: (f.sigma2 * if ratio.is_finite() { ratio } else { 1.0 }).sqrt(),
            lag1_autocorrelation: if order == 0 { 0.0 } else { f.rho1() },
        }
    }
}

/// What the residuals of one case say.
#[derive(Debug, Clone, Serialize)]
pub struct CaseVerdict {
    pub explains_log: bool,
    pub reason: String,
    /// What the verdict judged by: the log's own noise (`noise.source` says where).
    pub judged_by: String,
    pub noise: NoiseFloor,
    /// The residuals' own noise model, beside it.
    pub residual_noise: ResidualNoise,
    pub residual_rms: f64,
    pub residual_lag1_autocorrelation: f64,
    pub residual_mean: f64,
    /// The three statistics (each standard normal under "the run explains the log").
    pub z_magnitude: f64,
    pub z_structure: f64,
    pub z_bias: f64,
}

/// One-sided standard normal quantile at 1 - ALPHA, and the two-sided one.
fn z_one() -> f64 {
    normal_quantile(1.0 - ALPHA)
}
fn z_two() -> f64 {
    normal_quantile(1.0 - 0.5 * ALPHA)
}

pub fn normal_quantile(p: f64) -> f64 {
    crate::dist::inv_phi(p)
}

fn lag1(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 3 {
        return 0.0;
    }
    let m = x.iter().sum::<f64>() / n as f64;
    let den: f64 = x.iter().map(|v| (v - m) * (v - m)).sum();
    let num: f64 = x.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum();
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// The noise floor of `case` from its samples `quiet` (before first motion), or from
/// the second differences of its compared samples when `quiet` is too short.
pub fn noise_floor(case: &CaseData, quiet: Range<usize>) -> NoiseFloor {
    if quiet.len() >= QUIET_MIN_SAMPLES {
        let t = &case.t[quiet.clone()];
        let y = &case.y[quiet.clone()];
        // Straight-line detrend (least squares).
        let n = t.len() as f64;
        let (tm, ym) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
        let stt: f64 = t.iter().map(|x| (x - tm) * (x - tm)).sum();
        let sty: f64 = t.iter().zip(y).map(|(x, v)| (x - tm) * (v - ym)).sum();
        let b = if stt > 0.0 { sty / stt } else { 0.0 };
        let d: Vec<f64> = t
            .iter()
            .zip(y)
            .map(|(x, v)| v - ym - b * (x - tm))
            .collect();
        let var = d.iter().map(|x| x * x).sum::<f64>() / (n - 2.0).max(1.0);
        let order = select_order(&d, MAX_ORDER);
        let rho = if order == 0 {
            0.0
        } else {
            ar_fit(&d, order, order).rho1()
        };
        return NoiseFloor {
            source: format!(
                "the {:.3} s of log before the run's first motion ({} samples)",
                t[t.len() - 1] - t[0],
                t.len()
            ),
            samples: t.len(),
            rms: var.sqrt(),
            lag1_autocorrelation: rho,
            order,
        };
    }
    let y = &case.y[case.idx.clone()];
    let mut d: Vec<f64> = y
        .windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
        .collect();
    d.sort_by(|a, b| a.total_cmp(b));
    let mad = d.get(d.len() / 2).copied().unwrap_or(0.0);
    // |N(0, 6 s^2)| has median 0.6745 sqrt(6) s.
    let rms = mad / (0.674_489_750_196_081_7 * 6f64.sqrt());
    NoiseFloor {
        source: format!(
            "the second differences of the {} compared samples (white noise assumed: the log has fewer than {QUIET_MIN_SAMPLES} samples before the run's first motion)",
            y.len()
        ),
        samples: y.len(),
        rms,
        lag1_autocorrelation: 0.0,
        order: 0,
    }
}

/// The verdict on residuals `r` against the floor `noise`.
pub fn judge(r: &[f64], noise: NoiseFloor) -> CaseVerdict {
    let residual_noise = ResidualNoise::of(r);
    let n = r.len().max(1) as f64;
    let m = noise.samples.max(1) as f64;
    let ms = r.iter().map(|x| x * x).sum::<f64>() / n;
    let mean = r.iter().sum::<f64>() / n;
    let rho_q = noise.lag1_autocorrelation.clamp(-0.99, 0.99);
    let rho_r = lag1(r);
    let var_q = noise.rms * noise.rms;
    let dof = |k: f64| k * (1.0 - rho_q * rho_q) / (1.0 + rho_q * rho_q);
    let z_mag = if var_q > 0.0 {
        (ms / var_q).ln() / (2.0 / dof(n) + 2.0 / dof(m)).sqrt()
    } else {
        f64::INFINITY
    };
    let v_r = (1.0 - rho_q * rho_q) / n;
    let v_q = (1.0 - rho_q * rho_q) / m;
    let z_str = (rho_r - rho_q) / (v_r + v_q).sqrt();
    let lr = var_q * (1.0 + rho_q) / (1.0 - rho_q);
    let z_bias = if lr > 0.0 {
        mean / (lr / n).sqrt()
    } else {
        f64::INFINITY
    };
    let mut why = vec![];
    if z_mag > z_one() {
        why.push(format!(
            "the residuals are {:.2} times the log's own noise (rms {:.4} against {:.4})",
            (ms / var_q).sqrt(),
            ms.sqrt(),
            noise.rms
        ));
    }
    if z_str > z_one() {
        why.push(format!(
            "the residuals have systematic structure (lag-1 autocorrelation {rho_r:.3} where the log's noise has {rho_q:.3})"
        ));
    }
    if z_bias.abs() > z_two() {
        why.push(format!(
            "the residuals have a mean of {mean:+.4} ({:.1} standard errors of the noise): a bias the run does not reproduce",
            z_bias.abs()
        ));
    }
    let explains = why.is_empty();
    let judged_by = format!(
        "the log's own noise, rms {:.4} (lag-1 {rho_q:.3}), from {}; beside it the residuals' own noise model, AR({}), rms {:.4} (lag-1 {:.3})",
        noise.rms,
        noise.source,
        residual_noise.order,
        residual_noise.rms,
        residual_noise.lag1_autocorrelation
    );
    let reason = if explains {
        format!(
            "the residuals (rms {:.4}, lag-1 autocorrelation {rho_r:.3}) are consistent with the log's own noise (rms {:.4}, lag-1 {rho_q:.3}, from {})",
            ms.sqrt(),
            noise.rms,
            noise.source
        )
    } else {
        format!("{} (the noise from {})", why.join("; "), noise.source)
    };
    CaseVerdict {
        explains_log: explains,
        reason,
        judged_by,
        noise,
        residual_noise,
        residual_rms: ms.sqrt(),
        residual_lag1_autocorrelation: rho_r,
        residual_mean: mean,
        z_magnitude: z_mag,
        z_structure: z_str,
        z_bias,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gauss(seed: u64, n: usize) -> Vec<f64> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| StandardNormal.sample(&mut r)).collect()
    }

    fn floor(rms: f64, rho: f64, samples: usize) -> NoiseFloor {
        NoiseFloor {
            source: "test".into(),
            samples,
            rms,
            lag1_autocorrelation: rho,
            order: 1,
        }
    }

    #[test]
    fn noise_like_the_floor_is_explained_and_a_misfit_is_not() {
        // False alarms over many seeds stay near the tests' level; a smooth misfit of a
        // tenth of the noise's size over 3000 samples, or twice the noise, is caught.
        let mut alarms = 0;
        for seed in 0..200 {
            let r: Vec<f64> = gauss(seed, 3000).iter().map(|x| 0.3 * x).collect();
            // The floor's own sampling error: estimated from 200 other samples.
            let q = gauss(seed + 10_000, 200);
            let s = (q.iter().map(|x| x * x).sum::<f64>() / 200.0).sqrt() * 0.3;
            if !judge(&r, floor(s, lag1(&q), 200)).explains_log {
                alarms += 1;
            }
        }
        assert!(alarms <= 3, "{alarms} false alarms in 200");
        let r: Vec<f64> = gauss(1, 3000)
            .iter()
            .enumerate()
            .map(|(i, x)| 0.3 * x + 0.4 * (i as f64 / 300.0).sin())
            .collect();
        let v = judge(&r, floor(0.3, 0.0, 200));
        assert!(
            !v.explains_log && v.reason.contains("structure"),
            "{}",
            v.reason
        );
        let r: Vec<f64> = gauss(2, 3000).iter().map(|x| 0.6 * x).collect();
        let v = judge(&r, floor(0.3, 0.0, 200));
        assert!(
            !v.explains_log && v.reason.contains("times the log's own noise"),
            "{}",
            v.reason
        );
    }
}
