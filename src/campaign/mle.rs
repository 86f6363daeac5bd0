//! The maximum-likelihood fit of one family (normal, lognormal, uniform, triangular)
//! about a location that is a constant or a line in a condition, to estimates that carry
//! their own measurement error or are censored (`dispersion` chooses among the families
//! and gives the intervals).
//!
//! The measurement-error model: test i's estimate is its true value (drawn from the
//! dispersion) plus a normal error whose sd is its 95 % profile interval's half width
//! over 1.96. For the lognormal the error is taken in log space, from the interval of
//! the log (a profile-likelihood interval maps through the logarithm exactly). The
//! likelihood of an estimate is the family's density convolved with that error
//! (`Dist::pdf_observed`), so the fitted scatter is the parameter's own, not the
//! estimates' (which the errors widen): it is what the Monte Carlo draws.
//!

use crate::config::file::TrendSpace;
use crate::dist::{Dist, Family};

use serde::Serialize;

/// Where the location lies: a constant, or a line in a condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Location {
    Constant,
    Trend { space: TrendSpace },
}

/// What an estimate says of its test's true value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Limit {
    /// An estimate with its measurement error (a two-sided interval).
    Observed,
    /// Only that it lies below this value (an interval resolved on its upper side
    /// alone: the log says "below", and no more).
    Below(f64),
    /// Only that it lies above this value.
    Above(f64),
}

/// The estimates of one parameter: values, their measurement sds (in the value and in
/// its log; NaN where not known), the tests' conditions (for a trend), and what each
/// estimate says (a censored one's `x` is its limit).
#[derive(Debug, Clone)]
pub struct Sample {
    pub x: Vec<f64>,
    pub s: Vec<f64>,
    pub s_log: Vec<f64>,
    pub c: Vec<f64>,
    pub lim: Vec<Limit>,
}

impl Sample {
    /// A sample of observed estimates only.
    pub fn observed(x: Vec<f64>, s: Vec<f64>, s_log: Vec<f64>, c: Vec<f64>) -> Sample {
        let n = x.len();
        Sample {
            x,
            s,
            s_log,
            c,
            lim: vec![Limit::Observed; n],
        }
    }

    /// The estimates at indices `k`, in that order.
    pub fn subset(&self, k: &[usize]) -> Sample {
        let pick = |v: &Vec<f64>| k.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        Sample {
            x: pick(&self.x),
            s: pick(&self.s),
            s_log: pick(&self.s_log),
            c: pick(&self.c),
            lim: k.iter().map(|&i| self.lim[i]).collect(),
        }
    }

    /// How many estimates are observed (not censored).
    pub fn observed_count(&self) -> usize {
        self.lim.iter().filter(|l| **l == Limit::Observed).count()
    }
}

/// A fitted dispersion: the family, its location function and scatter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Model {
    pub family: Family,
    pub location: Location,
    /// Constant: [m]. Trend: the line's intercept and slope about the conditions'
    /// centre `c0` (in log of the condition for space log, and in log of the location).
    pub line: Vec<f64>,
    pub c0: f64,
    /// Scatter parameters (sd, log sd, half width; below and above the mode).
    pub scatter: Vec<f64>,
}

impl Model {
    /// The location at condition `c`.
    pub fn loc(&self, c: f64) -> f64 {
        match self.location {
            Location::Constant => self.line[0],
            Location::Trend {
                space: TrendSpace::Linear,
            } => self.line[0] + self.line[1] * (c - self.c0),
            Location::Trend {
                space: TrendSpace::Log,
            } => (self.line[0] + self.line[1] * (c.ln() - self.c0)).exp(),
        }
    }

    /// The distribution at condition `c`.
    pub fn at(&self, c: f64) -> Dist {
        Dist::new(
            self.family,
            self.loc(c),
            self.scatter[0],
            self.scatter.get(1).copied().unwrap_or(0.0),
        )
    }

    /// The measurement sd of estimate `i` in this family's space.
    fn err(&self, s: &Sample, i: usize) -> f64 {
        if self.family.log_space() {
            s.s_log[i]
        } else {
            s.s[i]
        }
    }

    /// Minus the log-likelihood of the sample.
    pub fn nll(&self, s: &Sample) -> f64 {
        let mut t = 0.0;
        for i in 0..s.x.len() {
            let d = self.at(s.c[i]);
            if !d.valid() {
                return f64::INFINITY;
            }
            // A censored estimate: the probability of its side of the limit.
            let p = match s.lim[i] {
                Limit::Observed => d.pdf_observed(s.x[i], self.err(s, i)),
                Limit::Below(u) => d.cdf(u),
                Limit::Above(l) => 1.0 - d.cdf(l),
            };
            if !(p > 0.0) {
                return f64::INFINITY;
            }
            t -= p.ln();
        }
        t
    }

