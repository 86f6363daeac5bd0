//! `chutesim fit` speed with the default flags on the 23-ft input against 1 kHz
//! synthetic logs (0.3 g white noise, a 50-s clock offset), started where the shipped
//! input starts a user (the response time is a table there: the middle of the bounds).
//! - 2 free parameters: bag response time, first reefing line (goal <= 30 s);
//! - 4 free parameters: those, a point of the drag table and the lines' stiffness as a
//!   scale of their load-strain curve (goal <= 120 s);
//! - 2 free parameters against a log made through a 2-pole Butterworth anti-alias filter
//!   at 200 Hz (point-sampled), fitted with that filter given, and with its cutoff
//!   fitted (`--anti-alias fit`: a third free parameter).
//!
//! `cargo bench --bench fit` prints, per case, the wall time of each repetition, the
//! evaluations by stage, the values found against the truth, and the median.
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
    println!("threads {}", rayon::current_num_threads());
    let two = vec![
        (
            "bag.response_time=0 s..0.03 s",
            "bag.response_time=0.0107 s",
            0.0107,
        ),
        (
            "reefing.stage[0].line_length=6 ft..12 ft",
            "reefing.stage[0].line_length=9.03 ft",
            9.03 * 0.3048,
        ),
    ];
    let cases: [(&str, Vec<(&str, &str, f64)>); 4] = [
        (
            "2 free",
            vec![
                (
                    "bag.response_time=0 s..0.03 s",
                    "bag.response_time=0.0107 s",
                    0.0107,
                ),
                (
                    "reefing.stage[0].line_length=6 ft..12 ft",
                    "reefing.stage[0].line_length=9.03 ft",
                    9.03 * 0.3048,
                ),
            ],
        ),
        (
            "4 free",
            vec![
                (
                    "bag.response_time=0 s..0.03 s",
                    "bag.response_time=0.0107 s",
                    0.0107,
                ),
                (
                    "reefing.stage[0].line_length=6 ft..12 ft",
                    "reefing.stage[0].line_length=9.03 ft",
                    9.03 * 0.3048,
                ),
                (
                    "canopy.coefficients.drag[1][1]=0.8..1.3",
                    "canopy.coefficients.drag[1][1]=1.1",
                    1.1,
                ),
                (
                    "lines.load_strain*=0.8..1.3",
                    "lines.load_strain*=1.12",
                    1.12,
                ),
            ],
        ),
        ("2 free, filter given", two.clone()),
        ("2 free, cutoff fitted", two),
    ];
    for (name, frees) in cases {
        let log = dir.join(format!("{}.csv", name.replace([' ', ','], "-")));
        let sets: Vec<&str> = frees.iter().map(|f| f.1).collect();
        let spec = synthetic::LogSpec {
            shift_s: 50.0,
            seed: 7,
            ..Default::default()
        };
        let flags: Vec<&str> = if name.contains("filter given") {
            vec!["--anti-alias", "butterworth:2:200Hz"]
        } else if name.contains("cutoff fitted") {
            vec!["--anti-alias", "fit"]
        } else {
            vec!["--sampling", "mean"]
        };
        if name.contains(", ") {
            let (t, v) = synthetic::run_signal(config, &sets);
            let logger = synthetic::LoggerSpec {
                cutoff_hz: Some(200.0),
                range_g: None,
            };
            synthetic::write_logged(&t, &v, &spec, &logger, &log);
        } else {
            synthetic::accelerometer_log_with(config, &sets, &spec, &log);
        }
        let src = Source::from_file(config).unwrap();
        let opts = How::parse_from(std::iter::once("fit").chain(flags.iter().copied()))
            .how
            .options(Default::default(), log.clone(), None)
            .unwrap();
        let specs: Vec<String> = frees.iter().map(|f| f.0.to_string()).collect();
        let prob = Problem::new(
            &src,
            &specs,
            &[(log, vec![])],
            opts,
            Objective::Likelihood,
            PhaseChoice::All,
        )
        .unwrap();
        println!("\n{name}: {}", specs.join(", "));
        let mut times = vec![];
        for i in 0..reps {
            let t0 = Instant::now();
            let r = prob.fit(&Settings::default(), &|_, _| {}).unwrap();
            let dt = t0.elapsed().as_secs_f64();
            times.push(dt);
            let found: Vec<String> = r
                .parameters
                .iter()
                .zip(frees.iter().map(|f| f.2).chain([200.0]))
                .map(|(p, truth)| format!("{} {:.5} (truth {truth:.5})", p.path, p.value_si))
                .collect();
            println!(
                "  rep {i}: {dt:.2} s, {} evaluations {:?}, converged {}, explains {}\n    {}",
                r.evaluations,
                r.evaluations_by_stage,
                r.converged,
                r.explains_log,
                found.join("; ")
            );
        }
        println!("  {name}: median wall time {:.2} s", median(&mut times));
    }
    let _ = std::fs::remove_dir_all(&dir);
}
