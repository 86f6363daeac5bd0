//! The logger between the forebody's acceleration and a log: how it samples, its analog
//! anti-alias filter, and the range of its sensor.
//!
//! A log is not the acceleration: it is what a logger made of it. The anti-alias filter
//! is an analog low-pass in front of the converter, continuous and causal, with its phase
//! lag; the converter then takes the filter's output at an instant (`point`, most
//! loggers) or integrates it over the sample period (`mean`, integrating converters).
//! The sensor saturates at its range: a sample on the rail says only that the signal was
//! at or beyond it.
//!
//! The filters are the standard all-pole low-passes (Butterworth, and Bessel normalised
//! to -3 dB at the cutoff, as datasheets and SciPy's `bessel(norm='mag')` give them),
//! realised as state-space systems in time scaled by the cutoff's angular frequency and
//! stepped exactly for an input linear between grid points (first-order hold: the matrix
//! exponential of the augmented system). Hand-written: no crate in the tree designs
//! analog prototypes and steps them on a time grid.

use nalgebra::{DMatrix, DVector};
use std::fmt;

/// How the converter takes each sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// The (filtered) signal at the sample's time.
    #[default]
    Point,
    /// The (filtered) signal's mean over the sample period about the sample's time.
    Mean,
}

/// The family of an anti-alias filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterKind {
    Butterworth,
    Bessel,
}

impl fmt::Display for FilterKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FilterKind::Butterworth => "butterworth",
            FilterKind::Bessel => "bessel",
        })
    }
}

/// Highest filter order accepted.
pub const MAX_ORDER: usize = 8;

/// An analog low-pass: family, order, -3 dB cutoff.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AntiAlias {
    pub kind: FilterKind,
    pub order: usize,
    pub cutoff_hz: f64,
}

impl fmt::Display for AntiAlias {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}Hz", self.kind, self.order, self.cutoff_hz)
    }
}

/// What is said about the logger's filter: none, a given one, or a family whose cutoff
/// is to be fitted.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AntiAliasSpec {
    #[default]
    None,
    Given(AntiAlias),
    Fit {
        kind: FilterKind,
        order: usize,
    },
}

impl fmt::Display for AntiAliasSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AntiAliasSpec::None => f.write_str("none"),
            AntiAliasSpec::Given(a) => a.fmt(f),
            AntiAliasSpec::Fit { kind, order } => write!(f, "fit:{kind}:{order}"),
        }
    }
}

impl std::str::FromStr for AntiAliasSpec {
    type Err = String;

    /// `none`, `butterworth:ORDER:FREQ`, `bessel:ORDER:FREQ` (FREQ in Hz, `Hz` or `kHz`
    /// suffix optional), `fit` (a 2-pole Butterworth), `fit:KIND:ORDER`.
    fn from_str(s: &str) -> Result<Self, String> {
        let parts: Vec<&str> = s.trim().split(':').map(str::trim).collect();
        let kind = |k: &str| match k.to_ascii_lowercase().as_str() {
            "butterworth" => Ok(FilterKind::Butterworth),
            "bessel" => Ok(FilterKind::Bessel),
            other => Err(format!(
                "unknown filter kind '{other}' (known: butterworth, bessel)"
            )),
        };
        let order = |o: &str| -> Result<usize, String> {
            match o.parse::<usize>() {
                Ok(n) if (1..=MAX_ORDER).contains(&n) => Ok(n),
                _ => Err(format!(
                    "order '{o}': expected a whole number from 1 to {MAX_ORDER}"
                )),
            }
        };
        let usage =
            "expected none, butterworth:ORDER:FREQ, bessel:ORDER:FREQ, fit or fit:KIND:ORDER";
        match parts.as_slice() {
            ["none"] => Ok(AntiAliasSpec::None),
            ["fit"] => Ok(AntiAliasSpec::Fit {
                kind: FilterKind::Butterworth,
                order: 2,
            }),
            ["fit", k, o] => Ok(AntiAliasSpec::Fit {
                kind: kind(k)?,
                order: order(o)?,
            }),
            [k, o, f] => {
                let (kind, order) = (kind(k)?, order(o)?);
                let low = f.to_ascii_lowercase();
                let (num, scale) = if let Some(x) = low.strip_suffix("khz") {
                    (x, 1e3)
                } else if let Some(x) = low.strip_suffix("hz") {
                    (x, 1.0)
                } else {
                    (low.as_str(), 1.0)
                };
                let hz = num
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .map(|v| v * scale)
                    .filter(|v| v.is_finite() && *v > 0.0)
                    .ok_or_else(|| format!("cutoff '{f}': expected a positive frequency (Hz)"))?;
                Ok(AntiAliasSpec::Given(AntiAlias {
                    kind,
                    order,
                    cutoff_hz: hz,
                }))
            }
            _ => Err(usage.into()),
        }
    }
}