    /// Each estimate's distribution function at itself (uniform under the model). A
    /// censored estimate's is drawn uniformly over its side of the limit (the randomised
    /// transform, uniform under the model too), from a fixed sequence.
    pub fn pit(&self, s: &Sample) -> Vec<f64> {
        (0..s.x.len())
            .map(|i| {
                let d = self.at(s.c[i]);
                // A fixed low-discrepancy fraction per estimate (golden ratio).
                let v = ((i as f64 + 1.0) * 0.618_033_988_749_894_9).fract();
                match s.lim[i] {
                    Limit::Observed => d.cdf_observed(s.x[i], self.err(s, i)),
                    Limit::Below(u) => v * d.cdf(u),
                    Limit::Above(l) => {
                        let f = d.cdf(l);
                        f + v * (1.0 - f)
                    }
                }
            })
            .collect()
    }

    /// The free numbers of the model (line, then log scatter).
    fn theta(&self) -> Vec<f64> {
        let mut v = self.line.clone();
        v.extend(self.scatter.iter().map(|x| x.ln()));
        v
    }

    fn with_theta(&self, th: &[f64]) -> Model {
        let k = self.line.len();
        Model {
            line: th[..k].to_vec(),
            scatter: th[k..].iter().map(|x| x.exp()).collect(),
            ..self.clone()
        }
    }

    /// Number of fitted parameters (for AIC).
    pub fn parameters(&self) -> usize {
        self.line.len() + self.scatter.len()
    }
}

/// argmin's view of a closure.
/// Nelder-Mead from `x0` (steps `step` per axis), restarted from its result until it
/// stops improving (at most four rounds; `minimise::rounds`).
fn minimise(f: &(dyn Fn(&[f64]) -> f64 + Sync), x0: &[f64], step: &[f64]) -> (Vec<f64>, f64) {
    let safe = |x: &[f64]| {
        let v = f(x);
        if v.is_finite() {
            v
        } else {
            crate::minimise::BAD_POINT
        }
    };
    let out = crate::minimise::rounds(
        &safe,
        x0,
        f(x0),
        &|x, shrink| {
            let mut simplex = vec![x.to_vec()];
            for i in 0..x.len() {
                let mut v = x.to_vec();
                v[i] += step[i] * shrink;
                simplex.push(v);
            }
            simplex
        },
        &mut |_, _| {},
        &|b| b.to_vec(),
        &crate::minimise::Restarts {
            scales: &[1.0, 0.3, 0.1, 0.03],
            sd_tolerance: 1e-12,
            max_iters: 3000,
            stop: crate::minimise::Stop::UnlessImproved,
        },
    );
    (out.x, out.f)
}

/// Weighted least squares of y on the design's rows (1, u): (intercept, slope).
pub(super) fn line_fit(u: &[f64], y: &[f64]) -> (f64, f64) {
    let n = u.len() as f64;
    let mu = u.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = u.iter().map(|a| (a - mu).powi(2)).sum();
    let sxy: f64 = u.iter().zip(y).map(|(a, b)| (a - mu) * (b - my)).sum();
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (my - b * mu, b)
}

/// Whether the location is a line in log space (of the values and the conditions).
pub(super) fn is_log_line(location: Location) -> bool {
    matches!(
        location,
        Location::Trend {
            space: TrendSpace::Log
        }
    )
}

/// A sample laid out for a line through it: the conditions' coordinates (`coord`) about
/// their mean `c0` (0 for a constant location), and the values in the line's space
/// (their logs for a line in log space).
pub(super) struct LineData {
    pub c0: f64,
    pub uc: Vec<f64>,
    pub y: Vec<f64>,
}

impl LineData {
    pub fn of(location: Location, s: &Sample) -> LineData {
        let u: Vec<f64> = s.c.iter().map(|&c| coord(location, c)).collect();
        let c0 = match location {
            Location::Constant => 0.0,
            _ => u.iter().sum::<f64>() / s.x.len() as f64,
        };
        let uc = u.iter().map(|a| a - c0).collect();
        let y = if is_log_line(location) {
            s.x.iter().map(|x| x.ln()).collect()
        } else {
            s.x.clone()
        };
        LineData { c0, uc, y }
    }
}

/// The condition's coordinate on the line (its log for space log).
pub(super) fn coord(location: Location, c: f64) -> f64 {
    match location {
        Location::Trend {
            space: TrendSpace::Log,
        } => c.ln(),
        _ => c,
    }
}

