//! Sweeps through the binary: factorial and Monte Carlo case lists are exactly
//! reproducible (also across thread counts), shards are disjoint and their merge equals
//! the unsharded run, and a failing case does not stop the sweep.

use crate::common;
use std::path::PathBuf;
use std::process::Command;

fn dir() -> PathBuf {
    let d = common::root().join("sweep");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sweep(args: &[&str], out: &str) -> (PathBuf, String) {
    let o = dir().join(out);
    let r = Command::new(env!("CARGO_BIN_EXE_chutesim"))
        .args([
            "sweep",
            "configs/23ft-ribbon.toml",
            "--set",
            "simulation.end_time=0.6 s",
        ])
        .args(args)
        .arg("-o")
        .arg(&o)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let text = std::fs::read_to_string(&o).unwrap();
    (o, text)
}

const VARY: [&str; 4] = [
    "--vary",
    "deployment.dynamic_pressure=500 psf..2500 psf:5",
    "--vary",
    "bag.response_time=0 s,11 ms,0.018 s",
];

#[test]
fn a_factorial_sweep_is_reproducible_and_complete() {
    let (_, a) = sweep(&VARY, "fa.csv");
    let (_, b) = sweep(&[&VARY[..], &["--threads", "1"]].concat(), "fb.csv");
    assert_eq!(a, b, "same cases, same results, whatever the thread count");
    let mut r = csv::Reader::from_reader(a.as_bytes());
    let h = r.headers().unwrap().clone();
    assert_eq!(&h[1], "deployment.dynamic_pressure");
    assert_eq!(&h[2], "bag.response_time");
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 15);
    // The last axis varies fastest; the range is evenly spaced in the start's unit; the
    // inputs written in the table's system (SI by default: Pa; times as typed).
    let psf = |cell: &str| {
        let pa: f64 = cell
            .strip_suffix(" Pa")
            .unwrap_or_else(|| panic!("{cell}"))
            .parse()
            .unwrap();
        pa / 47.880_258_980_335_8
    };
    let close = |cell: &str, want: f64| (psf(cell) - want).abs() < 1e-9 * want;
    assert!(
        close(&rows[0][1], 500.0) && &rows[0][2] == "0 s",
        "{:?}",
        rows[0]
    );
    assert!(
        close(&rows[1][1], 500.0) && &rows[1][2] == "11 ms",
        "{:?}",
        rows[1]
    );
    assert!(close(&rows[3][1], 1000.0), "{:?}", rows[3]);
    assert!(close(&rows[14][1], 2500.0), "{:?}", rows[14]);
    // Peak snatch rises with bag response time at each dynamic pressure.
    let g = |r: &csv::StringRecord| r[7].parse::<f64>().unwrap();
    for q in 0..5 {
        assert!(g(&rows[3 * q + 2]) >= g(&rows[3 * q]), "{:?}", rows[3 * q]);
    }
}

#[test]
fn monte_carlo_cases_are_reproducible_for_a_seed_and_differ_for_another() {
    let input = dir().join("mc.toml");
    // The shipped input without its own dispersions.
    let base = std::fs::read_to_string("configs/23ft-ribbon.toml").unwrap();
    let base = base.split("[[sweep.random]]").next().unwrap();
    std::fs::write(
        &input,
        format!(
            "{base}\n[[sweep.random]]\npath = \"bag.response_time\"\ndistribution = \"normal\"\nmean = \"8 ms\"\nsd = \"3 ms\"\nmin = \"0 s\"\nmax = \"20 ms\"\n\n[[sweep.random]]\npath = \"forebody.mass\"\ndistribution = \"triangular\"\nmin = \"2200 lb\"\nmode = \"2370 lb\"\nmax = \"2600 lb\"\n"
        ),
    )
    .unwrap();
    let run = |seed: &str, threads: &str, out: &str| {
        let o = dir().join(out);
        let r = Command::new(env!("CARGO_BIN_EXE_chutesim"))
            .args([
                "sweep",
                input.to_str().unwrap(),
                "--set",
                "simulation.end_time=0.4 s",
                "--monte-carlo",
                "12",
                "--seed",
                seed,
                "--threads",
                threads,
                "-o",
            ])
            .arg(&o)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        std::fs::read_to_string(&o).unwrap()
    };
    let a = run("7", "2", "m1.csv");
    let b = run("7", "1", "m2.csv");
    let c = run("8", "2", "m3.csv");
    assert_eq!(a, b);
    assert_ne!(a, c);
    let mut r = csv::Reader::from_reader(a.as_bytes());
    for rec in r.records() {
        let rec = rec.unwrap();
        // Drawn values are written with their SI unit (no input takes a bare one).
        let si = |x: &str| chutesim::units::parse_quantity(x).unwrap().si;
        let tau: f64 = si(&rec[1]);
        let m: f64 = si(&rec[2]);
        assert!((0.0..=0.020).contains(&tau), "{tau}");
        assert!(
            (2200.0 * 0.45359237..=2600.0 * 0.45359237).contains(&m),
            "{m}"
        );
        assert_eq!(&rec[3], "ok");
    }
}