/// The monic denominator of the family's normalised low-pass (cutoff 1 rad/s at -3 dB),
/// lowest power first: `s^n + c[n-1] s^(n-1) + ... + c[0]`, numerator `c[0]` (unit DC
/// gain).
pub fn denominator(kind: FilterKind, n: usize) -> Vec<f64> {
    match kind {
        FilterKind::Butterworth => {
            // Products of s^2 + 2 sin((2k-1) pi / 2n) s + 1, and s + 1 for odd n.
            let mut p = vec![1.0];
            for k in 1..=n / 2 {
                let b = 2.0 * ((2 * k - 1) as f64 * std::f64::consts::PI / (2 * n) as f64).sin();
                p = poly_mul(&p, &[1.0, b, 1.0]);
            }
            if n % 2 == 1 {
                p = poly_mul(&p, &[1.0, 1.0]);
            }
            p.truncate(n);
            p
        }
        FilterKind::Bessel => {
            // The reverse Bessel polynomial, a_k = (2n - k)! / (2^(n-k) k! (n-k)!)
            // (unit group delay at DC), its frequency scaled so that |H(j)| = 1/sqrt 2.
            let fact = |m: usize| (1..=m).map(|i| i as f64).product::<f64>();
            let a: Vec<f64> = (0..=n)
                .map(|k| fact(2 * n - k) / (2f64.powi((n - k) as i32) * fact(k) * fact(n - k)))
                .collect();
            let gain2 = |w: f64, a: &[f64]| {
                let (re, im) = at_jw(a, w);
                a[0] * a[0] / (re * re + im * im)
            };
            // |H| falls monotonically: bisect for the -3 dB frequency.
            let (mut lo, mut hi) = (1e-3f64, 1e3f64);
            for _ in 0..200 {
                let mid = (lo * hi).sqrt();
                if gain2(mid, &a) > 0.5 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let w3 = (lo * hi).sqrt();
            // H(s w3): coefficients a_k w3^k, made monic.
            let lead = a[n] * w3.powi(n as i32);
            (0..n).map(|k| a[k] * w3.powi(k as i32) / lead).collect()
        }
    }
}

/// A polynomial (coefficients lowest power first) at `j w`: (real, imaginary part).
fn at_jw(c: &[f64], w: f64) -> (f64, f64) {
    let (mut re, mut im) = (0.0, 0.0);
    for (k, c) in c.iter().enumerate() {
        let m = c * w.powi(k as i32);
        match k % 4 {
            0 => re += m,
            1 => im += m,
            2 => re -= m,
            _ => im -= m,
        }
    }
    (re, im)
}

/// The product of two polynomials, coefficients lowest power first.
fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// An anti-alias filter ready to step a signal sampled on a uniform grid.
#[derive(Debug, Clone)]
pub struct AnalogFilter {
    pub spec: AntiAlias,
    /// Companion-form system in normalised time (cutoff 1 rad/s).
    a: DMatrix<f64>,
    /// Output row: `c0 x_1`.
    c0: f64,
}

/// One grid step of the discretised filter: `x' = phi x + g0 u_k + g1 (u_k+1 - u_k)`.
#[derive(Debug, Clone)]
pub struct Stepper {
    phi: DMatrix<f64>,
    g0: DVector<f64>,
    g1: DVector<f64>,
    c0: f64,
}

impl AnalogFilter {
    pub fn new(spec: AntiAlias) -> AnalogFilter {
        let n = spec.order;
        let d = denominator(spec.kind, n);
        let mut a = DMatrix::zeros(n, n);
        for i in 0..n - 1 {
            a[(i, i + 1)] = 1.0;
        }
        for k in 0..n {
            a[(n - 1, k)] = -d[k];
        }
        AnalogFilter { spec, a, c0: d[0] }
    }

    /// The frequency response at `f_hz`: (magnitude, phase in radians).
    pub fn response(&self, f_hz: f64) -> (f64, f64) {
        let w = f_hz / self.spec.cutoff_hz;
        let mut d = denominator(self.spec.kind, self.spec.order);
        d.push(1.0);
        let (re, im) = at_jw(&d, w);
        let mag = d[0] / (re * re + im * im).sqrt();
        (mag, -im.atan2(re))
    }

    /// The exact step of the filter over `h` seconds for an input linear across it.
    pub fn stepper(&self, h: f64) -> Stepper {
        let n = self.spec.order;
        let hn = h * 2.0 * std::f64::consts::PI * self.spec.cutoff_hz;
        // Augmented state [x; u; du/dtau]: d/dtau = [[A, B, 0], [0, 0, 1], [0, 0, 0]].
        let mut m = DMatrix::zeros(n + 2, n + 2);
        m.view_mut((0, 0), (n, n)).copy_from(&self.a);
        m[(n - 1, n)] = 1.0;
        m[(n, n + 1)] = 1.0;
        let e = (m * hn).exp();
        Stepper {
            phi: e.view((0, 0), (n, n)).into_owned(),
            g0: e.view((0, n), (n, 1)).column(0).into_owned(),
            // The slope in normalised time is (u_k+1 - u_k) / hn.
            g1: e.view((0, n + 1), (n, 1)).column(0).into_owned() / hn,
            c0: self.c0,
        }
    }
}

impl Stepper {
    /// The filter's output at every point of `u` (a signal on a uniform grid of the
    /// stepper's step), started at rest at `u[0]` (the steady state of a constant input).
    pub fn run(&self, u: &[f64]) -> Vec<f64> {
        let n = self.phi.nrows();
        if u.is_empty() {
            return vec![];
        }
        // Steady state for a constant u0: A x = -B u0, i.e. x = (u0 / c0, 0, ..., 0).
        let mut x = DVector::zeros(n);
        x[0] = u[0] / self.c0;
        let mut y = Vec::with_capacity(u.len());
        y.push(self.c0 * x[0]);
        let mut next = DVector::zeros(n);
        for k in 1..u.len() {
            next.gemv(1.0, &self.phi, &x, 0.0);
            next.axpy(u[k - 1], &self.g0, 1.0);
            next.axpy(u[k] - u[k - 1], &self.g1, 1.0);
            std::mem::swap(&mut x, &mut next);
            y.push(self.c0 * x[0]);
        }
        y
    }
}

/// The grid step a filtered signal is computed on: fine against the filter's time
/// constant and the log's sample period, so that the input's linear pieces and the
/// output's interpolation between grid points stay far below a log's resolution.
pub fn grid_step(filter: &AntiAlias, sample_period_s: f64) -> f64 {
    (1.0 / (40.0 * filter.cutoff_hz)).min(sample_period_s / 8.0)
}

/// A signal `(t, v)` (sorted, unevenly spaced) as the logger takes it before its
/// converter samples: through `filter` (from rest at its first value), and averaged over
/// the sample `period` about each time for `mean` sampling; on a uniform grid fine
/// against both (`grid_step`). Point sampling with no filter is the signal itself.
pub fn as_logged(
    t: &[f64],
    v: &[f64],
    filter: Option<&AntiAlias>,
    sampling: Sampling,
    period: f64,
) -> Result<(Vec<f64>, Vec<f64>), String> {
    if filter.is_none() && sampling == Sampling::Point || t.len() < 2 {
        return Ok((t.to_vec(), v.to_vec()));
    }
    let h = filter.map_or(period / 8.0, |f| grid_step(f, period));
    let (t0, t1) = (t[0], t[t.len() - 1]);
    let n = super::grid_samples(t1 - t0, h)?;
    let grid: Vec<f64> = (0..n).map(|i| t0 + i as f64 * h).collect();
    let mut y = super::resample(t, v, t0, h, n);
    if let Some(f) = filter {
        y = AnalogFilter::new(*f).stepper(h).run(&y);
    }
    if sampling == Sampling::Mean {
        y = period_mean(&y, h, period);
    }
    Ok((grid, y))
}

/// The mean of a signal on a uniform grid of step `h` over `period` about each point
/// (trapezoids of its linear pieces; held at its end values beyond the grid).
pub fn period_mean(y: &[f64], h: f64, period: f64) -> Vec<f64> {
    let n = y.len();
    // Running integral at grid points, then the integral at any time by the piece.
    let mut cum = vec![0.0; n];
    for k in 1..n {
        cum[k] = cum[k - 1] + 0.5 * h * (y[k - 1] + y[k]);
    }
    let integral = |x: f64| -> f64 {
        // x in grid units from the start.
        if x <= 0.0 {
            return x * h * y[0];
        }
        let last = (n - 1) as f64;
        if x >= last {
            return cum[n - 1] + (x - last) * h * y[n - 1];
        }
        let k = x.floor() as usize;
        let s = x - k as f64;
        let yk = y[k];
        let y1 = y[k + 1];
        cum[k] + h * s * (yk + 0.5 * s * (y1 - yk))
    };
    let half = 0.5 * period / h;
    (0..n)
        .map(|i| (integral(i as f64 + half) - integral(i as f64 - half)) / period)
        .collect()
}

/// The samples of a log on its sensor's rail: +1 at the upper rail, -1 at the lower, 0
/// free; with what was found, for the notes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rail {
    pub clip: Vec<i8>,
    pub upper: Option<f64>,
    pub lower: Option<f64>,
    pub count: usize,
    /// How the rail was known: given (`--range`) or found (runs at the extremes).
    pub given: bool,
}