/// The maximum-likelihood model of `family` about `location` (None when the family
/// cannot describe the sample: a lognormal of non-positive values, or a trend in log
/// space with non-positive conditions).
pub fn fit(family: Family, location: Location, s: &Sample) -> Option<Model> {
    let n = s.x.len();
    if n < 2 {
        return None;
    }
    let obs: Vec<usize> = (0..n).filter(|&i| s.lim[i] == Limit::Observed).collect();
    if obs.len() < 2 {
        return None;
    }
    if family.log_space() && s.x.iter().any(|&x| !(x > 0.0)) {
        return None;
    }
    if family.log_space() && obs.iter().any(|&i| s.s_log[i].is_nan()) {
        return None;
    }
    let log_loc = is_log_line(location);
    if log_loc && (s.c.iter().any(|&c| !(c > 0.0)) || s.x.iter().any(|&x| !(x > 0.0))) {
        return None;
    }
    // The start: least squares of the value (its log when the line is in log space).
    let LineData { c0, uc, y } = LineData::of(location, s);
    let (a, b) = match location {
        Location::Constant => (y.iter().sum::<f64>() / n as f64, 0.0),
        _ => line_fit(&uc, &y),
    };
    let line = match location {
        Location::Constant => vec![a],
        _ => vec![a, b],
    };
    let base = Model {
        family,
        location,
        line: line.clone(),
        c0,
        scatter: vec![],
    };
    let loc: Vec<f64> = (0..n)
        .map(|i| {
            Model {
                scatter: vec![1.0, 1.0],
                ..base.clone()
            }
            .loc(s.c[i])
        })
        .collect();
    let r: Vec<f64> = (0..n).map(|i| s.x[i] - loc[i]).collect();
    let spread = {
        let m = r.iter().sum::<f64>() / n as f64;
        let v = r.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n as f64;
        let range = r.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - r.iter().cloned().fold(f64::INFINITY, f64::min);
        let scale = s.x.iter().map(|x| x.abs()).fold(0.0, f64::max).max(1e-300);
        (v.sqrt(), range.max(1e-9 * scale))
    };
    let starts: Vec<Vec<f64>> = match family {
        Family::Normal => vec![vec![spread.0.max(spread.1 * 0.05)]],
        Family::Lognormal => {
            let lr: Vec<f64> = (0..n)
                .map(|i| (s.x[i] / loc[i].max(1e-300)).ln())
                .filter(|v| v.is_finite())
                .collect();
            let m = lr.iter().sum::<f64>() / lr.len().max(1) as f64;
            let v = lr.iter().map(|x| (x - m).powi(2)).sum::<f64>() / lr.len().max(1) as f64;
            vec![vec![v.sqrt().max(1e-3)]]
        }
        Family::Uniform => [0.6, 0.9, 1.5].iter().map(|k| vec![k * spread.1]).collect(),
        Family::Triangular => {
            let mut v = vec![];
            for (kl, ku) in [(1.0, 1.0), (0.5, 1.5), (1.5, 0.5), (0.3, 0.3)] {
                v.push(vec![kl * spread.1, ku * spread.1]);
            }
            v
        }
    };
    let mut best: Option<(Model, f64)> = None;
    for sc in starts {
        let m0 = Model {
            scatter: sc,
            ..base.clone()
        };
        // A lognormal's location must stay positive: start it at the median's line.
        let m0 = if family.log_space() && !log_loc {
            let mut m = m0;
            if (0..n).any(|i| m.loc(s.c[i]) <= 0.0) {
                m.line = match location {
                    Location::Constant => vec![s
                        .x
                        .iter()
                        .map(|x| x.ln())
                        .sum::<f64>()
                        .exp()
                        .powf(1.0 / n as f64)],
                    _ => vec![s.x.iter().sum::<f64>() / n as f64, 0.0],
                };
            }
            m
        } else {
            m0
        };
        let th0 = m0.theta();
        let reach = uc.iter().fold(1e-300, |a: f64, x| a.max(x.abs()));
        let size = spread.0.max(spread.1 * 0.1);
        let step: Vec<f64> = (0..th0.len())
            .map(|i| match (i, log_loc) {
                (0, true) => 0.05,
                (0, false) => 0.1 * size.max(th0[0].abs() * 1e-3),
                (1, true) if m0.line.len() == 2 => 0.05 / reach,
                (1, false) if m0.line.len() == 2 => 0.1 * size / reach,
                _ => 0.3,
            })
            .collect();
        let f = |th: &[f64]| m0.with_theta(th).nll(s);
        let (th, fv) = minimise(&f, &th0, &step);
        if fv.is_finite() && best.as_ref().is_none_or(|b| fv < b.1) {
            best = Some((m0.with_theta(&th), fv));
        }
    }
    best.filter(|b| b.1 < 1e299).map(|b| b.0)
}

/// The Anderson-Darling statistic of probability-integral-transform values.
pub fn anderson_darling(u: &[f64]) -> f64 {
    let mut v: Vec<f64> = u.iter().map(|x| x.clamp(1e-12, 1.0 - 1e-12)).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let s: f64 = (0..n)
        .map(|i| (2 * i + 1) as f64 * (v[i].ln() + (1.0 - v[n - 1 - i]).ln()))
        .sum();
    -(n as f64) - s / n as f64
}
