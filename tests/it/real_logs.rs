//! Real logs read right: the unit checked by the log's steady level, the measured peaks
//! as the log's own samples, an offset that does not move with the log's window or its
//! unit, units in JSON as people write them, and a `fit` that survives a hostile log.

use crate::common::{self, bin, text};
use crate::replay::{self, flightlog, replay};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const G0: f64 = 9.80665;
const FT: f64 = 0.3048;
const HEDY: &str = "01_rocketpy_hedy_cats-vega_imu.csv";
const JACKPOT: &str = "02_ncsu_jackpot_launch_4_firm.csv";

fn dir() -> PathBuf {
    let d = common::root().join("real_logs");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The Hedy drogue example's recording.
fn hedy_recording() -> &'static Path {
    static R: OnceLock<PathBuf> = OnceLock::new();
    R.get_or_init(|| {
        let p = dir().join("hedy.mcap");
        let o = bin()
            .args([
                "simulate",
                "examples/rocketry/hedy-drogue.toml",
                "--force",
                "-o",
            ])
            .arg(&p)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        p
    })
}

/// (time, x, y, z) of a real log's accelerometer columns, rows with a cell that is not
/// a finite number left out (as the reader does).
fn axes(name: &str, t_col: &str, cols: [&str; 3]) -> Vec<(f64, [f64; 3])> {
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(flightlog(name))
        .unwrap();
    let h = r.headers().unwrap().clone();
    let at = |c: &str| h.iter().position(|x| x == c).unwrap();
    let (it, ic) = (at(t_col), cols.map(at));
    r.records()
        .filter_map(|row| {
            let row = row.ok()?;
            let num = |i: usize| row.get(i)?.parse::<f64>().ok().filter(|x| x.is_finite());
            Some((num(it)?, [num(ic[0])?, num(ic[1])?, num(ic[2])?]))
        })
        .collect()
}

fn hedy_axes() -> Vec<(f64, [f64; 3])> {
    axes(HEDY, "ts", ["Ax", "Ay", "Az"])
}

fn jackpot_axes() -> Vec<(f64, [f64; 3])> {
    let c = |a: &str| format!("raw_acceleration_{a}_gs");
    let (x, y, z) = (c("x"), c("y"), c("z"));
    axes(JACKPOT, "timestamp_seconds", [&x, &y, &z])
}

/// A copy of a three-axis log with its values multiplied by `k`, under plain column
/// names (no unit in them).
fn scaled_copy(rows: &[(f64, [f64; 3])], k: f64, name: &str) -> PathBuf {
    let p = dir().join(name);
    let mut s = String::from("time,ax,ay,az\n");
    for (t, a) in rows {
        s.push_str(&format!("{t},{},{},{}\n", k * a[0], k * a[1], k * a[2]));
    }
    std::fs::write(&p, s).unwrap();
    p
}

fn compare(rec: &Path, log: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["compare", rec.to_str().unwrap(), log.to_str().unwrap()];
    args.extend_from_slice(extra);
    replay(&args)
}

fn compare_json(rec: &Path, log: &Path, extra: &[&str]) -> serde_json::Value {
    replay::compare_json_with(rec, log, extra)
}

