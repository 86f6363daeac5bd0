//! The `chutesim` binary at its boundary: bad input of every class gives exit code 2 and
//! a message naming the file, line and field; good input gives the summary and JSON.

use std::path::PathBuf;
use std::process::Output;

use crate::common;
use common::bin;

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run chutesim")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Writes the 23-ft input with one line replaced (the first containing `from`).
fn variant(name: &str, from: &str, to: &str) -> PathBuf {
    // Without its canopy kind, which would supply a value a variant leaves out.
    let text = std::fs::read_to_string("configs/23ft-ribbon.toml")
        .unwrap()
        .replacen("kind = \"conical_ribbon\"", "", 1);
    assert!(text.contains(from), "fixture line not found: {from}");
    let out = common::tmp("cli", &format!("{name}.toml"));
    std::fs::write(&out, text.replacen(from, to, 1)).unwrap();
    out
}

fn line_of(path: &PathBuf, needle: &str) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

/// Runs `check` on a variant and asserts exit code 2 and the message parts.
fn refused(name: &str, from: &str, to: &str, field: &str, words: &[&str]) {
    let f = variant(name, from, to);
    let o = run(&["check", f.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{name}: {e}");
    assert!(e.contains(field), "{name}: no field '{field}' in: {e}");
    for w in words {
        assert!(e.contains(w), "{name}: no '{w}' in: {e}");
    }
    // The same through `simulate`.
    let o = run(&["simulate", f.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{name} (simulate): {}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"));
    let _ = std::fs::remove_file(f);
}

#[test]
fn wrong_dimension_names_the_field_the_line_and_both_dimensions() {
    let f = variant("dim", r#"mass = "2370 lb""#, r#"mass = "2370 ft""#);
    let o = run(&["check", f.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2));
    let line = line_of(&f, r#"mass = "2370 ft""#);
    assert!(e.contains(&format!(":{line}: forebody.mass")), "{e}");
    assert!(e.contains("expected a mass, got a length"), "{e}");
}

#[test]
fn pound_mass_where_a_force_is_expected_is_explained() {
    refused(
        "lb",
        r#"internal_force = "200 lbf""#,
        r#"internal_force = "200 lb""#,
        "bag.internal_force",
        &["lbf"],
    );
}

#[test]
fn an_unknown_unit_is_named() {
    refused(
        "unit",
        r#"length = "103.2609 %""#,
        r#"length = "23.75 furlong""#,
        "lines.length",
        &["unknown unit 'furlong'"],
    );
}

#[test]
fn a_missing_field_is_named() {
    refused(
        "missing",
        r#"internal_force = "200 lbf""#,
        "",
        "bag.internal_force",
        &["missing"],
    );
}

#[test]
fn a_misspelt_field_is_refused() {
    refused(
        "typo",
        r#"internal_force = "200 lbf""#,
        r#"internal_forse = "200 lbf""#,
        "bag.internal_force",
        &["unknown field", "bag.internal_forse", "did you mean"],
    );
    // A misspelt optional field is an unknown field.
    refused(
        "typo2",
        r#"crown_eccentricity = 0.6"#,
        r#"crown_eccentricty = 0.6"#,
        "canopy.crown_eccentricty",
        &["unknown field"],
    );
}

#[test]
fn a_non_monotone_load_strain_table_is_refused() {
    refused(
        "table",
        r#"["10 %", "3150 lbf"], ["15 %", "5130 lbf"]"#,
        r#"["10 %", "3150 lbf"], ["8 %", "5130 lbf"]"#,
        "lines.load_strain",
        &["strain must increase"],
    );
}

#[test]
fn a_negative_mass_is_refused() {
    refused(
        "negmass",
        r#"mass = "13 lb""#,
        r#"mass = "-13 lb""#,
        "bag.mass",
        &["positive"],
    );
}

#[test]
fn initial_radii_that_violate_the_over_inflation_constraint_name_both_and_the_minimum() {
    refused(
        "radii",
        r#"initial_skirt_radius = "2.6 %""#,
        r#"initial_skirt_radius = "1.4 ft""#,
        "canopy.initial_canopy_radius",
        &["R_s0", "R_c0", "minimum R_c0"],
    );
}

#[test]
fn a_cutter_beyond_the_lines_is_impossible_geometry() {
    refused(
        "cutter",
        r#"cutter_station = "91.79 %""#,
        r#"cutter_station = "30 ft""#,
        "bag.cutter_station",
        &["on the suspension lines"],
    );
}

#[test]
fn invalid_toml_names_the_line() {
    let f = variant("toml", r#"gores = 32"#, r#"gores = = 32"#);
    let o = run(&["check", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let line = line_of(&f, "gores = = 32");
    assert!(stderr(&o).contains(&format!(":{line}:")), "{}", stderr(&o));
}

#[test]
fn a_missing_file_is_a_clear_error() {
    let o = run(&["check", "configs/no-such-file.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no-such-file.toml") && stderr(&o).contains("cannot read"));
}

#[test]
fn bad_overrides_are_refused_with_the_override_named() {
    let o = run(&[
        "check",
        "configs/23ft-ribbon.toml",
        "--set",
        "bag.response_time=3 ft",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("--set") && e.contains("bag.response_time") && e.contains("expected a time"),
        "{e}"
    );
    let o = run(&[
        "check",
        "configs/23ft-ribbon.toml",
        "--set",
        "no_equals_sign",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&[
        "check",
        "configs/23ft-ribbon.toml",
        "--set",
        "reefing.stage[3].cut_time=1 s",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no element 3"), "{}", stderr(&o));
}

#[test]
fn set_reads_toml_values_and_strings_alike() {
    let json = |v: &str| {
        let o = run(&[
            "simulate",
            "configs/23ft-ribbon.toml",
            "--json",
            "--no-record",
            "--set",
            v,
            "--set",
            "simulation.end_time=0.3 s",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        j["bag_response_time_s"].as_f64().unwrap()
    };
    let a = json("bag.response_time=0.011 s");
    let b = json("bag.response_time=\"11 ms\"");
    assert_eq!(a, b);
    assert!((a - 0.011).abs() < 1e-12);
}

#[test]
fn simulate_prints_the_event_table_and_json_with_the_documented_fields() {
    let o = run(&["simulate", "configs/23ft-ribbon.toml", "--no-record"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for w in [
        "first_motion",
        "line_stretch",
        "snatch",
        "reefed stage 1",
        "full open",
        "lbf",
        "decel (g)",
    ] {
        assert!(text.contains(w), "no '{w}' in:\n{text}");
    }
    let o = run(&[
        "simulate",
        "configs/76ft-ribbon.toml",
        "--json",
        "--no-record",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in [
        "events",
        "snatch",
        "stages",
        "cut_delay_s",
        "q_line_stretch_pa",
        "full_open_t_s",
        "steps",
        "rhs_evals",
    ] {
        assert!(!j[k].is_null(), "no {k}");
    }
    for k in ["peak_load_n", "t_s", "deceleration_g"] {
        assert!(j["snatch"][k].is_number());
    }
    let stages = j["stages"].as_array().unwrap();
    assert_eq!(stages.len(), 3, "two reefed stages and full open");
    for s in stages {
        for k in ["stage", "peak_load_n", "t_s", "deceleration_g"] {
            assert!(s[k].is_number(), "{s}");
        }
    }
    let names: Vec<&str> = j["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    for n in [
        "first_motion",
        "strip_start",
        "cutter",
        "line_stretch",
        "canopy_release",
        "full_extension",
        "snatch_peak",
        "canopy_taut",
        "reef_taut",
        "disreef",
        "stage_peak",
        "full_open",
        "end",
    ] {
        assert!(names.contains(&n), "no event {n} in {names:?}");
    }
    assert_eq!(names.iter().filter(|n| **n == "disreef").count(), 2);
}

#[test]
fn a_run_that_fails_part_way_exits_1_and_says_why() {
    // A vacuum: the canopy cannot inflate and its radius collapses onto the vent.
    let mut args = vec![
        "simulate",
        "configs/23ft-ribbon.toml",
        "--no-record",
        "--json",
    ];
    args.extend(common::FAILING_RUN);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["status"], "error");
    let err = j["error"].as_str().unwrap();
    assert!(
        err.contains("canopy radius R_c") && err.contains("phase II") && err.contains("t = "),
        "{err}"
    );
    // Everything up to the failure is in the summary.
    assert!(j["snatch"]["peak_load_n"].is_number());
    assert_eq!(
        j["events"].as_array().unwrap().last().unwrap()["name"],
        "end"
    );
}

#[test]
fn check_accepts_the_shipped_inputs() {
    for f in ["configs/23ft-ribbon.toml", "configs/76ft-ribbon.toml"] {
        let o = run(&["check", f]);
        assert!(o.status.success(), "{f}: {}", stderr(&o));
        assert!(!stderr(&o).contains("warning"), "{f}: {}", stderr(&o));
    }
}

/// Appends `extra` to the shipped 23-ft input, as file `name`.
fn with_tables(name: &str, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string("configs/23ft-ribbon.toml").unwrap();
    let out = common::tmp("cli", &format!("{name}.toml"));
    std::fs::write(&out, format!("{text}\n{extra}")).unwrap();
    out
}

#[test]
fn a_misspelt_key_in_a_calibration_anchor_is_refused_not_run_as_the_base_case() {
    let f = with_tables(
        "anchor",
        "[[calibration.anchor]]\nname = \"x\"\nsets = [\"bag.response_time=0 s\"]\nquantity = \"snatch.deceleration_g\"\ntarget = 19.0\ntolerance = 0.1\n",
    );
    let line = line_of(&f, "sets = [");
    for cmd in ["check", "simulate", "calibrate"] {
        let o = run(
            &[cmd, f.to_str().unwrap(), "--no-record"][..if cmd == "simulate" { 3 } else { 2 }]
        );
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {e}");
        assert!(
            e.contains("calibration.anchor[7].sets") && e.contains("unknown field"),
            "{cmd}: {e}"
        );
        assert!(
            e.contains(&format!(":{line}:")),
            "{cmd}: line {line} in {e}"
        );
        assert!(
            e.contains("did you mean 'calibration.anchor[7].set'"),
            "{cmd}: {e}"
        );
    }
}

#[test]
fn an_anchor_override_of_the_wrong_dimension_names_the_anchor() {
    let f = with_tables(
        "anchor-dim",
        "[[calibration.anchor]]\nname = \"x\"\nset = [\"forebody.mass=10 lbf\"]\nquantity = \"snatch.deceleration_g\"\nrange = [1.0, 2.0]\n",
    );
    for cmd in ["check", "calibrate"] {
        let o = run(&[cmd, f.to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {e}");
        assert!(
            e.contains("calibration.anchor[7].set") && e.contains("expected a mass, got a force"),
            "{cmd}: {e}"
        );
    }
    // Neither a target with a tolerance nor a range.
    let f = with_tables(
        "anchor-target",
        "[[calibration.anchor]]\nquantity = \"snatch.deceleration_g\"\ntarget = 19.0\n",
    );
    let o = run(&["check", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("calibration.anchor[7]"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_distribution_value_of_the_wrong_dimension_is_refused() {
    // 'lb' is a mass: the bag's internal force needs lbf.
    let f = with_tables(
        "random-dim",
        "[[sweep.random]]\npath = \"bag.internal_force\"\ndistribution = \"normal\"\nmean = \"10 lb\"\nsd = \"1 lbf\"\n",
    );
    let line = line_of(&f, "mean = \"10 lb\"");
    for args in [
        vec!["check", f.to_str().unwrap()],
        vec![
            "sweep",
            f.to_str().unwrap(),
            "--monte-carlo",
            "2",
            "-o",
            "/tmp/chutesim-never.csv",
        ],
    ] {
        let o = run(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(
            e.contains("sweep.random[3].mean") && e.contains("expected a force, got a mass"),
            "{e}"
        );
        assert!(e.contains("lbf") && e.contains(&format!(":{line}:")), "{e}");
    }
    // An unknown key and an unknown distribution name.
    for (extra, field, word) in [
        ("[[sweep.random]]\npath = \"bag.mass\"\ndistribution = \"uniform\"\nmin = \"1 kg\"\nmax = \"2 kg\"\nmaximum = \"3 kg\"\n", "sweep.random[3].maximum", "unknown field"),
        ("[[sweep.random]]\npath = \"bag.mass\"\ndistribution = \"gauss\"\nmean = \"1 kg\"\nsd = \"2 kg\"\n", "sweep.random[3].distribution", "unknown variant"),
        ("[[sweep.random]]\npath = \"bag.mas\"\ndistribution = \"uniform\"\nmin = \"1 kg\"\nmax = \"2 kg\"\n", "sweep.random[3].path", "not a field"),
    ] {
        let f = with_tables("random-key", extra);
        let o = run(&["check", f.to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{field}: {e}");
        assert!(e.contains(field) && e.contains(word), "{field}: {e}");
    }
}

#[test]
fn the_json_summary_lists_events_in_time_order() {
    for config in ["configs/23ft-ribbon.toml", "configs/76ft-ribbon.toml"] {
        let o = run(&["simulate", config, "--no-record", "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let t: Vec<f64> = v["events"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["t_s"].as_f64().unwrap())
            .collect();
        assert!(t.windows(2).all(|w| w[0] <= w[1]), "{config}: {t:?}");
        // The peaks are among them, in place.
        let names: Vec<&str> = v["events"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["name"].as_str().unwrap())
            .collect();
        let at = |n: &str| names.iter().position(|x| *x == n).unwrap();
        assert!(at("snatch_peak") < at("full_extension"), "{names:?}");
    }
}

#[test]
fn bad_member_loss_inputs_are_refused_naming_the_field() {
    // The first energy_return is the lines'.
    let er = "energy_return = 0.6\n";
    refused(
        "er-negative",
        er,
        "energy_return = -0.2\n",
        "lines.energy_return",
        &["fraction in (0, 1]"],
    );
    refused(
        "er-above-one",
        er,
        "energy_return = 1.4\n",
        "lines.energy_return",
        &["fraction in (0, 1]"],
    );
    refused(
        "unload-above",
        er,
        "unload_strain = [[0, \"0 lbf\"], [\"5 %\", \"2000 lbf\"], [\"25 %\", \"9000 lbf\"]]\n",
        "lines.unload_strain",
        &["at or below the loading curve", "strain 0.0500"],
    );
    refused(
        "unload-not-monotone",
        er,
        "unload_strain = [[0, \"0 lbf\"], [\"10 %\", \"2000 lbf\"], [\"20 %\", \"1000 lbf\"]]\n",
        "lines.unload_strain",
        &["load must not decrease"],
    );
    refused(
        "both-unloadings",
        er,
        "energy_return = 0.6\nunload_strain = [[0, \"0 lbf\"], [\"25 %\", \"5000 lbf\"]]\n",
        "lines.energy_return",
        &["not both"],
    );
    refused(
        "rate-zero",
        er,
        "energy_return = 0.6\nhysteresis_rate = \"0 1/s\"\n",
        "lines.hysteresis_rate",
        &["positive strain rate"],
    );
    refused(
        "damping-negative",
        er,
        "energy_return = 0.6\ndamping = \"-5 N*s\"\n",
        "lines.damping",
        &["must not be negative"],
    );
}

#[test]
fn bad_radial_force_inputs_are_refused_naming_the_field() {
    let dc = "discharge_coefficient = 0.6";
    refused(
        "dc-zero",
        dc,
        "discharge_coefficient = 0",
        "canopy.coefficients.discharge_coefficient",
        &["(0, 1]"],
    );
    refused(
        "dc-above-one",
        dc,
        "discharge_coefficient = 1.5",
        "canopy.coefficients.discharge_coefficient",
        &["(0, 1]"],
    );
    refused(
        "dc-missing",
        dc,
        "",
        "canopy.coefficients.discharge_coefficient",
        &["required", "unsteady"],
    );
    refused(
        "rp-unknown",
        "radial_pressure = \"unsteady\"",
        "radial_pressure = \"lagged\"",
        "canopy.coefficients.radial_pressure",
        &["'lagged'", "steady or unsteady"],
    );
    refused(
        "area-unknown",
        "radial_force_area = \"crown\"",
        "radial_force_area = \"skirt\"",
        "canopy.coefficients.radial_force_area",
        &["'skirt'", "crown or paper"],
    );
}

#[test]
fn a_radial_ratio_that_admits_no_equilibrium_is_warned_of_before_the_run() {
    // MODEL.md's area with the shipped k_R (0.245 < 0.5): `simulate` says so on stderr
    // before it runs, and the run then fails (exit 1) with the crown at the vent; with
    // its own k_R line (common::MODEL_MD_RADIAL_FORCE) no such warning.
    let o = run(&[
        "simulate",
        "configs/23ft-ribbon.toml",
        "--no-record",
        "--set",
        "canopy.coefficients.radial_force_area=paper",
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("warning: reefed stage 1: the radial-force ratio k_R falls to 0.245"),
        "{e}"
    );
    let mut args = vec!["simulate", "configs/23ft-ribbon.toml", "--no-record"];
    for s in common::MODEL_MD_RADIAL_FORCE {
        args.extend(["--set", s]);
    }
    let o = run(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(!e.contains("radial-force ratio"), "{e}");
}
