//! Order statistics shared by the campaign's design loads and the sweep's Monte Carlo
//! statistics: the percentile (Hyndman & Fan's type 7), distribution-free confidence
//! intervals of a percentile and the one-sided tolerance bound, both from the binomial
//! law of how many of N independent values fall below the true quantile.

use statrs::distribution::{Binomial, DiscreteCDF};

/// The 1-based rank of the order statistic that bounds the `p`-quantile from above
/// with probability >= `confidence` among `n` values (None: `n` is too small).
pub fn tolerance_rank(n: usize, p: f64, confidence: f64) -> Option<usize> {
    if n == 0 {
        return None;
    }
    let b = Binomial::new(p, n as u64).ok()?;
    // P(X_(r) >= x_p) = P(B <= r - 1): the smallest r with it >= confidence.
    let (mut lo, mut hi) = (1usize, n);
    if b.cdf(n as u64 - 1) < confidence {
        return None;
    }
    while lo < hi {
        let mid = (lo + hi) / 2;
        if b.cdf(mid as u64 - 1) >= confidence {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Some(lo)
}

/// Fewest cases for which the bound exists.
pub fn cases_needed(p: f64, confidence: f64) -> usize {
    ((1.0 - confidence).ln() / p.ln()).ceil() as usize
}

/// The `q`-th percentile (0-100) of sorted values, linearly interpolated between order
/// statistics (Hyndman & Fan's type 7, the usual default).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = q / 100.0 * (sorted.len() - 1) as f64;
    let (i, f) = (h.floor() as usize, h.fract());
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + f * (sorted[j] - sorted[i])
}

/// The JSON key of a percentile ("50", "99.865").
pub fn key(q: f64) -> String {
    let s = format!("{q}");
    s.trim_end_matches(".0").to_string()
}

/// The distribution-free two-sided interval of the `p`-quantile (0 < p < 1) at level
/// `level` from `n` independent values: the 1-based ranks `(l, u)` of the order
/// statistics with `P(X_(l) <= x_p <= X_(u)) = P(l <= B <= u - 1) >= level`, `B ~
/// Binomial(n, p)`, each end the tightest with at most `(1 - level) / 2` beyond it. An
/// end is None where no order statistic of `n` reaches it (too few values: the
/// interval is open on that side).
pub fn percentile_ci_ranks(n: usize, p: f64, level: f64) -> (Option<usize>, Option<usize>) {
    let Ok(b) = Binomial::new(p, n as u64) else {
        return (None, None);
    };
    let tail = 0.5 * (1.0 - level);
    // P(B <= l - 1) <= tail: the largest such l (l >= 1).
    let mut lower = None;
    for l in 1..=n {
        if b.cdf(l as u64 - 1) <= tail {
            lower = Some(l);
        } else {
            break;
        }
    }
    // P(B <= u - 1) >= 1 - tail: the smallest such u (u <= n).
    let upper = (1..=n).find(|&u| b.cdf(u as u64 - 1) >= 1.0 - tail);
    (lower, upper)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::Distribution;

    #[test]
    fn the_percentile_intervals_cover_at_their_level_whatever_the_law() {
        // 600 samples of 300 from a lognormal and from a uniform: the 95 % intervals of
        // the median and the 90th percentile hold the true value in 95 % (binomial sd
        // 0.9 %: 92.5-98.5 % allowed; an order-statistic interval is at or above its
        // level).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for (q, z) in [(50.0, 0.0), (90.0, 1.281_551_565_545)] {
            let (l, u) = percentile_ci_ranks(300, q / 100.0, 0.95);
            let (l, u) = (l.unwrap(), u.unwrap());
            for law in ["lognormal", "uniform"] {
                let truth = if law == "lognormal" {
                    f64::exp(0.5 * z)
                } else {
                    q / 100.0
                };
                let mut hit = 0;
                for _ in 0..600 {
                    let mut v: Vec<f64> = (0..300)
                        .map(|_| {
                            if law == "lognormal" {
                                {
                                    let z: f64 = rand_distr::StandardNormal.sample(&mut rng);
                                    (0.5 * z).exp()
                                }
                            } else {
                                rand_distr::Uniform::new(0.0, 1.0).unwrap().sample(&mut rng)
                            }
                        })
                        .collect();
                    v.sort_by(f64::total_cmp);
                    hit += usize::from(v[l - 1] <= truth && truth <= v[u - 1]);
                }
                let c = hit as f64 / 600.0;
                assert!((0.925..=0.985).contains(&c), "{law} p{q}: {c}");
            }
        }
        // Too few values for the 99.865th: the upper end is open.
        let (l, u) = percentile_ci_ranks(300, 0.99865, 0.95);
        assert!(l.is_some() && u.is_none(), "{l:?} {u:?}");
    }
}
