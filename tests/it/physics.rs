//! Physics of the model checked against laws and analytic limits: momentum balance in a
//! vacuum, terminal descent, the steady reefed shape, event location and convergence,
//! and the constraints.

use chutesim::config::{self, Source};
use chutesim::record::MemoryRecorder;
use chutesim::sim::{self, Outcome};
use std::path::Path;

const C23: &str = "configs/23ft-ribbon.toml";
const C76: &str = "configs/76ft-ribbon.toml";

fn run(file: &str, sets: &[&str]) -> (Outcome, MemoryRecorder) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (_, p) = config::load(Path::new(file), &sets).unwrap_or_else(|e| panic!("{e}"));
    let mut rec = MemoryRecorder::default();
    let out = sim::run(&p, &mut rec, None);
    (out, rec)
}

/// Time of the last disreef (0 with none).
fn last_disreef_t(out: &Outcome) -> f64 {
    out.summary
        .events
        .iter()
        .filter(|e| e.name() == "disreef")
        .map(|e| e.t_s)
        .fold(0.0, f64::max)
}

fn event_t(out: &Outcome, name: &str) -> Option<f64> {
    out.summary
        .events
        .iter()
        .find(|e| e.name() == name)
        .map(|e| e.t_s)
}

/// Largest relative change of the recorded axial momentum within one phase.
fn momentum_drift(rec: &MemoryRecorder, phase: u32) -> (f64, usize) {
    let p: Vec<f64> = rec
        .steps
        .iter()
        .filter(|o| o.state.phase == phase)
        .map(|o| o.derived.axial_momentum_kg_m_s)
        .collect();
    let p0 = p[0];
    let drift = p.iter().map(|x| ((x - p0) / p0).abs()).fold(0.0, f64::max);
    (drift, p.len())
}

#[test]
fn axial_momentum_is_conserved_in_a_vacuum_in_both_phases() {
    // No air, no gravity: only internal forces (lines, bag, mass flux out of the bag,
    // skirt/canopy mass exchange, radial constraints) act. The bag is ejected rearward
    // so that the lines strip in a vacuum. Phase II starts with all velocities equal to
    // the forebody's (the model's transition), so each phase is checked on its own.
    let (out, rec) = run(
        C23,
        &[
            "atmosphere.density=0",
            "environment.gravity=0",
            "deployment.velocity=100 m/s",
            "deployment.bag_ejection_velocity=40 m/s",
            "simulation.end_time=0.6 s",
        ],
    );
    assert!(
        event_t(&out, "full_extension").is_some(),
        "{:?}",
        out.summary.end_reason
    );
    let (d1, n1) = momentum_drift(&rec, 1);
    let (d2, n2) = momentum_drift(&rec, 2);
    assert!(n1 > 100 && n2 > 100, "{n1} {n2}");
    // The stripping mass flux and the stretched lines exchange momentum between bag and
    // forebody all through phase I.
    let strip_flux = rec
        .steps
        .iter()
        .map(|o| o.forces.bag_strip_flux_n.abs())
        .fold(0.0, f64::max);
    assert!(strip_flux > 1000.0, "strip flux {strip_flux}");
    let exchange = rec
        .steps
        .iter()
        .map(|o| o.coef.canopy_mass_flux_kg_s.abs())
        .fold(0.0, f64::max);
    assert!(exchange > 0.1, "canopy mass flux {exchange}");
    assert!(d1 < 1e-7, "phase I drift {d1}");
    assert!(d2 < 1e-7, "phase II drift {d2}");
}

#[test]
fn a_full_open_canopy_falling_vertically_reaches_the_speed_where_weight_equals_drag() {
    let (out, rec) = run(
        C23,
        &[
            "atmosphere.density=1.2 kg/m^3",
            "deployment.flight_path_angle=90 deg",
            "deployment.velocity=90 m/s",
            "reefing.stage=[]",
            "simulation.end_time=40 s",
            "simulation.after_full_open=30 s",
        ],
    );
    assert!(out.error.is_none(), "{:?}", out.error);
    let last = rec.steps.last().unwrap();
    let rho = 1.2;
    let g = 9.80665;
    // Weight of everything against the drag of canopy and forebody at the final shape.
    let weight = last.derived.total_mass_kg * g;
    let canopy =
        last.coef.drag_coefficient * std::f64::consts::PI * last.state.canopy_radius_m.powi(2);
    let v_terminal = (2.0 * weight / (rho * (canopy + 1.4 * 0.3048f64.powi(2)))).sqrt();
    let v = last.state.forebody_velocity_m_s;
    assert!(
        (v / v_terminal - 1.0).abs() < 0.005,
        "v {v} vs terminal {v_terminal}"
    );
    // And it got there from well above.
    assert!(90.0 / v_terminal > 2.0);
    // The summary's steady descent rate is that speed.
    let sd = out.summary.steady_descent.expect("a steady descent rate");
    assert!(
        (sd.rate_m_s / v - 1.0).abs() < 0.005,
        "steady descent rate {} vs final speed {v}",
        sd.rate_m_s
    );
}

