//! The steady full-open shape (docs/full-open.md): equation (1) solved here from its
//! derivation, against `chutesim check`'s solver and against a long steady descent of
//! the simulator; and the conditioning of the two radial-force forms.

use chutesim::config;
use chutesim::crown;
use chutesim::params::{Params, RadialForceArea};
use std::path::Path;

fn params(file: &str, sets: &[&str]) -> Params {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    config::load(Path::new(file), &sets).unwrap().1
}

/// Bisection for a sign change of `f` on [a, b].
fn root(mut a: f64, mut b: f64, f: impl Fn(f64) -> f64) -> Option<f64> {
    let fa = f(a);
    if fa.signum() == f(b).signum() {
        return None;
    }
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if f(m).signum() == fa.signum() {
            a = m;
        } else {
            b = m;
        }
    }
    Some(0.5 * (a + b))
}

/// D_p / D_0 from equation (1) of docs/full-open.md with the geometric closure
/// R_c = L_lines sin(theta_l) + L_u(R_c) sin(theta_c), theta_l = theta_c - theta_r.
fn equation_1(p: &Params) -> Option<f64> {
    let lam = p.porosity;
    let k = p.kr_line.at(lam);
    let th_r = p.theta_r_line.at(lam).max(0.0);
    let ll = p.line_length_m;
    let g0 = p.gravity_m_s2;
    let l_u =
        |rc: f64| p.gore_length_m - crown::arc(p.crown_eccentricity, p.vent_radius_m, rc).length_m;
    let theta_at = |rc: f64| -> Option<f64> {
        let lu = l_u(rc);
        let m_s = 0.5 * p.line_mass_kg + p.canopy_mass.mass_to(lu);
        let m_c = p.canopy_mass.total() - p.canopy_mass.mass_to(lu);
        let w = (p.forebody_mass_kg + 0.5 * p.line_mass_kg + m_s + m_c) * g0;
        let (wc, ws) = (m_c * g0 / w, m_s * g0 / w);
        let f = |th: f64| {
            let tl = th - th_r;
            let (a, b) = (th.cos() / lu, tl.cos() / ll);
            let phi = match p.radial_force_area {
                RadialForceArea::Crown => 2.0 * p.crown_eccentricity,
                RadialForceArea::Paper => 2.0 * th.sin() * th.cos(),
            };
            (a + b) * k * phi - (b * (1.0 - wc) * th.tan() + a * (1.0 - wc - ws) * tl.tan())
        };
        root(th_r + 1e-6, 1.4, f)
    };
    let rc_max = crown::radius_for_arc(
        p.crown_eccentricity,
        p.vent_radius_m,
        p.gore_length_m - p.min_uninflated_length_m,
    );
    let rc = root(p.vent_radius_m * 1.01, rc_max, |rc| match theta_at(rc) {
        Some(th) => rc - (ll * (th - th_r).sin() + l_u(rc) * th.sin()),
        None => f64::NAN,
    })?;
    Some(rc / p.nominal_radius_m())
}

use crate::common;
use common::MODEL_MD_RADIAL_FORCE as PAPER;
const C23: &str = "configs/23ft-ribbon.toml";
const C76: &str = "configs/76ft-ribbon.toml";

#[test]
fn equation_1_agrees_with_check_for_both_forms_canopies_and_porosities() {
    for file in [C23, C76] {
        for porosity in ["12 %", "20 %", "28 %"] {
            let por = format!("canopy.porosity={porosity}");
            for form in [&[][..], &PAPER[..]] {
                let mut sets = vec![por.as_str()];
                sets.extend_from_slice(form);
                let p = params(file, &sets);
                let Some(want) = equation_1(&p) else { continue };
                let got = chutesim::check::full_open_shape(&p).unwrap();
                if got.on_crown_limit {
                    // No interior equilibrium: equation (1) has none below the limit either.
                    assert!(want > got.dp_d0 - 1e-3, "{file} {sets:?}");
                    continue;
                }
                assert!(
                    (got.dp_d0 - want).abs() < 1e-4,
                    "{file} {sets:?}: check {} vs equation (1) {want}",
                    got.dp_d0
                );
            }
        }
    }
}

#[test]
fn a_long_steady_descent_ends_in_the_derived_shape() {
    // Vertical descent for 40 s with the shipped form (crown area, unsteady pressure,
    // whose ratios are 1 once steady): the run settles on the steady shape. The members
    // are strained in the run (unstrained in the equilibrium), which moves D_p/D_0 by
    // about 0.01.
    for file in [C23, C76] {
        for porosity in ["12 %", "20 %", "28 %"] {
            let por = format!("canopy.porosity={porosity}");
            let p = params(
                file,
                &[
                    &por,
                    "simulation.end_time=40 s",
                    "simulation.after_full_open=40 s",
                    "deployment.flight_path_angle=90 deg",
                ],
            );
            assert_eq!(p.radial_force_area, RadialForceArea::Crown);
            let want = equation_1(&p).unwrap();
            let out = chutesim::sim::run(&p, &mut chutesim::record::NullRecorder, None);
            assert!(out.error.is_none(), "{file} {porosity}: {:?}", out.error);
            let got = out.summary.end_dp_d0.unwrap();
            assert!(
                (got - want).abs() < 0.015,
                "{file} {porosity}: run {got} vs equation (1) {want}"
            );
        }
    }
}

