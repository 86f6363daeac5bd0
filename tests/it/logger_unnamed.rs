//! A logger nobody named: a fit told of no anti-alias filter tries one and says when it
//! explains the log better (`fit::logger_check`). The logs are the truth of `logger`'s
//! studies through a first-order RC filter (`write_rc_logged`, an exact solution of
//! its differential equation): a family and order the check does not try.

use super::logger::{fit_with, logged, spec, truth_signal, CONFIG, FREES};
use crate::common::synthetic::{write_rc_logged, LoggerSpec};
use crate::common::{bin, text, tmp};
use std::path::PathBuf;

/// The logger's check over logs of one truth, default flags (no `--anti-alias`): how
/// many it flagged as filtered, how many were said to be explained, the cutoffs found
/// and the most evaluations and seconds one check took.
fn noticed(logs: &[PathBuf]) -> (usize, usize, Vec<f64>, usize, f64) {
    let (mut flagged, mut explained, mut cutoffs, mut evals, mut secs) = (0, 0, vec![], 0, 0.0f64);
    for log in logs {
        let r = fit_with(log, &[]);
        let c = r.cases[0]
            .logger_check
            .as_ref()
            .expect("the check runs with no --anti-alias");
        flagged += usize::from(c.filtered);
        explained += usize::from(r.explains_log);
        if c.filtered {
            cutoffs.push(c.cutoff_hz);
            assert!(
                !r.explains_log && r.explains_reason.contains(&c.flag()),
                "{}",
                r.explains_reason
            );
        }
        evals = evals.max(c.evaluations);
        secs = secs.max(c.wall_time_s);
        eprintln!(
            "{}: LR {:.2}, cutoff {:.1} Hz, explains {}: {}",
            log.display(),
            c.likelihood_ratio,
            c.cutoff_hz,
            r.explains_log,
            r.explains_reason
        );
    }
    (flagged, explained, cutoffs, evals, secs)
}

#[test]
#[ignore = "minutes: run by .ci/run"]
fn coverage_an_unnamed_first_order_logger_is_noticed_and_a_plain_one_is_not() {
    // A filter no other study uses, and not the family the check tries: a first-order
    // RC low-pass at 60 Hz on the 500-Hz logger (an independent exact solution of
    // `tau y' + y = u`), white 0.3 g, 8 logs of one truth.
    let (t, v) = truth_signal();
    let rc: Vec<PathBuf> = (141..149)
        .map(|seed| {
            let p = tmp("logger", &format!("rc-{seed}.csv"));
            write_rc_logged(t, v, &spec(2000 + seed, 0.0), 60.0, &p);
            p
        })
        .collect();
    let (flagged, explained, cutoffs, evals, secs) = noticed(&rc);
    eprintln!("RC 60 Hz: flagged {flagged} of 8, explained {explained}, cutoffs {cutoffs:?}, at most {evals} evaluations, {secs:.2} s");
    assert!(
        flagged >= 7,
        "the check noticed the filter in {flagged} of 8"
    );
    assert!(explained <= 1, "{explained} of 8 said to be explained");
    // The cutoff found is the RC's order of magnitude (a 2-pole fitted to a 1-pole).
    for c in &cutoffs {
        assert!((20.0..200.0).contains(c), "cutoff {c} Hz");
    }
    // Bounded: a fixed budget of evaluations, no run of the model.
    assert!(evals <= 40, "{evals} evaluations");
    // The same truth through no filter: the test at 5 % flags few (binomial(8, 0.05):
    // three or more with probability 0.6 %).
    let plain: Vec<PathBuf> = (141..149)
        .map(|seed| {
            logged(
                &format!("plain-{seed}.csv"),
                &spec(3000 + seed, 0.0),
                &LoggerSpec::default(),
            )
        })
        .collect();
    let (flagged, ..) = noticed(&plain);
    assert!(flagged <= 2, "{flagged} of 8 unfiltered logs flagged");
}

#[test]
fn an_unnamed_logger_changes_the_verdict_and_the_exit_code() {
    // One RC-filtered log through the binary: exit 4, the note names the flag; told of
    // a filter (the one found), no check is made.
    let (t, v) = truth_signal();
    let p = tmp("logger", "rc-binary.csv");
    write_rc_logged(t, v, &spec(2999, 0.0), 60.0, &p);
    let j = tmp("logger", "rc-binary.json");
    let o = bin()
        .args(["fit", CONFIG])
        .arg(&p)
        .args(["--free", FREES[0], "--free", FREES[1], "--json"])
        .arg(&j)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    let out: serde_json::Value = serde_json::from_slice(&std::fs::read(&j).unwrap()).unwrap();
    let c = &out["cases"][0]["logger_check"];
    assert_eq!(c["filtered"], true, "{c}");
    assert!(
        text(&o).contains("--anti-alias butterworth:2:"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("logger check"), "{}", text(&o));
    let o = bin()
        .args(["fit", CONFIG])
        .arg(&p)
        .args([
            "--free",
            FREES[0],
            "--free",
            FREES[1],
            "--anti-alias",
            "butterworth:2:60Hz",
            "--json",
        ])
        .arg(&j)
        .output()
        .unwrap();
    let out: serde_json::Value = serde_json::from_slice(&std::fs::read(&j).unwrap()).unwrap();
    assert!(out["cases"][0]["logger_check"].is_null(), "{}", text(&o));
}
