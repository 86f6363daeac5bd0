//! `chutesim runs`: an archive made here (two inputs, a failed run, a run killed
//! part-way, a file that is not a recording) listed with the right statuses from the
//! files' summary sections, filtered by `--where`, sorted; bad expressions refused with
//! the position of the error.

use crate::common::{self, bin, root};
use std::path::{Path, PathBuf};

/// The archive, made once per test process (the tests run in parallel: one makes it,
/// the others wait).
fn archive() -> PathBuf {
    static ONCE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    ONCE.get_or_init(make_archive).clone()
}

fn make_archive() -> PathBuf {
    let dir = root().join("archive");
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let sim = |input: &str, out: &str, extra: &[&str]| {
        let o = bin()
            .args(["simulate", input, "--force", "-o"])
            .arg(dir.join(out))
            .args(extra)
            .output()
            .unwrap();
        o.status.code()
    };
    assert_eq!(sim("configs/23ft-ribbon.toml", "a23.mcap", &[]), Some(0));
    assert_eq!(
        sim("configs/76ft-ribbon.toml", "sub/b76.mcap", &[]),
        Some(0)
    );
    assert_eq!(
        sim(
            "configs/23ft-ribbon.toml",
            "c-failed.mcap",
            &common::FAILING_RUN
        ),
        Some(1)
    );
    // Killed part-way: no summary section.
    let killed = dir.join("d-killed.mcap");
    let mut child = bin()
        .args(["simulate", "configs/23ft-ribbon.toml", "--force"])
        .args(common::LONG_RUN)
        .arg("-o")
        .arg(&killed)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    common::wait_for_size(&killed, 200_000, std::time::Duration::from_secs(60));
    child.kill().unwrap();
    child.wait().unwrap();
    std::fs::write(dir.join("notes.mcap"), "not a recording").unwrap();
    std::fs::write(dir.join("readme.txt"), "ignored").unwrap();
    std::fs::write(dir.join("done"), "").unwrap();
    dir
}

fn runs(args: &[&str], dir: &Path) -> (i32, serde_json::Value, String) {
    let o = bin()
        .arg("runs")
        .arg(dir)
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let v = serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null);
    (o.status.code().unwrap_or(-1), v, err)
}

#[test]
fn an_archive_is_listed_with_each_runs_status_and_results() {
    let dir = archive();
    let (code, v, err) = runs(&[], &dir);
    assert_eq!(code, 0, "{err}");
    let rows = v.as_array().unwrap();
    let by = |name: &str| {
        rows.iter()
            .find(|r| r["file"].as_str().unwrap().ends_with(name))
            .unwrap_or_else(|| panic!("{name}: {v}"))
    };
    assert_eq!(rows.len(), 4, "{v}");
    assert_eq!(by("a23.mcap")["status"], "complete");
    assert_eq!(by("b76.mcap")["status"], "complete");
    assert_eq!(by("c-failed.mcap")["status"], "failed");
    assert!(!by("c-failed.mcap")["reason"].as_str().unwrap().is_empty());
    assert_eq!(by("d-killed.mcap")["status"], "truncated");
    // What a truncated file can tell: its input and program, from the run metadata.
    assert!(by("d-killed.mcap")["input"]
        .as_str()
        .unwrap()
        .ends_with("23ft-ribbon.toml"));
    assert!(by("d-killed.mcap")["snatch_peak_load_n"].is_null());
    assert!(
        err.contains("notes.mcap") && err.contains("not an MCAP file"),
        "{err}"
    );
    // The results are the summary's (as `inspect` reads it from the whole file).
    let a = by("a23.mcap");
    let s = chutesim::reading::Recording::read(&dir.join("a23.mcap")).unwrap();
    let sum: chutesim::summary::Summary = serde_json::from_str(
        s.metadata(chutesim::recording::SUMMARY_METADATA)
            .unwrap()
            .get("summary_json")
            .unwrap(),
    )
    .unwrap();
    assert_eq!(
        a["snatch_peak_load_n"].as_f64(),
        sum.snatch.map(|p| p.peak_load_n)
    );
    assert_eq!(
        a["stage1_peak_load_n"].as_f64(),
        Some(sum.stages[0].peak_load_n)
    );
    assert_eq!(a["end_time_s"].as_f64(), Some(sum.end_t_s));
    assert_eq!(a["input_sha256"].as_str().unwrap().len(), 12);
    assert!(a["utc"].as_str().unwrap().starts_with("20"));
}