/// `canopy.coefficients.radial_ratio` scaled by `x` from the file's line.
fn scaled_kr(p: &Params, x: f64) -> String {
    let (a, b) = (p.kr_line.at(0.1), p.kr_line.at(0.4));
    format!(
        "canopy.coefficients.radial_ratio=[[0.1, {}], [0.4, {}]]",
        a * x,
        b * x
    )
}

#[test]
fn the_crown_form_is_well_conditioned_and_the_papers_is_not() {
    // +-5 % on k_R moves the steady D_p/D_0 by at most 0.03 in the shipped (crown)
    // form, over the porosities of the lines' range, for both canopies; in MODEL.md's
    // form +5 % moves it by more.
    for file in [C23, C76] {
        for porosity in ["12 %", "20 %", "28 %"] {
            let por = format!("canopy.porosity={porosity}");
            let base = params(file, &[&por]);
            let dp = |x: f64| {
                chutesim::check::full_open_shape(&params(file, &[&por, &scaled_kr(&base, x)]))
                    .unwrap()
                    .dp_d0
            };
            let (lo, mid, hi) = (dp(0.95), dp(1.0), dp(1.05));
            assert!(
                (hi - mid).abs() <= 0.03 && (mid - lo).abs() <= 0.03,
                "{file} {porosity}: crown {lo} / {mid} / {hi}"
            );
            assert!(
                (0.60..0.75).contains(&mid),
                "{file} {porosity}: crown {mid}"
            );
        }
    }
    let p = params(C23, &PAPER);
    let a = chutesim::check::full_open_shape(&p).unwrap().dp_d0;
    let mut up = PAPER.to_vec();
    let k = scaled_kr(&p, 1.05);
    up.push(&k);
    let b = chutesim::check::full_open_shape(&params(C23, &up))
        .unwrap()
        .dp_d0;
    assert!((b - a).abs() > 0.03, "paper form: {a} -> {b}");
}

#[test]
fn both_inputs_carry_one_set_of_porosity_lines_and_open_below_the_crown_limit() {
    let (p23, p76) = (params(C23, &[]), params(C76, &[]));
    // The same lines, as in the paper (Figs 14, 15, 17), over the whole porosity range.
    for lam in [0.0, 0.1, 0.16, 0.2, 0.23, 0.3, 0.4, 0.6] {
        assert_eq!(p23.cd_line.at(lam), p76.cd_line.at(lam), "C_D at {lam}");
        assert_eq!(p23.kr_line.at(lam), p76.kr_line.at(lam), "k_R at {lam}");
        assert_eq!(
            p23.theta_r_line.at(lam),
            p76.theta_r_line.at(lam),
            "theta_r at {lam}"
        );
    }
    assert_eq!(p23.radial_force_area, p76.radial_force_area);
    assert_eq!(p23.radial_pressure, p76.radial_pressure);
    for (file, p) in [(C23, &p23), (C76, &p76)] {
        let steady = chutesim::check::full_open_shape(p).unwrap();
        assert!(
            (0.65..=0.72).contains(&steady.dp_d0) && !steady.on_crown_limit,
            "{file}: steady D_p/D_0 {}",
            steady.dp_d0
        );
        // The crown limit: R_c where the uninflated length is its minimum.
        let rc_max = crown::radius_for_arc(
            p.crown_eccentricity,
            p.vent_radius_m,
            p.gore_length_m - p.min_uninflated_length_m,
        );
        let limit = rc_max / p.nominal_radius_m();
        let out = chutesim::sim::run(p, &mut chutesim::record::NullRecorder, None);
        assert!(out.error.is_none());
        let first = out.summary.full_open_dp_d0.unwrap();
        // Below the limit by more than the engagement's slack, and the limit never
        // engaged; over-inflated above the steady shape (the paper: slightly).
        assert!(
            first < limit - 0.005,
            "{file}: first maximum {first}, limit {limit}"
        );
        assert!(first > steady.dp_d0, "{file}: first maximum {first}");
        assert!(
            !out.summary
                .events
                .iter()
                .any(|e| e.name() == "constraint_engaged" && e.detail.contains("crown limit")),
            "{file}: the crown limit engaged"
        );
    }
}
