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

mod filter;
mod rail;

pub use filter::{denominator, grid_step, AnalogFilter, Stepper};
pub use rail::{Rail, RAIL_RUN};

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

impl AntiAlias {
    /// Refused at or above the Nyquist frequency of `log`, sampled every `period` s.
    pub fn below_nyquist(&self, period: f64, log: &str) -> Result<(), String> {
        let nyquist = 0.5 / period;
        if self.cutoff_hz >= nyquist {
            return Err(format!(
                "--anti-alias {self}: the cutoff is at or above the Nyquist frequency of {log} ({nyquist:.4} Hz at its median rate of {:.4} Hz); an anti-alias filter cuts below it",
                1.0 / period
            ));
        }
        Ok(())
    }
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
