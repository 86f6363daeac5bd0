//! The run's signal between its integration steps, and its mean over a sample period:
//! what the fit's likelihood compares with each sample of a log.

use crate::compare::grid_samples;
use crate::compare::logger::{AnalogFilter, AntiAlias};

/// A run's signal as the log should read it, between the run's accepted steps by a
/// monotone cubic Hermite interpolant (PCHIP: C1, no overshoot between steps). Held
/// at its end values outside the run (before first motion a drop test reads its steady
/// deceleration; after the end, the run's last). Its running integral gives the
/// signal's mean over a sample period (`mean_sorted`).
#[derive(Debug, Clone)]
pub struct Curve {
    t: Vec<f64>,
    v: Vec<f64>,
    m: Vec<f64>,
    /// Integral of the curve from `t[0]` to `t[k]`.
    cum: Vec<f64>,
}

impl Curve {
    pub fn new(t: Vec<f64>, v: Vec<f64>) -> Curve {
        let n = t.len();
        let mut m = vec![0.0; n];
        for k in 0..n {
            let left = (k > 0 && t[k] > t[k - 1])
                .then(|| ((v[k] - v[k - 1]) / (t[k] - t[k - 1]), t[k] - t[k - 1]));
            let right = (k + 1 < n && t[k + 1] > t[k])
                .then(|| ((v[k + 1] - v[k]) / (t[k + 1] - t[k]), t[k + 1] - t[k]));
            m[k] = match (left, right) {
                // Fritsch-Carlson with Fritsch-Butland weights (PCHIP): no overshoot
                // where a short step holds a sharp transient beside a long one (the
                // centred three-point slope takes the short step's secant there and
                // bulges the long interval by its ratio: a bump of several g whose area
                // changes with the step pattern), zero at a local extremum.
                (Some((sl, hl)), Some((sr, hr))) => {
                    if sl * sr <= 0.0 {
                        0.0
                    } else {
                        let (w1, w2) = (2.0 * hr + hl, hr + 2.0 * hl);
                        (w1 + w2) / (w1 / sl + w2 / sr)
                    }
                }
                (Some((s, _)), None) | (None, Some((s, _))) => s,
                _ => 0.0,
            };
        }
        let mut cum = vec![0.0; n];
        for k in 1..n {
            let h = t[k] - t[k - 1];
            cum[k] = cum[k - 1] + h * (0.5 * (v[k - 1] + v[k]) + h * (m[k - 1] - m[k]) / 12.0);
        }
        Curve { t, v, m, cum }
    }

    /// The integral of the curve from `t[0]` to `x` (`j`: a hint of x's interval,
    /// advanced in place; the queries of one call come in increasing order).
    fn integral(&self, x: f64, j: &mut usize) -> f64 {
        let n = self.t.len();
        if n == 1 || x <= self.t[0] {
            return (x - self.t[0]) * self.v[0];
        }
        if x >= self.t[n - 1] {
            return self.cum[n - 1] + (x - self.t[n - 1]) * self.v[n - 1];
        }
        while *j + 2 < n && self.t[*j + 1] <= x {
            *j += 1;
        }
        let k = *j;
        let h = self.t[k + 1] - self.t[k];
        if h <= 0.0 {
            return self.cum[k + 1];
        }
        let s = (x - self.t[k]) / h;
        let (s2, s3, s4) = (s * s, s * s * s, s * s * s * s);
        self.cum[k]
            + h * (self.v[k] * (s - s3 + 0.5 * s4)
                + h * self.m[k] * (0.5 * s2 - 2.0 * s3 / 3.0 + 0.25 * s4)
                + self.v[k + 1] * (s3 - 0.5 * s4)
                + h * self.m[k + 1] * (0.25 * s4 - s3 / 3.0))
    }

    /// The curve's mean over `[x - w/2, x + w/2]` at the sorted times `x`, into `out`
    /// (cleared first): what a sensor that averages over its sample period `w` reads.
    pub fn mean_sorted(&self, x: impl Iterator<Item = f64>, w: f64, out: &mut Vec<f64>) {
        out.clear();
        let n = self.t.len();
        let mut x = x.peekable();
        let start = |x0: f64| {
            self.t
                .partition_point(|&t| t <= x0)
                .saturating_sub(1)
                .min(n.saturating_sub(2))
        };
        let (mut ja, mut jb) = match x.peek() {
            Some(&x0) => (start(x0 - 0.5 * w), start(x0 + 0.5 * w)),
            None => return,
        };
        for xi in x {
            let a = self.integral(xi - 0.5 * w, &mut ja);
            let b = self.integral(xi + 0.5 * w, &mut jb);
            out.push((b - a) / w);
        }
    }

    /// The curve through the analog filter `f`, stepped on a grid of `h` from the
    /// curve's start (at rest there: the curve is held at its first value before it) to
    /// past its end by the filter's settling (40 of its time constants), then held.
    pub fn through(&self, f: &AntiAlias, h: f64) -> Result<Curve, String> {
        let settle = 40.0 / (2.0 * std::f64::consts::PI * f.cutoff_hz);
        let t0 = self.start();
        let n = grid_samples(self.end() + settle - t0, h)?;
        let grid: Vec<f64> = (0..n).map(|i| t0 + i as f64 * h).collect();
        let mut u = vec![];
        self.eval_sorted(grid.iter().copied(), &mut u);
        let y = AnalogFilter::new(*f).stepper(h).run(&u);
        Ok(Curve::new(grid, y))
    }

