//! The whole `chutesim simulate` process against the run it makes, side by side on one
//! machine, and the recorded process against the unrecorded one - the two figures a
//! user sees at the command line. Interleaved (one of each per round) so that the
//! machine's changing load falls on all alike; medians, and the median of the per-round
//! ratios.
//!
//! - `run`: the 23-ft input's run in this process (`sim::run` into no recorder), what
//!   `cargo bench --bench simulate` times;
//! - `load+run`: the same with reading the input and building the parameters;
//! - `--version`: the binary's start and exit (exec, loader, runtime) for scale;
//! - `--no-record`, `-o (zstd)`, `-o (lz4)`, `-o (none)`: the whole process.
use chutesim::{config, record::NullRecorder, sim};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

mod common;
use common::median;

const INPUT: &str = "configs/23ft-ribbon.toml";

fn process(args: &[&str]) -> f64 {
    let t0 = Instant::now();
    let st = Command::new(env!("CARGO_BIN_EXE_chutesim"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("run chutesim");
    let dt = t0.elapsed().as_secs_f64() * 1e3;
    assert!(st.success(), "chutesim {args:?}");
    dt
}

fn main() {
    let reps = common::reps(41);
    let dir = tempfile::tempdir().expect("temporary folder");
    let out = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let (zstd, lz4, none) = (out("zstd.mcap"), out("lz4.mcap"), out("none.mcap"));
    let rows: [(&str, Vec<&str>); 5] = [
        ("--version", vec!["--version"]),
        ("--no-record", vec!["simulate", INPUT, "--no-record"]),
        ("-o (zstd)", vec!["simulate", INPUT, "--force", "-o", &zstd]),
        (
            "-o (lz4)",
            vec![
                "simulate",
                INPUT,
                "--force",
                "--compression",
                "lz4",
                "-o",
                &lz4,
            ],
        ),
        (
            "-o (none)",
            vec![
                "simulate",
                INPUT,
                "--force",
                "--compression",
                "none",
                "-o",
                &none,
            ],
        ),
    ];
    let (_, p) = config::load(Path::new(INPUT), &[]).expect("input");
    let mut run = vec![];
    let mut load_run = vec![];
    let mut t: Vec<Vec<f64>> = vec![vec![]; rows.len()];
    for _ in 0..reps {
        let t0 = Instant::now();
        let o = sim::run(&p, &mut NullRecorder, None);
        run.push(t0.elapsed().as_secs_f64() * 1e3);
        assert!(o.error.is_none());
        let t0 = Instant::now();
        let (_, p2) = config::load(Path::new(INPUT), &[]).expect("input");
        let o = sim::run(&p2, &mut NullRecorder, None);
        load_run.push(t0.elapsed().as_secs_f64() * 1e3);
        assert!(o.error.is_none());
        for (i, (_, args)) in rows.iter().enumerate() {
            // A fresh file each time (no truncation of the last one).
            for f in [&zstd, &lz4, &none] {
                let _ = std::fs::remove_file(f);
            }
            t[i].push(process(args));
        }
    }
    let ratio = |a: &[f64], b: &[f64]| {
        let mut r: Vec<f64> = a.iter().zip(b).map(|(x, y)| x / y).collect();
        median(&mut r)
    };
    println!("{:<14} {:>10} {:>10}", "", "median ms", "min ms");
    let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
    println!(
        "{:<14} {:>10.2} {:>10.2}",
        "run",
        median(&mut run.clone()),
        min(&run)
    );
    println!(
        "{:<14} {:>10.2} {:>10.2}",
        "load+run",
        median(&mut load_run.clone()),
        min(&load_run)
    );
    for (i, (name, _)) in rows.iter().enumerate() {
        println!(
            "{:<14} {:>10.2} {:>10.2}",
            name,
            median(&mut t[i].clone()),
            min(&t[i])
        );
    }
    println!(
        "process / run (--no-record against run): {:.2}x (ratio of medians {:.2}x)",
        ratio(&t[1], &run),
        median(&mut t[1].clone()) / median(&mut run.clone())
    );
    for (i, name) in [(2, "zstd"), (3, "lz4"), (4, "none")] {
        println!(
            "recorded / unrecorded, whole process, {name}: {:.2}x (ratio of medians {:.2}x)",
            ratio(&t[i], &t[1]),
            median(&mut t[i].clone()) / median(&mut t[1].clone())
        );
    }
}