#[test]
fn where_filters_and_sort_orders() {
    let dir = archive();
    let (code, v, err) = runs(
        &["--where", "snatch_deceleration_g > 1 and input ~ 76ft"],
        &dir,
    );
    assert_eq!(code, 0, "{err}");
    let files: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["file"].as_str().unwrap())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    assert!(files[0].ends_with("b76.mcap"));
    let (_, v, _) = runs(&["--where", "status == truncated or status = failed"], &dir);
    assert_eq!(v.as_array().unwrap().len(), 2);
    // Units: the 23-ft's snatch is above 100 kN and below 100 000 lbf... as the summary says.
    // The sweep table's names (`figures`).
    let (_, v, _) = runs(
        &[
            "--where",
            "snatch_peak_load_n > 1 kN and snatch_peak_load_n < 1e6 lbf",
            "--sort",
            "-snatch_peak_load_n",
        ],
        &dir,
    );
    let loads: Vec<f64> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["snatch_peak_load_n"].as_f64().unwrap())
        .collect();
    assert!(
        loads.len() >= 2 && loads.windows(2).all(|w| w[0] >= w[1]),
        "{loads:?}"
    );
    // The names `runs` had before are read by --where for one release, with a note.
    let (code, old, err) = runs(
        &[
            "--where",
            "snatch_load_n > 1 kN and snatch_load_n < 1e6 lbf",
            "--sort",
            "-snatch_peak_load_n",
        ],
        &dir,
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(old, v);
    assert!(
        err.contains("'snatch_load_n' is now 'snatch_peak_load_n'"),
        "{err}"
    );
}

#[test]
fn bad_where_expressions_exit_2_with_the_position() {
    let dir = archive();
    for (expr, pos) in [
        ("snatch_deceleration_g >", 24),
        ("snatch_deceleration_g > 25 andd input ~ 76ft", 28),
        ("snatch_decel > 25", 1),
        ("snatch_load_n > 25 s", 17),
    ] {
        let o = bin()
            .arg("runs")
            .arg(&dir)
            .args(["--where", expr])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{expr}: {err}");
        assert!(
            err.contains(&format!("at character {pos}:")),
            "{expr}: {err}"
        );
    }
}