    pub fn start(&self) -> f64 {
        self.t[0]
    }

    pub fn end(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    /// The curve at the sorted times `x`, into `out` (cleared first).
    pub fn eval_sorted(&self, x: impl Iterator<Item = f64>, out: &mut Vec<f64>) {
        out.clear();
        let n = self.t.len();
        let mut x = x.peekable();
        // The walk starts at the first time's interval (found by bisection).
        let mut j = x
            .peek()
            .map_or(0, |&x0| {
                self.t.partition_point(|&t| t <= x0).saturating_sub(1)
            })
            .min(n.saturating_sub(2));
        for xi in x {
            if n == 1 || xi <= self.t[0] {
                out.push(self.v[0]);
                continue;
            }
            if xi >= self.t[n - 1] {
                out.push(self.v[n - 1]);
                continue;
            }
            while j + 2 < n && self.t[j + 1] <= xi {
                j += 1;
            }
            let (a, b) = (self.t[j], self.t[j + 1]);
            let h = b - a;
            if h <= 0.0 {
                out.push(self.v[j + 1]);
                continue;
            }
            let s = (xi - a) / h;
            let s2 = s * s;
            let s3 = s2 * s;
            out.push(
                (2.0 * s3 - 3.0 * s2 + 1.0) * self.v[j]
                    + (s3 - 2.0 * s2 + s) * h * self.m[j]
                    + (-2.0 * s3 + 3.0 * s2) * self.v[j + 1]
                    + (s3 - s2) * h * self.m[j + 1],
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_curve_is_accurate_monotone_and_holds_its_ends() {
        // A smooth monotone function on uneven steps: the interpolant converges at
        // third order (error / 8 per halving of the steps, at least / 6 measured here),
        // stays within each interval's end values, and holds the ends outside.
        let q = |x: f64| (2.0 * x).exp() - 1.0;
        let err = |n: usize| {
            let t: Vec<f64> = (0..=n)
                .map(|i| {
                    let u = i as f64 / n as f64;
                    u + 0.3 * u * (1.0 - u) * (7.0 * u).sin() / 7.0
                })
                .collect();
            let c = Curve::new(t.clone(), t.iter().map(|&x| q(x)).collect());
            let xs: Vec<f64> = (0..1000).map(|i| 0.1 + 0.8 * i as f64 / 1000.0).collect();
            let mut out = vec![];
            c.eval_sorted(xs.iter().copied(), &mut out);
            for (k, &x) in xs.iter().enumerate() {
                let j = t.partition_point(|&a| a <= x) - 1;
                assert!(out[k] >= q(t[j]) - 1e-12 && out[k] <= q(t[j + 1]) + 1e-12);
            }
            xs.iter()
                .zip(&out)
                .map(|(&x, v)| (v - q(x)).abs())
                .fold(0.0, f64::max)
        };
        let (e1, e2) = (err(40), err(80));
        assert!(e2 < e1 / 6.0, "{e1} {e2}");
        // A sharp transient in a short step beside a long one: no bulge in the long one.
        let t = vec![0.0, 1.0, 1.001, 2.0];
        let v = vec![0.0, 1.0, 2.0, 2.1];
        let c = Curve::new(t, v);
        let mut out = vec![];
        c.eval_sorted((0..100).map(|i| i as f64 / 100.0), &mut out);
        assert!(
            out.iter().all(|&y| (-1e-12..=1.0 + 1e-12).contains(&y)),
            "{out:?}"
        );
        c.eval_sorted([-1.0, 3.0].into_iter(), &mut out);
        assert_eq!(out, vec![0.0, 2.1]);
    }

    #[test]
    fn the_mean_over_a_period_is_the_integral_of_the_curve() {
        // A cubic's interpolant (three-point slopes) is not exact, but its running mean
        // must equal the average of finely sampled values of the interpolant, across
        // knots, a duplicated knot (a step) and the ends.
        let t = vec![0.0, 0.1, 0.25, 0.25, 0.4, 0.7, 1.0];
        let v = vec![1.0, 2.0, 1.5, 3.0, 2.5, 0.5, 0.7];
        let c = Curve::new(t, v);
        let w = 0.08;
        let xs = [-0.1, 0.02, 0.13, 0.24, 0.26, 0.5, 0.97, 1.2];
        let mut out = vec![];
        c.mean_sorted(xs.iter().copied(), w, &mut out);
        for (k, &x) in xs.iter().enumerate() {
            let m = 20_000;
            let pts: Vec<f64> = (0..m)
                .map(|i| x - 0.5 * w + w * (i as f64 + 0.5) / m as f64)
                .collect();
            let mut vals = vec![];
            c.eval_sorted(pts.iter().copied(), &mut vals);
            let want = vals.iter().sum::<f64>() / m as f64;
            assert!((out[k] - want).abs() < 1e-6, "{x}: {} vs {want}", out[k]);
        }
        // Across a step the mean moves continuously with the time.
        let mut a = vec![];
        c.mean_sorted([0.25 - 1e-9, 0.25 + 1e-9].into_iter(), w, &mut a);
        assert!((a[1] - a[0]).abs() < 1e-6, "{a:?}");
    }
}
