//! The reader's units (`--units si|us`, `--plot-y-unit`): the same run shown in US units
//! is the SI figures divided by the exact definitions (NIST SP 811: 1 lbf =
//! 4.4482216152605 N, 1 psf = 47.880258980336 Pa, 1 ft = 0.3048 m), in the text tables
//! (rounded to 4 significant digits), the CSV and JSON (full precision, the unit in each
//! column's name) and the statistics; a column is named in either system.

use super::common::{bin, csv_maps as table, text, tmp};

const C23: &str = "configs/23ft-ribbon.toml";
const LBF: f64 = 4.448_221_615_260_5;
const PSF: f64 = 47.880_258_980_335_8;
const FT: f64 = 0.3048;

/// The SI per US factor a column's name says, by its US suffix (the test's own table).
fn factor(us_name: &str) -> Option<(String, f64)> {
    [
        ("_ft_s", "_m_s", FT),
        ("_ft2", "_m2", FT * FT),
        ("_lbf", "_n", LBF),
        ("_psf", "_pa", PSF),
        ("_ft", "_m", FT),
        ("_lb", "_kg", 0.453_592_37),
    ]
    .iter()
    .find(|(us, _, _)| us_name.ends_with(us))
    .map(|(us, si, f)| (format!("{}{si}", &us_name[..us_name.len() - us.len()]), *f))
}

fn run(args: &[&str]) -> String {
    let o = bin().args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", text(&o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn a_sweep_in_us_units_is_the_si_table_divided_by_the_definitions_column_by_column() {
    let (si, us) = (tmp("units", "si.csv"), tmp("units", "us.csv"));
    let vary = [
        "--vary",
        "deployment.dynamic_pressure=1000 psf,60 kPa",
        "--vary",
        "bag.response_time=5 ms,10 ms",
    ];
    for (out, sys) in [(&si, "si"), (&us, "us")] {
        let mut a = vec!["sweep", C23, "-o", out.to_str().unwrap(), "--units", sys];
        a.extend(vary);
        run(&a);
    }
    let (si, us) = (table(&si), table(&us));
    assert_eq!(si.len(), 4);
    let mut converted = 0;
    for (a, b) in si.iter().zip(&us) {
        for (k, v) in b {
            if k == "deployment.dynamic_pressure" {
                // The input in the system's unit: psf in US, Pa in SI (typed in either).
                let q =
                    |t: &str, u: &str| t.strip_suffix(u).unwrap().trim().parse::<f64>().unwrap();
                let (pa, psf) = (q(&a[k], " Pa"), q(v, " psf"));
                assert!(
                    (psf * PSF - pa).abs() <= 1e-9 * pa,
                    "{pa} Pa against {psf} psf"
                );
                continue;
            }
            match factor(k) {
                Some((si_name, f)) => {
                    assert!(!b.contains_key(&si_name), "{si_name} and {k} both");
                    let x = &a[&si_name];
                    if x.is_empty() {
                        assert!(v.is_empty(), "{k}");
                        continue;
                    }
                    let (x, y): (f64, f64) = (x.parse().unwrap(), v.parse().unwrap());
                    assert!((y * f - x).abs() <= 1e-12 * x.abs(), "{k}: {y} against {x}");
                    converted += 1;
                }
                // Times, decelerations in g, ratios, text: the same cell.
                None => assert_eq!(&a[k], v, "{k}"),
            }
        }
    }
    // Each case's snatch, stage and full-open loads, q at line stretch, final velocity,
    // two drag areas, three member tensions and the descent rate.
    assert!(converted >= 4 * 11, "{converted}");
}

#[test]
fn the_report_in_us_units_holds_the_si_figures_in_lbf_psf_and_ft_s_to_four_digits() {
    let si = run(&["simulate", C23, "--no-record", "--units", "si"]);
    let us = run(&["simulate", C23, "--no-record", "--units", "us"]);
    // The peak table's loads: the row's third cell.
    let loads = |t: &str, head: &str| -> Vec<f64> {
        let i = t.find(head).unwrap_or_else(|| panic!("{head} not in {t}"));
        t[i..]
            .lines()
            .skip(1)
            .take_while(|l| !l.trim().is_empty())
            .map(|l| {
                let c: Vec<&str> = l.split_whitespace().collect();
                c[c.len() - 2].parse().unwrap()
            })
            .collect()
    };
    let (n, lbf) = (loads(&si, "load (N)"), loads(&us, "load (lbf)"));
    assert_eq!(n.len(), 3, "{si}");
    for (n, lbf) in n.iter().zip(&lbf) {
        // Each rounded to 4 significant digits: within one unit of the 4th digit.
        assert!(
            (lbf * LBF - n).abs() <= 1.5e-3 * n,
            "{n} N against {lbf} lbf"
        );
    }
    for want in [
        "q_s (psf)",
        "V_s (ft/s)",
        "CdS (ft^2)",
        "peak (lbf)",
        "rated (lbf)",
        " ft/s ",
    ] {
        assert!(us.contains(want), "'{want}' not in {us}");
    }
    // One system per table: no SI unit left in the US report's tables.
    for unit in ["(N)", "(Pa)", "(m/s)", "(m^2)", " m/s ", "kg/m^3"] {
        assert!(!us.contains(unit), "'{unit}' in {us}");
    }
    assert!(us.contains("dynamic_pressure_psf=2500.0000"), "{us}");
}

