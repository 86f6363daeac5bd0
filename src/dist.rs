//! Distributions of one input about a location: normal (location = mean), lognormal
//! (location = median), uniform (location = centre) and triangular (location = mode).
//! The Monte Carlo draws them (`sweep::random`); the campaign fits them to estimates
//! that carry their own measurement error (`campaign::dispersion`), so each has its
//! density and distribution function convolved with a normal error of known sd, in
//! closed form.
//!
//! Uniform and triangular are piecewise polynomial: a distribution function of degree
//! <= 2 on each piece. Convolved with N(0, s^2), each piece integrates against the normal
//! density through its first three truncated moments, so no quadrature is needed.

use serde::{Deserialize, Serialize};

/// The families offered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    Normal,
    Lognormal,
    Uniform,
    Triangular,
}

impl Family {
    pub const ALL: [Family; 4] = [
        Family::Normal,
        Family::Lognormal,
        Family::Uniform,
        Family::Triangular,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Family::Normal => "normal",
            Family::Lognormal => "lognormal",
            Family::Uniform => "uniform",
            Family::Triangular => "triangular",
        }
    }

    /// Parameters of the scatter about the location (sd; log sd; half width; below and
    /// above the mode).
    pub fn scatter_parameters(self) -> usize {
        match self {
            Family::Triangular => 2,
            _ => 1,
        }
    }

    /// Whether the measurement error is taken in log space (a lognormal's profile
    /// interval is as exact in the log of the value as in the value).
    pub fn log_space(self) -> bool {
        self == Family::Lognormal
    }
}

impl std::str::FromStr for Family {
    type Err = String;
    fn from_str(s: &str) -> Result<Family, String> {
        Family::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                format!("'{s}' is not a known family (normal, lognormal, uniform, triangular)")
            })
    }
}

/// A member of a family: the location and the scatter's parameters `a` (sd, log sd,
/// half width, or the distance below the mode) and `b` (the distance above the mode;
/// unused otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Dist {
    pub family: Family,
    pub loc: f64,
    pub a: f64,
    pub b: f64,
}

fn standard() -> statrs::distribution::Normal {
    statrs::distribution::Normal::standard()
}

/// The standard normal density (statrs).
pub fn phi(z: f64) -> f64 {
    use statrs::distribution::Continuous;
    if z.is_infinite() {
        return 0.0;
    }
    standard().pdf(z)
}

/// The standard normal distribution function (statrs).
pub fn big_phi(z: f64) -> f64 {
    use statrs::distribution::ContinuousCDF;
    standard().cdf(z)
}

/// The standard normal quantile (statrs), the infinities at 0 and 1.
pub fn inv_phi(p: f64) -> f64 {
    use statrs::distribution::ContinuousCDF;
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    standard().inverse_cdf(p)
}

/// z phi(z), 0 at the infinities.
fn zphi(z: f64) -> f64 {
    if z.is_infinite() {
        0.0
    } else {
        z * phi(z)
    }
}

/// The plain functions of a statrs distribution, one interface for the four families.
trait Plain {
    fn density(&self, x: f64) -> f64;
    fn distribution(&self, x: f64) -> f64;
    fn quantile(&self, p: f64) -> f64;
}

impl<D> Plain for D
where
    D: statrs::distribution::Continuous<f64, f64> + statrs::distribution::ContinuousCDF<f64, f64>,
{
    fn density(&self, x: f64) -> f64 {
        self.pdf(x)
    }
    fn distribution(&self, x: f64) -> f64 {
        self.cdf(x)
    }
    fn quantile(&self, p: f64) -> f64 {
        self.inverse_cdf(p)
    }
}

impl Dist {
    pub fn new(family: Family, loc: f64, a: f64, b: f64) -> Dist {
        Dist { family, loc, a, b }
    }

