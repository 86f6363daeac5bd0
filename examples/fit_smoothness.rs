//! How smooth the fit's objective is in a parameter, at two integrator tolerances
//! (docs/fit.md, "Smoothness"): the likelihood's deviance along the bag response time
//! near a synthetic log's truth (23-ft input, 0.011 s and 9 ft, 0.3 g white noise at
//! 1 kHz), its roughness about a fitted quadratic (RMS and largest, in deviance units,
//! against 3.84, the rise that bounds a 95 % interval), and the cost of one evaluation.
//!
//!     cargo run --release --example fit_smoothness

use chutesim::compare::args::LogArgs;
use chutesim::config::Source;
use chutesim::fit::{Objective, PhaseChoice, Problem};
use clap::Parser;
use std::path::Path;
use std::time::Instant;

#[path = "../tests/it/common/synthetic.rs"]
mod synthetic;

#[derive(Parser)]
struct How {
    #[command(flatten)]
    how: LogArgs,
}

fn main() {
    let config = Path::new("configs/23ft-ribbon.toml");
    let dir = tempfile_dir();
    let log = dir.join("truth.csv");
    synthetic::accelerometer_log_with(
        config,
        &[
            "bag.response_time=0.011 s",
            "reefing.stage[0].line_length=9 ft",
        ],
        &synthetic::LogSpec {
            shift_s: 1.0,
            ..Default::default()
        },
        &log,
    );
    let mut src = Source::from_file(config).unwrap();
    src.set("bag.response_time=0.011 s").unwrap();
    src.set("reefing.stage[0].line_length=9 ft").unwrap();
    if let Ok(m) = std::env::var("MAX_STEP") {
        src.set(&format!("integrator.max_step={m} s")).unwrap();
    }
    let opts = How::parse_from(["fit", "--sampling", "mean"])
        .how
        .options(Default::default(), log.clone(), None)
        .unwrap();
    let mut prob = Problem::new(
        &src,
        &["bag.response_time=0 s..0.03 s".into()],
        &[(log, vec![])],
        opts,
        Objective::Likelihood,
        PhaseChoice::All,
    )
    .unwrap();
    // 81 points 0.0025 ms apart across +-0.1 ms (about +-5 standard errors).
    let pts: Vec<Vec<f64>> = (0..81)
        .map(|i| vec![0.0109 + 0.0002 * i as f64 / 80.0])
        .collect();
    println!("deviance along bag.response_time 10.9-11.1 ms (81 points), white noise");
    println!(
        "{:>8} {:>8} {:>12} {:>12} {:>12} {:>14} {:>10}",
        "rtol", "atol", "rough (2nd)", "rms quad", "max quad", "curvature sd", "ms/eval"
    );
    for (rtol, atol) in [(1e-8, 1e-9), (1e-9, 1e-10), (1e-10, 1e-11), (1e-11, 1e-12)] {
        prob.tolerances = (rtol, atol);
        let t0 = Instant::now();
        let d = prob.deviances(&pts, 0).unwrap();
        let ms = t0.elapsed().as_secs_f64() * 1e3 / pts.len() as f64
            * rayon::current_num_threads() as f64;
        let x: Vec<f64> = pts.iter().map(|p| (p[0] - 0.011) * 1e3).collect();
        let y: Vec<f64> = d.iter().map(|p| p.0).collect();
        let (c, res) = quadratic(&x, &y);
        let rms = (res.iter().map(|r| r * r).sum::<f64>() / res.len() as f64).sqrt();
        let max = res.iter().cloned().fold(0.0, |m: f64, r| m.max(r.abs()));
        // sd from the curvature: D = D0 + (x - x0)^2 / sd^2, in ms.
        let sd = if c[2] > 0.0 {
            1.0 / c[2].sqrt()
        } else {
            f64::NAN
        };
        // Roughness from second differences: a smooth curve's are nearly constant over so
        // fine a grid; independent roughness e gives sd(d2) = sqrt(6) sd(e).
        let d2: Vec<f64> = y.windows(3).map(|w| w[2] - 2.0 * w[1] + w[0]).collect();
        let m = d2.iter().sum::<f64>() / d2.len() as f64;
        let rough =
            (d2.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / d2.len() as f64 / 6.0).sqrt();
        println!("{rtol:>8.0e} {atol:>8.0e} {rough:>12.4} {rms:>12.4} {max:>12.4} {sd:>11.4} ms {ms:>10.1}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn tempfile_dir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("chutesim-smooth-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Least-squares quadratic c0 + c1 x + c2 x^2 and its residuals.
fn quadratic(x: &[f64], y: &[f64]) -> ([f64; 3], Vec<f64>) {
    let a = nalgebra::DMatrix::from_fn(x.len(), 3, |i, j| x[i].powi(j as i32));
    let b = nalgebra::DVector::from_column_slice(y);
    let c = a.clone().svd(true, true).solve(&b, 1e-14).unwrap();
    let r = &a * &c - b;
    ([c[0], c[1], c[2]], r.iter().copied().collect())
}
