//! `chutesim runs` over an archive of 1 000 recordings (copies of one 23-ft run):
//! wall time of the listing (each file's summary section read), median of 3, and the
//! same through the binary, whole process.
use std::path::Path;
use std::time::Instant;

fn main() {
    let dir = std::env::temp_dir().join(format!("chutesim-bench-runs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let one = dir.join("one.mcap");
    let (src, p) = chutesim::config::load(Path::new("configs/23ft-ribbon.toml"), &[]).unwrap();
    let info = chutesim::recording::RunInfo {
        input_file: src.file.clone(),
        input_text: src.text.clone(),
        ..Default::default()
    };
    let mut rec = chutesim::recording::McapRecorder::create(
        &one,
        true,
        chutesim::recording::RecordOptions::default(),
        &info,
        chutesim::scene::SceneSpec::new(&p),
    )
    .unwrap();
    let out = chutesim::sim::run(&p, &mut rec as &mut dyn chutesim::record::Recorder, None);
    assert!(out.error.is_none());
    let bytes = std::fs::metadata(&one).unwrap().len();
    let arch = dir.join("archive");
    std::fs::create_dir_all(&arch).unwrap();
    for i in 0..1000 {
        std::fs::copy(&one, arch.join(format!("run-{i:04}.mcap"))).unwrap();
    }
    let mut t = vec![];
    for _ in 0..3 {
        let t0 = Instant::now();
        let (rows, w) = chutesim::archive::list(&[arch.clone()]);
        t.push(t0.elapsed().as_secs_f64());
        assert_eq!(rows.len(), 1000);
        assert!(w.is_empty());
    }
    t.sort_by(f64::total_cmp);
    println!(
        "runs over 1000 recordings of {:.1} MB each: median {:.3} s in-process ({:.2} ms per file)",
        bytes as f64 / 1e6,
        t[1],
        t[1]
    );
    let exe = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/release/chutesim");
    if exe.exists() {
        let mut t = vec![];
        for _ in 0..3 {
            let t0 = Instant::now();
            let o = std::process::Command::new(&exe)
                .arg("runs")
                .arg(&arch)
                .arg("--csv")
                .output()
                .unwrap();
            assert!(o.status.success());
            t.push(t0.elapsed().as_secs_f64());
        }
        t.sort_by(f64::total_cmp);
        println!("chutesim runs (the binary, CSV out): median {:.3} s", t[1]);
    }
    std::fs::remove_dir_all(&dir).ok();
}