/// Fewest consecutive samples at the log's extreme value taken as its rail.
pub const RAIL_RUN: usize = 3;

impl Rail {
    /// The rail of the values `v` (in g): `range_g` (both signs) when given, else each
    /// extreme that `RAIL_RUN` consecutive samples sit on. `Err` when every sample is at
    /// or beyond the given range.
    pub fn find(v: &[f64], range_g: Option<f64>) -> Result<Rail, String> {
        let mut r = Rail {
            clip: vec![0; v.len()],
            ..Rail::default()
        };
        match range_g {
            Some(range) => {
                // At the rail within the last digit a logger writes.
                let at = range * (1.0 - 1e-6);
                r.given = true;
                for (c, x) in r.clip.iter_mut().zip(v) {
                    if *x >= at {
                        *c = 1;
                    } else if *x <= -at {
                        *c = -1;
                    }
                }
                r.upper = Some(range);
                r.lower = Some(-range);
            }
            None => {
                let run_at = |level: f64| {
                    let mut run = 0usize;
                    v.iter().any(|&x| {
                        run = if x == level { run + 1 } else { 0 };
                        run >= RAIL_RUN
                    })
                };
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                if hi > lo {
                    if run_at(hi) {
                        r.upper = Some(hi);
                    }
                    if run_at(lo) {
                        r.lower = Some(lo);
                    }
                }
                for (c, x) in r.clip.iter_mut().zip(v) {
                    if Some(*x) == r.upper {
                        *c = 1;
                    } else if Some(*x) == r.lower {
                        *c = -1;
                    }
                }
            }
        }
        r.count = r.clip.iter().filter(|c| **c != 0).count();
        if r.given && r.count == v.len() {
            return Err(format!(
                "every one of the {} samples is at or beyond the range",
                v.len()
            ));
        }
        Ok(r)
    }

