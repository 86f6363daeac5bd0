//! Phase II on stiff members (docs/integrators.md, "A descent that costs what its
//! dynamics need"): the stiffness switch is taken and recorded, a settled descent's step
//! follows the descent rather than the stiffest member, and the results are those of the
//! explicit method within the tolerance.

use super::physics::{event_t, run, C23, C76};
use chutesim::config;
use chutesim::record::NullRecorder;
use chutesim::sim::{self, Outcome};
use std::path::Path;

const DROGUE: &str = "tests/data/inputs/stiff-drogue.toml";

fn run_null(file: &str, sets: &[&str]) -> Outcome {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (_, p) = config::load(Path::new(file), &sets).unwrap_or_else(|e| panic!("{e}"));
    let out = sim::run(&p, &mut NullRecorder, None);
    assert!(out.error.is_none(), "{file}: {:?}", out.error);
    out
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs())
}

#[test]
fn a_settled_stiff_descent_takes_steps_by_its_own_time_scale() {
    // The drogue (17 kg under grams of canopy on stiff lines): after it settles, the
    // explicit method is held at its stability limit (~5e4 steps per second); the
    // switching one is not.
    let (out, rec) = run(DROGUE, &["simulation.end_time=4 s"]);
    assert!(out.error.is_none(), "{:?}", out.error);
    let per_s = |d: &[chutesim::records::Diagnostics], a: f64, b: f64| {
        d.iter().filter(|x| x.t_s > a && x.t_s <= b).count() as f64 / (b - a)
    };
    let auto = per_s(&rec.diagnostics, 2.0, 4.0);
    let explicit = |end: &str| {
        run_null(
            DROGUE,
            &[
                &format!("simulation.end_time={end}"),
                "integrator.inflation_method=dopri5",
            ],
        )
    };
    let (e2, e4) = (explicit("2 s"), explicit("4 s"));
    let dopri = (e4.summary.steps - e2.summary.steps) as f64 / 2.0;
    assert!(dopri > 2e4, "Dormand-Prince {dopri} steps/s");
    assert!(
        auto < 2e4 && auto * 5.0 < dopri,
        "switching {auto} steps/s, Dormand-Prince {dopri}"
    );
    // Settled (20-30 s of descent): the goal, at most 1 000 steps per second.
    let (long, rec30) = run(DROGUE, &["simulation.end_time=30 s"]);
    assert!(long.error.is_none(), "{:?}", long.error);
    let settled = per_s(&rec30.diagnostics, 20.0, 30.0);
    assert!(settled <= 1000.0, "settled descent {settled} steps/s");
    // The same descent: velocity and altitude at the end, to the tolerance.
    for (a, b) in [
        (
            out.summary.final_velocity_m_s,
            e4.summary.final_velocity_m_s,
        ),
        (out.summary.final_altitude_m, e4.summary.final_altitude_m),
    ] {
        assert!(rel(a, b) < 1e-6, "{a} vs {b}");
    }
}

#[test]
fn the_switch_is_an_event_at_a_step_end_with_its_reason() {
    let (out, rec) = run(DROGUE, &["simulation.end_time=1 s"]);
    let switches: Vec<_> = out
        .summary
        .events
        .iter()
        .filter(|e| e.name() == "integrator_switch")
        .collect();
    assert!(!switches.is_empty());
    let first = switches[0];
    assert!(first.detail.contains("to sdirk4") && first.detail.contains("stability limit"));
    assert!(first.values["h_lambda"] > 3.25 && first.values["step_s"] > 0.0);
    // Made where a step ended (recorded there), after full extension.
    for s in &switches {
        assert!(
            rec.diagnostics.iter().any(|d| d.t_s == s.t_s),
            "switch at {} is not at a step end",
            s.t_s
        );
        assert!(s.t_s > event_t(&out, "full_extension").unwrap());
    }
    // The explicit method alone records none.
    let (plain, _) = run(
        DROGUE,
        &[
            "simulation.end_time=0.5 s",
            "integrator.inflation_method=dopri5",
        ],
    );
    assert!(plain
        .summary
        .events
        .iter()
        .all(|e| e.name() != "integrator_switch"));
}

#[test]
fn shipped_inputs_give_the_explicit_methods_results_within_the_tolerance() {
    // Every peak and event time within 1e-4 of Dormand-Prince alone (the bound
    // is 0.1 %), and the 76-ft flown to the ground in fewer than 25 000 steps.
    let ground = [
        "simulation.end_time=600 s",
        "simulation.after_full_open=600 s",
    ];
    for (file, sets) in [(C23, &[][..]), (C76, &[][..]), (C76, &ground[..])] {
        let mut with: Vec<&str> = sets.to_vec();
        let a = run_null(file, &with);
        with.push("integrator.inflation_method=dopri5");
        let b = run_null(file, &with);
        let ev = |o: &Outcome| {
            o.summary
                .events
                .iter()
                .filter(|e| e.name() != "integrator_switch")
                .map(|e| (e.name().to_string(), e.t_s, e.values.get("load_n").copied()))
                .collect::<Vec<_>>()
        };
        let (ea, eb) = (ev(&a), ev(&b));
        assert_eq!(ea.len(), eb.len(), "{file} {sets:?}");
        for (x, y) in ea.iter().zip(&eb) {
            assert_eq!(x.0, y.0);
            assert!(
                (x.1 - y.1).abs() <= 1e-4 * y.1.max(1e-3),
                "{file} {}: {} vs {}",
                x.0,
                x.1,
                y.1
            );
            if let (Some(p), Some(q)) = (x.2, y.2) {
                assert!(rel(p, q) < 1e-4, "{file} {}: {p} vs {q}", x.0);
            }
        }
        if sets.len() == 2 {
            assert!(event_t(&a, "touchdown").is_some());
            assert!(
                a.summary.steps < 25_000,
                "76-ft to the ground: {} steps",
                a.summary.steps
            );
        }
    }
}
