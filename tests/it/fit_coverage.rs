//! The fit's statistics by simulation: synthetic logs of known truths, fitted with the
//! default flags. Coverage of the 95 % intervals over many noise seeds of one truth
//! (white and AR(1) noise), the estimates' spread against the reported standard errors,
//! and the recovery of truths on both sides of the response time's plateau.
//!
//! The full studies take many minutes: they are ignored by default and run by `.ci/run`
//! (`cargo test --release --test it -- --ignored coverage_`); a short version of each
//! is in the default suite. The seeds and truths were fixed before any was run.

use crate::common::synthetic::{accelerometer_log_with, LogSpec};
use crate::common::{fit_in_process, median, sd_of, tmp};
use chutesim::fit::FitResult;
use std::path::{Path, PathBuf};

const CONFIG: &str = "configs/23ft-ribbon.toml";
const FREES: [&str; 2] = [
    "bag.response_time=0 s..0.03 s",
    "reefing.stage[0].line_length=6 ft..12 ft",
];
const FT: f64 = 0.3048;
/// Log before the run's first motion, s: the verdict's noise floor comes from it (1 s,
/// the most it takes; a drop-test record has seconds of it).
const LEAD_S: f64 = 1.0;

/// A log of the truth (response time s, line length ft) under `spec`.
fn log_of(name: &str, truth: (f64, f64), spec: &LogSpec) -> PathBuf {
    let path = tmp("coverage", name);
    let sets = [
        format!("bag.response_time={} s", truth.0),
        format!("reefing.stage[0].line_length={} ft", truth.1),
    ];
    let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
    accelerometer_log_with(Path::new(CONFIG), &sets, spec, &path);
    path
}

/// `chutesim fit CONFIG LOG --free ... --sampling mean` with nothing else (the library's
/// defaults are the command's).
fn fit_default(log: &Path, frees: &[&str]) -> FitResult {
    // The synthetic logs are period means.
    fit_in_process(CONFIG, log, frees, &["--sampling", "mean"])
}

/// What a study of one truth over many seeds found, per parameter.
struct Study {
    covered: Vec<usize>,
    estimates: Vec<Vec<f64>>,
    sds: Vec<Vec<f64>>,
    explained: usize,
    fits: usize,
}