    /// Whether the parameters make a distribution.
    pub fn valid(&self) -> bool {
        let ok = self.loc.is_finite() && self.a.is_finite() && self.a > 0.0;
        match self.family {
            Family::Lognormal => ok && self.loc > 0.0,
            Family::Triangular => ok && self.b.is_finite() && self.b > 0.0,
            _ => ok,
        }
    }

    /// The support (infinite ends for the normal; 0 for the lognormal's lower end).
    pub fn support(&self) -> (f64, f64) {
        match self.family {
            Family::Normal => (f64::NEG_INFINITY, f64::INFINITY),
            Family::Lognormal => (0.0, f64::INFINITY),
            Family::Uniform => (self.loc - self.a, self.loc + self.a),
            Family::Triangular => (self.loc - self.a, self.loc + self.b),
        }
    }

    pub fn mean(&self) -> f64 {
        match self.family {
            Family::Normal | Family::Uniform => self.loc,
            Family::Lognormal => self.loc * (0.5 * self.a * self.a).exp(),
            Family::Triangular => self.loc + (self.b - self.a) / 3.0,
        }
    }

    pub fn sd(&self) -> f64 {
        match self.family {
            Family::Normal => self.a,
            Family::Lognormal => {
                let s2 = self.a * self.a;
                self.loc * ((s2.exp() - 1.0) * s2.exp()).sqrt()
            }
            Family::Uniform => self.a / 3f64.sqrt(),
            Family::Triangular => {
                let (l, m, h) = (self.loc - self.a, self.loc, self.loc + self.b);
                ((l * l + m * m + h * h - l * m - l * h - m * h) / 18.0).sqrt()
            }
        }
    }

    /// The distribution function as polynomial pieces in the value, `(u, v, [q0, q1,
    /// q2])` meaning F = q0 + q1 x + q2 x^2 on [u, v] (F = 1 above the last piece), for
    /// the piecewise families.
    fn pieces(&self) -> Vec<(f64, f64, [f64; 3])> {
        match self.family {
            Family::Uniform => {
                let (l, h) = self.support();
                vec![(l, h, [-l / (h - l), 1.0 / (h - l), 0.0])]
            }
            Family::Triangular => {
                let (l, m, h) = (self.loc - self.a, self.loc, self.loc + self.b);
                let w = h - l;
                // Left: (x - l)^2 / (w (m - l)); right: 1 - (h - x)^2 / (w (h - m)).
                let cl = 1.0 / (w * (m - l));
                let cr = 1.0 / (w * (h - m));
                vec![
                    (l, m, [cl * l * l, -2.0 * cl * l, cl]),
                    (m, h, [1.0 - cr * h * h, 2.0 * cr * h, -cr]),
                ]
            }
            _ => vec![],
        }
    }

    /// `f` of the family as statrs has it (NaN for parameters that make no distribution).
    fn with_statrs(&self, f: impl FnOnce(&dyn Plain) -> f64) -> f64 {
        use statrs::distribution::{LogNormal, Normal, Triangular, Uniform};
        let (l, h) = self.support();
        let r = match self.family {
            Family::Normal => Normal::new(self.loc, self.a).map(|d| f(&d)).ok(),
            Family::Lognormal => LogNormal::new(self.loc.ln(), self.a).map(|d| f(&d)).ok(),
            Family::Uniform => Uniform::new(l, h).map(|d| f(&d)).ok(),
            Family::Triangular => Triangular::new(l, h, self.loc).map(|d| f(&d)).ok(),
        };
        r.unwrap_or(f64::NAN)
    }

    pub fn pdf(&self, x: f64) -> f64 {
        self.with_statrs(|d| d.density(x))
    }

    pub fn cdf(&self, x: f64) -> f64 {
        self.with_statrs(|d| d.distribution(x))
    }

    pub fn quantile(&self, p: f64) -> f64 {
        let p = p.clamp(0.0, 1.0);
        self.with_statrs(|d| d.quantile(p))
    }

