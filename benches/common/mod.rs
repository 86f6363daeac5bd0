//! Helpers shared by the benchmarks (each bench is its own crate and uses what it needs).
#![allow(dead_code)]

use chutesim::config::Source;
use chutesim::recording::RunInfo;

/// The median (sorts in place).
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Repetitions: `BENCH_REPS` from the environment, else `default`.
pub fn reps(default: usize) -> usize {
    std::env::var("BENCH_REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The run description a recording of the 23-ft input carries.
pub fn run_info(src: &Source) -> RunInfo {
    RunInfo {
        input_file: "configs/23ft-ribbon.toml".into(),
        input_text: src.text.clone(),
        resolved_toml: src.resolved_toml(),
        ..Default::default()
    }
}