#[test]
fn shards_are_disjoint_and_their_merge_equals_the_unsharded_run() {
    let (_, whole) = sweep(&VARY, "whole.csv");
    let mut parts = vec![];
    for i in 1..=4 {
        let (p, _) = sweep(
            &[&VARY[..], &["--shard", &format!("{i}/4")]].concat(),
            &format!("s{i}.csv"),
        );
        parts.push(p);
    }
    let merged = dir().join("merged.csv");
    let r = Command::new(env!("CARGO_BIN_EXE_chutesim"))
        .arg("sweep-merge")
        .args(parts.iter().rev())
        .arg("-o")
        .arg(&merged)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(std::fs::read_to_string(&merged).unwrap(), whole);
    // Overlapping shards are refused.
    let r = Command::new(env!("CARGO_BIN_EXE_chutesim"))
        .args(["sweep-merge"])
        .arg(&parts[0])
        .arg(&parts[0])
        .arg("-o")
        .arg(dir().join("bad.csv"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("overlap"));
}

#[test]
fn a_failing_case_is_reported_and_the_sweep_goes_on() {
    // Each value is a good input alone; together, a vacuum cannot turn the dynamic
    // pressure into a speed: those cases' input error, and the sweep goes on.
    let (_, text) = sweep(
        &[
            "--vary",
            "bag.response_time=0 s,11 ms",
            "--vary",
            "atmosphere.density=1.0 kg/m^3,0",
        ],
        "fail.csv",
    );
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 4);
    let status: Vec<&str> = rows.iter().map(|r| &r[3]).collect();
    assert_eq!(
        status,
        ["ok", "input error", "ok", "input error"],
        "{status:?}"
    );
    assert!(rows[1][4].contains("vacuum"), "{:?}", rows[1]);
    // JSON output has the same rows.
    let (_, json) = sweep(&["--vary", "atmosphere.density=1.0 kg/m^3,0"], "fail.json");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 2);
    assert_eq!(v[1]["status"], "input error");
}

#[test]
fn a_varied_value_the_input_refuses_stops_the_sweep_before_any_case_naming_it() {
    // A value without its unit (no unit is assumed: metres or feet?), one in the wrong
    // dimension, one out of range: exit 2 naming the value, and no table written.
    for (vary, value, says) in [
        ("reefing.stage[0].line_length=8", "8", "has no unit"),
        (
            "reefing.stage[0].line_length=30 ft,6 lbf",
            "6 lbf",
            "expected a length",
        ),
        ("bag.response_time=0 s,-5 ms", "-5 ms", "bag.response_time"),
    ] {
        let o = dir().join("refused.csv");
        let _ = std::fs::remove_file(&o);
        let r = Command::new(env!("CARGO_BIN_EXE_chutesim"))
            .args(["sweep", "configs/23ft-ribbon.toml", "--vary", vary, "-o"])
            .arg(&o)
            .output()
            .unwrap();
        let msg = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{vary}: {msg}");
        assert!(
            msg.contains(&format!("'{value}'")) && msg.contains(says),
            "{vary}: {msg}"
        );
        assert!(!o.exists(), "{vary}: a table was written");
    }
}

#[test]
fn a_monte_carlo_plot_with_no_finite_figure_is_refused_not_drawn_for_ever() {
    // Every case fails (an initial skirt radius longer than the lines): the table and
    // statistics are written, the plot has nothing to draw and says so.
    let disp = dir().join("unbuildable.toml");
    std::fs::write(
        &disp,
        "[[sweep.random]]\npath = \"canopy.initial_skirt_radius\"\ndistribution = \"uniform\"\nmin = \"30 m\"\nmax = \"40 m\"\n",
    )
    .unwrap();
    let (o, svg) = (dir().join("none.csv"), dir().join("none.svg"));
    let r = Command::new(env!("CARGO_BIN_EXE_chutesim"))
        .args([
            "sweep",
            "configs/23ft-ribbon.toml",
            "--monte-carlo",
            "40",
            "--random",
        ])
        .arg(&disp)
        .arg("--plot")
        .arg(&svg)
        .args(["--plot-y", "stage1_peak_load_n", "-o"])
        .arg(&o)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{msg}");
    assert!(msg.contains("nothing to plot"), "{msg}");
    let rows = std::fs::read_to_string(&o).unwrap();
    assert_eq!(rows.lines().count(), 41, "{rows}");
}

