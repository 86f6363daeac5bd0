//! Sweep throughput: cases per second of the 23-ft input (full cases, no per-case
//! recording) on 1 and 2 threads, the scaling ratio; on 2 threads with every case
//! recorded (`sweep --record DIR`, zstd and uncompressed) against without, paired; and the peak memory (VmHWM)
//! after sweeps of growing size (results stream to disk, so it should not grow).
use chutesim::config::Source;
use chutesim::recording::Compression;
use chutesim::sweep::{self, Cases, Sink};
use std::path::Path;
use std::time::Instant;

fn vm_hwm_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// Runs all `cases` into the table `out` (each case's recording into `record`, if
/// given); returns (cases, failed).
fn sweep_all(src: &Source, cases: &Cases, stages: usize, out: &Path) -> (usize, usize) {
    sweep_rec(src, cases, stages, out, None)
}

fn sweep_rec(
    src: &Source,
    cases: &Cases,
    stages: usize,
    out: &Path,
    record: Option<&sweep::CaseRecording>,
) -> (usize, usize) {
    let id = sweep::SweepId::new(src, cases);
    let shown = sweep::Columns::new(
        &sweep::header(cases, stages),
        cases.columns.len(),
        chutesim::units::System::Si,
    );
    let mut sink = Sink::create(out, &shown, &id).unwrap();
    let r = sweep::run_cases(
        src,
        cases,
        0..cases.count,
        stages,
        &mut sink,
        record,
        |_| {},
    );
    sink.finish().unwrap();
    r.unwrap()
}

fn main() {
    let (src, p) = chutesim::config::load(Path::new("configs/23ft-ribbon.toml"), &[]).unwrap();
    let stages = p.stages.len() + 1;
    let dir = std::env::temp_dir().join(format!("chutesim-bench-sweep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let make = |n: usize| {
        Cases::factorial(vec![
            sweep::parse_axis(&format!(
                "deployment.dynamic_pressure=300 psf..2500 psf:{}",
                n / 4
            ))
            .unwrap(),
            sweep::parse_axis("bag.response_time=0 s,6 ms,11 ms,18 ms").unwrap(),
        ])
    };
    let mut rates = vec![];
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let cases = make(200);
        let mut best = vec![];
        for rep in 0..3 {
            let out = dir.join(format!("t{threads}-{rep}.csv"));
            let t0 = Instant::now();
            let (n, failed) = pool.install(|| sweep_all(&src, &cases, stages, &out));
            let dt = t0.elapsed().as_secs_f64();
            assert_eq!(failed, 0);
            best.push(n as f64 / dt);
        }
        best.sort_by(|a, b| a.total_cmp(b));
        println!(
            "{threads} thread(s): median {:.1} cases/s over 3 sweeps of 200 cases",
            best[1]
        );
        rates.push(best[1]);
    }
    println!("scaling 1 -> 2 threads: {:.2}x", rates[1] / rates[0]);
    // With and without recording every case, on 2 threads, paired (alternating): the
    // default compression and none.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let cases = make(40);
    for (name, compression) in [
        ("zstd, the default", Compression::Zstd),
        ("--compression none", Compression::None),
    ] {
        let (mut plain, mut rec, mut ratios) = (vec![], vec![], vec![]);
        for rep in 0..7 {
            let mut to = sweep::CaseRecording::new(&dir.join(format!("rec-{rep}")));
            to.options.compression = compression;
            std::fs::create_dir_all(&to.dir).unwrap();
            let t0 = Instant::now();
            pool.install(|| sweep_rec(&src, &cases, stages, &dir.join("p.csv"), None));
            let a = cases.count as f64 / t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            pool.install(|| sweep_rec(&src, &cases, stages, &dir.join("r.csv"), Some(&to)));
            let b = cases.count as f64 / t0.elapsed().as_secs_f64();
            std::fs::remove_dir_all(&to.dir).ok();
            plain.push(a);
            rec.push(b);
            ratios.push(a / b);
        }
        for v in [&mut plain, &mut rec, &mut ratios] {
            v.sort_by(|a, b| a.total_cmp(b));
        }
        println!(
            "2 threads, 40 cases: median {:.1} cases/s without recording, {:.1} with --record ({name}); paired slowdown median {:.2}x",
            plain[3], rec[3], ratios[3]
        );
    }
    for n in [200usize, 1200] {
        let cases = make(n);
        let out = dir.join(format!("mem-{n}.csv"));
        sweep_all(&src, &cases, stages, &out);
        println!(
            "peak memory after a sweep of {n} cases: {} MB",
            vm_hwm_kb() / 1024
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
