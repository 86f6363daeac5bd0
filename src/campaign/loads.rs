//! Design loads from the Monte Carlo's peaks: per stage and per member, the mean, the
//! percentiles, and a distribution-free upper tolerance bound on the 99.865th
//! percentile (3 sigma one-sided) at a stated confidence, by order statistics.
//!
//! The bound: of N independent peaks sorted ascending, the r-th smallest exceeds the
//! p-quantile with probability P(Binomial(N, p) <= r - 1). The bound is the smallest
//! order statistic for which that probability reaches the confidence; it holds for any
//! continuous distribution of the peak. It needs N >= ln(1 - confidence) / ln(p) cases
//! (1 705 for p = 0.99865 at 90 %); with fewer there is none, and the table says so.

use serde::Serialize;
use statrs::distribution::{Binomial, DiscreteCDF};

use std::collections::BTreeMap;

/// The percentile the bound is on, and the confidence it is stated at.
pub const DESIGN_PERCENTILE: f64 = 99.865;
pub const CONFIDENCE: f64 = 0.90;
/// The percentiles reported.
pub const PERCENTILES: [f64; 4] = [50.0, 90.0, 99.0, 99.865];

pub use crate::order_stats::{cases_needed, key, percentile, tolerance_rank};

/// One stage's or member's peak loads summarised.
#[derive(Debug, Clone, Serialize)]
pub struct LoadStats {
    pub n: usize,
    pub mean_n: f64,
    pub sd_n: f64,
    pub max_n: f64,
    /// Keyed "50", "90", "99", "99.865".
    pub percentiles: BTreeMap<String, f64>,
    /// The upper tolerance bound on the 99.865th percentile (None: too few cases).
    pub upper_bound_n: Option<f64>,
    /// Its order statistic (1-based, ascending) and the achieved confidence.
    pub upper_bound_rank: Option<usize>,
    pub achieved_confidence: Option<f64>,
    pub confidence: f64,
}

/// The summary of `values` (the ok cases' peaks).
pub fn stats(values: &[f64]) -> LoadStats {
    let mut v: Vec<f64> = values.iter().cloned().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n.max(1) as f64;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n.max(2) - 1) as f64).sqrt();
    let p = DESIGN_PERCENTILE / 100.0;
    let rank = tolerance_rank(n, p, CONFIDENCE);
    let achieved = rank.and_then(|r| Binomial::new(p, n as u64).ok().map(|b| b.cdf(r as u64 - 1)));
    LoadStats {
        n,
        mean_n: mean,
        sd_n: sd,
        max_n: v.last().copied().unwrap_or(f64::NAN),
        percentiles: PERCENTILES
            .iter()
            .map(|&q| (key(q), percentile(&v, q)))
            .collect(),
        upper_bound_n: rank.map(|r| v[r - 1]),
        upper_bound_rank: rank,
        achieved_confidence: achieved,
        confidence: CONFIDENCE,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::Distribution;

    #[test]
    fn the_rank_is_the_smallest_that_reaches_the_confidence() {
        let p = 0.99865;
        assert_eq!(cases_needed(p, 0.9), 1705);
        assert_eq!(tolerance_rank(1704, p, 0.9), None);
        assert_eq!(tolerance_rank(1705, p, 0.9), Some(1705));
        let r = tolerance_rank(20_000, p, 0.9).unwrap();
        let b = Binomial::new(p, 20_000).unwrap();
        assert!(b.cdf(r as u64 - 1) >= 0.9 && b.cdf(r as u64 - 2) < 0.9);
        // The median's bound at 50 % is the median's order statistic, near n/2.
        let m = tolerance_rank(1001, 0.5, 0.5).unwrap();
        assert!((500..=502).contains(&m));
    }

    #[test]
    fn the_upper_bound_covers_the_percentile_at_its_confidence() {
        // 400 Monte Carlos of 3 000 lognormal peaks: the bound lies above the true
        // 99.865th percentile in 90 % of them (binomial sd 1.5 %: 86 %..95 % allowed),
        // and is distribution-free (the same for a heavy-tailed and a bounded law).
        let p = 0.99865;
        let z = crate::dist::inv_phi(p);
        for (law, truth) in [("lognormal", (0.3 * z).exp()), ("uniform", p)] {
            let mut above = 0;
            let studies = 400;
            for k in 0..studies {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + k);
                let v: Vec<f64> = (0..3000)
                    .map(|_| match law {
                        "lognormal" => {
                            let z: f64 = rand_distr::StandardNormal.sample(&mut rng);
                            (0.3 * z).exp()
                        }
                        _ => rand_distr::Uniform::new(0.0, 1.0).unwrap().sample(&mut rng),
                    })
                    .collect();
                let s = stats(&v);
                if s.upper_bound_n.unwrap() >= truth {
                    above += 1;
                }
                assert!(s.achieved_confidence.unwrap() >= 0.9);
            }
            let f = above as f64 / studies as f64;
            assert!((0.86..=0.95).contains(&f), "{law}: {f}");
        }
    }

    #[test]
    fn percentiles_interpolate_between_order_statistics() {
        let v: Vec<f64> = (0..=100).map(|i| i as f64).collect();
        assert_eq!(percentile(&v, 50.0), 50.0);
        assert!((percentile(&v, 99.865) - 99.865).abs() < 1e-12);
        assert_eq!(key(99.865), "99.865");
        assert_eq!(key(50.0), "50");
    }
}
