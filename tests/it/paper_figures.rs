//! The paper's comparison figures made with `sweep` as `docs/README.md` makes them, and
//! what the paper says of them: Fig. 9 (76-ft snatch against the dynamic pressure at line
//! stretch: a 0.050-s bag response time above one no longer than the cut time) and
//! Fig. 25 (23-ft reefed and full-open peaks rising with dynamic pressure).

use crate::common;
use std::collections::BTreeMap;

/// Runs `chutesim sweep` with `args` into a CSV and its plot; the rows as maps.
fn sweep(name: &str, args: &[&str]) -> Vec<BTreeMap<String, String>> {
    let csv = common::tmp("figures", &format!("{name}.csv"));
    let svg = common::tmp("figures", &format!("{name}.svg"));
    let o = common::bin()
        .arg("sweep")
        .args(args)
        .args(["-o", csv.to_str().unwrap(), "--plot", svg.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    common::csv_maps(&csv)
}

fn num(row: &BTreeMap<String, String>, k: &str) -> f64 {
    row[k]
        .parse()
        .unwrap_or_else(|_| panic!("{k}: {:?}", row.get(k)))
}

#[test]
fn fig9_the_0050_s_curve_lies_above_the_distributed_one_at_every_dynamic_pressure() {
    let rows = sweep(
        "fig9",
        &[
            "configs/76ft-ribbon.toml",
            "--vary",
            "deployment.dynamic_pressure=140 psf..300 psf:9",
            "--vary",
            "bag.response_time=0 s,0.050 s",
            "--plot-x",
            "q_line_stretch_pa",
            "--plot-x-unit",
            "psf",
        ],
    );
    assert_eq!(rows.len(), 18);
    // By the dynamic pressure's value (the table writes it in SI: "6703.2 Pa").
    let mut by_q: BTreeMap<i64, [Option<(f64, f64, f64)>; 2]> = BTreeMap::new();
    for r in &rows {
        assert_eq!(r["status"], "ok", "{r:?}");
        let k = usize::from(r["bag.response_time"] == "0.050 s");
        let q = &r["deployment.dynamic_pressure"];
        let pa: f64 = q
            .strip_suffix(" Pa")
            .unwrap_or_else(|| panic!("{q}"))
            .parse()
            .unwrap();
        by_q.entry((pa * 1e3).round() as i64).or_default()[k] = Some((
            num(r, "q_line_stretch_pa"),
            num(r, "snatch_deceleration_g"),
            num(r, "cut_delay_s"),
        ));
    }
    let mut last_gap = 0.0;
    for (q, [short, long]) in &by_q {
        let (short, long) = (short.unwrap(), long.unwrap());
        // The same flight up to line stretch: one x for both curves.
        assert!((short.0 - long.0).abs() < 1e-6 * short.0, "{q}");
        // Above the cut delay: a concentrated interval, a larger snatch.
        assert!(long.2 < 0.050, "{q}: cut delay {}", long.2);
        assert!(
            long.1 > short.1,
            "{q}: {} g not above {} g",
            long.1,
            short.1
        );
        let gap = long.1 - short.1;
        assert!(
            gap > last_gap,
            "{q}: the gap shrinks ({gap} after {last_gap})"
        );
        last_gap = gap;
    }
    // Both rise with dynamic pressure.
    for k in 0..2 {
        let v: Vec<(f64, f64)> = by_q
            .values()
            .map(|c| {
                let c = c[k].unwrap();
                (c.0, c.1)
            })
            .collect();
        let mut v = v;
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert!(v.windows(2).all(|w| w[1].1 > w[0].1), "{v:?}");
    }
}

#[test]
fn fig25_the_reefed_and_full_open_peaks_rise_with_dynamic_pressure() {
    let rows = sweep(
        "fig25",
        &[
            "configs/23ft-ribbon.toml",
            "--vary",
            "deployment.dynamic_pressure=300 psf..2500 psf:12",
            "--plot-y",
            "stage1_deceleration_g",
            "--plot-y",
            "full_open_deceleration_g",
        ],
    );
    assert_eq!(rows.len(), 12);
    for col in ["stage1_deceleration_g", "full_open_deceleration_g"] {
        let v: Vec<f64> = rows
            .iter()
            .map(|r| {
                assert_eq!(r["status"], "ok", "{r:?}");
                num(r, col)
            })
            .collect();
        assert!(
            v.windows(2).all(|w| w[1] > w[0]),
            "{col} does not rise with dynamic pressure: {v:?}"
        );
    }
}