#[test]
fn bad_sweep_definitions_are_refused() {
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_chutesim"))
            .args(["sweep", "configs/23ft-ribbon.toml", "-o"])
            .arg(dir().join("x.csv"))
            .args(args)
            .output()
            .unwrap()
    };
    for (args, word) in [
        (&["--vary", "bag.response_time"][..], "PATH=LIST"),
        (&["--vary", "bag.respnse_time=1 s"][..], "unknown field"),
        (
            &["--vary", "deployment.dynamic_pressure=300 psf..2 s:4"][..],
            "different dimensions",
        ),
        (
            &["--vary", "deployment.dynamic_pressure=300 psf..2500 psf:1"][..],
            "at least 2",
        ),
        (
            &["--vary", "bag.response_time=1 s", "--shard", "5/4"][..],
            "between 1 and N",
        ),
        (&[][..], "--vary"),
    ] {
        let o = run(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(word),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // --monte-carlo on an input without [[sweep.random]] distributions (the 76-ft).
    let o = Command::new(env!("CARGO_BIN_EXE_chutesim"))
        .args([
            "sweep",
            "configs/76ft-ribbon.toml",
            "--monte-carlo",
            "3",
            "-o",
        ])
        .arg(dir().join("x.csv"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("sweep.random"));
}

#[test]
fn result_columns_have_distinct_names() {
    let (_, text) = sweep(&["--vary", "bag.response_time=0 s"], "names.csv");
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let mut seen = std::collections::BTreeSet::new();
    for c in &h {
        assert!(seen.insert(c), "column '{c}' twice in {h:?}");
    }
}

#[test]
fn a_table_valued_input_is_a_sweep_axis() {
    // Two drag lines as one axis: the list splits at its top-level commas only, each case
    // runs the line it names (the same as a single run with that --set), and more drag
    // gives the larger reefed peak.
    let lines = [
        r#"[["10 %", 1.35], ["30 %", 1.0]]"#,
        r#"[["10 %", 1.5], ["30 %", 1.15]]"#,
    ];
    let axis = format!("canopy.coefficients.drag={}", lines.join(","));
    let (_, text) = sweep(&["--vary", &axis], "drag-axis.csv");
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let h = rd.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 2, "{text}");
    let mut peaks = vec![];
    for (row, line) in rows.iter().zip(lines) {
        assert_eq!(&row[col("canopy.coefficients.drag")], line);
        assert_eq!(&row[col("status")], "ok", "{text}");
        let peak: f64 = row[col("stage1_peak_load_n")].parse().unwrap();
        let single = Command::new(env!("CARGO_BIN_EXE_chutesim"))
            .args([
                "simulate",
                "configs/23ft-ribbon.toml",
                "--no-record",
                "--json",
            ])
            .args(["--set", "simulation.end_time=0.6 s", "--set"])
            .arg(format!("canopy.coefficients.drag={line}"))
            .output()
            .unwrap();
        assert!(single.status.success());
        let s: serde_json::Value = serde_json::from_slice(&single.stdout).unwrap();
        let alone = s["stages"][0]["peak_load_n"].as_f64().unwrap();
        assert!((peak / alone - 1.0).abs() < 1e-12, "{peak} vs {alone}");
        peaks.push(peak);
    }
    assert!(peaks[1] > peaks[0] * 1.02, "{peaks:?}");
    // As the x axis of a plot it is refused, naming the axis.
    let o = Command::new(env!("CARGO_BIN_EXE_chutesim"))
        .args([
            "sweep",
            "configs/23ft-ribbon.toml",
            "--vary",
            &axis,
            "--plot",
        ])
        .arg(dir().join("drag.svg"))
        .arg("-o")
        .arg(dir().join("drag-plot.csv"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("canopy.coefficients.drag"));
}

#[test]
fn a_point_of_a_table_and_a_table_scale_vary_as_the_single_runs_set_them() {
    // The scale multiplies every load of the lines' curve: the same run as the table
    // written out scaled by hand; the point sets one coefficient of the drag table.
    let (_, text) = sweep(
        &[
            "--vary",
            "canopy.coefficients.drag[0][1]=1.2,1.5",
            "--vary",
            "lines.load_strain*=0.9,1.1",
        ],
        "table-points.csv",
    );
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let h = rd.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 4, "{text}");
    let single = |sets: &[String]| -> f64 {
        let mut c = Command::new(env!("CARGO_BIN_EXE_chutesim"));
        c.args([
            "simulate",
            "configs/23ft-ribbon.toml",
            "--no-record",
            "--json",
        ])
        .args(["--set", "simulation.end_time=0.6 s"]);
        for s in sets {
            c.arg("--set").arg(s);
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        s["stages"][0]["peak_load_n"].as_f64().unwrap()
    };
    for row in &rows {
        assert_eq!(&row[col("status")], "ok", "{text}");
        let cd: f64 = row[col("canopy.coefficients.drag[0][1]")].parse().unwrap();
        let k: f64 = row[col("lines.load_strain*")].parse().unwrap();
        let peak: f64 = row[col("stage1_peak_load_n")].parse().unwrap();
        let by_hand = format!(
            "lines.load_strain=[[0, \"0 lbf\"], [\"5 %\", \"{} lbf\"], [\"10 %\", \"{} lbf\"], [\"15 %\", \"{} lbf\"], [\"20 %\", \"{} lbf\"], [\"25 %\", \"{} lbf\"]]",
            1350.0 * k,
            3150.0 * k,
            5130.0 * k,
            7200.0 * k,
            9000.0 * k
        );
        let alone = single(&[
            format!("canopy.coefficients.drag=[[\"10 %\", {cd}], [\"30 %\", 1.0]]"),
            by_hand,
        ]);
        assert!(
            (peak / alone - 1.0).abs() < 1e-9,
            "{cd} {k}: {peak} vs {alone}"
        );
    }
}

/// `sweep --record DIR`: each case's file holds exactly what `simulate` of that case
/// records (every message of every topic), complete, whichever thread wrote it.
#[test]
fn each_recorded_case_is_the_single_run_of_that_case() {
    let rec = dir().join("recorded-cases");
    let _ = std::fs::remove_dir_all(&rec);
    let args = [
        "--vary",
        "deployment.dynamic_pressure=500 psf,2500 psf",
        "--threads",
        "2",
        "--record",
        rec.to_str().unwrap(),
    ];
    sweep(&args, "recorded.csv");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&rec)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 2, "{files:?}");
    for (q, file) in ["500 psf", "2500 psf"].iter().zip(&files) {
        let single = dir().join(format!("single-{}.mcap", q.replace(' ', "")));
        let r = Command::new(env!("CARGO_BIN_EXE_chutesim"))
            .args(["simulate", "configs/23ft-ribbon.toml", "--force", "--set"])
            .arg("simulation.end_time=0.6 s")
            .arg("--set")
            .arg(format!("deployment.dynamic_pressure={q}"))
            .arg("-o")
            .arg(&single)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let case = std::fs::read(file).unwrap();
        let read = chutesim::reading::Recording::from_bytes(&case).unwrap();
        assert!(read.complete, "{}", file.display());
        let (a, b) = (
            crate::recording::by_topic(&case),
            crate::recording::by_topic(&std::fs::read(&single).unwrap()),
        );
        assert!(a["/state"].len() > 100 && a.contains_key("/scene"));
        assert_eq!(a, b, "{} against simulate at {q}", file.display());
    }
    std::fs::remove_dir_all(&rec).ok();
}

