//! Profile-likelihood intervals. For parameter j, the profile `P(v)` is the deviance
//! minimised over every other parameter (and, inside each evaluation, the offsets and
//! the noise) with j held at v; the 95 % interval is where `P(v) - D_min` stays below
//! the chi-square quantile with one degree of freedom, 3.841 (Wilks). From the best
//! value the walk goes out each way with doubling steps until the profile crosses it,
//! then closes on the crossing by interpolating `sqrt(P - D_min)`, which is linear in v
//! where the profile is quadratic. A profile that does not cross before a bound leaves
//! that side of the interval at the bound, marked unresolved: a flat direction gives a
//! one-sided or unbounded interval, never a narrow one. Intervals never leave the bounds.

use super::likelihood::brent;
use super::search::{nelder_mead, Cost};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The deviance rise that bounds a 95 % interval of one parameter.
pub fn threshold_95() -> f64 {
    ChiSquared::new(1.0).expect("one dof").inverse_cdf(0.95)
}

/// One side of an interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct End {
    /// Unit-box coordinate of the end.
    pub u: f64,
    /// The profile crossed the threshold there (false: the end is the bound).
    pub resolved: bool,
}

/// The profile of one parameter.
#[derive(Debug, Clone)]
pub struct Profile {
    pub lo: End,
    pub hi: End,
    /// (u, P(u) - D_min) of every profile point evaluated, sorted by u.
    pub points: Vec<(f64, f64)>,
    /// A point the profile found below the minimum (the search had not found the global
    /// minimum): its deviance and full unit-box point.
    pub better: Option<(f64, Vec<f64>)>,
}

/// How the profile's inner minimisations run.
#[derive(Debug, Clone)]
pub struct ProfileSettings {
    /// How the other parameters' optimum moves with the profiled one (unit box, from
    /// the curvature; zeros when unknown): the warm start of each inner minimisation.
    pub slope: Vec<f64>,
    /// Their spread at a fixed value of the profiled one (unit box; the step of the
    /// inner search).
    pub inner_sd: Vec<f64>,
    /// Initial step out from the best value (unit box).
    pub step: f64,
    pub inner_tolerance: f64,
    pub inner_iter: u64,
    /// Tolerance on the other parameter when there is one (unit box; Brent).
    pub inner_xtol: f64,
    /// Most steps on the bracket of a crossing.
    pub refine: usize,
    /// A bracket narrower than this (unit box) is closed.
    pub xtol: f64,
}

