//! `chutesim fit` against synthetic truth: a run with hidden input values is turned into
//! a noisy, shifted, resampled accelerometer log; the fit, started elsewhere, must give
//! the hidden values back inside its own intervals.

use crate::common;

use common::{bin, tmp};
use std::path::{Path, PathBuf};
use std::process::Output;

const CONFIG: &str = "configs/23ft-ribbon.toml";

/// A log of the 23-ft run with `sets` (the hidden truth), written to the test folder.
fn synthetic_log(name: &str, sets: &[&str], shift_s: f64, rate: f64, noise_g: f64) -> PathBuf {
    let path = tmp("fit", name);
    common::synthetic::accelerometer_log(Path::new(CONFIG), sets, shift_s, rate, noise_g, &path);
    path
}

/// The fit of synthetic logs, which are made of period means (`--sampling mean`).
fn fit(args: &[&str]) -> Output {
    bin()
        .arg("fit")
        .arg(CONFIG)
        .args(["--sampling", "mean"])
        .args(args)
        .output()
        .unwrap()
}

fn json_of(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn param<'a>(j: &'a serde_json::Value, path: &str) -> &'a serde_json::Value {
    j["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["path"] == path)
        .unwrap_or_else(|| panic!("no parameter {path} in {j}"))
}

#[test]
fn hidden_values_come_back_inside_their_intervals() {
    // Truth: a 0.011-s bag response time (the paper's Fig. 6 curve) and a 9-ft reefing
    // line; the fit starts at 0.005 s and 8 ft.
    let log = synthetic_log(
        "truth.csv",
        &[
            "bag.response_time=0.011 s",
            "reefing.stage[0].line_length=9 ft",
        ],
        3.21,
        1000.0,
        0.3,
    );
    let out_json = tmp("fit", "truth.json");
    let out_cfg = tmp("fit", "fitted.toml");
    let best = tmp("fit", "best.mcap");
    let plot = tmp("fit", "fit.svg");
    let o = fit(&[
        log.to_str().unwrap(),
        "--free",
        "bag.response_time=0 s..0.05 s",
        "--free",
        "reefing.stage[0].line_length=6 ft..12 ft",
        "--set",
        "bag.response_time=0.005 s",
        "--set",
        "reefing.stage[0].line_length=8 ft",
        "--json",
        out_json.to_str().unwrap(),
        "--out-config",
        out_cfg.to_str().unwrap(),
        "-o",
        best.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{stderr}");
    let j = json_of(&out_json);
    assert_eq!(j["converged"], true);
    let truth = [
        ("bag.response_time", 0.011, 0.0015),
        ("reefing.stage[0].line_length", 9.0 * 0.3048, 0.02),
    ];
    for (path, want, tol) in truth {
        let p = param(&j, path);
        let v = p["value_si"].as_f64().unwrap();
        let ci = p["ci95_si"].as_array().unwrap();
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        assert!(
            (v - want).abs() < tol,
            "{path}: {v} vs truth {want}\n{stdout}"
        );
        assert!(
            lo <= want && want <= hi,
            "{path}: truth {want} outside [{lo}, {hi}]\n{stdout}"
        );
        assert!(p["informed"] == true);
    }
    let start = j["objective"]["start"].as_f64().unwrap();
    let end = j["objective"]["end"].as_f64().unwrap();
    assert!(end < start, "objective {start} -> {end}");
    assert_eq!(j["explains_log"], true, "{stdout}");
    assert!(stdout.contains("explains the log: yes"), "{stdout}");
    // The log was shifted 3.21 s later: the offset added to its time is -3.21 s, inside
    // its own interval.
    let off = j["cases"][0]["offset_s"].as_f64().unwrap();
    assert!((off + 3.21).abs() < 2e-3, "offset {off}");
    let oci = j["cases"][0]["offset_ci95_s"].as_array().unwrap();
    assert!(
        oci[0].as_f64().unwrap() <= -3.21 && -3.21 <= oci[1].as_f64().unwrap(),
        "{oci:?}"
    );
    assert_eq!(j["cases"][0]["offset_at_bound"], false);
    // The fitted input runs, and holds the fitted values with their comments.
    let cfg = std::fs::read_to_string(&out_cfg).unwrap();
    assert!(cfg.contains("fitted by chutesim fit"), "{cfg}");
    // JSON, text and fitted input say the same of each parameter's interval.
    for path in ["bag.response_time", "reefing.stage[0].line_length"] {
        assert_eq!(param(&j, path)["informed"], true);
        let line = cfg
            .lines()
            .find(|l| l.contains("fitted by") && l.starts_with(path.rsplit('.').next().unwrap()))
            .unwrap();
        assert!(line.contains("; informed)"), "{line}");
        let text = stdout
            .lines()
            .find(|l| l.trim_start().starts_with(path))
            .unwrap();
        assert!(!text.contains("not informed"), "{text}");
    }
    let src = chutesim::config::Source::from_file(&out_cfg).unwrap();
    let p = chutesim::config::build(&src).unwrap();
    let fitted = param(&j, "reefing.stage[0].line_length")["value_si"]
        .as_f64()
        .unwrap();
    assert!((p.stages[0].line_length_m - fitted).abs() < 1e-5 * fitted);
    // The best run's recording names the fit.
    let rec = chutesim::reading::Recording::read(&best).unwrap();
    let meta = rec.metadata(chutesim::recording::RUN_METADATA).unwrap();
    assert!(meta.get("fit_log").unwrap().ends_with("truth.csv"));
    assert!(meta
        .get("fit_parameters_json")
        .unwrap()
        .contains("bag.response_time"));
    assert!(std::fs::read_to_string(&plot)
        .unwrap()
        .contains("start run"));
}

#[test]
fn a_parameter_acting_after_the_window_is_reported_as_not_informed() {
    let log = synthetic_log(
        "snatch.csv",
        &["bag.response_time=0.011 s"],
        0.5,
        1000.0,
        0.3,
    );
    let out_json = tmp("fit", "snatch.json");
    let o = fit(&[
        log.to_str().unwrap(),
        "--free",
        "bag.response_time=0 s..0.05 s",
        "--free",
        "reefing.stage[0].cut_time=1 s..3 s",
        "--set",
        "bag.response_time=0.006 s",
        "--phase",
        "snatch",
        "--json",
        out_json.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{stderr}");
    let j = json_of(&out_json);
    let cut = param(&j, "reefing.stage[0].cut_time");
    assert_eq!(cut["informed"], false, "{stdout}");
    // Not informed: its interval is its bounds, neither end resolved.
    assert_eq!(cut["interval"], "unbounded", "{stdout}");
    assert_eq!(cut["ci95_si"][0].as_f64(), Some(1.0));
    assert_eq!(cut["ci95_si"][1].as_f64(), Some(3.0));
    assert_eq!(cut["ci95_resolved"], serde_json::json!([false, false]));
    assert!(
        stderr.contains("reefing.stage[0].cut_time: the log does not inform it"),
        "{stderr}"
    );
    // The snatch alone pins the bag response time: two-sided, the truth within 3.29
    // of its standard errors (a 99.9 % interval: one seed is one draw; the 95 %
    // intervals' coverage is fit_coverage's).
    let rt = param(&j, "bag.response_time");
    let v = rt["value_si"].as_f64().unwrap();
    let sd = rt["sd_si"].as_f64().unwrap();
    assert_eq!(rt["interval"], "two-sided", "{stdout}");
    assert!((v - 0.011).abs() < 3.29 * sd, "{v} +- {sd}\n{stdout}");
}

fn refused(args: &[&str], words: &[&str]) {
    let o = fit(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for w in words {
        assert!(err.contains(w), "{args:?}: '{w}' not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_fit_input_is_refused_with_the_reason() {
    let log = synthetic_log("bad.csv", &[], 0.0, 500.0, 0.1);
    let l = log.to_str().unwrap();
    refused(
        &[l, "--free", "bag.respons_time=0 s..0.05 s"],
        &["bag.respons_time", "not a field", "bag.response_time"],
    );
    refused(
        &[l, "--free", "bag.response_time=0.05 s..0 s"],
        &["reversed", "LO < HI"],
    );
    refused(
        &[l, "--free", "bag.response_time=0 ft..3 ft"],
        &["bag.response_time", "expected a time"],
    );
    refused(
        &[
            l,
            "--free",
            "bag.response_time=0.02 s..0.05 s",
            "--set",
            "bag.response_time=0.01 s",
        ],
        &["outside the bounds"],
    );
    refused(
        &[l, "--free", "bag.response_time"],
        &["expected PATH=LO..HI"],
    );
    // Points of tables and scales of tables: a missing point names the table's size, a
    // bad index what was expected, a scale what it applies to; bounds that break a
    // table's order name it.
    refused(
        &[l, "--free", "canopy.coefficients.drag[5][1]=1..2"],
        &["canopy.coefficients.drag", "has no element 5 (it has 2"],
    );
    refused(
        &[l, "--free", "canopy.coefficients.drag[0][x]=1..2"],
        &["bad index 'x'", "expected a whole number"],
    );
    refused(
        &[l, "--free", "lines.count*=0.9..1.1"],
        &["lines.count", "not a table"],
    );
    refused(
        &[l, "--free", "lines.load_strain*=0.9 lbf..1.1 lbf"],
        &["lines.load_strain*", "positive bare numbers"],
    );
    refused(
        &[l, "--free", "lines.load_strain[3][1]=2000 lbf..6000 lbf"],
        &[
            "lower bound 2000 lbf",
            "lines.load_strain",
            "must not decrease",
        ],
    );
    let junk = tmp("fit", "junk.csv");
    std::fs::write(&junk, "no numbers here\nat all\n").unwrap();
    refused(
        &[
            junk.to_str().unwrap(),
            "--free",
            "bag.response_time=0 s..0.05 s",
        ],
        &["junk.csv"],
    );
    refused(
        &[
            "/nonexistent/log.csv",
            "--free",
            "bag.response_time=0 s..0.05 s",
        ],
        &["/nonexistent/log.csv"],
    );
    refused(
        &[
            l,
            "--free",
            "bag.response_time=0 s..0.05 s",
            "--phase",
            "snatch",
            "--window",
            "0:1",
        ],
        &["--window", "--phase"],
    );
}

#[test]
fn logs_at_two_dynamic_pressures_share_one_response_time() {
    // Two tests with the same bag response time, one at 1000 psf: each --set after a
    // --case is that case's alone.
    let hi = synthetic_log(
        "q2500.csv",
        &["bag.response_time=0.011 s"],
        1.0,
        1000.0,
        0.2,
    );
    let lo = synthetic_log(
        "q1000.csv",
        &[
            "bag.response_time=0.011 s",
            "deployment.dynamic_pressure=1000 psf",
        ],
        2.0,
        1000.0,
        0.1,
    );
    let out_json = tmp("fit", "cases.json");
    let o = fit(&[
        // Before any --case: every case's start.
        "--set",
        "bag.response_time=0.007 s",
        "--case",
        hi.to_str().unwrap(),
        "--case",
        lo.to_str().unwrap(),
        "--set",
        "deployment.dynamic_pressure=1000 psf",
        "--free",
        "bag.response_time=0 s..0.05 s",
        "--phase",
        "snatch",
        "--json",
        out_json.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j = json_of(&out_json);
    assert_eq!(j["cases"][0]["sets"].as_array().unwrap().len(), 0);
    assert_eq!(
        j["cases"][1]["sets"][0],
        "deployment.dynamic_pressure=1000 psf"
    );
    let v = param(&j, "bag.response_time")["value_si"].as_f64().unwrap();
    assert!((v - 0.011).abs() < 1e-3, "{stdout}");
    for c in j["cases"].as_array().unwrap() {
        assert!(c["correlation"].as_f64().unwrap() > 0.99, "{c}");
    }
}

#[test]
fn a_fit_that_runs_out_of_iterations_exits_4_and_still_writes_its_best_point() {
    let log = synthetic_log(
        "short.csv",
        &["bag.response_time=0.011 s"],
        0.0,
        1000.0,
        0.3,
    );
    let out_json = tmp("fit", "short.json");
    let out_cfg = tmp("fit", "short.toml");
    let o = fit(&[
        log.to_str().unwrap(),
        "--free",
        "bag.response_time=0 s..0.05 s",
        "--set",
        "bag.response_time=0.005 s",
        "--phase",
        "snatch",
        "--max-iter",
        "2",
        "--json",
        out_json.to_str().unwrap(),
        "--out-config",
        out_cfg.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(4), "{stderr}");
    assert!(stderr.contains("did not converge"), "{stderr}");
    let j = json_of(&out_json);
    assert_eq!(j["converged"], false);
    assert!(j["objective"]["end"].as_f64().unwrap() <= j["objective"]["start"].as_f64().unwrap());
    assert!(std::fs::read_to_string(&out_cfg)
        .unwrap()
        .contains("NOT converged"));
}

#[test]
fn a_point_of_a_table_and_a_table_scale_are_fitted_and_written_back() {
    // The paper's unknowns: a drag coefficient of the porosity table and the stiffness of
    // the suspension lines (their load-strain curve scaled).
    let log = synthetic_log(
        "tables.csv",
        &[
            "canopy.coefficients.drag[1][1]=1.1",
            "lines.load_strain*=1.12",
        ],
        0.7,
        1000.0,
        0.3,
    );
    let out_json = tmp("fit", "tables.json");
    let out_cfg = tmp("fit", "tables.toml");
    let o = fit(&[
        log.to_str().unwrap(),
        "--free",
        "canopy.coefficients.drag[1][1]=0.8..1.3",
        "--free",
        "lines.load_strain*=0.8..1.3",
        "--json",
        out_json.to_str().unwrap(),
        "--out-config",
        out_cfg.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{stderr}");
    let j = json_of(&out_json);
    for (path, want) in [
        ("canopy.coefficients.drag[1][1]", 1.1),
        ("lines.load_strain*", 1.12),
    ] {
        let p = param(&j, path);
        let v = p["value_si"].as_f64().unwrap();
        let ci = p["ci95_si"].as_array().unwrap();
        assert!(
            (v - want).abs() < 0.02 * want,
            "{path}: {v} vs {want}\n{stdout}"
        );
        assert!(
            ci[0].as_f64().unwrap() <= want && want <= ci[1].as_f64().unwrap(),
            "{path}: {ci:?} misses {want}\n{stdout}"
        );
    }
    // The fitted input carries both tables, and reads back with the fitted values.
    let src = chutesim::config::Source::from_file(&out_cfg).unwrap();
    let p = chutesim::config::build(&src).unwrap();
    let fitted = chutesim::config::path::value_at(&src, "canopy.coefficients.drag[1][1]").unwrap();
    let drag = param(&j, "canopy.coefficients.drag[1][1]")["value_si"]
        .as_f64()
        .unwrap();
    assert!((fitted.as_float().unwrap() - drag).abs() < 1e-5, "{fitted}");
    let base =
        chutesim::config::build(&chutesim::config::Source::from_file(Path::new(CONFIG)).unwrap())
            .unwrap();
    let scale = param(&j, "lines.load_strain*")["value_si"]
        .as_f64()
        .unwrap();
    // Every load of the fitted line curve is the input's times the scale.
    for &e in p.lines.curve.strains() {
        let (fitted, _) = p.lines.curve.load(e);
        let (orig, _) = base.lines.curve.load(e);
        assert!(
            (fitted - scale * orig).abs() <= 1e-4 * orig.abs().max(1.0),
            "{e}: {fitted} vs {scale} x {orig}"
        );
    }
    let cfg = std::fs::read_to_string(&out_cfg).unwrap();
    let line = cfg
        .lines()
        .find(|l| l.starts_with("load_strain") && l.contains("lines.load_strain* ="))
        .unwrap_or_else(|| panic!("{cfg}"));
    assert!(line.contains("fitted by chutesim fit"), "{line}");
}

#[test]
fn a_log_the_model_cannot_explain_exits_4_with_everything_written() {
    // A heavier forebody than the input's, not freed: the snatch and the reefed stage
    // are off whatever the response time.
    let log = synthetic_log("heavy.csv", &["forebody.mass=2900 lb"], 0.4, 1000.0, 0.3);
    let out_json = tmp("fit", "heavy.json");
    let o = fit(&[
        log.to_str().unwrap(),
        "--free",
        "bag.response_time=0 s..0.03 s",
        "--json",
        out_json.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(4), "{stdout}\n{stderr}");
    assert!(stdout.contains("explains the log: NO"), "{stdout}");
    assert!(stderr.contains("does not explain the log"), "{stderr}");
    let j = json_of(&out_json);
    assert_eq!(j["explains_log"], false);
    assert_eq!(j["converged"], true, "{stdout}");
    assert!(j["cases"][0]["verdict"]["z_magnitude"].as_f64().unwrap() > 3.0);
}
