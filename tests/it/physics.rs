//! Physics of the model checked against laws and analytic limits: momentum balance in a
//! vacuum, terminal descent, the steady reefed shape, event location and convergence,
//! and the constraints.

use chutesim::config::{self, Source};
use chutesim::record::MemoryRecorder;
use chutesim::sim::{self, Outcome};
use std::path::Path;

pub(crate) const C23: &str = "configs/23ft-ribbon.toml";
pub(crate) const C76: &str = "configs/76ft-ribbon.toml";

pub(crate) fn run(file: &str, sets: &[&str]) -> (Outcome, MemoryRecorder) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (_, p) = config::load(Path::new(file), &sets).unwrap_or_else(|e| panic!("{e}"));
    let mut rec = MemoryRecorder::default();
    let out = sim::run(&p, &mut rec, None);
    (out, rec)
}

/// Time of the last disreef (0 with none).
pub(crate) fn last_disreef_t(out: &Outcome) -> f64 {
    out.summary
        .events
        .iter()
        .filter(|e| e.name() == "disreef")
        .map(|e| e.t_s)
        .fold(0.0, f64::max)
}

pub(crate) fn event_t(out: &Outcome, name: &str) -> Option<f64> {
    out.summary
        .events
        .iter()
        .find(|e| e.name() == name)
        .map(|e| e.t_s)
}

/// Largest relative change of the recorded axial momentum within one phase.
pub(crate) fn momentum_drift(rec: &MemoryRecorder, phase: u32) -> (f64, usize) {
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
        .filter(|n| *n != "member_over_range" && *n != "integrator_switch")
        .collect();
    let b: Vec<_> = names(&coarse)
        .into_iter()
        .filter(|n| *n != "member_over_range" && *n != "integrator_switch")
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
