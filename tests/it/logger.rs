//! `fit` and `replay` that know the logger: its sampling, its anti-alias filter, its
//! range, and which part of the log is the parachute. The synthetic logs here are made
//! by `write_logged`, an independent simulation of the analog filter (RK4 of its
//! differential equation on a 2-us grid), not the library's discretisation.
//!
//! The coverage studies take many minutes: ignored by default, run by `.ci/run`
//! (`--ignored coverage_`); a short version is in the default suite. Seeds and truths
//! were fixed before any was run.

use crate::common::synthetic::{run_signal, write_logged, LogSpec, LoggerSpec};
use crate::common::{bin, fit_in_process, log_args, median, sd_of, text, tmp};
use chutesim::fit::FitResult;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

pub(crate) const CONFIG: &str = "configs/23ft-ribbon.toml";
pub(crate) const FREES: [&str; 2] = [
    "bag.response_time=0 s..0.03 s",
    "reefing.stage[0].line_length=6 ft..12 ft",
];
const FT: f64 = 0.3048;
/// The truth of the studies (response time s, line length ft), as in `fit_coverage`.
const TRUTH: (f64, f64) = (0.011, 9.0);
const RATE_HZ: f64 = 500.0;
/// The logger's filter in the filtered studies: a 2-pole Butterworth at a fifth of the
/// rate (as the 500-Hz logger at 100 Hz).
const CUTOFF_HZ: f64 = 100.0;

fn replay() -> Command {
    Command::new(env!("CARGO_BIN_EXE_replay"))
}

/// The truth's run signal, once (it is the same for every seed).
pub(crate) fn truth_signal() -> &'static (Vec<f64>, Vec<f64>) {
    static S: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    S.get_or_init(|| {
        let sets = [
            format!("bag.response_time={} s", TRUTH.0),
            format!("reefing.stage[0].line_length={} ft", TRUTH.1),
        ];
        let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
        run_signal(Path::new(CONFIG), &sets)
    })
}

pub(crate) fn spec(seed: u64, rho: f64) -> LogSpec {
    LogSpec {
        shift_s: 50.0,
        rate_hz: RATE_HZ,
        rho,
        seed,
        lead_s: 1.0,
        ..LogSpec::default()
    }
}

pub(crate) fn logged(name: &str, spec: &LogSpec, logger: &LoggerSpec) -> PathBuf {
    let (t, v) = truth_signal();
    let p = tmp("logger", name);
    write_logged(t, v, spec, logger, &p);
    p
}

/// `chutesim fit CONFIG LOG --free ... FLAGS`, in-process.
pub(crate) fn fit_with(log: &Path, flags: &[&str]) -> FitResult {
    fit_in_process(CONFIG, log, &FREES, flags)
}

/// What a study found, per physical parameter.
#[derive(Default)]
struct Study {
    covered: [usize; 2],
    estimates: [Vec<f64>; 2],
    sds: [Vec<f64>; 2],
    explained: usize,
    fits: usize,
    /// The fitted cutoffs (Hz) and whether their intervals covered the truth.
    cutoffs: Vec<(f64, bool)>,
}

fn study(
    name: &str,
    seeds: std::ops::Range<u64>,
    rho: f64,
    logger: LoggerSpec,
    flags: &[&str],
) -> Study {
    let want = [TRUTH.0, TRUTH.1 * FT];
    let mut s = Study::default();
    for seed in seeds {
        let log = logged(
            &format!("{name}-{seed}.csv"),
            &spec(2000 + seed, rho),
            &logger,
        );
        let r = fit_with(&log, flags);
        s.fits += 1;
        s.explained += usize::from(r.explains_log);
        for j in 0..2 {
            let par = &r.parameters[j];
            if let Some([lo, hi]) = par.ci95_si {
                s.covered[j] += usize::from(lo <= want[j] && want[j] <= hi);
            }
            s.estimates[j].push(par.value_si);
            if let Some(sd) = par.sd_si {
                s.sds[j].push(sd);
            }
        }
        if let (Some(c), Some(fc)) = (r.parameters.get(2), logger.cutoff_hz) {
            let covered = c.ci95_si.is_some_and(|[lo, hi]| lo <= fc && fc <= hi);
            s.cutoffs.push((c.value_si, covered));
        }
        eprintln!(
            "{name} seed {seed}: {} | explains {} | notes {:?} | {:.1} s, {} evaluations",
            r.parameters
                .iter()
                .map(|x| format!(
                    "{} {:.6e} [{:.6e}, {:.6e}]",
                    x.path,
                    x.value_si,
                    x.ci95_si.map_or(f64::NAN, |c| c[0]),
                    x.ci95_si.map_or(f64::NAN, |c| c[1])
                ))
                .collect::<Vec<_>>()
                .join("; "),
            if r.explains_log {
                "true".to_string()
            } else {
                format!("false: {}", r.explains_reason)
            },
            r.notes,
            r.wall_time_s,
            r.evaluations
        );
        std::fs::remove_file(&log).ok();
    }
    s
}

