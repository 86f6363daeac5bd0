//! Simulation speed with recording off: accepted steps, right-hand-side evaluations,
//! wall time per run, per step and per evaluation, for both shipped inputs (phase II on
//! the default stiffness-switching integrator, on Dormand-Prince alone, and phase I on
//! the explicit integrator), the 76-ft flown to the ground, and a small stiff system
//! (`tests/data/inputs/stiff-drogue.toml`) flown to the ground; for the last two also the
//! steps per second of descent once settled (after `SETTLED_S`), against the goal of
//! docs/integrators.md.
//!
//! `cargo bench --bench simulate` prints medians over repeated runs (the machine is
//! shared and noisy: medians and the spread, not single timings); `-- WORD` runs only
//! the rows whose label contains WORD.
use chutesim::events::Event;
use chutesim::record::{RecordError, Recorder, StepView};
use chutesim::summary::Summary;
use chutesim::{config, sim};
use std::path::Path;
use std::time::Instant;

mod common;
use common::median;

/// Counts the accepted steps after a time (the settled descent's), records nothing.
struct StepsAfter(f64, u64, f64);

impl Recorder for StepsAfter {
    fn step(&mut self, s: StepView<'_>) -> Result<(), RecordError> {
        if s.diag.t_s > self.0 {
            self.1 += 1;
            self.2 = s.diag.t_s;
        }
        Ok(())
    }
    fn event(&mut self, _: &Event) -> Result<(), RecordError> {
        Ok(())
    }
    fn finish(&mut self, _: &Summary) -> Result<(), RecordError> {
        Ok(())
    }
}

/// Settled by then: both to-the-ground runs are full open within 6 s.
const SETTLED_S: f64 = 20.0;

fn main() {
    let reps = common::reps(31);
    println!(
        "{:<52} {:>8} {:>9} {:>10} {:>10} {:>10} {:>9} {:>8} {:>10}",
        "input",
        "steps",
        "rhs evals",
        "median ms",
        "min ms",
        "max ms",
        "us/step",
        "ns/eval",
        "settled/s"
    );
    let set = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let ground = [
        "simulation.end_time=600 s",
        "simulation.after_full_open=600 s",
    ];
    let dopri5 = "integrator.inflation_method=dopri5";
    // The integration before the stiffness switch: Dormand-Prince in phase II, held to
    // the inputs' 2-ms largest step through the descent as well.
    let before = [
        "integrator.inflation_method=dopri5",
        "integrator.descent_max_step=0.002 s",
    ];
    let c23 = "configs/23ft-ribbon.toml";
    let c76 = "configs/76ft-ribbon.toml";
    let drogue = "tests/data/inputs/stiff-drogue.toml";
    let cases: Vec<(&str, &str, Vec<String>, usize)> = vec![
        (c23, "", set(&[]), reps),
        (c76, "", set(&[]), reps),
        (c23, " (phase II dopri5)", set(&[dopri5]), reps),
        (c76, " (phase II dopri5)", set(&[dopri5]), reps),
        (
            c23,
            " (phase I dopri5)",
            set(&["integrator.deployment_method=dopri5"]),
            reps,
        ),
        (
            c76,
            " (phase I dopri5)",
            set(&["integrator.deployment_method=dopri5"]),
            reps,
        ),
        (c76, " to the ground", set(&ground), reps.div_ceil(4)),
        (
            c76,
            " to the ground (before)",
            set(&[&ground[..], &before[..]].concat()),
            reps.div_ceil(4),
        ),
        (drogue, " to the ground", set(&ground), reps.div_ceil(10)),
        (
            drogue,
            " 30 s (phase II dopri5)",
            set(&["simulation.end_time=30 s", dopri5]),
            3.min(reps),
        ),
    ];
    // `cargo bench --bench simulate -- WORD`: only the rows whose label contains WORD.
    let filter: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    for (file, label, sets, n) in cases {
        let row = format!("{file}{label}");
        if !filter.is_empty() && !filter.iter().any(|f| row.contains(f.as_str())) {
            continue;
        }
        let (_, p) = config::load(Path::new(file), &sets).expect("input");
        let mut times = vec![];
        let (mut steps, mut evals, mut settled) = (0, 0, f64::NAN);
        for _ in 0..n {
            let mut rec = StepsAfter(SETTLED_S, 0, SETTLED_S);
            let t0 = Instant::now();
            let out = sim::run(&p, &mut rec, None);
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            assert!(out.error.is_none(), "{file}{label}: {:?}", out.error);
            steps = out.summary.steps;
            evals = out.summary.rhs_evals;
            if rec.2 > SETTLED_S {
                settled = rec.1 as f64 / (rec.2 - SETTLED_S);
            }
        }
        let (lo, hi) = (
            times.iter().cloned().fold(f64::INFINITY, f64::min),
            times.iter().cloned().fold(0.0, f64::max),
        );
        let med = median(&mut times);
        println!(
            "{:<52} {:>8} {:>9} {:>10.3} {:>10.3} {:>10.3} {:>9.3} {:>8.0} {:>10.0}",
            format!("{file}{label}"),
            steps,
            evals,
            med,
            lo,
            hi,
            med * 1e3 / steps as f64,
            med * 1e6 / evals as f64,
            settled
        );
    }
}
