//! `chutesim sensitivity` on the 23-ft input's three dispersions: Sobol' indices at 512
//! rows (2 560 runs) through the binary on all cores, 3 repetitions; prints the median
//! wall time, the runs per second and the ratio to the 30-s goal.
use std::process::Command;
use std::time::Instant;

fn main() {
    let dir =
        std::env::temp_dir().join(format!("chutesim-bench-sensitivity-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut times = vec![];
    for rep in 0..3 {
        let out = dir.join(format!("sobol-{rep}.json"));
        let t0 = Instant::now();
        let o = Command::new(env!("CARGO_BIN_EXE_chutesim"))
            .args([
                "sensitivity",
                "configs/23ft-ribbon.toml",
                "--samples",
                "512",
                "-o",
            ])
            .arg(&out)
            .output()
            .unwrap();
        let dt = t0.elapsed().as_secs_f64();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        times.push(dt);
        eprintln!("rep {rep}: {dt:.2} s");
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let median = times[1];
    println!(
        "sensitivity sobol 512 rows (2560 runs), 23-ft, all cores: median {median:.2} s ({:.1} runs/s); goal 30 s: {:.2}x of it",
        2560.0 / median,
        median / 30.0
    );
    let _ = std::fs::remove_dir_all(&dir);
}