/// The studies' criteria: 95 % intervals covering the truth in `min_covered` of the
/// fits, the estimates' spread 0.6-1.6 times the median reported standard error, and
/// "does not explain the log" no more often than the verdict's false-alarm rate allows
/// (`min_explained`).
fn check(s: &Study, name: &str, min_covered: usize, min_explained: usize) {
    let want = [TRUTH.0, TRUTH.1 * FT];
    for j in 0..2 {
        let spread = sd_of(&s.estimates[j]);
        let se = median(&s.sds[j]);
        let bias = (s.estimates[j].iter().sum::<f64>() / s.fits as f64 - want[j]) / se;
        eprintln!(
            "{name} parameter {j}: covered {} of {}, spread {spread:.4e} against median se {se:.4e} (ratio {:.2}), mean bias {bias:+.2} se, explained {} of {}",
            s.covered[j],
            s.fits,
            spread / se,
            s.explained,
            s.fits
        );
        assert!(
            s.covered[j] >= min_covered,
            "{name} parameter {j}: covered the truth in {} of {} (at least {min_covered} expected)",
            s.covered[j],
            s.fits
        );
        assert_eq!(
            s.sds[j].len(),
            s.fits,
            "{name} parameter {j}: one-sided intervals"
        );
        let ratio = spread / se;
        assert!(
            (0.6..=1.6).contains(&ratio),
            "{name} parameter {j}: the estimates spread {ratio:.2} times the median standard error"
        );
    }
    assert!(
        s.explained >= min_explained,
        "{name}: explained the log in {} of {} (at least {min_explained} expected)",
        s.explained,
        s.fits
    );
}

// A correct 95 % interval covers the truth in >= 26 of 30 with probability 0.98; the
// verdict's false alarms (5 % by its design) exceed 3 of 30 with probability 0.06, 4 of 30
// with 0.016.

#[test]
#[ignore = "minutes: run by .ci/run"]
fn coverage_point_sampling_behind_a_given_butterworth() {
    let logger = LoggerSpec {
        cutoff_hz: Some(CUTOFF_HZ),
        range_g: None,
    };
    let s = study(
        "given",
        1..31,
        0.0,
        logger,
        &["--anti-alias", "butterworth:2:100Hz"],
    );
    check(&s, "given filter", 26, 26);
}

#[test]
#[ignore = "minutes: run by .ci/run"]
fn coverage_point_sampling_behind_a_butterworth_whose_cutoff_is_fitted() {
    let logger = LoggerSpec {
        cutoff_hz: Some(CUTOFF_HZ),
        range_g: None,
    };
    let s = study("fitted", 31..61, 0.0, logger, &["--anti-alias", "fit"]);
    check(&s, "fitted cutoff", 26, 26);
    let covered = s.cutoffs.iter().filter(|c| c.1).count();
    eprintln!("fitted cutoff: covered {covered} of {}", s.cutoffs.len());
    assert!(
        covered >= 26,
        "the cutoff's interval covered {covered} of {}",
        s.cutoffs.len()
    );
}

#[test]
#[ignore = "minutes: run by .ci/run"]
fn coverage_point_sampling_in_ar1_noise() {
    let s = study("ar1", 61..91, 0.6, LoggerSpec::default(), &[]);
    check(&s, "point AR(1) 0.6", 26, 26);
}

/// The reefed stage peaks at 36.8 g: a 32-g sensor sits on its rail there.
const RANGE_G: f64 = 32.0;

#[test]
#[ignore = "minutes: run by .ci/run"]
fn coverage_of_a_clipped_log() {
    let logger = LoggerSpec {
        cutoff_hz: None,
        range_g: Some(RANGE_G),
    };
    // The range in the log's unit (m/s^2), as a user reads it off the datasheet.
    let range = format!("{}", RANGE_G * 9.80665);
    let s = study("clipped", 91..121, 0.0, logger, &["--range", &range]);
    check(&s, "clipped", 26, 26);
}

#[test]
#[ignore = "minutes: run by .ci/run"]
fn coverage_filtered_log_fitted_without_its_filter_is_measured() {
    // Not a pass/fail of coverage: what a wrong logger model costs (docs/fit.md's
    // table). The test holds the documented outcome: the verdict or the bias says so.
    let logger = LoggerSpec {
        cutoff_hz: Some(CUTOFF_HZ),
        range_g: None,
    };
    let s = study("unfiltered-model", 121..131, 0.0, logger, &[]);
    let want = [TRUTH.0, TRUTH.1 * FT];
    for j in 0..2 {
        let se = median(&s.sds[j]);
        let bias = (s.estimates[j].iter().sum::<f64>() / s.fits as f64 - want[j]) / se;
        eprintln!(
            "filtered log, no filter in the model: parameter {j} covered {} of {}, mean bias {bias:+.2} se; explained {} of {}",
            s.covered[j], s.fits, s.explained, s.fits
        );
        if j == 0 {
            // docs/fit.md: the response time comes out low by about 5 standard errors
            // (the filter's lag taken up by the release time), the verdict silent.
            assert!(bias < -2.0, "the documented bias is gone: {bias:+.2} se");
        }
    }
}

