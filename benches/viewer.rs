//! Cost of `--rerun-save`: a full 23-ft run with nothing recorded, with the MCAP, with
//! the `.rrd`, and with both, interleaved in one process (medians; the machine is
//! shared), plus the size of each file.
use chutesim::record::{Fanout, NullRecorder, Recorder};
use chutesim::recording::{McapRecorder, RecordOptions};
use chutesim::scene::SceneSpec;
use chutesim::viewer::{RerunRecorder, ViewerOptions};
use chutesim::{config, sim};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

mod common;
use common::median;

fn main() {
    let reps = common::reps(11);
    let (src, p) = config::load(Path::new("configs/23ft-ribbon.toml"), &[]).expect("input");
    let info = common::run_info(&src);
    let dir = std::env::temp_dir().join(format!("chutesim-bench-rrd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let viewer = |path: &Path| {
        let opts = ViewerOptions {
            save: Some(path.to_path_buf()),
            force: true,
            scene_rate_hz: 50.0,
            flush_timeout: Duration::from_secs(3),
            probe_timeout: Duration::from_millis(500),
            recording_name: "bench".into(),
            ..Default::default()
        };
        RerunRecorder::create(
            &opts,
            &info,
            SceneSpec::new(&p),
            Arc::new(|m: &str| eprintln!("{m}")),
        )
        .unwrap()
    };
    let mcap = |path: &Path| {
        McapRecorder::create(
            path,
            true,
            RecordOptions::default(),
            &info,
            SceneSpec::new(&p),
        )
        .unwrap()
    };
    let (mut off, mut m, mut r, mut both) = (vec![], vec![], vec![], vec![]);
    let (mut mb, mut rb, mut steps) = (0u64, 0u64, 0u64);
    for i in 0..reps {
        let t0 = Instant::now();
        let o = sim::run(&p, &mut NullRecorder, None);
        off.push(t0.elapsed().as_secs_f64() * 1e3);
        steps = o.summary.steps;

        let mp = dir.join(format!("{i}.mcap"));
        let t0 = Instant::now();
        let mut rec = mcap(&mp);
        assert!(sim::run(&p, &mut rec, None).error.is_none());
        m.push(t0.elapsed().as_secs_f64() * 1e3);
        mb = std::fs::metadata(&mp).unwrap().len();
        std::fs::remove_file(&mp).ok();

        let rp = dir.join(format!("{i}.rrd"));
        let t0 = Instant::now();
        let mut rec = viewer(&rp);
        assert!(sim::run(&p, &mut rec, None).error.is_none());
        r.push(t0.elapsed().as_secs_f64() * 1e3);
        rb = std::fs::metadata(&rp).unwrap().len();
        std::fs::remove_file(&rp).ok();

        let t0 = Instant::now();
        let mut a = mcap(&mp);
        let mut b = viewer(&rp);
        let mut fan = Fanout {
            sinks: vec![&mut a as &mut dyn Recorder, &mut b],
        };
        assert!(sim::run(&p, &mut fan, None).error.is_none());
        both.push(t0.elapsed().as_secs_f64() * 1e3);
        std::fs::remove_file(&mp).ok();
        std::fs::remove_file(&rp).ok();
    }
    let off = median(&mut off);
    println!("23-ft run, {steps} steps, medians of {reps} interleaved runs");
    println!(
        "{:<14} {:>9} {:>8} {:>9} {:>11}",
        "recording", "ms", "ratio", "MB", "bytes/step"
    );
    println!("{:<14} {:>9.2} {:>8.2}", "none", off, 1.0);
    for (name, v, bytes) in [
        ("mcap (zstd)", median(&mut m), mb),
        (".rrd", median(&mut r), rb),
        ("mcap + .rrd", median(&mut both), mb + rb),
    ] {
        println!(
            "{:<14} {:>9.2} {:>8.2} {:>9.2} {:>11.0}",
            name,
            v,
            v / off,
            bytes as f64 / 1e6,
            bytes as f64 / steps as f64
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
