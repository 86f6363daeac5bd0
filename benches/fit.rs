//! `chutesim fit` speed: two free parameters (bag response time, reefing line length) on
//! the 23-ft input against a 1 kHz synthetic log, from a start away from the truth.
//!
//! `cargo bench --bench fit` prints the median wall time over repeated fits, the
//! evaluations, the objective and the values found (goal: <= 30 s on 2 cores).
use chutesim::compare::args::LogArgs;
use chutesim::config::Source;
use chutesim::fit::{Objective, PhaseChoice, Problem, Settings};
use clap::Parser;
use std::path::Path;
use std::time::Instant;

mod common;
use common::median;
#[path = "../tests/it/common/synthetic.rs"]
mod synthetic;

#[derive(Parser)]
struct How {
    #[command(flatten)]
    how: LogArgs,
}

fn main() {
    let reps = common::reps(3);
    let config = Path::new("configs/23ft-ribbon.toml");
    let dir = std::env::temp_dir().join(format!("chutesim-bench-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("truth.csv");
    synthetic::accelerometer_log(
        config,
        &[
            "bag.response_time=0.011 s",
            "reefing.stage[0].line_length=9 ft",
        ],
        3.21,
        1000.0,
        0.3,
        &log,
    );
    let mut src = Source::from_file(config).unwrap();
    src.set("bag.response_time=0.005 s").unwrap();
    src.set("reefing.stage[0].line_length=8 ft").unwrap();
    let opts = How::parse_from(["fit", "--cfc", "60"])
        .how
        .options(Default::default(), log.clone(), None)
        .unwrap();
    let prob = Problem::new(
        &src,
        &[
            "bag.response_time=0 s..0.05 s".into(),
            "reefing.stage[0].line_length=6 ft..12 ft".into(),
        ],
        &[(log, vec![])],
        opts,
        Objective::Nrmse,
        PhaseChoice::All,
    )
    .unwrap();
    println!(
        "2 free parameters, 23-ft, 1 kHz log, threads {}",
        rayon::current_num_threads()
    );
    println!(
        "{:>6} {:>12} {:>10} {:>12} {:>14} {:>14}",
        "rep", "wall s", "evals", "objective", "response s", "reef line ft"
    );
    let mut times = vec![];
    for i in 0..reps {
        let t0 = Instant::now();
        let r = prob.fit(&Settings::default(), &|_, _| {}).unwrap();
        let dt = t0.elapsed().as_secs_f64();
        times.push(dt);
        println!(
            "{:>6} {:>12.2} {:>10} {:>12.6} {:>14.6} {:>14.4}",
            i,
            dt,
            r.evaluations,
            r.objective.end,
            r.parameters[0].value_si,
            r.parameters[1].value_si / 0.3048
        );
    }
    println!("median wall time {:.2} s", median(&mut times));
    let _ = std::fs::remove_dir_all(&dir);
}