    /// Density of an observation `x` of a value drawn from this distribution with an
    /// independent normal measurement error of sd `s` (`s` in log space for the
    /// lognormal: the observation's log carries it). `s = 0`: the density itself.
    pub fn pdf_observed(&self, x: f64, s: f64) -> f64 {
        if !(s > 0.0) {
            return self.pdf(x);
        }
        match self.family {
            Family::Normal => {
                let t = (self.a * self.a + s * s).sqrt();
                phi((x - self.loc) / t) / t
            }
            Family::Lognormal => {
                if x <= 0.0 {
                    return 0.0;
                }
                let t = (self.a * self.a + s * s).sqrt();
                phi((x / self.loc).ln() / t) / (t * x)
            }
            _ => {
                // Each piece's density alpha + beta theta against N(x - theta; 0, s^2):
                // with theta = x - s z, (alpha + beta x) M0 - beta s M1.
                self.pieces()
                    .iter()
                    .map(|&(u, v, q)| {
                        let (alpha, beta) = (q[1], 2.0 * q[2]);
                        let (z1, z2) = ((x - v) / s, (x - u) / s);
                        let m0 = big_phi(z2) - big_phi(z1);
                        let m1 = phi(z1) - phi(z2);
                        (alpha + beta * x) * m0 - beta * s * m1
                    })
                    .sum::<f64>()
                    .max(0.0)
            }
        }
    }

    /// Distribution function of such an observation.
    pub fn cdf_observed(&self, x: f64, s: f64) -> f64 {
        if !(s > 0.0) {
            return self.cdf(x);
        }
        match self.family {
            Family::Normal => big_phi((x - self.loc) / (self.a * self.a + s * s).sqrt()),
            Family::Lognormal => {
                if x <= 0.0 {
                    return 0.0;
                }
                big_phi((x / self.loc).ln() / (self.a * self.a + s * s).sqrt())
            }
            _ => {
                // G(x) = E F(x - s z): the region above the support contributes
                // Phi((x - hi)/s); each piece q(theta), theta = x - s z, is quadratic in z.
                let (_, h) = self.support();
                let mut g = big_phi((x - h) / s);
                for (u, v, q) in self.pieces() {
                    let (z1, z2) = ((x - v) / s, (x - u) / s);
                    let m0 = big_phi(z2) - big_phi(z1);
                    let m1 = phi(z1) - phi(z2);
                    let m2 = m0 + zphi(z1) - zphi(z2);
                    let c0 = q[0] + q[1] * x + q[2] * x * x;
                    let c1 = -s * (q[1] + 2.0 * q[2] * x);
                    let c2 = q[2] * s * s;
                    g += c0 * m0 + c1 * m1 + c2 * m2;
                }
                g.clamp(0.0, 1.0)
            }
        }
    }

    /// The quantile of the distribution truncated to [lo, hi] (inverse transform: the
    /// draw needs no rejection).
    pub fn quantile_truncated(&self, p: f64, lo: f64, hi: f64) -> f64 {
        let (fa, fb) = (self.cdf(lo), self.cdf(hi));
        let x = if fb > fa {
            self.quantile(fa + p.clamp(0.0, 1.0) * (fb - fa))
        } else {
            // No mass inside: the nearer bound.
            if self.cdf(lo) >= 1.0 {
                lo
            } else {
                hi
            }
        };
        x.clamp(lo, hi)
    }

