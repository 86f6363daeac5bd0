//! Cost of one phase II right-hand side, apart from the integrator: every accepted phase
//! II state of a run of each shipped input (recorded, then rebuilt as a state vector in
//! its reefing stage), each evaluated `BENCH_REPS` times (default 40) as the derivative
//! alone (the integrator's inner stages) and with the recorded outputs (a step's end).
//!
//! `cargo bench --bench evaluation` prints the medians (and the minima, steadier on a
//! shared machine) in ns per evaluation.
use chutesim::model::phase2 as p2;
use chutesim::{config, record::MemoryRecorder, sim};
use std::path::Path;

mod common;
use common::median;

fn main() {
    let reps = common::reps(40);
    println!(
        "{:<28} {:>8} {:>16} {:>10} {:>18} {:>10}",
        "input", "states", "derivative ns", "(min)", "with outputs ns", "(min)"
    );
    for file in ["configs/23ft-ribbon.toml", "configs/76ft-ribbon.toml"] {
        let (_, p) = config::load(Path::new(file), &[]).expect("input");
        let mut rec = MemoryRecorder::default();
        let out = sim::run(&p, &mut rec, None);
        assert!(out.error.is_none());
        let states: Vec<(f64, p2::Y, p2::Mode)> = rec
            .steps
            .iter()
            .filter(|o| o.state.phase == 2)
            .map(|o| {
                let s = &o.state;
                let mut y = p2::Y::zeros();
                y[p2::SF] = s.forebody_position_m;
                y[p2::VF] = s.forebody_velocity_m_s;
                y[p2::SS] = s.skirt_position_m;
                y[p2::VS] = s.skirt_velocity_m_s;
                y[p2::RS] = s.skirt_radius_m;
                y[p2::US] = s.skirt_radial_velocity_m_s;
                y[p2::SC] = s.canopy_position_m;
                y[p2::VC] = s.canopy_velocity_m_s;
                y[p2::RC] = s.canopy_radius_m;
                y[p2::UC] = s.canopy_radial_velocity_m_s;
                y[p2::GAM] = s.flight_path_angle_rad;
                y[p2::H] = s.altitude_m;
                y[p2::R] = s.downrange_m;
                let mode = p2::Mode {
                    stage: s.reef_stage as usize - 1,
                    active: [false; 3],
                    watch_full_open: false,
                    mass_span: (f64::NEG_INFINITY, f64::INFINITY),
                };
                (s.t_s, y, mode)
            })
            .collect();
        let n = states.len() as f64;
        let (mut deriv, mut full) = (vec![], vec![]);
        let mut sink = 0.0;
        for _ in 0..reps {
            let t0 = std::time::Instant::now();
            for (t, y, m) in &states {
                sink += p2::deriv(&p, *t, y, m).map_or(0.0, |d| d[p2::VS]);
            }
            deriv.push(t0.elapsed().as_secs_f64() * 1e9 / n);
            let t0 = std::time::Instant::now();
            for (t, y, m) in &states {
                sink += p2::eval(&p, *t, y, m).map_or(0.0, |e| e.1 .0.derived.deceleration_g);
            }
            full.push(t0.elapsed().as_secs_f64() * 1e9 / n);
        }
        std::hint::black_box(sink);
        let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
        let (dmin, fmin) = (min(&deriv), min(&full));
        println!(
            "{:<28} {:>8} {:>16.1} {:>10.1} {:>18.1} {:>10.1}",
            file,
            states.len(),
            median(&mut deriv),
            dmin,
            median(&mut full),
            fmin
        );
    }
}
