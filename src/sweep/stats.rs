//! Statistics of a Monte Carlo's figures (`sweep --monte-carlo N`): per run-table column,
//! over the cases whose status is `ok`, the mean, the standard deviation and the 50, 90,
//! 99 and 99.865th percentiles (Hyndman & Fan's type 7, the campaign's), each with its
//! distribution-free 95 % interval by order statistics (`order_stats`), and the failed
//! cases counted.

use crate::order_stats::{key, percentile, percentile_ci_ranks};
use std::fmt::Write as _;

/// The percentiles reported (the campaign's).
pub const PERCENTILES: [f64; 4] = [50.0, 90.0, 99.0, 99.865];
/// The intervals' level.
pub const LEVEL: f64 = 0.95;

/// One percentile with its interval and the ranks of the interval's ends (1-based
/// order statistics of the ok cases; None: too few cases for that end).
#[derive(Debug, Clone, PartialEq)]
pub struct Percentile {
    pub q: f64,
    pub value: f64,
    pub ci95: [Option<f64>; 2],
    pub rank: [Option<usize>; 2],
}

/// One figure's statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureStats {
    pub n: usize,
    pub mean: f64,
    pub sd: f64,
    pub percentiles: Vec<Percentile>,
}

/// The statistics of `values` (finite ones; None when there are none).
pub fn figure(values: &[f64]) -> Option<FigureStats> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    let percentiles = PERCENTILES
        .iter()
        .map(|&q| {
            let (l, u) = percentile_ci_ranks(n, q / 100.0, LEVEL);
            Percentile {
                q,
                value: percentile(&v, q),
                ci95: [l.map(|r| v[r - 1]), u.map(|r| v[r - 1])],
                rank: [l, u],
            }
        })
        .collect();
    Some(FigureStats {
        n,
        mean,
        sd,
        percentiles,
    })
}

/// The document `--stats FILE.json` holds.
pub fn json(cases: usize, failed: usize, figures: &[(String, FigureStats)]) -> serde_json::Value {
    let mut f = serde_json::Map::new();
    for (name, s) in figures {
        let mut p = serde_json::Map::new();
        for x in &s.percentiles {
            p.insert(
                key(x.q),
                serde_json::json!({ "value": x.value, "ci95": x.ci95, "rank": x.rank }),
            );
        }
        f.insert(
            name.clone(),
            serde_json::json!({ "n": s.n, "mean": s.mean, "sd": s.sd, "percentiles": p }),
        );
    }
    serde_json::json!({
        "cases": cases,
        "failed": failed,
        "percentile_definition": DEFINITION,
        "figures": f,
    })
}

/// What the percentiles and their intervals are, in words (the text and the JSON).
pub const DEFINITION: &str = "percentiles of the ok cases by linear interpolation between order statistics (Hyndman & Fan type 7, as the campaign's); 95 % intervals distribution-free by order statistics: X_(l) and X_(u) (ranks 1-based ascending) with P(l <= Binomial(n, p) <= u - 1) >= 0.95, an end open (null) where n is too small";

/// The text table of `figures`.
pub fn text(cases: usize, failed: usize, figures: &[(String, FigureStats)]) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "statistics of {} ok of {cases} cases ({failed} failed):",
        cases - failed
    );
    let _ = writeln!(o, "  ({DEFINITION})");
    for (name, s) in figures {
        let _ = writeln!(
            o,
            "  {name}: mean {}, sd {} (n {})",
            g(s.mean),
            g(s.sd),
            s.n
        );
        for p in &s.percentiles {
            let end = |x: Option<f64>, r: Option<usize>| match (x, r) {
                (Some(x), Some(r)) => format!("{} (rank {r})", g(x)),
                _ => "open (too few cases)".into(),
            };
            let _ = writeln!(
                o,
                "    p{:<7} {:>12}   95 % {} .. {}",
                key(p.q),
                g(p.value),
                end(p.ci95[0], p.rank[0]),
                end(p.ci95[1], p.rank[1])
            );
        }
    }
    o
}

/// Four significant digits (`units::rounded`; the JSON keeps full precision).
fn g(x: f64) -> String {
    crate::units::rounded(x, 4)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_statistics_of_known_values() {
        let v: Vec<f64> = (1..=1000).map(f64::from).collect();
        let s = figure(&v).unwrap();
        assert_eq!(s.n, 1000);
        assert!((s.mean - 500.5).abs() < 1e-9);
        let p50 = &s.percentiles[0];
        assert!((p50.value - 500.5).abs() < 1e-9);
        // The ends are order statistics, around the median, the ranks their positions.
        let [l, u] = p50.rank;
        assert!(l.unwrap() < 500 && u.unwrap() > 501);
        assert_eq!(p50.ci95[0], Some(l.unwrap() as f64));
        // 1000 cases cannot bound the 99.865th above.
        assert_eq!(s.percentiles[3].ci95[1], None);
        assert!(figure(&[f64::NAN]).is_none());
    }
}
