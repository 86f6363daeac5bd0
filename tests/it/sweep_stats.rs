//! A Monte Carlo sweep's statistics through the binary: each figure's mean, sd and
//! percentiles with their order-statistic intervals, in the text and the JSON.

use crate::common;
use std::path::PathBuf;
use std::process::Command;

fn dir() -> PathBuf {
    let d = common::root().join("sweep-stats");
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_monte_carlo_gives_its_figures_statistics_with_order_statistic_intervals() {
    let stats = dir().join("mc-stats.json");
    let plot = dir().join("mc-ecdf.svg");
    let o = Command::new(env!("CARGO_BIN_EXE_chutesim"))
        .args([
            "sweep",
            "configs/23ft-ribbon.toml",
            "--monte-carlo",
            "120",
            "-o",
        ])
        .arg(dir().join("mc-stats.csv"))
        .arg("--stats")
        .arg(&stats)
        .arg("--plot")
        .arg(&plot)
        .args(["--plot-y", "stage1_peak_load_n"])
        .output()
        .unwrap();
    let out = common::text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("p99.865") && out.contains("Hyndman & Fan type 7"),
        "{out}"
    );
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    assert_eq!(j["cases"], 120);
    assert_eq!(j["failed"], 0);
    // The figures from the table, recomputed here: mean, sd, type-7 percentiles, and
    // each interval's ends the order statistics of their ranks, which hold the
    // percentile with binomial probability >= 95 %.
    let mut rd = csv::Reader::from_path(dir().join("mc-stats.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let col = h.iter().position(|c| c == "stage1_peak_load_n").unwrap();
    let mut v: Vec<f64> = rd
        .records()
        .map(|r| r.unwrap()[col].parse().unwrap())
        .collect();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let f = &j["figures"]["stage1_peak_load_n"];
    assert!((f["mean"].as_f64().unwrap() / mean - 1.0).abs() < 1e-12);
    assert!((f["sd"].as_f64().unwrap() / sd - 1.0).abs() < 1e-9);
    use statrs::distribution::{Binomial, DiscreteCDF};
    for (k, q) in [("50", 0.5), ("90", 0.9), ("99", 0.99), ("99.865", 0.99865)] {
        let p = &f["percentiles"][k];
        let h = q * (n - 1.0);
        let want = v[h.floor() as usize]
            + h.fract() * (v[(h.floor() as usize + 1).min(v.len() - 1)] - v[h.floor() as usize]);
        assert!(
            (p["value"].as_f64().unwrap() / want - 1.0).abs() < 1e-12,
            "p{k}"
        );
        let b = Binomial::new(q, 120).unwrap();
        let rank = |i: usize| p["rank"][i].as_u64().map(|r| r as usize);
        let (l, u) = (rank(0), rank(1));
        let below = l.map_or(0.0, |l| b.cdf(l as u64 - 1));
        let upto = u.map_or(1.0, |u| b.cdf(u as u64 - 1));
        assert!(
            upto - below >= 0.95,
            "p{k}: ranks {l:?} {u:?} give {}",
            upto - below
        );
        for (i, r) in [(0, l), (1, u)] {
            match r {
                Some(r) => assert_eq!(p["ci95"][i].as_f64().unwrap(), v[r - 1], "p{k}"),
                None => assert!(p["ci95"][i].is_null()),
            }
        }
    }
    // 120 cases cannot bound the 99.865th percentile from above: the end is open.
    assert!(f["percentiles"]["99.865"]["ci95"][1].is_null());
    // The plot is the figure's ECDF: no legend entry per draw.
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(!svg.contains("bag.response_time ="), "a curve per draw");
    assert!(svg.contains("fraction of the ok cases"), "not an ECDF");
}