/// The profile of parameter `j` about the minimum `(u_best, f_best)` of `f` (unit box).
pub fn profile(
    f: &(dyn Fn(&[f64]) -> f64 + Sync),
    inner: Option<&(dyn Fn(&[f64]) -> (f64, Vec<f64>) + Sync)>,
    j: usize,
    u_best: &[f64],
    f_best: f64,
    s: &ProfileSettings,
) -> Profile {
    let c = threshold_95();
    let p = u_best.len();
    let others: Vec<usize> = (0..p).filter(|&i| i != j).collect();
    let full = |v: f64, w: &[f64]| -> Vec<f64> {
        let mut u = vec![0.0; p];
        u[j] = v;
        for (k, &i) in others.iter().enumerate() {
            u[i] = w[k];
        }
        u
    };
    // P(v): the other parameters minimised from `w0` (the optimum at the last point,
    // moved along the curvature's slope).
    let prof = |v: f64, v0: f64, w0: &[f64]| -> (f64, Vec<f64>) {
        if others.is_empty() {
            return (f(&[v]), vec![]);
        }
        let wp: Vec<f64> = w0
            .iter()
            .enumerate()
            .map(|(k, w)| (w + s.slope.get(k).copied().unwrap_or(0.0) * (v - v0)).clamp(0.0, 1.0))
            .collect();
        if others.len() == 1 {
            // One other parameter: a parabola through three points about the predicted
            // optimum (run in parallel; exact where the deviance is quadratic), checked
            // at its vertex; Brent's method on a wider bracket where it is not convex.
            let h = s
                .inner_sd
                .first()
                .copied()
                .unwrap_or(0.01)
                .clamp(1e-4, 0.05);
            let g = |x: f64| f(&full(v, &[x]));
            let x0 = wp[0].clamp(h, 1.0 - h);
            let ((fm, f0), fp) = rayon::join(|| rayon::join(|| g(x0 - h), || g(x0)), || g(x0 + h));
            let den = fm - 2.0 * f0 + fp;
            let mut best = [(x0 - h, fm), (x0, f0), (x0 + h, fp)]
                .into_iter()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("three");
            if den > 0.0 {
                let xs = x0 + 0.5 * h * (fm - fp) / den;
                if (xs - x0).abs() <= 3.0 * h && (0.0..=1.0).contains(&xs) {
                    let fs = g(xs);
                    if fs < best.1 {
                        best = (xs, fs);
                    }
                    return (best.1, vec![best.0]);
                }
            }
            let mut half = 5.0 * h;
            loop {
                let (a, b) = ((best.0 - half).max(0.0), (best.0 + half).min(1.0));
                let (x, fx) = brent(g, a, b, s.inner_xtol);
                let edge = (x - a < 1e-6 && a > 0.0) || (b - x < 1e-6 && b < 1.0);
                if !edge || half >= 1.0 {
                    return (fx, vec![x]);
                }
                half *= 4.0;
            }
        }
        if let Some(min) = inner {
            // The caller's minimiser over the full point, j held at v.
            let (fb, ub) = min(&full(v, &wp));
            let wb: Vec<f64> = others.iter().map(|&i| ub[i]).collect();
            return (fb, wb);
        }
        let g = |w: &[f64]| f(&full(v, w));
        let cost = Cost::new(&g);
        let step = s
            .inner_sd
            .iter()
            .cloned()
            .fold(0.0, f64::max)
            .clamp(1e-3, 0.05);
        match nelder_mead(&cost, &wp, step, s.inner_tolerance, s.inner_iter) {
            Ok(l) => (l.f, l.u),
            Err(_) => {
                let (fb, wb) = cost.best();
                (fb, if wb.is_empty() { wp.to_vec() } else { wb })
            }
        }
    };
    let w_best: Vec<f64> = others.iter().map(|&i| u_best[i]).collect();
    let mut points = vec![(u_best[j], 0.0)];
    let mut better: Option<(f64, Vec<f64>)> = None;
    let mut side = |dir: f64| -> End {
        let bound = if dir > 0.0 { 1.0 } else { 0.0 };
        let mut a = (u_best[j], 0.0f64, w_best.clone());
        let mut step = s.step.max(1e-4);
        if (bound - a.0).abs() < 1e-9 {
            return End {
                u: bound,
                resolved: false,
            };
        }
        let b = loop {
            let v = (a.0 + dir * step).clamp(0.0, 1.0);
            let (pv, w) = prof(v, a.0, &a.2);
            let d = pv - f_best;
            points.push((v, d));
            if d < -0.5 && better.as_ref().is_none_or(|b| pv < b.0) {
                better = Some((pv, full(v, &w)));
            }
            if d >= c {
                break (v, d, w);
            }
            if (v - bound).abs() < 1e-12 {
                return End {
                    u: bound,
                    resolved: false,
                };
            }
            if d > a.1 {
                a = (v, d, w);
            }
            step *= 2.0;
        };
        // Close in on the crossing between a (below) and b (above): interpolation on
        // sqrt(P - D_min) where the bracket looks quadratic, bisection where it does not
        // (a cliff: the run changes regime between a and b).
        let (mut a, mut b) = (a, b);
        for _ in 0..s.refine {
            let (ra, rb) = (a.1.max(0.0).sqrt(), b.1.sqrt());
            let t = if rb > ra && b.1 < 9.0 * c {
                ((c.sqrt() - ra) / (rb - ra)).clamp(0.1, 0.9)
            } else {
                0.5
            };
            let v = a.0 + t * (b.0 - a.0);
            let (pv, w) = prof(v, a.0, &a.2);
            let d = pv - f_best;
            points.push((v, d));
            if d < -0.5 && better.as_ref().is_none_or(|b| pv < b.0) {
                better = Some((pv, full(v, &w)));
            }
            if (d - c).abs() < 0.05 {
                return End {
                    u: v,
                    resolved: true,
                };
            }
            if d < c {
                a = (v, d, w);
            } else {
                b = (v, d, w);
            }
            if (b.0 - a.0).abs() < s.xtol {
                break;
            }
        }
        // The crossing by the last interpolation (the middle of a cliff's bracket).
        let (ra, rb) = (a.1.max(0.0).sqrt(), b.1.sqrt());
        let t = if rb > ra && b.1 < 9.0 * c {
            ((c.sqrt() - ra) / (rb - ra)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        End {
            u: a.0 + t * (b.0 - a.0),
            resolved: true,
        }
    };
    let lo = side(-1.0);
    let hi = side(1.0);
    points.sort_by(|x, y| x.0.total_cmp(&y.0));
    Profile {
        lo,
        hi,
        points,
        better,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> ProfileSettings {
        ProfileSettings {
            slope: vec![],
            inner_sd: vec![0.02],
            step: 0.02,
            inner_tolerance: 1e-6,
            inner_iter: 300,
            inner_xtol: 1e-6,
            refine: 30,
            xtol: 1e-5,
        }
    }

    #[test]
    fn a_quadratic_deviance_gives_the_wald_interval() {
        // D = ((u0 - 0.5)/0.05)^2 + correlated second parameter: the profile over u1 of
        // a bivariate normal deviance is ((u0 - m)/sd0)^2, so the interval is
        // m +- 1.96 sd0 whatever the correlation.
        let (sd0, sd1, r) = (0.05, 0.08, 0.7);
        let f = |u: &[f64]| {
            let (a, b) = ((u[0] - 0.5) / sd0, (u[1] - 0.4) / sd1);
            (a * a - 2.0 * r * a * b + b * b) / (1.0 - r * r)
        };
        let pr = profile(&f, None, 0, &[0.5, 0.4], 0.0, &settings());
        let z = threshold_95().sqrt();
        assert!(pr.lo.resolved && pr.hi.resolved);
        assert!((pr.lo.u - (0.5 - z * sd0)).abs() < 2e-3, "{:?}", pr.lo);
        assert!((pr.hi.u - (0.5 + z * sd0)).abs() < 2e-3, "{:?}", pr.hi);
    }

    #[test]
    fn a_plateau_leaves_its_side_unresolved_at_the_bound() {
        // Rises below 0.3, flat above: "above about 0.25, not resolved above".
        let f = |u: &[f64]| {
            let x = u[0];
            if x < 0.3 {
                ((0.3 - x) / 0.02).powi(2)
            } else {
                0.0
            }
        };
        let pr = profile(&f, None, 0, &[0.4], 0.0, &settings());
        assert!(!pr.hi.resolved && pr.hi.u == 1.0);
        assert!(pr.lo.resolved);
        let want = 0.3 - 0.02 * threshold_95().sqrt();
        assert!((pr.lo.u - want).abs() < 2e-3, "{:?}", pr.lo);
    }
}
