//! A worked campaign in one command: writes a synthetic campaign of 12 drop tests of
//! the 23-ft parachute (logs from runs whose bag response time follows Fig. 6's trend
//! in dynamic pressure with lognormal scatter and whose first reefing line varies
//! normally; the hidden truth in `truth.toml` beside them), then reduces it with
//! `chutesim campaign` into `DIR/out/`.
//!
//!     cargo run --release --example campaign [-- DIR]      (default target/campaign-example)
//!
//! The same campaign again from the command line:
//!     cargo run --release -- campaign DIR/campaign.toml --out DIR/out

#[path = "../../tests/it/common/synthetic.rs"]
mod synthetic;
#[path = "../../tests/it/common/campaign.rs"]
mod synthetic_campaign;

use std::path::PathBuf;

fn main() {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "target/campaign-example".into()),
    );
    let input = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("configs/23ft-ribbon.toml");
    let t0 = std::time::Instant::now();
    let truth = synthetic_campaign::Truth::default();
    let drawn = synthetic_campaign::write_campaign(&input, &dir, 12, &truth, 2026, 5000);
    eprintln!(
        "wrote {} synthetic tests in {:.1} s into {} (hidden truth: truth.toml)",
        drawn.len(),
        t0.elapsed().as_secs_f64(),
        dir.display()
    );
    for (q, t, l) in &drawn {
        eprintln!(
            "  q {q:6.0} psf: bag response time {:.4} s, reefing line {l:.3} ft",
            t
        );
    }
    let c = match chutesim::campaign::Campaign::read(&dir.join("campaign.toml")) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let opts = chutesim::campaign::RunOptions {
        out: dir.join("out"),
        command_line: "cargo run --release --example campaign".into(),
        sensitivity_samples: 64,
        ..Default::default()
    };
    let t1 = std::time::Instant::now();
    let progress = |what: &str, done: usize, total: usize| {
        if done == total || done % 500 == 0 && done > 0 {
            eprintln!(
                "  {what}: {done}/{total} ({:.0} s)",
                t1.elapsed().as_secs_f64()
            );
        }
    };
    match chutesim::campaign::run(&c, &opts, &progress) {
        Ok(o) => {
            print!("{}", chutesim::campaign::output_text(&c, &o));
            for w in &o.warnings {
                eprintln!("warning: {w}");
            }
            eprintln!(
                "campaign: fits {:.1} s, Monte Carlo {:.1} s, total {:.1} s -> {}",
                o.fit_time_s,
                o.mc_time_s,
                t1.elapsed().as_secs_f64(),
                opts.out.display()
            );
        }
        Err(e) => {
            eprintln!("error: {e}");
            use chutesim::error::HasKind;
            std::process::exit(chutesim::cli::exit_code(e.kind()) as i32);
        }
    }
}
