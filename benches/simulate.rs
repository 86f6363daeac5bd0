//! Simulation speed with recording off: accepted steps, right-hand-side evaluations,
//! wall time per run, per step and per evaluation, for both shipped inputs, and for
//! each with phase I on the explicit integrator (`integrator.deployment_method=dopri5`)
//! beside the default L-stable one.
//!
//! `cargo bench --bench simulate` prints medians over repeated runs (the machine is
//! shared and noisy: medians and the spread, not single timings).
use chutesim::{config, record::NullRecorder, sim};
use std::path::Path;
use std::time::Instant;

mod common;
use common::median;

fn main() {
    let reps = common::reps(31);
    println!(
        "{:<40} {:>8} {:>9} {:>11} {:>11} {:>11} {:>10} {:>9}",
        "input", "steps", "rhs evals", "median ms", "min ms", "max ms", "us/step", "ns/eval"
    );
    let dopri5 = || vec!["integrator.deployment_method=dopri5".to_string()];
    for (file, sets) in [
        ("configs/23ft-ribbon.toml", vec![]),
        ("configs/76ft-ribbon.toml", vec![]),
        ("configs/23ft-ribbon.toml", dopri5()),
        ("configs/76ft-ribbon.toml", dopri5()),
    ] {
        let (_, p) = config::load(Path::new(file), &sets).expect("input");
        let mut times = vec![];
        let mut steps = 0;
        let mut evals = 0;
        for _ in 0..reps {
            let t0 = Instant::now();
            let out = sim::run(&p, &mut NullRecorder, None);
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            assert!(out.error.is_none());
            steps = out.summary.steps;
            evals = out.summary.rhs_evals;
        }
        let (lo, hi) = (
            times.iter().cloned().fold(f64::INFINITY, f64::min),
            times.iter().cloned().fold(0.0, f64::max),
        );
        let med = median(&mut times);
        let label = if sets.is_empty() {
            file.to_string()
        } else {
            format!("{file} (phase I dopri5)")
        };
        println!(
            "{:<40} {:>8} {:>9} {:>11.3} {:>11.3} {:>11.3} {:>10.3} {:>9.0}",
            label,
            steps,
            evals,
            med,
            lo,
            hi,
            med * 1e3 / steps as f64,
            med * 1e6 / evals as f64
        );
    }
}