#[test]
fn monte_carlo_statistics_in_us_units_are_the_si_statistics_divided_by_the_definition() {
    let json = |sys: &str| {
        let (out, st) = (
            tmp("units", &format!("mc-{sys}.csv")),
            tmp("units", &format!("mc-{sys}.json")),
        );
        run(&[
            "sweep",
            C23,
            "--monte-carlo",
            "24",
            "-o",
            out.to_str().unwrap(),
            "--stats",
            st.to_str().unwrap(),
            "--stats-figure",
            if sys == "us" {
                "full_open_peak_load_lbf"
            } else {
                "full_open_peak_load_n"
            },
            "--units",
            sys,
        ]);
        serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(st).unwrap()).unwrap()
    };
    let (si, us) = (json("si"), json("us"));
    let (a, b) = (
        &si["figures"]["full_open_peak_load_n"],
        &us["figures"]["full_open_peak_load_lbf"],
    );
    for k in ["mean", "sd"] {
        let (x, y) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
        assert!((y * LBF - x).abs() <= 1e-9 * x, "{k}: {x} N, {y} lbf");
    }
    let (x, y) = (
        a["percentiles"]["99"]["value"].as_f64().unwrap(),
        b["percentiles"]["99"]["value"].as_f64().unwrap(),
    );
    assert!((y * LBF - x).abs() <= 1e-9 * x);
    assert_eq!(
        a["percentiles"]["99"]["rank"],
        b["percentiles"]["99"]["rank"]
    );
}

#[test]
fn a_plot_unit_of_another_dimension_or_for_a_column_without_one_is_refused() {
    let out = tmp("units", "p.csv");
    let plot = tmp("units", "p.svg");
    let base = [
        "sweep",
        C23,
        "--vary",
        "bag.response_time=5 ms,10 ms",
        "-o",
        out.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ];
    let go = |more: &[&str]| {
        let mut a = base.to_vec();
        a.extend(more);
        bin().args(&a).output().unwrap()
    };
    let o = go(&["--plot-y", "full_open_peak_load_n", "--plot-y-unit", "ft"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("is a force"), "{}", text(&o));
    let o = go(&["--plot-y", "full_open_deceleration_g", "--plot-y-unit", "N"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // A load in kN, named in US units, and a time in ms: drawn.
    let o = go(&["--plot-y", "full_open_peak_load_lbf", "--plot-y-unit", "kN"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.contains("full_open_peak_load (kN)"), "label");
    let o = go(&["--plot-y", "full_open_peak_t_s", "--plot-y-unit", "ms"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}

#[test]
fn runs_takes_a_column_named_in_us_units_and_reads_a_bare_number_in_its_unit() {
    let dir = tmp("units-runs", "a.mcap");
    run(&["simulate", C23, "-o", dir.to_str().unwrap()]);
    let folder = dir.parent().unwrap().to_str().unwrap().to_string();
    let count = |args: &[&str]| {
        let mut a = vec!["runs", folder.as_str(), "--csv"];
        a.extend(args);
        run(&a).lines().count() - 1
    };
    // The 23-ft's snatch is 206 kN = 46 370 lbf.
    assert_eq!(count(&["--where", "snatch_peak_load_lbf > 46000"]), 1);
    assert_eq!(count(&["--where", "snatch_peak_load_lbf > 47000"]), 0);
    assert_eq!(count(&["--where", "snatch_peak_load_n > 46000 lbf"]), 1);
    let us = run(&["runs", folder.as_str(), "--csv", "--units", "us"]);
    let head = us.lines().next().unwrap();
    assert!(
        head.contains("snatch_peak_load_lbf") && !head.contains("snatch_peak_load_n"),
        "{head}"
    );
    let si = run(&["runs", folder.as_str()]);
    assert!(si.contains("snatch (N)"), "{si}");
    let us = run(&["runs", folder.as_str(), "--units", "us"]);
    assert!(us.contains("snatch (lbf)") && us.contains("46370"), "{us}");
}
