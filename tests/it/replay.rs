//! `replay compare` at its boundary: the four real flight logs, synthetic logs made from
//! a real recording (known offset, another rate with jitter, m/s2, gravity, noise, bad
//! rows), every output, and every class of malformed input.

use crate::common;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

pub(crate) fn dir() -> PathBuf {
    let d = common::root().join("replay");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// One 23-ft recording shared by the tests.
pub(crate) fn recording() -> &'static Path {
    static R: OnceLock<PathBuf> = OnceLock::new();
    R.get_or_init(|| {
        let p = dir().join("sim.mcap");
        let o = Command::new(env!("CARGO_BIN_EXE_chutesim"))
            .args(["simulate", "configs/23ft-ribbon.toml", "--force", "-o"])
            .arg(&p)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        p
    })
}

pub(crate) fn replay(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_replay"))
        .args(args)
        .output()
        .unwrap()
}

pub(crate) fn compare_json(log: &Path, extra: &[&str]) -> serde_json::Value {
    compare_json_with(recording(), log, extra)
}

pub(crate) fn compare_json_with(rec: &Path, log: &Path, extra: &[&str]) -> serde_json::Value {
    // A file of its own per call: tests comparing the same log run at once.
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let j = dir().join(format!(
        "{}-{n}.json",
        log.file_stem().unwrap().to_string_lossy()
    ));
    let mut args = vec![
        "compare",
        rec.to_str().unwrap(),
        log.to_str().unwrap(),
        "--json",
        j.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = replay(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&std::fs::read(&j).unwrap()).unwrap()
}

pub(crate) fn flightlog(name: &str) -> PathBuf {
    let p = Path::new("tests/data/flightlogs").join(name);
    assert!(p.exists(), "{} missing", p.display());
    p
}

#[test]
fn the_four_real_logs_are_read_and_their_opening_found_where_their_readme_says() {
    // (file, extra flags, README peak time, README peak in g)
    let cases: [(&str, &[&str], f64, f64); 4] = [
        (
            "01_rocketpy_hedy_cats-vega_imu.csv",
            &["--accel-unit", "m/s2"],
            38.56,
            88.0 / 9.80665,
        ),
        ("02_ncsu_jackpot_launch_4_firm.csv", &[], 3408.63, 21.0),
        ("03_ncsu_jackpot_launch_1_firm.csv", &[], 1246.23, 19.0),
        (
            "04_rocketpy_prometheus_2022-06-24-serial-6583-flight-0003-TeleMega.csv",
            &[
                "--time-col",
                "time",
                "--accel-col",
                "acceleration",
                "--accel-unit",
                "m/s2",
            ],
            159.0,
            199.0 / 9.80665,
        ),
    ];
    for (f, extra, t_peak, g_peak) in cases {
        let j = compare_json(&flightlog(f), extra);
        let a = &j["alignment"];
        let t = a["log_peak_t_s"].as_f64().unwrap();
        assert!(
            (t - t_peak).abs() < 0.1,
            "{f}: opening found at {t} s, README says {t_peak}"
        );
        for k in ["offset_s", "correlation"] {
            assert!(a[k].is_number(), "{f}: {k}");
        }
        assert!(a["method"].is_string());
        // The measured peak over the compared window is the opening's.
        let measured = j["peaks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["measured"].as_f64().unwrap())
            .fold(0.0, f64::max);
        assert!(
            (measured / g_peak - 1.0).abs() < 0.2,
            "{f}: peak {measured} g vs README {g_peak} g"
        );
    }
}

/// A log made from the recording: the simulated accelerometer, shifted, resampled with
/// jitter, in m/s2, with gravity removed or kept, noisy, with bad rows.
pub(crate) fn synthetic(name: &str, shift_s: f64, rate: f64, remove_gravity: bool) -> PathBuf {
    synthetic_from(recording(), name, shift_s, rate, remove_gravity, 1.0)
}

/// A log made from recording `from`: on another clock (`shift_s` earlier), at `rate`
/// with jitter, noisy, in m/s^2, with its sign multiplied by `sign`, and bad rows.
pub(crate) fn synthetic_from(
    from: &Path,
    name: &str,
    shift_s: f64,
    rate: f64,
    remove_gravity: bool,
    sign: f64,
) -> PathBuf {
    let rec = chutesim::reading::Recording::read(from).unwrap();
    let s = chutesim::compare::sim_signal(&rec, None).unwrap();
    let path = chutesim::compare::sim_signal(&rec, Some("/state.flight_path_angle_rad")).unwrap();
    let mut seed = 12345u64;
    let mut rnd = || {
        // xorshift64*, uniform in [0, 1)
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        (seed.wrapping_mul(2685821657736338717) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut out = String::from("# logger v2.1 export\ntime_s;accel_z;temperature\ns;m/s^2;C\n");
    let (t0, t1) = (s.t[0], *s.t.last().unwrap());
    let n = ((t1 - t0) * rate) as usize;
    let mut rows = vec![];
    for i in 0..n {
        let t = t0 + (i as f64 + 0.2 * (rnd() - 0.5)) / rate;
        let Some(v) = chutesim::compare::log::interp(&s.t, &s.v, t) else {
            continue;
        };
        // Box-Muller noise of 0.02 g.
        let noise = 0.02
            * (-2.0 * rnd().max(1e-12).ln()).sqrt()
            * (2.0 * std::f64::consts::PI * rnd()).cos();
        // A logger that removes gravity takes off what an axial accelerometer along the
        // path reads of it: g0 sin(gamma).
        let gamma = chutesim::compare::log::interp(&path.t, &path.v, t).unwrap_or(0.0);
        let g = v + noise - if remove_gravity { gamma.sin() } else { 0.0 };
        rows.push(format!("{:.6};{:.5};21.5", t - shift_s, sign * g * 9.80665));
    }
    // Bad rows: text, NaN, empty cells, a duplicate and an out-of-order timestamp.
    rows.insert(100, "oops;not a number;21.5".into());
    rows.insert(200, format!("{:.6};NaN;21.5", t0 - shift_s + 200.0 / rate));
    rows.insert(300, format!("{:.6};;21.5", t0 - shift_s + 300.0 / rate));
    let dup = rows[400].clone();
    rows.insert(401, dup);
    rows.swap(500, 501);
    out.push_str(&rows.join("\n"));
    out.push('\n');
    let p = dir().join(name);
    std::fs::write(&p, out).unwrap();
    p
}

#[test]
fn a_known_offset_is_recovered_from_a_degraded_copy_of_the_recording() {
    let shift = 12.3456789;
    let clean = compare_json(&synthetic("clean.csv", shift, 1000.0, false), &[]);
    let off = clean["alignment"]["offset_s"].as_f64().unwrap();
    // log time + offset = recording time: offset = +shift.
    assert!((off - shift).abs() < 1e-3, "offset {off} vs {shift}");
    let m = &clean["metrics"];
    assert!(m["correlation"].as_f64().unwrap() > 0.99, "{m}");
    assert!(m["nrmse"].as_f64().unwrap() < 0.01, "{m}");
    assert!(m["iso18571"]["R"].as_f64().unwrap() > 0.9, "{m}");
    assert!(m["sprague_geers"]["C"].as_f64().unwrap() < 0.02, "{m}");
    // The same with gravity removed by the logger, told with --gravity remove.
    let g = compare_json(
        &synthetic("nograv.csv", shift, 1000.0, true),
        &["--gravity", "remove"],
    );
    let off = g["alignment"]["offset_s"].as_f64().unwrap();
    assert!((off - shift).abs() < 1e-3, "offset {off}");
    assert!((g["metrics"]["rmse"].as_f64().unwrap() - m["rmse"].as_f64().unwrap()).abs() < 0.01);
    // The guesses and repairs are reported.
    let notes = clean["log"]["notes"].to_string();
    for w in ["units row", "malformed", "duplicate", "backwards"] {
        assert!(notes.contains(w), "no '{w}' in {notes}");
    }
    assert_eq!(clean["log"]["accel_unit"], "m/s2");
    // Another rate: still within one sample.
    let slow = compare_json(&synthetic("slow.csv", shift, 200.0, false), &[]);
    let off = slow["alignment"]["offset_s"].as_f64().unwrap();
    assert!((off - shift).abs() < 1.0 / 200.0, "offset {off}");
    // event-only alignment lands near, and --offset is taken as given.
    let ev = compare_json(
        &synthetic("ev.csv", shift, 1000.0, false),
        &["--align", "event"],
    );
    assert!((ev["alignment"]["offset_s"].as_f64().unwrap() - shift).abs() < 0.01);
    let given = compare_json(
        &synthetic("given.csv", shift, 1000.0, false),
        &["--offset", "12.3"],
    );
    assert_eq!(given["alignment"]["offset_s"].as_f64().unwrap(), 12.3);
    assert_eq!(given["alignment"]["method"], "offset");
}

#[test]
fn outputs_json_plot_mcap_and_fail_bounds() {
    let log = synthetic("out.csv", 3.0, 500.0, false);
    let d = dir();
    let (svg, png, mcap) = (d.join("p.svg"), d.join("p.png"), d.join("cmp.mcap"));
    let o = replay(&[
        "compare",
        recording().to_str().unwrap(),
        log.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
        "--out",
        mcap.to_str().unwrap(),
        "--cfc",
        "60",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for w in [
        "offset",
        "RMSE",
        "Sprague & Geers",
        "Russell",
        "ISO/TS 18571",
        "snatch",
        "reefed stage 1",
        "full open",
    ] {
        assert!(text.contains(w), "no '{w}' in:\n{text}");
    }
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    assert!(svg_text.contains("<svg") && svg_text.contains("residual"));
    let o = replay(&[
        "compare",
        recording().to_str().unwrap(),
        log.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    // Both series and the residual on one time base.
    let rec = chutesim::reading::Recording::read(&mcap).unwrap();
    assert!(rec.complete);
    let rows: Vec<chutesim::pb::Comparison> = rec.decode("/comparison");
    assert!(rows.len() > 1000);
    assert!(rows
        .iter()
        .all(|r| (r.residual - (r.simulated - r.measured)).abs() < 1e-12));
    // Regression gates.
    let base = [
        "compare",
        recording().to_str().unwrap(),
        log.to_str().unwrap(),
    ];
    let mut a = base.to_vec();
    a.extend(["--fail-below", "iso18571.R=0.999"]);
    assert_eq!(replay(&a).status.code(), Some(3));
    let mut a = base.to_vec();
    a.extend([
        "--fail-above",
        "nrmse=0.5",
        "--fail-below",
        "correlation=0.5",
    ]);
    assert_eq!(replay(&a).status.code(), Some(0));
    let mut a = base.to_vec();
    a.extend(["--fail-above", "bogus=1"]);
    let o = replay(&a);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown metric 'bogus'"));
    // `chutesim compare` is the same command: the same report and the same exit codes.
    let both = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend(extra);
        let r = replay(&a);
        let c = crate::common::bin().args(&a).output().unwrap();
        assert_eq!(r.status.code(), c.status.code(), "{extra:?}");
        assert_eq!(r.stdout, c.stdout, "{extra:?}");
        c.status.code()
    };
    assert_eq!(both(&[]), Some(0));
    assert_eq!(both(&["--fail-below", "iso18571.R=0.999"]), Some(3));
    assert_eq!(both(&["--fail-above", "bogus=1"]), Some(2));
}

#[test]
fn a_log_in_either_sign_aligns_to_the_same_offset() {
    let shift = 7.654321;
    let rate = 1000.0;
    let up = compare_json(
        &synthetic_from(recording(), "up.csv", shift, rate, false, 1.0),
        &[],
    );
    let down = compare_json(
        &synthetic_from(recording(), "down.csv", shift, rate, false, -1.0),
        &[],
    );
    let off = |j: &serde_json::Value| j["alignment"]["offset_s"].as_f64().unwrap();
    assert!((off(&up) - shift).abs() < 1.0 / rate, "{}", off(&up));
    assert!(
        (off(&down) - off(&up)).abs() < 1.0 / rate,
        "{} vs {}",
        off(&down),
        off(&up)
    );
    assert_eq!(up["alignment"]["polarity"], "as_logged");
    assert_eq!(down["alignment"]["polarity"], "inverted");
    assert_eq!(down["alignment"]["polarity_choice"], "auto");
    assert!(down["metrics"]["correlation"].as_f64().unwrap() > 0.99);
    assert_eq!(down["alignment"]["trusted"], true);
    // Forced the wrong way, the alignment is flagged and the run says so.
    let log = synthetic_from(recording(), "down2.csv", shift, rate, false, -1.0);
    let o = replay(&[
        "compare",
        recording().to_str().unwrap(),
        log.to_str().unwrap(),
        "--no-invert",
    ]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning:") && err.contains("not to be trusted"),
        "{err}"
    );
    // --invert forces the flip.
    let forced = compare_json(&log, &["--invert"]);
    assert_eq!(forced["alignment"]["polarity"], "inverted");
    assert_eq!(forced["alignment"]["polarity_choice"], "inverted");
}

#[test]
fn an_unrelated_log_is_flagged_as_not_to_be_trusted() {
    let mut seed = 99u64;
    let mut out = String::from("time_s,accel_g\n");
    for i in 0..5000 {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
        out.push_str(&format!(
            "{:.4},{:.5}\n",
            i as f64 * 1e-3,
            1.0 + 4.0 * (u - 0.5)
        ));
    }
    let log = dir().join("noise.csv");
    std::fs::write(&log, out).unwrap();
    let j = dir().join("noise.json");
    let o = replay(&[
        "compare",
        recording().to_str().unwrap(),
        log.to_str().unwrap(),
        "--json",
        j.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not to be trusted"));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&j).unwrap()).unwrap();
    assert_eq!(v["alignment"]["trusted"], false);
    assert!(v["alignment"]["advice"]
        .as_str()
        .unwrap()
        .contains("--offset"));
}

#[test]
fn gravity_is_restored_along_the_recorded_flight_path() {
    // A descending release: the component of gravity along the path, g0 sin(gamma),
    // is far from 1 g.
    let rec = dir().join("dive.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_chutesim"))
        .args([
            "simulate",
            "configs/23ft-ribbon.toml",
            "--force",
            "--set",
            "deployment.flight_path_angle=40 deg",
            "-o",
        ])
        .arg(&rec)
        .output()
        .unwrap();
    assert!(o.status.success());
    let log = synthetic_from(&rec, "dive.csv", 2.0, 1000.0, true, 1.0);
    let j = compare_json_with(&rec, &log, &["--gravity", "remove"]);
    // What is left is the logger's noise (0.02 g).
    assert!(
        j["metrics"]["rmse"].as_f64().unwrap() < 0.03,
        "{}",
        j["metrics"]
    );
    // Adding a constant 1 g instead would leave about 1 - sin(40 deg) = 0.36 g.
    let kept = compare_json_with(&rec, &log, &[]);
    assert!(
        kept["metrics"]["mae"].as_f64().unwrap() > 0.3,
        "{}",
        kept["metrics"]
    );
}

#[test]
fn cfc_filters_both_signals_unless_told_otherwise() {
    let log = synthetic("cfc.csv", 1.0, 1000.0, false);
    let both = compare_json(&log, &["--cfc", "60"]);
    let notes = both["log"]["notes"].to_string();
    assert!(
        notes.contains("CFC 60 applied to the log")
            && notes.contains("CFC 60 applied to the simulated signal"),
        "{notes}"
    );
    let one = compare_json(&log, &["--cfc", "60", "--cfc-log-only"]);
    assert!(!one["log"]["notes"].to_string().contains("simulated signal"));
    // The same filter on both sides compares like with like: closer than filtering one.
    let r = |j: &serde_json::Value| j["metrics"]["rmse"].as_f64().unwrap();
    assert!(r(&both) < r(&one), "{} vs {}", r(&both), r(&one));
}

#[test]
fn a_run_in_memory_compares_as_its_recording_does() {
    use chutesim::compare::options::CompareOptions;
    use chutesim::compare::report::{compare, compare_signal};
    use chutesim::compare::PolarityChoice;
    use chutesim::record::{Fanout, MemoryRecorder, Recorder};
    use chutesim::recording::{McapRecorder, RecordOptions, RunInfo};
    let (_src, p) = chutesim::config::load(Path::new("configs/23ft-ribbon.toml"), &[]).unwrap();
    let path = dir().join("mem.mcap");
    let mut mcap = McapRecorder::create(
        &path,
        true,
        RecordOptions::default(),
        &RunInfo::default(),
        chutesim::scene::SceneSpec::new(&p),
    )
    .unwrap();
    let mut mem = MemoryRecorder::default();
    let out = {
        let mut fan = Fanout {
            sinks: vec![&mut mcap as &mut dyn Recorder, &mut mem],
        };
        chutesim::sim::run(&p, &mut fan, None)
    };
    assert!(out.error.is_none());
    let log = synthetic_from(&path, "mem.csv", 3.25, 1000.0, true, -1.0);
    let opts = CompareOptions {
        recording: path.clone(),
        log,
        signal: None,
        time_col: None,
        accel_cols: vec![],
        time_unit: None,
        accel_unit: None,
        accept_unit: false,
        gravity_removed: true,
        polarity: PolarityChoice::Auto,
        align: chutesim::compare::AlignMethod::Auto,
        offset_s: None,
        search_s: 0.5,
        seed_offset_s: None,
        window: None,
        rate_hz: None,
        cfc: Some(60),
        cfc_simulated: true,
        sampling: chutesim::compare::logger::Sampling::Point,
        anti_alias: chutesim::compare::logger::AntiAliasSpec::None,
        range: None,
        log_window: None,
    };
    let a = compare(&opts).unwrap();
    let sim = chutesim::compare::SimSignal::from_run(&mem.steps, &out.summary.events);
    let b = compare_signal(
        &opts,
        sim,
        Some(chutesim::compare::flight_path_of(&mem.steps)),
    )
    .unwrap();
    // The recording's times are whole nanoseconds: the same comparison to that.
    assert!((a.alignment.offset_s - b.alignment.offset_s).abs() < 1e-6);
    assert_eq!(a.alignment.polarity, b.alignment.polarity);
    assert!(
        (a.metrics.nrmse - b.metrics.nrmse).abs() < 1e-6,
        "{} vs {}",
        a.metrics.nrmse,
        b.metrics.nrmse
    );
    assert!((a.metrics.iso18571.R - b.metrics.iso18571.R).abs() < 1e-6);
    assert_eq!(a.peaks.len(), b.peaks.len());
}

#[test]
fn phase_peaks_give_the_runs_own_peak_beside_the_grids() {
    // At 200 Hz the comparison grid steps over most of the snatch's rise: the run's own
    // peak (at its steps) is reported beside the grid's, and is the recording's maximum
    // in the phase.
    let log = synthetic("peaks-200hz.csv", 0.0, 200.0, false);
    let j = compare_json(&log, &[]);
    let rec = chutesim::reading::Recording::read(recording()).unwrap();
    let s = chutesim::compare::sim_signal(&rec, None).unwrap();
    let windows = chutesim::compare::phase_windows(&s);
    for p in j["peaks"].as_array().unwrap() {
        let name = p["phase"].as_str().unwrap();
        let (_, a, b) = windows.iter().find(|w| w.0 == name).unwrap().clone();
        let max = (0..s.t.len())
            .filter(|&k| s.t[k] >= a && s.t[k] <= b)
            .map(|k| s.v[k])
            .fold(f64::NEG_INFINITY, f64::max);
        let own = p["run_peak"].as_f64().unwrap();
        // The same number, up to the last bit of a unit conversion on the way.
        assert!(
            (own - max).abs() <= 1e-12 * max.abs(),
            "{name}: {own} vs {max}"
        );
        assert!(
            own >= p["simulated"].as_f64().unwrap() - 1e-12,
            "{name}: {p}"
        );
    }
}

#[test]
fn a_log_whose_largest_excursion_comes_after_the_opening_aligns_on_its_load_onset() {
    // The log of the run with a landing-like bump three times the run's largest load,
    // 1.1 s after the run ends: the largest excursion is not the opening. The alignment
    // seeds on the load onsets as well, and says which it used.
    let rec = chutesim::reading::Recording::read(recording()).unwrap();
    let s = chutesim::compare::sim_signal(&rec, None).unwrap();
    let (t0, t1) = (s.t[0], *s.t.last().unwrap());
    let peak = s.v.iter().cloned().fold(0.0, f64::max);
    let shift = 2.5;
    let mut text = String::from("time_s,accel_g\n");
    let rate = 500.0;
    let n = ((t1 - t0 + 2.5) * rate) as usize;
    for i in 0..n {
        let t = t0 + i as f64 / rate;
        let v = chutesim::compare::log::interp(&s.t, &s.v, t.min(t1)).unwrap();
        let bump = 3.0 * peak * (-((t - t1 - 1.1) / 0.05).powi(2)).exp();
        text.push_str(&format!("{:.6},{:.6}\n", t + shift, v + bump));
    }
    let log = dir().join("landing.csv");
    std::fs::write(&log, text).unwrap();
    let j = compare_json(&log, &["--accel-unit", "g"]);
    let off = j["alignment"]["offset_s"].as_f64().unwrap();
    assert!(
        (off + shift).abs() < 2e-3,
        "offset {off}: {}",
        j["alignment"]
    );
    let seed = j["alignment"]["seed"].as_str().unwrap();
    assert!(seed.contains("load onset"), "{seed}");
}
