//! Helpers shared by the integration tests, and their scratch folder.
#![allow(dead_code)]

pub mod campaign;
pub mod synthetic;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// `--set`s for MODEL.md's radial force (area 2 S_c sin cos, steady pressure) with the
/// k_R line the 23-ft input carried with it (that form needs k_R above 0.5); the
/// shipped inputs use the crown's area and the unsteady pressure.
pub const MODEL_MD_RADIAL_FORCE: [&str; 3] = [
    "canopy.coefficients.radial_force_area=paper",
    "canopy.coefficients.radial_pressure=steady",
    "canopy.coefficients.radial_ratio=[[0.1, 0.545], [0.4, 0.51]]",
];
use std::process::Command;

/// A finished command's standard output followed by its standard error.
pub fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The `chutesim` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_chutesim"))
}

/// This test process's scratch folder: one temporary directory (under the system's
/// temporary directory), removed when the process ends.
pub fn root() -> &'static Path {
    SCRATCH
        .get_or_init(|| {
            tempfile::Builder::new()
                .prefix("chutesim-tests-")
                .tempdir()
                .expect("a scratch folder for the tests")
        })
        .path()
}

static SCRATCH: OnceLock<tempfile::TempDir> = OnceLock::new();

/// Statics are never dropped: the scratch folder goes when the process exits (after the
/// test harness has run every test and before the exit status is returned).
#[dtor::dtor]
unsafe fn remove_scratch() {
    if let Some(d) = SCRATCH.get() {
        let _ = std::fs::remove_dir_all(d.path());
    }
}

/// A CSV file's rows, each a map of its header's names to its cells.
pub fn csv_maps(path: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            h.iter()
                .zip(rec.iter())
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

/// A file in this test process's scratch folder (`tag` keeps test files apart).
pub fn tmp(tag: &str, name: &str) -> PathBuf {
    let d = root().join(tag);
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Overrides that make a run fail part-way: in a vacuum the canopy cannot inflate and
/// its radius collapses onto the vent (the bag is ejected so the lines still strip).
pub const FAILING_RUN: [&str; 8] = [
    "--set",
    "atmosphere.density=0",
    "--set",
    "environment.gravity=0",
    "--set",
    "deployment.velocity=100 m/s",
    "--set",
    "deployment.bag_ejection_velocity=40 m/s",
];

/// Overrides that make the 23-ft run last long enough (seconds of wall time) to be
/// interrupted or lose its viewer part-way: the descent to the ground held to 1-ms steps
/// (the stiff integrator would otherwise fly it in a few thousand steps, in well under a
/// second).
pub const LONG_RUN: [&str; 6] = [
    "--set",
    "simulation.end_time=400 s",
    "--set",
    "simulation.after_full_open=400 s",
    "--set",
    "integrator.descent_max_step=0.001 s",
];

/// The log options of `flags`, as the command line reads them.
pub fn log_args(flags: &[&str]) -> chutesim::compare::args::LogArgs {
    #[derive(clap::Parser)]
    struct How {
        #[command(flatten)]
        how: chutesim::compare::args::LogArgs,
    }
    <How as clap::Parser>::parse_from(std::iter::once("fit").chain(flags.iter().copied())).how
}

/// `chutesim fit CONFIG LOG --free FREES... FLAGS...` in-process, with the likelihood
/// over the whole run (the command's defaults).
pub fn fit_in_process(
    config: &str,
    log: &Path,
    frees: &[&str],
    flags: &[&str],
) -> chutesim::fit::FitResult {
    use chutesim::fit::{Objective, PhaseChoice, Problem, Settings};
    let src = chutesim::config::Source::from_file(Path::new(config)).unwrap();
    let opts = log_args(flags)
        .options(Default::default(), log.to_path_buf(), None)
        .unwrap();
    let frees: Vec<String> = frees.iter().map(|s| s.to_string()).collect();
    let prob = Problem::new(
        &src,
        &frees,
        &[(log.to_path_buf(), vec![])],
        opts,
        Objective::Likelihood,
        PhaseChoice::All,
    )
    .unwrap();
    prob.fit(&Settings::default(), &|_, _| {}).unwrap()
}

/// The sample standard deviation of `x`.
pub fn sd_of(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// The median of `x` (the upper one of an even count; NaN when empty).
pub fn median(x: &[f64]) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Waits until `path` holds at least `bytes` (or `timeout` passes).
pub fn wait_for_size(path: &std::path::Path, bytes: u64, timeout: std::time::Duration) {
    let t0 = std::time::Instant::now();
    while std::fs::metadata(path).map(|m| m.len()).unwrap_or(0) < bytes && t0.elapsed() < timeout {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}