    /// In words, values written by `show`.
    pub fn describe(&self, show: &dyn Fn(f64) -> String) -> String {
        match self.family {
            Family::Normal => format!("normal: mean {}, sd {}", show(self.loc), show(self.a)),
            Family::Lognormal => {
                format!("lognormal: median {}, log sd {:.4}", show(self.loc), self.a)
            }
            Family::Uniform => format!(
                "uniform: {} .. {}",
                show(self.loc - self.a),
                show(self.loc + self.a)
            ),
            Family::Triangular => format!(
                "triangular: {} .. {} .. {} (min, mode, max)",
                show(self.loc - self.a),
                show(self.loc),
                show(self.loc + self.b)
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all() -> Vec<Dist> {
        vec![
            Dist::new(Family::Normal, 1.0, 0.3, 0.0),
            Dist::new(Family::Lognormal, 2.0, 0.4, 0.0),
            Dist::new(Family::Uniform, -1.0, 0.5, 0.0),
            Dist::new(Family::Triangular, 3.0, 1.0, 0.25),
        ]
    }

    /// Simpson's rule on [a, b] with n (even) intervals.
    fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }

    #[test]
    fn the_quantile_inverts_the_distribution_function() {
        for d in all() {
            for p in [0.001, 0.1, 0.37, 0.5, 0.8, 0.999] {
                let x = d.quantile(p);
                assert!((d.cdf(x) - p).abs() < 1e-9, "{d:?} p {p}: {}", d.cdf(x));
            }
        }
    }

    #[test]
    fn each_density_is_the_derivative_of_its_distribution_function() {
        for d in all() {
            for p in [0.05, 0.3, 0.6, 0.9] {
                let x = d.quantile(p);
                let h = 1e-6;
                let num = (d.cdf(x + h) - d.cdf(x - h)) / (2.0 * h);
                assert!((num - d.pdf(x)).abs() < 1e-5 * d.pdf(x).max(1.0), "{d:?}");
            }
        }
    }

    #[test]
    fn the_observed_density_is_the_convolution_with_the_error() {
        // Against the convolution integral by Simpson's rule, and integrating to 1.
        for d in all() {
            let s = 0.2;
            let (lo, hi) = (
                d.quantile(1e-15).max(-50.0),
                d.quantile(1.0 - 1e-15).min(50.0),
            );
            for x in [lo - 0.3, d.quantile(0.2), d.loc, d.quantile(0.7), hi + 0.1] {
                let conv = if d.family.log_space() {
                    // ln x = ln theta + e.
                    simpson(
                        |lt: f64| {
                            let th = lt.exp();
                            d.pdf(th) * th * phi(((x.max(1e-300)).ln() - lt) / s) / (s * x)
                        },
                        lo.max(1e-12).ln(),
                        hi.ln(),
                        4000,
                    )
                } else {
                    simpson(|th| d.pdf(th) * phi((x - th) / s) / s, lo, hi, 4000)
                };
                let got = d.pdf_observed(x, s);
                assert!(
                    (got - conv).abs() < 1e-6 * conv.max(1e-2),
                    "{d:?} at {x}: {got} vs {conv}"
                );
                // The distribution function's derivative is the density.
                let h = 1e-6;
                let num = (d.cdf_observed(x + h, s) - d.cdf_observed(x - h, s)) / (2.0 * h);
                assert!((num - got).abs() < 1e-5, "{d:?} at {x}: {num} vs {got}");
            }
            assert!(d.cdf_observed(-1e6, s) < 1e-12 && d.cdf_observed(1e6, s) > 1.0 - 1e-12);
        }
    }

    #[test]
    fn moments_match_the_formulas() {
        for d in all() {
            let (lo, hi) = (d.quantile(1e-12), d.quantile(1.0 - 1e-12));
            let m = simpson(|x| x * d.pdf(x), lo, hi, 200_000);
            let v = simpson(|x| (x - m).powi(2) * d.pdf(x), lo, hi, 200_000);
            assert!((m - d.mean()).abs() < 1e-4, "{d:?}: {m}");
            assert!((v.sqrt() - d.sd()).abs() < 1e-4, "{d:?}: {}", v.sqrt());
        }
    }

    #[test]
    fn a_truncated_quantile_stays_in_its_bounds() {
        let d = Dist::new(Family::Normal, 0.0, 1.0, 0.0);
        let x = d.quantile_truncated(0.5, 0.0, 1.0);
        assert!((d.cdf(x) - 0.5 * (d.cdf(0.0) + d.cdf(1.0))).abs() < 1e-12);
        assert_eq!(d.quantile_truncated(0.0, 0.0, 1.0), 0.0);
        assert!(d.quantile_truncated(1.0, 0.0, 1.0) <= 1.0);
    }
}