use crate::common;
use common::MODEL_MD_RADIAL_FORCE as PAPER_FORM;

#[test]
fn the_steady_reefed_shape_satisfies_the_radial_equilibrium_identity() {
    // Constant dynamic pressure: a very heavy forebody, no gravity, constant density,
    // the reefing line never cut. Damping (an input) lets the elastic ringing die out.
    // The canopy's radial balance -T_c sin(theta_c) + F_R = 0 with its axial one
    // T_c cos(theta_c) = D gives k_R phi(theta_c) = tan(theta_c): phi = 2 sin cos
    // (MODEL.md: k_R = 1 / (2 cos^2)), phi = 2 e_c on the crown's area. The unsteady
    // pressure's two ratios are 1 in a steady state.
    let steady = [
        "forebody.mass=1e8 kg",
        "environment.gravity=0",
        "atmosphere.density=1.0 kg/m^3",
        "deployment.dynamic_pressure=20 kPa",
        "reefing.stage[0].cut_time=100 s",
        "reefing.stage[0].damping=200 N*s",
        "canopy.radials.damping=200 N*s",
        "lines.damping=200 N*s",
        "simulation.end_time=4 s",
    ];
    for form in [&[][..], &PAPER_FORM[..]] {
        let sets: Vec<&str> = steady.iter().chain(form).copied().collect();
        let owned: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let (_, p) = config::load(Path::new(C23), &owned).unwrap();
        let (out, rec) = run(C23, &sets);
        assert!(out.error.is_none(), "{:?}", out.error);
        let last = rec.steps.last().unwrap();
        assert_eq!(last.state.reef_stage, 1);
        assert!(
            last.forces.overinflation_multiplier == 0.0 && last.geom.overinflation_margin_rad > 0.0
        );
        let k_r = last.coef.radial_force_coefficient / last.coef.drag_coefficient;
        let theta = last.geom.canopy_angle_rad;
        let phi = match p.radial_force_area {
            chutesim::params::RadialForceArea::Paper => 2.0 * theta.sin() * theta.cos(),
            chutesim::params::RadialForceArea::Crown => 2.0 * p.crown_eccentricity,
        };
        assert!(
            (k_r * phi / theta.tan() - 1.0).abs() < 0.01,
            "{:?}: k_R phi {} vs tan(theta_c) {}",
            p.radial_force_area,
            k_r * phi,
            theta.tan()
        );
        assert!((last.coef.filling_pressure_ratio - 1.0).abs() < 1e-3);
        assert!((last.coef.acceleration_pressure_ratio - 1.0).abs() < 1e-3);
        // The shape is steady.
        assert!(last.state.canopy_radial_velocity_m_s.abs() < 1e-3);
    }
}