#[test]
fn diff_says_identical_for_the_same_run_and_names_the_input_and_first_divergence_otherwise() {
    let dir = root().join("diff");
    std::fs::create_dir_all(&dir).unwrap();
    let sim = |out: &str, extra: &[&str]| {
        let o = bin()
            .args(["simulate", "configs/23ft-ribbon.toml", "--force", "-o"])
            .arg(dir.join(out))
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    sim("a.mcap", &[]);
    sim("b.mcap", &[]);
    sim("c.mcap", &["--set", "bag.response_time=0.015 s"]);
    let diff = |x: &str, y: &str, extra: &[&str]| {
        let o = bin()
            .arg("diff")
            .arg(dir.join(x))
            .arg(dir.join(y))
            .args(extra)
            .output()
            .unwrap();
        (
            o.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (code, out, err) = diff("a.mcap", "b.mcap", &["--fail-on-difference"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.starts_with("identical: every message"), "{out}");
    assert!(
        out.contains("inputs: the same")
            && out.contains("figures: the same")
            && out.contains("0 exceed"),
        "{out}"
    );
    let (code, out, _) = diff("a.mcap", "c.mcap", &["--fail-on-difference"]);
    assert_eq!(code, 3, "{out}");
    assert!(!out.contains("identical"), "{out}");
    // The figures that moved, by the sweep table's names (`figures`), with their unit.
    assert!(
        out.contains("figures (the sweep table's names):")
            && out.contains("  snatch_peak_load_n: ")
            && out.contains(" N  ("),
        "{out}"
    );
    // Every input that differs is the response time (a table in the input, a value in
    // the override: its points are named too).
    let j: serde_json::Value = serde_json::from_slice(
        &bin()
            .args(["diff", "--json"])
            .arg(dir.join("a.mcap"))
            .arg(dir.join("c.mcap"))
            .output()
            .unwrap()
            .stdout,
    )
    .unwrap();
    let inputs = j["inputs"].as_array().unwrap();
    assert!(
        !inputs.is_empty()
            && inputs
                .iter()
                .all(|v| v["path"].as_str().unwrap().starts_with("bag.response_time")),
        "{out}"
    );
    // The runs are the same until the bag's response: the first divergence is after
    // first motion, and is named.
    let o = bin()
        .args(["diff", "--json"])
        .arg(dir.join("a.mcap"))
        .arg(dir.join("c.mcap"))
        .output()
        .unwrap();
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (field, t) = (
        j["earliest"][0].as_str().unwrap(),
        j["earliest"][1].as_f64().unwrap(),
    );
    assert!(t > 0.0, "{field} at {t}");
    assert!(
        out.contains(&format!("earliest divergence: {field}")),
        "{out}"
    );
    // Without --fail-on-difference a difference is a report, exit 0.
    assert_eq!(diff("a.mcap", "c.mcap", &[]).0, 0);
    // The flag's earlier name is read for this release, with a note.
    let (code, _, err) = diff("a.mcap", "c.mcap", &["--fail-above"]);
    assert_eq!(code, 3);
    assert!(err.contains("now --fail-on-difference"), "{err}");
}

#[test]
fn a_reference_holds_for_its_run_and_catches_a_changed_one() {
    let dir = root().join("reference");
    std::fs::create_dir_all(&dir).unwrap();
    let sim = |out: &str, extra: &[&str]| {
        let o = bin()
            .args(["simulate", "configs/76ft-ribbon.toml", "--force", "-o"])
            .arg(dir.join(out))
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success());
    };
    sim("a.mcap", &[]);
    sim("b.mcap", &["--set", "bag.response_time=0.06 s"]);
    let r = bin()
        .args(["diff"])
        .arg(dir.join("a.mcap"))
        .arg("--write-reference")
        .arg(dir.join("a.json"))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let check = |run: &str| {
        let o = bin()
            .args(["diff"])
            .arg(dir.join(run))
            .arg(dir.join("a.json"))
            .arg("--fail-on-difference")
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
        )
    };
    let (code, out) = check("a.mcap");
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("matches the reference"), "{out}");
    // Another response time: the events and peaks after it move, and are named.
    let (code, out) = check("b.mcap");
    assert_eq!(code, Some(3), "{out}");
    assert!(
        out.contains("differs from the reference")
            && out.contains("event ")
            && out.contains("summary "),
        "{out}"
    );
}

#[test]
fn a_run_tagged_for_its_test_is_known_by_its_tags_in_inspect_runs_and_where() {
    let dir = root().join("archive-tags");
    std::fs::create_dir_all(&dir).unwrap();
    let sim = |out: &str, extra: &[&str]| {
        bin()
            .args(["simulate", "configs/23ft-ribbon.toml", "--force", "-o"])
            .arg(dir.join(out))
            .args(extra)
            .output()
            .unwrap()
    };
    let o = sim(
        "t1.mcap",
        &["--tag", "test_id=DT-17", "--tag", "serial=SN 3"],
    );
    assert!(o.status.success(), "{}", common::text(&o));
    let o = sim(
        "t2.mcap",
        &["--tag", "test_id=DT-18", "--set", "bag.response_time=5 ms"],
    );
    assert!(o.status.success(), "{}", common::text(&o));
    // inspect shows them.
    let o = bin()
        .arg("inspect")
        .arg(dir.join("t1.mcap"))
        .output()
        .unwrap();
    let t = common::text(&o);
    assert!(
        t.contains("tag.test_id") && t.contains("DT-17") && t.contains("SN 3"),
        "{t}"
    );
    // A column and a --where key.
    let (code, v, err) = runs(&["--where", "tag.test_id == DT-17"], &dir);
    assert_eq!(code, 0, "{err}");
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 1, "{v}");
    assert_eq!(rows[0]["tag.serial"], "SN 3");
    // The text table: the full-open peak, the lowest margin, the tags and overrides.
    let o = bin().arg("runs").arg(&dir).output().unwrap();
    let t = common::text(&o);
    assert!(t.contains("full open (N)") && t.contains("min MoS"), "{t}");
    assert!(t.contains("test_id=DT-18; bag.response_time=5 ms"), "{t}");
    // A bad tag is named.
    for bad in ["no-equals", "=x", "a b=c"] {
        let o = sim("bad.mcap", &["--tag", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", common::text(&o));
        assert!(
            common::text(&o).contains(&format!("--tag {bad}")),
            "{}",
            common::text(&o)
        );
    }
    // diff compares the figures the summary holds, margins and C_x among them.
    let o = bin()
        .arg("diff")
        .arg(dir.join("t1.mcap"))
        .arg(dir.join("t2.mcap"))
        .output()
        .unwrap();
    let t = common::text(&o);
    assert!(
        t.contains("snatch_peak_load_n") && t.contains("_margin_of_safety") && t.contains("_cx"),
        "{t}"
    );
}

#[test]
fn inspect_groups_the_integrators_switches_and_reads_a_comparison_file() {
    let dir = root().join("archive-inspect");
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("hedy.mcap");
    let o = bin()
        .args([
            "simulate",
            "examples/rocketry/hedy-drogue.toml",
            "--force",
            "-o",
        ])
        .arg(&rec)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::text(&o));
    let t = common::text(&bin().arg("inspect").arg(&rec).output().unwrap());
    let all = common::text(
        &bin()
            .arg("inspect")
            .arg(&rec)
            .arg("--all-events")
            .output()
            .unwrap(),
    );
    let listed = |s: &str| {
        s.lines()
            .filter(|l| l.contains("integrator_switch:"))
            .count()
    };
    assert!(listed(&all) > 0, "{all}");
    assert_eq!(listed(&t), 0, "{t}");
    let line = t
        .lines()
        .find(|l| l.contains("integrator:"))
        .expect("the switches' line");
    assert!(
        line.contains(&format!("{} switch(es)", listed(&all))),
        "{line}"
    );
    // The time in each method adds up to the run's span.
    let secs: f64 = line
        .split("method: ")
        .nth(1)
        .unwrap()
        .split(", ")
        .map(|x| x.split_whitespace().nth(1).unwrap().parse::<f64>().unwrap())
        .sum();
    let span = t.lines().find(|l| l.starts_with("time span")).unwrap();
    let ends: Vec<f64> = span
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    assert!((secs - (ends[1] - ends[0])).abs() < 1e-5, "{line} / {span}");
    // A comparison file says what it is.
    let out = dir.join("aligned.mcap");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_replay"))
        .args(["compare"])
        .arg(&rec)
        .arg("tests/data/flightlogs/01_rocketpy_hedy_cats-vega_imu.csv")
        .args(["--accel-unit", "m/s2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::text(&o));
    let t = common::text(&bin().arg("inspect").arg(&out).output().unwrap());
    assert!(
        t.contains("a comparison written by `replay compare --out`"),
        "{t}"
    );
    assert!(
        t.contains("01_rocketpy_hedy") && t.contains("ISO/TS 18571 R"),
        "{t}"
    );
    assert!(!t.contains("no run metadata"), "{t}");
}