#[test]
fn a_log_whose_steady_level_is_one_g_in_another_unit_is_refused_naming_that_unit() {
    let rec = hedy_recording();
    // Hedy is in m/s2 (9.8 at rest): read as g, refused, naming m/s2 and the flag.
    let o = compare(rec, &flightlog(HEDY), &["--accel-unit", "g"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    for s in [HEDY, "m/s2", "--accept-unit", "not g"] {
        assert!(text(&o).contains(s), "{s}: {}", text(&o));
    }
    let o = compare(
        rec,
        &flightlog(HEDY),
        &["--accel-unit", "g", "--accept-unit"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("accepted as given"), "{}", text(&o));
    // Jackpot is in g (1 at rest): the same readings in each unit, each claimed in the
    // others, are refused naming the unit they are in; in their own unit they pass.
    let rows = jackpot_axes();
    let units = [("g", 1.0), ("m/s2", G0), ("ft/s2", G0 / FT)];
    for (unit, k) in units {
        let log = scaled_copy(&rows, k, &format!("jackpot-{}.csv", unit.replace('/', "")));
        for (claimed, _) in units {
            let o = compare(rec, &log, &["--accel-unit", claimed]);
            if claimed == unit {
                assert_eq!(o.status.code(), Some(0), "{unit}: {}", text(&o));
                assert!(text(&o).contains("unit checked"), "{unit}: {}", text(&o));
            } else {
                assert_eq!(
                    o.status.code(),
                    Some(2),
                    "{unit} as {claimed}: {}",
                    text(&o)
                );
                assert!(
                    text(&o).contains(&format!("likely in {unit}, not {claimed}")),
                    "{unit} as {claimed}: {}",
                    text(&o)
                );
            }
        }
        // No unit given (none in the columns' names): the steady level names it.
        let j = compare_json(rec, &log, &[]);
        assert_eq!(
            j["log"]["accel_unit"], unit,
            "{unit}: {}",
            j["log"]["notes"]
        );
    }
    // The same check before a fit starts.
    let o = bin()
        .args(["fit", "examples/rocketry/hedy-drogue.toml"])
        .arg(flightlog(HEDY))
        .args([
            "--accel-unit",
            "g",
            "--free",
            "deployment.bag_ejection_velocity=2 m/s..20 m/s",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("likely in m/s2"), "{}", text(&o));
}

/// The largest of the log's samples (magnitude in g, on the recording's time base) in
/// `[a, b]`: (value, time).
fn largest_sample(rows: &[(f64, [f64; 3])], to_g: f64, offset: f64, a: f64, b: f64) -> (f64, f64) {
    rows.iter()
        .map(|(t, x)| {
            (
                to_g * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt(),
                t + offset,
            )
        })
        .filter(|&(_, t)| t >= a && t <= b)
        .fold(
            (f64::NEG_INFINITY, f64::NAN),
            |m, s| if s.0 > m.0 { s } else { m },
        )
}

#[test]
fn the_measured_peak_of_each_phase_is_the_logs_own_largest_sample() {
    let cases: [(&Path, &str, Vec<(f64, [f64; 3])>, f64, &[&str]); 2] = [
        (
            hedy_recording(),
            HEDY,
            hedy_axes(),
            1.0 / G0,
            &["--accel-unit", "m/s2"],
        ),
        (replay::recording(), JACKPOT, jackpot_axes(), 1.0, &[]),
    ];
    for (rec, name, rows, to_g, flags) in cases {
        let j = compare_json(rec, &flightlog(name), flags);
        let off = j["alignment"]["offset_s"].as_f64().unwrap();
        let (g0, g1) = (
            j["grid"]["t0_s"].as_f64().unwrap(),
            j["grid"]["t1_s"].as_f64().unwrap(),
        );
        let peaks = j["peaks"].as_array().unwrap();
        assert!(!peaks.is_empty());
        for p in peaks {
            let f = |k: &str| p[k].as_f64().unwrap();
            let (a, b) = (f("t0_s").max(g0), f("t1_s").min(g1));
            let (v, t) = largest_sample(&rows, to_g, off, a, b);
            assert!(
                (f("measured") - v).abs() <= 1e-9 * v.abs(),
                "{name} {p}: {v} at {t}"
            );
            assert!(
                (f("measured_t_s") - t).abs() < 1e-9,
                "{name} {p}: {v} at {t}"
            );
            // The grid's peak falls between samples: never above the samples'.
            assert!(f("measured_grid") <= v + 1e-9, "{name} {p}");
            // The differences are the run's own peak against the log's sample.
            assert!(
                (f("difference") - (f("run_peak") - v)).abs() < 1e-9,
                "{name} {p}"
            );
            assert!((f("time_difference_s") - (f("run_peak_t_s") - t)).abs() < 1e-9);
        }
    }
    // Jackpot's opening as logged: its largest sample near 3408.6 s, about 21 g (README).
    let j = compare_json(replay::recording(), &flightlog(JACKPOT), &[]);
    let largest = j["peaks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["measured"].as_f64().unwrap())
        .fold(0.0, f64::max);
    let (v, _) = largest_sample(&jackpot_axes(), 1.0, 0.0, 3408.0, 3409.2);
    assert!(
        (largest - v).abs() < 1e-9 && (v - 21.0).abs() < 1.0,
        "{largest} g, logged {v}"
    );
}

#[test]
fn the_offset_does_not_move_with_the_log_window_or_the_logs_unit() {
    // (recording, log, its rows and their factor to g, flags, windows holding the event)
    let hedy = hedy_recording();
    let jackpot = replay::recording();
    let cases: [(&Path, &str, Vec<(f64, [f64; 3])>, f64, &[&str], &[&str]); 2] = [
        (
            hedy,
            HEDY,
            hedy_axes(),
            1.0 / G0,
            &["--accel-unit", "m/s2"],
            &["30:45", "35:42", "36:60"],
        ),
        (
            jackpot,
            JACKPOT,
            jackpot_axes(),
            1.0,
            &[],
            &["3395:3420", "3404:3415", "3300:3447"],
        ),
    ];
    for (rec, name, rows, to_g, flags, windows) in cases {
        let full = compare_json(rec, &flightlog(name), flags);
        let off = full["alignment"]["offset_s"].as_f64().unwrap();
        let period = 1.0 / full["log"]["median_rate_hz"].as_f64().unwrap();
        let mut seen = vec![];
        for w in windows {
            let mut f = flags.to_vec();
            f.extend(["--log-window", w]);
            seen.push((
                format!("--log-window {w}"),
                compare_json(rec, &flightlog(name), &f),
            ));
        }
        // The same readings in the other units (scaled values, said as such).
        for (unit, k) in [("g", 1.0), ("m/s2", G0), ("ft/s2", G0 / FT)] {
            let log = scaled_copy(
                &rows,
                k * to_g,
                &format!("{name}-{}.csv", unit.replace('/', "")),
            );
            seen.push((
                format!("in {unit}"),
                compare_json(rec, &log, &["--accel-unit", unit]),
            ));
        }
        for (what, j) in seen {
            let o = j["alignment"]["offset_s"].as_f64().unwrap();
            assert!(
                (o - off).abs() <= period,
                "{name} {what}: offset {o} s against {off} s (one sample {period} s)"
            );
        }
    }
}

/// Every enum variant name in the library's source (`enum X { Variant, Other(..) }`):
/// what a JSON output must not hold as a value or a key.
fn variant_names() -> std::collections::BTreeSet<String> {
    fn walk(d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut files = vec![];
    walk(Path::new("src"), &mut files);
    let mut names = std::collections::BTreeSet::new();
    for f in files {
        let s = std::fs::read_to_string(&f).unwrap();
        let mut rest = s.as_str();
        while let Some(i) = rest.find("enum ") {
            rest = &rest[i + 5..];
            let Some(open) = rest.find('{') else { break };
            // `enum Name {` (a declaration, not a word in a comment).
            let head = rest[..open].trim();
            if head.is_empty()
                || !head
                    .chars()
                    .all(|c| c.is_alphanumeric() || "_<>', ".contains(c))
            {
                continue;
            }
            let mut depth = 0usize;
            let mut body_end = open;
            for (k, c) in rest[open..].char_indices() {
                match c {
                    '{' | '(' => depth += 1,
                    '}' | ')' => {
                        depth -= 1;
                        if depth == 0 {
                            body_end = open + k;
                            break;
                        }
                    }
                    _ => {}
                }
            }
            // Variants: at depth 1, an identifier starting a line (after attributes).
            let body = &rest[open + 1..body_end];
            let mut d = 0usize;
            for line in body.lines() {
                let l = line.trim();
                if d == 0 && !l.starts_with("//") && !l.starts_with('#') {
                    let id: String = l
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if id.chars().next().is_some_and(|c| c.is_ascii_uppercase())
                        && id.chars().any(|c| c.is_ascii_lowercase() || id.len() <= 3)
                    {
                        names.insert(id);
                    }
                }
                for c in l.chars() {
                    match c {
                        '{' | '(' => d += 1,
                        '}' | ')' => d = d.saturating_sub(1),
                        _ => {}
                    }
                }
            }
            rest = &rest[body_end..];
        }
    }
    names
}

/// Every string value and key of a JSON document.
fn strings(v: &serde_json::Value, out: &mut Vec<String>) {
    match v {
        serde_json::Value::String(s) => out.push(s.clone()),
        serde_json::Value::Array(a) => a.iter().for_each(|x| strings(x, out)),
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                out.push(k.clone());
                strings(x, out);
            }
        }
        _ => {}
    }
}

#[test]
fn no_json_output_holds_a_rust_variant_name() {
    let names = variant_names();
    // The parser finds the variants (a check on the check).
    for n in [
        "MS2", "FtS2", "Rodas4", "Pilot", "AsLogged", "Given", "Observed",
    ] {
        assert!(
            names.contains(n),
            "{n} not found among {} names",
            names.len()
        );
    }
    let d = dir();
    let rec = hedy_recording();
    let mut docs: Vec<(String, serde_json::Value)> = vec![];
    // replay compare --json.
    docs.push((
        "replay compare --json".into(),
        compare_json(
            rec,
            &flightlog(HEDY),
            &["--accel-unit", "m/s2", "--anti-alias", "bessel:2:40Hz"],
        ),
    ));
    // chutesim fit --json.
    let fit_json = d.join("fit.json");
    let o = bin()
        .args(["fit", "examples/rocketry/hedy-drogue.toml"])
        .arg(flightlog(HEDY))
        .args([
            "--accel-unit",
            "m/s2",
            "--log-window",
            "30:45",
            "--free",
            "deployment.bag_ejection_velocity=2 m/s..20 m/s",
            "--json",
        ])
        .arg(&fit_json)
        .output()
        .unwrap();
    assert!(fit_json.exists(), "{}", text(&o));
    docs.push((
        "fit --json".into(),
        serde_json::from_slice(&std::fs::read(&fit_json).unwrap()).unwrap(),
    ));
    // simulate --json, runs --json, diff --json.
    let o = bin()
        .args([
            "simulate",
            "configs/23ft-ribbon.toml",
            "--force",
            "--json",
            "-o",
        ])
        .arg(d.join("s.mcap"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    docs.push((
        "simulate --json".into(),
        serde_json::from_slice(&o.stdout).unwrap(),
    ));
    let o = bin().args(["runs", "--json"]).arg(&d).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    docs.push((
        "runs --json".into(),
        serde_json::from_slice(&o.stdout).unwrap(),
    ));
    let o = bin()
        .args(["diff", "--json"])
        .arg(d.join("s.mcap"))
        .arg(rec)
        .output()
        .unwrap();
    assert!(!o.stdout.is_empty(), "{}", text(&o));
    docs.push((
        "diff --json".into(),
        serde_json::from_slice(&o.stdout).unwrap(),
    ));
    for (what, j) in docs {
        let mut s = vec![];
        strings(&j, &mut s);
        let bad: Vec<&String> = s.iter().filter(|x| names.contains(x.as_str())).collect();
        assert!(bad.is_empty(), "{what}: {bad:?}");
    }
}
