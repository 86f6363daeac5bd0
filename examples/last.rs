//! Prints every recorded field of the last step of a run (debugging aid):
//! `cargo run --release --example last -- configs/23ft-ribbon.toml [P=V]...`
use chutesim::{config, record::MemoryRecorder, sim};
use std::path::Path;
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sets: Vec<String> = args.iter().skip(1).cloned().collect();
    let (_, p) = config::load(Path::new(&args[0]), &sets).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let mut rec = MemoryRecorder::default();
    let out = sim::run(&p, &mut rec, None);
    let o = rec.steps.last().expect("a step");
    println!(
        "{:#?}\n{:#?}\n{:#?}\n{:#?}\n{:#?}",
        o.state, o.forces, o.coef, o.geom, o.derived
    );
    eprintln!("{}", out.summary.end_reason);
}
