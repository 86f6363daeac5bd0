//! Recording overhead: a full 23-ft run with MCAP recording against the same run with
//! recording off, interleaved in one process (medians; the machine is shared), plus
//! bytes per step and MB/s written, for each compression.
use chutesim::recording::{Compression, McapRecorder, RecordOptions};
use chutesim::scene::SceneSpec;
use chutesim::{config, record::NullRecorder, sim};
use std::path::Path;
use std::time::Instant;

mod common;
use common::median;

fn main() {
    let reps = common::reps(15);
    let (src, p) = config::load(Path::new("configs/23ft-ribbon.toml"), &[]).expect("input");
    let info = common::run_info(&src);
    let dir = std::env::temp_dir().join(format!("chutesim-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    println!(
        "{:<9} {:>10} {:>10} {:>8} {:>10} {:>12} {:>9}",
        "chunks", "off ms", "on ms", "ratio", "MB", "bytes/step", "MB/s"
    );
    // The default level of each, and zstd's levels either side of its default (what the
    // default was chosen from).
    for (name, c, level) in [
        ("zstd", Compression::Zstd, None),
        ("zstd -5", Compression::Zstd, Some(-5)),
        ("zstd -40", Compression::Zstd, Some(-40)),
        ("zstd 3", Compression::Zstd, Some(3)),
        ("lz4", Compression::Lz4, None),
        ("none", Compression::None, None),
    ] {
        let (mut off, mut on) = (vec![], vec![]);
        let mut last = (0u64, 0u64);
        for i in 0..reps {
            let t0 = Instant::now();
            let o = sim::run(&p, &mut NullRecorder, None);
            off.push(t0.elapsed().as_secs_f64() * 1e3);
            assert!(o.error.is_none());
            let path = dir.join(format!("{}-{i}.mcap", name.replace(' ', "")));
            let opts = RecordOptions {
                compression: c,
                level,
                ..Default::default()
            };
            let t0 = Instant::now();
            let mut rec =
                McapRecorder::create(&path, true, opts, &info, SceneSpec::new(&p)).unwrap();
            let o = sim::run(&p, &mut rec, None);
            on.push(t0.elapsed().as_secs_f64() * 1e3);
            assert!(o.error.is_none());
            let s = rec.stats().unwrap();
            last = (s.bytes, s.steps);
            std::fs::remove_file(&path).ok();
        }
        let (a, b) = (median(&mut off), median(&mut on));
        println!(
            "{:<9} {:>10.2} {:>10.2} {:>8.2} {:>10.2} {:>12.0} {:>9.1}",
            name,
            a,
            b,
            b / a,
            last.0 as f64 / 1e6,
            last.0 as f64 / last.1 as f64,
            last.0 as f64 / 1e6 / (b / 1e3)
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