    /// What the notes say of it.
    pub fn note(&self) -> Option<String> {
        if self.count == 0 {
            return None;
        }
        let levels: Vec<String> = [self.upper, self.lower]
            .iter()
            .flatten()
            .map(|l| format!("{l:+.4} g"))
            .collect();
        Some(if self.given {
            format!(
                "{} sample(s) at the sensor's range ({}): censored (at or beyond it), not compared as values",
                self.count,
                levels.join(" / ")
            )
        } else {
            format!(
                "the log is clipped: {} sample(s) sit at its extreme value ({}), runs of {RAIL_RUN} or more taken as the sensor's rail; censored, not compared as values (give --range to state it)",
                self.count,
                levels.join(" / ")
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(kind: FilterKind, order: usize) -> AntiAlias {
        AntiAlias {
            kind,
            order,
            cutoff_hz: 100.0,
        }
    }

    #[test]
    fn every_filter_is_3_db_down_at_its_cutoff_with_unit_dc_gain() {
        for kind in [FilterKind::Butterworth, FilterKind::Bessel] {
            for n in 1..=MAX_ORDER {
                let f = AnalogFilter::new(spec(kind, n));
                let (g, _) = f.response(100.0);
                assert!((g - 0.5f64.sqrt()).abs() < 1e-9, "{kind} {n}: {g}");
                assert!((f.response(1e-6).0 - 1.0).abs() < 1e-9);
                // A roll-off of n x 20 dB per decade far above the cutoff.
                let slope = f.response(100_000.0).0.log10() - f.response(10_000.0).0.log10();
                assert!((slope + n as f64).abs() < 0.01, "{kind} {n}: {slope}");
            }
        }
    }

    #[test]
    fn butterworth_is_maximally_flat_and_its_phase_is_known() {
        // |H|^2 = 1 / (1 + w^2n); phase of the 2-pole at the cutoff is -90 degrees.
        for n in 1..=MAX_ORDER {
            let f = AnalogFilter::new(spec(FilterKind::Butterworth, n));
            for w in [0.3, 0.7, 1.5, 3.0] {
                let (g, _) = f.response(100.0 * w);
                let want = 1.0 / (1.0 + w.powi(2 * n as i32)).sqrt();
                assert!((g - want).abs() < 1e-12, "{n} {w}");
            }
        }
        let (_, ph) = AnalogFilter::new(spec(FilterKind::Butterworth, 2)).response(100.0);
        assert!((ph + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn the_2_pole_bessel_is_the_analytic_one() {
        // 3 / (s^2 + 3 s + 3) is -3 dB at w^2 = (-3 + sqrt 45) / 2; scaled there its
        // denominator is s^2 + (3 / w) s + 3 / w^2.
        let w2 = (-3.0 + 45f64.sqrt()) / 2.0;
        let d = denominator(FilterKind::Bessel, 2);
        assert!(
            (d[0] - 3.0 / w2).abs() < 1e-9 && (d[1] - 3.0 / w2.sqrt()).abs() < 1e-9,
            "{d:?}"
        );
    }

    #[test]
    fn bessel_delays_every_low_frequency_alike() {
        // The group delay is flat well into the passband (the family's defining
        // property): phase / frequency at 0.05 and 0.3 of the cutoff agree to 1 %.
        for n in 2..=MAX_ORDER {
            let f = AnalogFilter::new(spec(FilterKind::Bessel, n));
            let d = |x: f64| -f.response(100.0 * x).1 / x;
            assert!((d(0.3) / d(0.05) - 1.0).abs() < 0.01, "{n}");
        }
    }

    #[test]
    fn the_stepped_filter_follows_its_analytic_step_response() {
        // First order: y = 1 - exp(-w t) for a unit step at t = 0 (exact for an input
        // linear between grid points: the step is taken as the ramp over one step).
        let f = AnalogFilter::new(spec(FilterKind::Butterworth, 1));
        let h = 1e-5;
        let s = f.stepper(h);
        let mut u = vec![0.0; 2];
        u.extend(std::iter::repeat_n(1.0, 2000));
        let y = s.run(&u);
        let w = 2.0 * std::f64::consts::PI * 100.0;
        for (k, yk) in y.iter().enumerate().skip(2) {
            // The ramp from sample 1 to 2: its response, exactly.
            let t = (k - 1) as f64 * h;
            let ramp = |t: f64| t - (1.0 - (-w * t).exp()) / w;
            let want = (ramp(t) - ramp(t - h)) / h;
            assert!((yk - want).abs() < 1e-9, "{k}: {yk} {want}");
        }
        // A sine through a 2-pole Butterworth: the amplitude and phase of its response.
        let f = AnalogFilter::new(spec(FilterKind::Butterworth, 2));
        let h = 2e-5;
        let s = f.stepper(h);
        let fr = 80.0;
        let u: Vec<f64> = (0..20_000)
            .map(|k| (2.0 * std::f64::consts::PI * fr * k as f64 * h).sin())
            .collect();
        let y = s.run(&u);
        let (g, ph) = f.response(fr);
        for (k, yk) in y.iter().enumerate().skip(15_000) {
            let t = k as f64 * h;
            let want = g * (2.0 * std::f64::consts::PI * fr * t + ph).sin();
            assert!((yk - want).abs() < 2e-3, "{k}");
        }
    }

    #[test]
    fn the_period_mean_of_a_sine_is_its_sinc() {
        // The mean of sin(w t) over a period P about t is sin(w t) sinc(w P / 2); a line
        // is its own mean.
        let (h, p, w) = (2e-5, 0.002, 2.0 * std::f64::consts::PI * 120.0);
        let y: Vec<f64> = (0..4000).map(|k| (w * k as f64 * h).sin()).collect();
        let m = period_mean(&y, h, p);
        let sinc = (w * p / 2.0).sin() / (w * p / 2.0);
        for k in 100..3900 {
            assert!((m[k] - y[k] * sinc).abs() < 2e-4, "{k}");
        }
        let line: Vec<f64> = (0..100).map(|k| 3.0 + 0.5 * k as f64).collect();
        let ml = period_mean(&line, 1.0, 4.0);
        for k in 2..98 {
            assert!((ml[k] - line[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn specs_parse_and_bad_ones_say_why() {
        let s: AntiAliasSpec = "butterworth:2:100Hz".parse().unwrap();
        assert_eq!(
            s,
            AntiAliasSpec::Given(AntiAlias {
                kind: FilterKind::Butterworth,
                order: 2,
                cutoff_hz: 100.0
            })
        );
        assert_eq!(
            "bessel:4:1.5kHz".parse::<AntiAliasSpec>().unwrap(),
            AntiAliasSpec::Given(AntiAlias {
                kind: FilterKind::Bessel,
                order: 4,
                cutoff_hz: 1500.0
            })
        );
        assert!(matches!(
            "fit".parse(),
            Ok(AntiAliasSpec::Fit { order: 2, .. })
        ));
        assert!(matches!(
            "fit:bessel:3".parse(),
            Ok(AntiAliasSpec::Fit { order: 3, .. })
        ));
        assert!("cheby:2:100"
            .parse::<AntiAliasSpec>()
            .unwrap_err()
            .contains("butterworth, bessel"));
        assert!("butterworth:9:100"
            .parse::<AntiAliasSpec>()
            .unwrap_err()
            .contains("1 to 8"));
        assert!("butterworth:2:-5"
            .parse::<AntiAliasSpec>()
            .unwrap_err()
            .contains("positive"));
    }

    #[test]
    fn a_rail_is_found_from_runs_at_the_extremes_or_given() {
        let mut v: Vec<f64> = (0..100).map(|i| (i as f64 * 0.1).sin() * 5.0).collect();
        for x in v.iter_mut() {
            *x = x.min(4.0);
        }
        let r = Rail::find(&v, None).unwrap();
        assert_eq!(r.upper, Some(4.0));
        assert_eq!(r.lower, None);
        assert_eq!(r.count, v.iter().filter(|x| **x == 4.0).count());
        assert!(r.note().unwrap().contains("clipped"));
        // No run of three at the extreme: no rail.
        let v2: Vec<f64> = (0..100).map(|i| (i as f64 * 0.1).sin()).collect();
        assert_eq!(Rail::find(&v2, None).unwrap().count, 0);
        // Given: both signs.
        let r = Rail::find(&v, Some(3.0)).unwrap();
        assert!(r.clip.contains(&-1) && r.clip.contains(&1));
        // A range that every sample exceeds says so.
        assert!(Rail::find(&[5.0; 20], Some(1.0))
            .unwrap_err()
            .contains("every one"));
    }
}