/// The cases' recordings take the compression flags `simulate` takes; without
/// `--record` the flags are refused rather than ignored.
#[test]
fn recorded_cases_take_the_compression_flags() {
    let rec = dir().join("recorded-none");
    let _ = std::fs::remove_dir_all(&rec);
    let args = [
        "--vary",
        "deployment.dynamic_pressure=800 psf",
        "--record",
        rec.to_str().unwrap(),
        "--compression",
        "none",
    ];
    sweep(&args, "recorded-none.csv");
    let bytes = std::fs::read(rec.join("case-000000.mcap")).unwrap();
    let s = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(!s.chunk_indexes.is_empty());
    assert!(s.chunk_indexes.iter().all(|c| c.compression.is_empty()));
    std::fs::remove_dir_all(&rec).ok();
    for bad in [
        &["--compression", "lz4"][..],
        &["--compression-level", "3"],
        &[
            "--record",
            "x",
            "--compression",
            "none",
            "--compression-level",
            "1",
        ],
    ] {
        let r = Command::new(env!("CARGO_BIN_EXE_chutesim"))
            .args(["sweep", "configs/23ft-ribbon.toml", "--vary"])
            .arg("deployment.dynamic_pressure=800 psf")
            .args(bad)
            .arg("-o")
            .arg(dir().join("refused.csv"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{bad:?}: {err}");
        assert!(err.contains("--compression"), "{err}");
    }
}