fn study(truth: (f64, f64), rho: f64, seeds: std::ops::Range<u64>, frees: &[&str]) -> Study {
    let want = [truth.0, truth.1 * FT];
    let p = frees.len();
    let mut s = Study {
        covered: vec![0; p],
        estimates: vec![vec![]; p],
        sds: vec![vec![]; p],
        explained: 0,
        fits: 0,
    };
    for seed in seeds {
        let spec = LogSpec {
            shift_s: 50.0,
            rho,
            seed: 1000 + seed,
            lead_s: LEAD_S,
            ..LogSpec::default()
        };
        let log = log_of(&format!("cov-{rho}-{seed}.csv"), truth, &spec);
        let r = fit_default(&log, frees);
        s.fits += 1;
        s.explained += usize::from(r.explains_log);
        for j in 0..p {
            let par = &r.parameters[j];
            if let Some([lo, hi]) = par.ci95_si {
                if lo <= want[j] && want[j] <= hi {
                    s.covered[j] += 1;
                }
            }
            s.estimates[j].push(par.value_si);
            if let Some(sd) = par.sd_si {
                s.sds[j].push(sd);
            }
        }
        eprintln!(
            "coverage rho {rho} seed {seed}: {} | explains {} | {:.1} s, {} evaluations",
            r.parameters
                .iter()
                .zip(&want)
                .map(|(x, w)| format!(
                    "{} {:.6e} [{:.6e}, {:.6e}] truth {w:.6e}",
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
            r.wall_time_s,
            r.evaluations
        );
        std::fs::remove_file(&log).ok();
    }
    s
}

/// Coverage and spread of a study: `min_covered` of `fits` per parameter, the spread of
/// the estimates 0.6-1.6 times the median reported standard error.
fn check(s: &Study, name: &str, min_covered: usize, min_explained: usize) {
    for j in 0..s.covered.len() {
        let spread = sd_of(&s.estimates[j]);
        let se = median(&s.sds[j]);
        eprintln!(
            "{name} parameter {j}: covered {} of {}, spread {spread:.4e} against median se {se:.4e} (ratio {:.2}), explained {} of {}",
            s.covered[j],
            s.fits,
            spread / se,
            s.explained,
            s.fits
        );
        assert!(
            s.covered[j] >= min_covered,
            "{name} parameter {j}: the 95 % interval covered the truth in {} of {} (at least {min_covered} expected)",
            s.covered[j],
            s.fits
        );
        assert!(
            s.sds[j].len() == s.fits,
            "{name} parameter {j}: {} of {} fits gave a two-sided interval",
            s.sds[j].len(),
            s.fits
        );
        let ratio = spread / se;
        assert!(
            (0.6..=1.6).contains(&ratio),
            "{name} parameter {j}: the estimates spread {ratio:.2} times the median reported standard error"
        );
    }
    assert!(
        s.explained >= min_explained,
        "{name}: the best run explained the log in {} of {} (at least {min_explained} expected)",
        s.explained,
        s.fits
    );
}

/// The truth of the coverage studies: below the plateau, away from the bounds.
const TRUTH: (f64, f64) = (0.011, 9.0);

#[test]
#[ignore = "minutes: run by .ci/run"]
fn coverage_of_the_intervals_in_white_noise() {
    // A correct 95 % interval covers the truth in >= 26 of 30 with probability 0.98.
    let s = study(TRUTH, 0.0, 1..31, &FREES);
    check(&s, "white", 26, 27);
}

#[test]
#[ignore = "minutes: run by .ci/run"]
fn coverage_of_the_intervals_in_ar1_noise() {
    let s = study(TRUTH, 0.6, 1..31, &FREES);
    check(&s, "AR(1) 0.6", 26, 27);
}

#[test]
fn coverage_short_version() {
    // Eight seeds, one parameter each way of noise: a correct 95 % interval covers all
    // eight with probability 0.66 and at least 6 with 0.994.
    // The line length held at the input's own 8 ft, as the one-parameter fit holds it.
    let truth = (TRUTH.0, 8.0);
    let s = study(truth, 0.0, 101..105, &FREES[..1]);
    let a = study(truth, 0.6, 105..109, &FREES[..1]);
    let both = Study {
        covered: vec![s.covered[0] + a.covered[0]],
        estimates: vec![],
        sds: vec![],
        explained: s.explained + a.explained,
        fits: s.fits + a.fits,
    };
    assert!(
        both.covered[0] >= 6,
        "covered {} of {}",
        both.covered[0],
        both.fits
    );
    assert!(
        both.explained >= 7,
        "explained {} of {}",
        both.explained,
        both.fits
    );
}

/// Ten truths across the response time's plateau edge (about 17 ms: above it the run no
/// longer depends on the response time), with line lengths across their range.
const TRUTHS: [(f64, f64); 10] = [
    (0.008, 7.5),
    (0.0095, 10.5),
    (0.011, 8.2),
    (0.0125, 11.0),
    (0.014, 9.0),
    (0.015, 7.0),
    (0.016, 10.0),
    (0.017, 8.5),
    (0.019, 9.5),
    (0.022, 11.5),
];

/// A truth is recovered when every parameter the log resolves (a two-sided interval)
/// is within 5 % of it, and every parameter it does not resolve has an interval that
/// contains it (on the plateau no value can be claimed: the fit must say so).
fn recovered(r: &FitResult, truth: (f64, f64)) -> Result<(), String> {
    let want = [truth.0, truth.1 * FT];
    for (j, p) in r.parameters.iter().enumerate() {
        let [lo, hi] = p.ci95_si.ok_or("no interval")?;
        if p.informed {
            if (p.value_si - want[j]).abs() > 0.05 * want[j] {
                return Err(format!(
                    "{}: {} against the truth {}",
                    p.path, p.value_si, want[j]
                ));
            }
        } else if !(lo <= want[j] && want[j] <= hi) {
            return Err(format!(
                "{}: not resolved, and its interval [{lo}, {hi}] misses the truth {}",
                p.path, want[j]
            ));
        }
    }
    Ok(())
}

fn recovery(truths: &[(f64, f64)]) -> usize {
    let mut ok = 0;
    for (i, &truth) in truths.iter().enumerate() {
        let spec = LogSpec {
            shift_s: 50.0,
            seed: 500 + i as u64,
            lead_s: LEAD_S,
            ..LogSpec::default()
        };
        let log = log_of(&format!("truth-{i}.csv"), truth, &spec);
        let r = fit_default(&log, &FREES);
        let verdict = recovered(&r, truth);
        eprintln!(
            "truth {truth:?}: {} ({}) | explains {} | {} | {:.1} s, {} evaluations {:?}",
            r.parameters
                .iter()
                .map(|p| format!("{} {} {:?} {}", p.path, p.value, p.ci95_si, p.interval))
                .collect::<Vec<_>>()
                .join("; "),
            verdict
                .as_ref()
                .err()
                .cloned()
                .unwrap_or("recovered".into()),
            r.explains_log,
            r.termination,
            r.wall_time_s,
            r.evaluations,
            r.evaluations_by_stage
        );
        if verdict.is_ok() && r.converged {
            ok += 1;
        }
        std::fs::remove_file(&log).ok();
    }
    ok
}

#[test]
#[ignore = "minutes: run by .ci/run"]
fn coverage_ten_truths_across_the_plateau_edge_are_recovered() {
    let ok = recovery(&TRUTHS);
    assert!(ok >= 9, "{ok} of 10 truths recovered");
}

#[test]
fn recovery_short_version() {
    // One truth below the plateau and one on it.
    assert_eq!(recovery(&[TRUTHS[1], TRUTHS[8]]), 2);
}