#[test]
fn event_times_converge_as_the_tolerance_tightens() {
    let names = [
        "strip_start",
        "cutter",
        "line_stretch",
        "canopy_release",
        "full_extension",
        "disreef",
        "full_open",
    ];
    let times: Vec<Vec<f64>> = ["1e-6", "1e-7", "1e-8", "1e-9"]
        .iter()
        .map(|rtol| {
            let (out, _) = run(
                C23,
                &[
                    &format!("integrator.rtol={rtol}"),
                    &format!("integrator.atol={rtol}"),
                ],
            );
            names
                .iter()
                .map(|n| event_t(&out, n).unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    for (i, n) in names.iter().enumerate() {
        let coarse = (times[0][i] - times[3][i]).abs();
        let fine = (times[2][i] - times[3][i]).abs();
        // Full open is the time of a flat maximum of R_c, ill-conditioned by nature: a
        // velocity error du gives a time error du / |dR_c''|.
        let bound = if *n == "full_open" { 1e-4 } else { 1e-6 };
        assert!(
            fine < bound,
            "{n}: {fine} s apart at rtol 1e-8 and 1e-9: {times:?}"
        );
        assert!(
            fine <= coarse + 2e-7,
            "{n}: no closer at rtol 1e-8 than at 1e-6: {times:?}"
        );
    }
}

#[test]
fn no_event_is_skipped_when_the_maximum_step_is_large() {
    let (fine, _) = run(C23, &[]);
    let (coarse, _) = run(C23, &["integrator.max_step=1 s"]);
    let names = |o: &Outcome| {
        o.summary
            .events
            .iter()
            .map(|e| e.name())
            .collect::<Vec<_>>()
    };
    // The same discrete events, in the same order, at nearly the same times.
    let a: Vec<_> = names(&fine)
        .into_iter()
        .filter(|n| *n != "member_over_range")
        .collect();
    let b: Vec<_> = names(&coarse)
        .into_iter()
        .filter(|n| *n != "member_over_range")
        .collect();
    assert_eq!(a, b);
    for n in [
        "cutter",
        "line_stretch",
        "full_extension",
        "disreef",
        "full_open",
    ] {
        let (x, y) = (event_t(&fine, n).unwrap(), event_t(&coarse, n).unwrap());
        assert!((x - y).abs() < 1e-4, "{n}: {x} vs {y}");
    }
}

#[test]
fn the_shape_constraints_hold() {
    for file in [C23, C76] {
        for q in ["300 psf", "1000 psf", "2500 psf"] {
            let set = format!("deployment.dynamic_pressure={q}");
            let sets: Vec<&str> = if file == C23 {
                vec![set.as_str()]
            } else {
                vec![]
            };
            let (out, rec) = run(file, &sets);
            assert!(out.error.is_none(), "{file} {q}: {:?}", out.error);
            let s = &out.summary;
            assert!(
                s.max_overinflation_violation_deg < 0.5,
                "{file} {q}: {}",
                s.max_overinflation_violation_deg
            );
            assert!(
                s.max_skirt_floor_violation_m < 1e-5,
                "{file} {q}: {}",
                s.max_skirt_floor_violation_m
            );
            assert!(
                s.max_crown_violation_m < 1e-5,
                "{file} {q}: {}",
                s.max_crown_violation_m
            );
            // Recomputed from the recorded geometry, independently of the summary.
            let worst = rec
                .steps
                .iter()
                .filter(|o| o.state.phase == 2)
                .map(|o| {
                    o.geom.canopy_angle_rad - o.geom.line_angle_rad - o.coef.overinflation_angle_rad
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                worst.to_degrees() > -0.5,
                "{file} {q}: {}",
                worst.to_degrees()
            );
            if file == C76 {
                break;
            }
        }
    }
}

#[test]
fn peak_loads_change_by_less_than_a_tenth_of_a_percent_when_the_tolerance_is_tightened() {
    for file in [C23, C76] {
        let (a, _) = run(file, &["integrator.rtol=1e-8", "integrator.atol=1e-9"]);
        let (b, _) = run(file, &["integrator.rtol=1e-9", "integrator.atol=1e-10"]);
        let peaks = |o: &Outcome| {
            let mut v = vec![o.summary.snatch.unwrap().peak_load_n];
            v.extend(o.summary.stages.iter().map(|s| s.peak_load_n));
            v
        };
        let (pa, pb) = (peaks(&a), peaks(&b));
        assert_eq!(pa.len(), pb.len());
        for (x, y) in pa.iter().zip(&pb) {
            assert!((x / y - 1.0).abs() < 1e-3, "{file}: {pa:?} vs {pb:?}");
        }
    }
}

#[test]
fn phase_one_gives_the_same_run_with_the_implicit_and_the_explicit_integrator() {
    // RODAS (L-stable, the default) at the input's tolerances and Dormand-Prince at a
    // tolerance 100x tighter are independent solutions: the snatch, the phase's events
    // and the state at full extension agree. At the same tolerance the explicit method
    // needs many times the steps on the stiff strip.
    for file in [C23, C76] {
        let (a, ra) = run(file, &["integrator.deployment_method=rodas4"]);
        let tight = ["integrator.rtol=1e-10", "integrator.atol=1e-10"];
        let (b, rt) = run(
            file,
            &["integrator.deployment_method=dopri5", tight[0], tight[1]],
        );
        let (_, rb) = run(file, &["integrator.deployment_method=dopri5"]);
        let (sa, sb) = (a.summary.snatch.unwrap(), b.summary.snatch.unwrap());
        assert!(
            (sa.peak_load_n / sb.peak_load_n - 1.0).abs() < 1e-5,
            "{file}: snatch {} vs {} N",
            sa.peak_load_n,
            sb.peak_load_n
        );
        assert!(
            (sa.t_s - sb.t_s).abs() < 1e-6,
            "{file}: {} vs {} s",
            sa.t_s,
            sb.t_s
        );
        for n in [
            "strip_start",
            "cutter",
            "line_stretch",
            "canopy_release",
            "full_extension",
        ] {
            let (ta, tb) = (event_t(&a, n).unwrap(), event_t(&b, n).unwrap());
            assert!((ta - tb).abs() < 1e-6, "{file}: {n} at {ta} vs {tb} s");
        }
        let t_ext = event_t(&a, "full_extension").unwrap();
        let at = |r: &MemoryRecorder| {
            let o = r.steps.iter().rfind(|o| o.state.t_s <= t_ext).unwrap();
            (o.state.forebody_velocity_m_s, o.state.altitude_m)
        };
        let ((va, ha), (vb, hb)) = (at(&ra), at(&rt));
        assert!(
            (va - vb).abs() < 1e-5 && (ha - hb).abs() < 1e-5,
            "{file}: {va} {ha} vs {vb} {hb}"
        );
        let phase1 = |r: &MemoryRecorder| r.steps.iter().filter(|o| o.state.t_s <= t_ext).count();
        assert!(
            phase1(&rb) > 5 * phase1(&ra),
            "{file}: {} explicit vs {} implicit phase I steps",
            phase1(&rb),
            phase1(&ra)
        );
    }
}

#[test]
fn runs_at_tight_tolerances_complete_through_the_density_jumps_of_the_strip() {
    // At rtol = atol = 1e-11 a step that straddles a jump of the stretched-out mass
    // density (a station) cannot meet the error test at any step size: within a mode the
    // right-hand side continues the current piece, so the step meets the station as an
    // event instead. High dynamic pressure and a short bag response time put the jump
    // at the snatch; the snatch agrees with the run at 1e-10.
    for (file, q) in [(C23, "3650 psf"), (C23, "4500 psf"), (C76, "600 psf")] {
        let q = format!("deployment.dynamic_pressure={q}");
        let base = [q.as_str(), "bag.response_time=0.001 s"];
        let snatch = |tol: &str| {
            let r = format!("integrator.rtol={tol}");
            let a = format!("integrator.atol={tol}");
            let (out, _) = run(file, &[base[0], base[1], &r, &a]);
            assert!(out.error.is_none(), "{file} {q} at {tol}: {:?}", out.error);
            out.summary.snatch.unwrap().peak_load_n
        };
        let (fine, finer) = (snatch("1e-10"), snatch("1e-11"));
        assert!(
            (fine / finer - 1.0).abs() < 1e-6,
            "{file} {q}: {fine} vs {finer} N"
        );
    }
}

#[test]
fn the_23ft_input_reproduces_the_reported_anchors() {
    let src = Source::from_file(Path::new(C23)).unwrap();
    let rows = chutesim::calibrate::run(&src).unwrap();
    assert!(rows.len() >= 7);
    for r in &rows {
        assert!(
            r.pass,
            "{}: model {} outside [{}, {}]",
            r.name, r.model, r.lo, r.hi
        );
    }
}

#[test]
fn peak_snatch_rises_with_dynamic_pressure_and_bag_response_time() {
    // The shape of the paper's Fig. 6.
    let qs = ["300 psf", "1000 psf", "1800 psf", "2500 psf"];
    let taus = ["0 s", "0.006 s", "0.011 s", "0.018 s"];
    let mut grid = vec![];
    for tau in taus {
        let row: Vec<f64> = qs
            .iter()
            .map(|q| {
                let (o, _) = run(
                    C23,
                    &[
                        &format!("deployment.dynamic_pressure={q}"),
                        &format!("bag.response_time={tau}"),
                        "simulation.end_time=1.5 s",
                    ],
                );
                o.summary.snatch.unwrap().deceleration_g
            })
            .collect();
        grid.push(row);
    }
    for row in &grid {
        assert!(
            row.windows(2).all(|w| w[1] > w[0]),
            "not rising with q: {grid:?}"
        );
    }
    for j in 0..qs.len() {
        assert!(
            grid.windows(2).all(|w| w[1][j] >= w[0][j] * 0.999),
            "not rising with tau: {grid:?}"
        );
    }
}

#[test]
fn the_less_porous_76ft_canopy_inflates_faster_after_disreef() {
    // Largest rate of R_c/R_0 after the last disreef, in nondimensional time t V / D_0.
    let rate = |file: &str| {
        let (o, rec) = run(file, &[]);
        let t_dis = last_disreef_t(&o);
        let mut best: f64 = 0.0;
        for o in rec.steps.iter().filter(|o| o.state.t_s > t_dis) {
            let r0 = o.state.canopy_radius_m / o.geom.canopy_radius_ratio;
            let v = o.state.forebody_velocity_m_s;
            let dimless = o.state.canopy_radial_velocity_m_s / r0 * (2.0 * r0) / v;
            best = best.max(dimless);
        }
        best
    };
    let (r23, r76) = (rate(C23), rate(C76));
    assert!(r76 > 1.2 * r23, "76-ft {r76} vs 23-ft {r23}");
}

/// Fractions of the steps, from `settle_s` after the first time each member goes taut in
/// a stage to the end of that stage, on which it is slack: (reefing line per reefed
/// stage, suspension lines per stage).
fn slack_fractions(rec: &MemoryRecorder, settle_s: f64) -> (Vec<f64>, Vec<f64>) {
    let stages = rec
        .steps
        .iter()
        .filter(|o| o.state.phase == 2)
        .map(|o| o.state.reef_stage)
        .max()
        .unwrap_or(0);
    let frac = |stage: u32, taut: &dyn Fn(&chutesim::model::Outputs) -> bool| {
        let steps: Vec<&chutesim::model::Outputs> = rec
            .steps
            .iter()
            .filter(|o| o.state.phase == 2 && o.state.reef_stage == stage)
            .collect();
        let Some(first) = steps.iter().find(|o| taut(o)).map(|o| o.state.t_s) else {
            return 1.0;
        };
        let s: Vec<bool> = steps
            .iter()
            .filter(|o| o.state.t_s >= first + settle_s)
            .map(|o| taut(o))
            .collect();
        s.iter().filter(|t| !**t).count() as f64 / s.len().max(1) as f64
    };
    let reef = (1..stages)
        .map(|k| frac(k, &|o| o.forces.reef_hoop_tension_n > 0.0))
        .collect();
    let lines = (1..=stages)
        .map(|k| frac(k, &|o| o.forces.line_tension_n > 0.0))
        .collect();
    (reef, lines)
}

#[test]
fn reefing_lines_and_suspension_lines_stay_taut_once_loaded() {
    // With members that lose energy on unloading (energy_return in the shipped inputs),
    // the suspension lines stay taut through every stage of both inputs, and the 23-ft
    // reefing line, once the skirt's arrival at it has settled (it arrives at ~13 m/s and
    // rebounds twice, each time with the restitution of its hysteresis, within 0.05 s),
    // stays taut until its disreef. Without the loss it is slack on more than half of
    // the reefed stage's steps.
    for file in ["configs/23ft-ribbon.toml", "configs/76ft-ribbon.toml"] {
        let (out, rec) = run(file, &[]);
        assert!(out.error.is_none());
        let (_, lines) = slack_fractions(&rec, 0.0);
        assert!(
            lines.iter().all(|&f| f == 0.0),
            "{file}: suspension lines slack {lines:?}"
        );
    }
    let (_, rec) = run("configs/23ft-ribbon.toml", &[]);
    let (reef, _) = slack_fractions(&rec, 0.1);
    assert_eq!(reef, vec![0.0], "reefing line slack after its arrival");
    // In MODEL.md's form (steady radial pressure: nothing else damps the radial
    // motion), the members' loss alone keeps the line taut; elastic members ring.
    let (_, paper) = run("configs/23ft-ribbon.toml", &PAPER_FORM);
    let (reef, _) = slack_fractions(&paper, 0.1);
    assert_eq!(reef, vec![0.0], "MODEL.md's form: reefing line slack");
    let elastic: Vec<&str> = PAPER_FORM
        .iter()
        .copied()
        .chain([
            "lines.energy_return=1",
            "canopy.radials.energy_return=1",
            "reefing.stage[0].energy_return=1",
        ])
        .collect();
    let (_, elastic) = run("configs/23ft-ribbon.toml", &elastic);
    let (reef, _) = slack_fractions(&elastic, 0.1);
    assert!(
        reef[0] > 0.3,
        "elastic members: reefing line slack on {:.0} %",
        100.0 * reef[0]
    );
}

/// Slack intervals (s) of the reefing line of `stage` (1-based) after it first goes
/// taut, and how long it is taut at the end of the stage.
fn reef_slack_intervals(rec: &MemoryRecorder, stage: u32) -> (Vec<f64>, f64) {
    let steps: Vec<_> = rec
        .steps
        .iter()
        .filter(|o| o.state.phase == 2 && o.state.reef_stage == stage)
        .collect();
    let mut gaps = vec![];
    let (mut seen_taut, mut slack_from, mut taut_from) = (false, None, None);
    for o in &steps {
        let (t, taut) = (o.state.t_s, o.forces.reef_hoop_tension_n > 0.0);
        match (taut, seen_taut) {
            (true, _) => {
                if let Some(t0) = slack_from.take() {
                    gaps.push(t - t0);
                }
                taut_from.get_or_insert(t);
                seen_taut = true;
            }
            (false, true) => {
                slack_from.get_or_insert(t);
                taut_from = None;
            }
            (false, false) => {}
        }
    }
    let end = steps.last().map_or(0.0, |o| o.state.t_s);
    (gaps, taut_from.map_or(0.0, |t0| end - t0))
}

#[test]
fn a_reefing_line_settles_onto_its_skirt_and_ends_its_stage_taut() {
    // The skirt arrives at its reefing line at speed and may rebound; with the members'
    // loss the rebounds die out - each slack interval shorter than the one before - and
    // the line is taut through the end of its stage. (A ringing line, as with elastic
    // members in MODEL.md's form, is slack again and again for about the same time.)
    for file in [C23, C76] {
        let (out, rec) = run(file, &[]);
        assert!(out.error.is_none());
        let (_, p) = config::load(Path::new(file), &[]).unwrap();
        for stage in 1..=p.stages.len() as u32 {
            let (gaps, taut_at_end) = reef_slack_intervals(&rec, stage);
            assert!(
                gaps.len() <= 6,
                "{file} stage {stage}: {} rebounds",
                gaps.len()
            );
            for w in gaps.windows(2) {
                assert!(w[1] < w[0], "{file} stage {stage}: rebounds {gaps:?}");
            }
            assert!(
                taut_at_end > 0.1,
                "{file} stage {stage}: taut for the last {taut_at_end} s only ({gaps:?})"
            );
        }
    }
}

#[test]
fn a_cut_time_before_full_extension_disreefs_there_with_a_warning() {
    // 0 s after line stretch: the reefing line is cut before the canopy is out.
    let (out, rec) = run(
        "configs/23ft-ribbon.toml",
        &["reefing.stage[0].cut_time=0 s"],
    );
    assert!(out.error.is_none(), "{:?}", out.error);
    let ext = event_t(&out, "full_extension").unwrap();
    let d = out
        .summary
        .events
        .iter()
        .find(|e| e.name() == "disreef")
        .unwrap();
    assert_eq!(d.t_s, ext);
    assert_eq!(d.severity(), chutesim::events::Severity::Warning);
    let ls = out.summary.line_stretch_t_s.unwrap();
    assert!((d.values["scheduled_t_s"] - ls).abs() < 1e-12);
    assert!((d.values["late_by_s"] - (ext - ls)).abs() < 1e-12);
    // Phase II starts full open: time never runs backwards.
    assert!(rec
        .steps
        .windows(2)
        .all(|w| w[1].state.t_s >= w[0].state.t_s));
    assert!(rec
        .steps
        .iter()
        .filter(|o| o.state.phase == 2)
        .all(|o| o.state.reef_stage == 2));
}

#[test]
fn phase_one_line_slack_and_taut_are_located_also_while_the_bag_is_locked() {
    // A long bag response time: bag and packed canopy bounce on the stretched lines.
    let (out, rec) = run("configs/23ft-ribbon.toml", &["bag.response_time=0.05 s"]);
    assert!(out.error.is_none());
    let p1: Vec<_> = rec.steps.iter().filter(|o| o.state.phase == 1).collect();
    let mut changes = 0;
    for w in p1.windows(2) {
        // A change between slack and taut ends a step at zero strain (located to the
        // event tolerance, 1e-7 s at strain rates of ~10 /s).
        let (a, b) = (w[0].geom.line_strain, w[1].geom.line_strain);
        if (a > 0.0) != (b > 0.0) {
            assert!(
                a.abs() < 1e-6 || b.abs() < 1e-6,
                "the lines changed between slack and taut inside a step: {a} -> {b} at {}",
                w[1].state.t_s
            );
            changes += 1;
        }
    }
    assert!(
        changes >= 2,
        "expected the lines to go slack and taut again, found {changes} crossings"
    );
}

#[test]
fn full_open_is_the_first_maximum_of_the_canopy_radius_also_through_an_engagement() {
    for file in ["configs/23ft-ribbon.toml", "configs/76ft-ribbon.toml"] {
        let (out, rec) = run(file, &[]);
        let t_fo = event_t(&out, "full_open").unwrap();
        let t_dis = last_disreef_t(&out);
        let rc = |o: &chutesim::model::Outputs| o.state.canopy_radius_m;
        let at = rec
            .steps
            .iter()
            .find(|o| o.state.t_s == t_fo)
            .expect("a step at full open");
        let before = rec
            .steps
            .iter()
            .filter(|o| o.state.t_s > t_dis && o.state.t_s < t_fo);
        assert!(
            before.clone().all(|o| rc(o) <= rc(at) * (1.0 + 1e-9)),
            "{file}"
        );
        // Growing just before: it is a maximum reached, not a plateau entered long ago.
        let last = before.last().unwrap();
        assert!(last.state.canopy_radial_velocity_m_s > 0.0, "{file}");
        let after = rec
            .steps
            .iter()
            .filter(|o| o.state.t_s > t_fo && o.state.t_s < t_fo + 0.02);
        assert!(
            after.clone().all(|o| rc(o) <= rc(at) * (1.0 + 1e-9)),
            "{file}"
        );
    }
}

#[test]
fn phase_two_masses_follow_the_chosen_distribution() {
    // 23-ft: cloth 15 lb, radials 30.8 lb, skirt hardware 12 lb, taper 0.25, gore 10.71 ft,
    // skirt width 0.6 ft, lines 68.4 lb; modified average with 2/3 of the cloth in the
    // 2 ft after the skirt band.
    let lb = 0.45359237;
    let ft = 0.3048;
    let (cloth, radial, skirt, taper) = (15.0 * lb, 30.8 * lb, 12.0 * lb, 0.25);
    let (gore, w, ls, lines) = (10.71 * ft, 0.6 * ft, 2.0 * ft, 68.4 * lb);
    // Mass from the skirt to arc length x, of each kind, computed here from its definition.
    let taper_mass = |a: f64, b: f64, m: f64, x: f64| {
        // Density d at a falling linearly to taper*d at b, total m.
        let d = 2.0 * m / ((b - a) * (1.0 + taper));
        let s = (x.clamp(a, b) - a) / (b - a);
        d * (b - a) * (s - 0.5 * (1.0 - taper) * s * s)
    };
    let flat_mass = |a: f64, b: f64, m: f64, x: f64| m * (x.clamp(a, b) - a) / (b - a);
    let kinds: [(&str, Vec<&str>, Box<dyn Fn(f64) -> f64>); 3] = [
        (
            "average",
            vec![],
            Box::new(move |x| flat_mass(0.0, w, skirt, x) + taper_mass(w, gore, cloth, x)),
        ),
        (
            "modified_average",
            vec![
                "canopy.mass_distribution.kind=modified_average",
                "canopy.mass_distribution.stick_length=2 ft",
            ],
            Box::new(move |x| {
                flat_mass(0.0, w, skirt, x)
                    + flat_mass(w, w + ls, 2.0 / 3.0 * cloth, x)
                    + taper_mass(w + ls, gore, cloth / 3.0, x)
            }),
        ),
        (
            "gross_average",
            vec!["canopy.mass_distribution.kind=gross_average"],
            Box::new(move |x| taper_mass(0.0, gore, cloth + skirt, x)),
        ),
    ];
    for (kind, sets, mass_to) in kinds.iter() {
        let (out, rec) = run("configs/23ft-ribbon.toml", sets);
        assert!(out.error.is_none(), "{kind}: {:?}", out.error);
        let mut crossed = false;
        for o in rec.steps.iter().filter(|o| o.state.phase == 2) {
            let l_u = o.geom.uninflated_arc_m;
            let want = 0.5 * lines + mass_to(l_u) + radial * l_u / gore;
            let got = o.coef.skirt_mass_kg;
            // The step that ends where L_u leaves its interval of the distribution may end
            // a little past the breakpoint (the crossing is located in time to the event
            // tolerance), on the interval's own piece continued: off by the density's jump
            // times that overshoot.
            let overshoot = [w, w + ls]
                .iter()
                .map(|&b| {
                    let d = 1e-7;
                    let jump = (mass_to(b + d) - 2.0 * mass_to(b) + mass_to(b - d)) / d;
                    let dist = (l_u - b).abs();
                    if dist < 1e-6 {
                        jump.abs() * dist
                    } else {
                        0.0
                    }
                })
                .fold(0.0, f64::max);
            assert!(
                (got - want).abs() < 1e-9 * want + overshoot,
                "{kind}: m_s {got} vs {want} at L_u {l_u}"
            );
            let total = 0.5 * lines + cloth + radial + skirt;
            assert!((o.coef.skirt_mass_kg + o.coef.canopy_mass_kg - total).abs() < 1e-9 * total);
            crossed |= (l_u - (w + ls)).abs() < 1e-6;
        }
        if *kind == "modified_average" {
            // The density jumps at the end of the stick length: L_u stops there.
            assert!(crossed, "no step ends where L_u crosses w + L_stick");
        }
    }
}

/// Checks every equation of motion of every recorded step: the recorded force terms sum
/// to mass x recorded acceleration; at a velocity jump (two steps at one time), the
/// recorded impulse equals inertia x the jump of the velocity.
fn equations_close(file: &str, sets: &[&str]) -> usize {
    let (out, rec) = run(file, sets);
    assert!(out.error.is_none(), "{file}: {:?}", out.error);
    let close = |what: &str, t: f64, terms: &[f64], ma: f64| {
        let scale = terms.iter().fold(ma.abs(), |m, x| m.max(x.abs())).max(1e-9);
        let sum: f64 = terms.iter().sum();
        assert!(
            (sum - ma).abs() <= 1e-9 * scale,
            "{file}: {what} at {t}: terms sum to {sum}, m a = {ma}"
        );
    };
    for o in &rec.steps {
        let (f, k, d, s, t) = (&o.forces, &o.coef, &o.derived, &o.state, o.state.t_s);
        let fore = [f.forebody_gravity_n, f.forebody_drag_n, f.forebody_line_n];
        close(
            "forebody",
            t,
            &fore,
            k.forebody_mass_kg * d.forebody_acceleration_m_s2,
        );
        let m_total = d.total_mass_kg
            + if s.phase == 2 {
                k.added_mass_axial_kg
            } else {
                0.0
            };
        let path = m_total * s.forebody_velocity_m_s * d.flight_path_angle_rate_rad_s;
        close("flight path", t, &[f.path_gravity_n], path);
        if s.phase == 1 {
            let bag = [
                f.bag_gravity_n,
                f.bag_pilot_drag_n,
                f.bag_line_n,
                f.bag_strip_flux_n,
            ];
            close("bag", t, &bag, k.bag_mass_kg * d.bag_acceleration_m_s2);
            continue;
        }
        let sk = [
            f.skirt_canopy_n,
            f.skirt_line_n,
            f.skirt_gravity_n,
            f.skirt_mass_flux_n,
        ];
        close(
            "skirt axial",
            t,
            &sk,
            k.skirt_mass_kg * d.skirt_acceleration_m_s2,
        );
        let skr = [
            f.skirt_radial_canopy_n,
            f.skirt_radial_line_n,
            f.skirt_radial_reef_n,
            f.skirt_radial_mass_flux_n,
            f.skirt_radial_added_mass_rate_n,
            f.skirt_radial_constraint_n,
        ];
        let m_rs = k.skirt_mass_kg + k.added_mass_skirt_radial_kg;
        close(
            "skirt radial",
            t,
            &skr,
            m_rs * d.skirt_radial_acceleration_m_s2,
        );
        let c = [
            f.canopy_tension_n,
            f.canopy_drag_n,
            f.canopy_gravity_n,
            f.canopy_added_mass_rate_n,
        ];
        let m_xc = k.canopy_mass_kg + k.added_mass_axial_kg;
        close("canopy axial", t, &c, m_xc * d.canopy_acceleration_m_s2);
        let cr = [
            f.canopy_radial_tension_n,
            f.canopy_radial_added_mass_rate_n,
            f.canopy_radial_aero_n,
            f.canopy_radial_constraint_n,
        ];
        let m_rc = k.canopy_mass_kg + k.added_mass_canopy_radial_kg;
        close(
            "canopy radial",
            t,
            &cr,
            m_rc * d.canopy_radial_acceleration_m_s2,
        );
    }
    // Impulses: a recorded pair at one time is the state before and after a jump.
    let mut jumps = 0;
    for w in rec.steps.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if a.state.t_s != b.state.t_s || b.state.phase != 2 {
            assert_eq!(b.forces.skirt_radial_impulse_n_s, 0.0);
            assert_eq!(b.forces.canopy_radial_impulse_n_s, 0.0);
            continue;
        }
        jumps += 1;
        let (k, fb) = (&b.coef, &b.forces);
        let m_rs = k.skirt_mass_kg + k.added_mass_skirt_radial_kg;
        let m_rc = k.canopy_mass_kg + k.added_mass_canopy_radial_kg;
        let du_s = b.state.skirt_radial_velocity_m_s - a.state.skirt_radial_velocity_m_s;
        let du_c = b.state.canopy_radial_velocity_m_s - a.state.canopy_radial_velocity_m_s;
        let j = (m_rs * du_s, m_rc * du_c);
        let sc = j.0.abs().max(j.1.abs());
        assert!(
            sc > 0.0,
            "{file}: a recorded jump at {} with no velocity change",
            b.state.t_s
        );
        assert!((fb.skirt_radial_impulse_n_s - j.0).abs() <= 1e-9 * sc);
        assert!((fb.canopy_radial_impulse_n_s - j.1).abs() <= 1e-9 * sc);
        // The axial velocities and every position are continuous.
        assert_eq!(a.state.skirt_velocity_m_s, b.state.skirt_velocity_m_s);
        assert_eq!(a.state.canopy_velocity_m_s, b.state.canopy_velocity_m_s);
        assert_eq!(a.state.canopy_radius_m, b.state.canopy_radius_m);
    }
    jumps
}

#[test]
fn every_equation_of_motion_closes_on_the_recorded_terms_with_the_impulses_at_jumps() {
    let mut jumps = 0;
    for file in ["configs/23ft-ribbon.toml", "configs/76ft-ribbon.toml"] {
        jumps += equations_close(file, &[]);
    }
    // The constraints engage with the state moving into them at least once.
    assert!(jumps > 0, "no velocity jump in either input");
}

#[test]
fn a_deployment_flown_upward_ends_where_the_forebody_comes_to_rest() {
    // Straight up, weight and drag take the speed out: the model's equations are along
    // the flight path, so the run ends at the located zero of v_f (apogee) - in phase II
    // for the 76-ft at its 200 psf, still stripping (phase I) for the 23-ft at 20 psf -
    // with no error, and nothing is recorded past it (before, the 23-ft case flew on
    // backwards to its end time and the 76-ft one failed on the step size).
    for (file, sets, phase) in [
        (C76, vec!["deployment.flight_path_angle=\"-90 deg\""], 2),
        (
            C23,
            vec![
                "deployment.flight_path_angle=\"-90 deg\"",
                "deployment.dynamic_pressure=\"20 psf\"",
            ],
            1,
        ),
    ] {
        let (out, rec) = run(file, &sets);
        assert!(out.error.is_none(), "{file}: {:?}", out.error);
        assert!(
            out.summary.end_reason.starts_with("apogee"),
            "{file}: {}",
            out.summary.end_reason
        );
        let last = rec.steps.last().expect("steps");
        assert_eq!(last.state.phase, phase, "{file}");
        // Located to the event tolerance (1e-9 s) at a deceleration of about 1 g.
        assert!(
            last.state.forebody_velocity_m_s.abs() < 1e-6,
            "{file}: v_f = {}",
            last.state.forebody_velocity_m_s
        );
        let n = rec.steps.len();
        assert!(
            rec.steps[..n - 1]
                .iter()
                .all(|o| o.state.forebody_velocity_m_s > 0.0),
            "{file}: a step before the end has v_f <= 0"
        );
    }
}

#[test]
fn a_run_that_ends_in_phase_one_after_line_stretch_reports_its_snatch() {
    // The same trajectory up to the end: a run cut between the snatch and full extension
    // has the whole run's snatch (time and load); one cut before line stretch has none.
    let (full, _) = run(C23, &[]);
    let snatch = full.summary.snatch.as_ref().expect("snatch");
    let (ext, stretch) = (
        full.summary.full_extension_t_s.expect("full extension"),
        full.summary.line_stretch_t_s.expect("line stretch"),
    );
    assert!(snatch.t_s > stretch && snatch.t_s < ext);
    let cut = format!("simulation.end_time=\"{} s\"", 0.5 * (snatch.t_s + ext));
    let (out, _) = run(C23, &[&cut]);
    assert!(out.summary.full_extension_t_s.is_none());
    let s = out.summary.snatch.as_ref().expect("snatch of the cut run");
    // (The steps after the peak may be cut differently: equal to the tolerance.)
    assert!(
        (s.t_s - snatch.t_s).abs() < 1e-6,
        "{} vs {}",
        s.t_s,
        snatch.t_s
    );
    assert!((s.peak_load_n / snatch.peak_load_n - 1.0).abs() < 1e-6);
    let early = format!("simulation.end_time=\"{} s\"", 0.9 * stretch);
    let (out, _) = run(C23, &[&early]);
    assert!(out.summary.snatch.is_none());
}