#[test]
fn coverage_short_version_behind_a_given_filter() {
    // Three seeds: a correct 95 % interval covers at least two with probability 0.993.
    let logger = LoggerSpec {
        cutoff_hz: Some(CUTOFF_HZ),
        range_g: None,
    };
    let s = study(
        "short",
        201..204,
        0.0,
        logger,
        &["--anti-alias", "butterworth:2:100Hz"],
    );
    for j in 0..2 {
        assert!(
            s.covered[j] >= 2,
            "parameter {j}: covered {} of 3",
            s.covered[j]
        );
    }
    assert!(s.explained >= 2, "explained {} of 3", s.explained);
}

/// A whole 23-ft recording, once.
fn recording() -> &'static PathBuf {
    static R: OnceLock<PathBuf> = OnceLock::new();
    R.get_or_init(|| {
        let p = tmp("logger", "23ft.mcap");
        let o = bin()
            .args(["simulate", CONFIG, "--force", "-o"])
            .arg(&p)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        p
    })
}

fn report_of(args: &[&str], log: &Path) -> serde_json::Value {
    let json = tmp(
        "logger",
        &format!("r-{}.json", args.join("_").replace(['/', ':'], "-")),
    );
    let o = replay()
        .arg("compare")
        .arg(recording())
        .arg(log)
        .args(args)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(o.status.success(), "{args:?}: {}", text(&o));
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

#[test]
fn the_log_window_picks_the_parachute_on_a_real_log_and_both_excursions_are_named() {
    // The Hedy log: the motor burn at launch (log ~0 s) and the drogue's opening
    // (~38.56 s) are of about one size.
    let log = Path::new("tests/data/flightlogs/01_rocketpy_hedy_cats-vega_imu.csv");
    let all = report_of(&[], log);
    let ex: Vec<f64> = all["alignment"]["excursions_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(ex.len() >= 2, "{ex:?}");
    assert!(
        ex.iter().any(|t| t.abs() < 2.0) && ex.iter().any(|t| (t - 38.56).abs() < 0.3),
        "{ex:?}"
    );
    let o = replay()
        .arg("compare")
        .arg(recording())
        .arg(log)
        .output()
        .unwrap();
    assert!(text(&o).contains("--log-window"), "{}", text(&o));
    // Around the burn: aligned there; around the drogue: aligned on it, one excursion.
    let burn = report_of(&["--log-window", "-5:10"], log);
    assert!(burn["alignment"]["log_peak_t_s"].as_f64().unwrap().abs() < 2.0);
    let drogue = report_of(&["--log-window", "30:45"], log);
    assert!((drogue["alignment"]["log_peak_t_s"].as_f64().unwrap() - 38.56).abs() < 0.3);
    assert!(drogue["alignment"].get("excursions_s").is_none());
    assert!(drogue["log"]["notes"]
        .to_string()
        .contains("log window 30 s to 45 s"));
    // The compared stretch's rate is stated.
    let rate = &drogue["log"]["compared_rate_hz"];
    assert!(
        (rate["median"].as_f64().unwrap() - 100.0).abs() < 1.0,
        "{rate}"
    );
}

#[test]
fn the_compared_stretchs_rate_is_stated_not_the_whole_logs() {
    // Prometheus: 100 Hz in boost, ~10 Hz in descent, where the main opens.
    let log = Path::new(
        "tests/data/flightlogs/04_rocketpy_prometheus_2022-06-24-serial-6583-flight-0003-TeleMega.csv",
    );
    let r = report_of(&["--log-window", "150:170"], log);
    let rate = &r["log"]["compared_rate_hz"];
    assert!(rate["median"].as_f64().unwrap() < 20.0, "{rate}");
}

#[test]
fn bad_logger_flags_exit_2_naming_the_flag_and_value() {
    let log = logged("bad-flags.csv", &spec(7, 0.0), &LoggerSpec::default());
    for (args, says) in [
        (
            vec!["--anti-alias", "chebyshev:2:100Hz"],
            "--anti-alias chebyshev:2:100Hz",
        ),
        (vec!["--anti-alias", "butterworth:9:100Hz"], "1 to 8"),
        (vec!["--anti-alias", "bessel:0:100Hz"], "1 to 8"),
        (vec!["--anti-alias", "butterworth:2:300Hz"], "Nyquist"),
        (vec!["--anti-alias", "fit"], "--anti-alias fit"),
        (vec!["--range", "0.01"], "--range 0.01"),
        (vec!["--range", "-3"], "--range -3"),
        (vec!["--log-window", "50:50.05"], "--log-window 50:50.05"),
        (vec!["--log-window", "3:1"], "--log-window 3:1"),
        (vec!["--sampling", "average"], "--sampling"),
    ] {
        let o = replay()
            .arg("compare")
            .arg(recording())
            .arg(&log)
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(says), "{args:?}: {}", text(&o));
    }
    // And through fit.
    let o = bin()
        .args(["fit", CONFIG])
        .arg(&log)
        .args(["--free", FREES[0], "--anti-alias", "butterworth:2:400Hz"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("Nyquist"), "{}", text(&o));
}

#[test]
fn replay_with_the_loggers_filter_leaves_only_the_noise() {
    // A filtered, point-sampled log with little noise: compared through the right
    // filter the error is the noise (0.05 g) and the linear interpolation of the log
    // between its samples on the comparison grid; without it, the filter's lag and
    // smoothing remain, several times larger.
    let sp = LogSpec {
        noise_g: 0.05,
        ..spec(11, 0.0)
    };
    let log = logged(
        "filtered.csv",
        &sp,
        &LoggerSpec {
            cutoff_hz: Some(60.0),
            range_g: None,
        },
    );
    // The recording is the 23-ft input's own run, the log the truth's (another response
    // time and line): compare the log with its own truth's signal instead.
    let (t, v) = truth_signal();
    let o = log_args(&["--anti-alias", "butterworth:2:60Hz"])
        .options(Default::default(), log.clone(), None)
        .unwrap();
    let sim = chutesim::compare::SimSignal {
        t: t.clone(),
        v: v.clone(),
        accelerometer: true,
        ..chutesim::compare::SimSignal::default()
    };
    let with = chutesim::compare::report::compare_signal(&o, sim.clone(), None).unwrap();
    let o0 = log_args(&[])
        .options(Default::default(), log.clone(), None)
        .unwrap();
    let without = chutesim::compare::report::compare_signal(&o0, sim, None).unwrap();
    eprintln!(
        "rmse with the filter {:.4} g, without {:.4} g",
        with.metrics.rmse, without.metrics.rmse
    );
    assert!(with.metrics.rmse < 0.1, "{}", with.metrics.rmse);
    assert!(without.metrics.rmse > 3.0 * with.metrics.rmse);
}

#[test]
fn replay_leaves_the_rail_out_of_its_metrics() {
    let sp = LogSpec {
        noise_g: 0.05,
        ..spec(12, 0.0)
    };
    let log = logged(
        "clipped.csv",
        &sp,
        &LoggerSpec {
            cutoff_hz: None,
            range_g: Some(RANGE_G),
        },
    );
    let (t, v) = truth_signal();
    let sim = chutesim::compare::SimSignal {
        t: t.clone(),
        v: v.clone(),
        accelerometer: true,
        ..chutesim::compare::SimSignal::default()
    };
    // Found from the runs at the extreme, then given.
    for args in [
        vec![],
        vec!["--range".to_string(), format!("{}", RANGE_G * 9.80665)],
    ] {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = log_args(&a)
            .options(Default::default(), log.clone(), None)
            .unwrap();
        let r = chutesim::compare::report::compare_signal(&o, sim.clone(), None).unwrap();
        assert!(r.log.clipped_samples > 0, "{args:?}");
        assert!(
            r.log.notes.iter().any(|n| n.contains("rail")),
            "{:?}",
            r.log.notes
        );
        // With the rail out, what is left is the noise.
        assert!(r.metrics.rmse < 0.08, "{args:?}: {}", r.metrics.rmse);
    }
}

#[test]
fn the_fits_plot_shows_the_fitted_offset() {
    let log = logged("plot.csv", &spec(21, 0.0), &LoggerSpec::default());
    let (svg, json) = (tmp("logger", "fit.svg"), tmp("logger", "fit.json"));
    let o = bin()
        .args(["fit", CONFIG])
        .arg(&log)
        .args(["--free", FREES[0], "--plot"])
        .arg(&svg)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        o.status.code().is_some_and(|c| c == 0 || c == 4),
        "{}",
        text(&o)
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let fitted = j["cases"][0]["offset_s"].as_f64().unwrap();
    let plot = std::fs::read_to_string(&svg).unwrap();
    let shown: f64 = plot
        .split("aligned by ")
        .nth(1)
        .and_then(|s| s.split(" s").next())
        .unwrap()
        .parse()
        .unwrap();
    assert!((shown - fitted).abs() < 6e-5, "plot {shown}, fit {fitted}");
}
