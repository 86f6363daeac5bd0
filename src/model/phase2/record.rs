//! Phase II's outputs at one evaluation: the state, every force term of every equation,
//! the coefficients, the geometry and the derived signals (the schema's fields, in its
//! order), and the solver's view of the step (its guards). Only an evaluation with
//! outputs calls it.

use super::super::elementary::angle;
use super::super::Outputs;
use super::mode::Constrained;
use super::terms::{Aero, Coefficients, Equations, Frustum, Lines, Masses, Reef};
use super::{
    Guards, Mode, Solver, C_CROWN, C_FLOOR, C_OVER, GAM, H, R, RC, RS, SC, SF, SS, UC, US, VC, VF,
    VS, Y,
};
use crate::atmosphere::Air;
use crate::params::Params;
use crate::units::G0;

/// One evaluation's parts, as `compute_with` made them.
pub(super) struct Evaluation<'a> {
    pub t: f64,
    pub y: &'a Y,
    pub mode: &'a Mode,
    pub air: &'a Air,
    pub gravity: (f64, f64, f64),
    pub lines: &'a Lines,
    pub frustum: &'a Frustum,
    pub reef: &'a Reef,
    pub coefficients: &'a Coefficients,
    pub masses: &'a Masses,
    pub aero: &'a Aero,
    pub equations: &'a Equations,
    pub constrained: &'a Constrained,
    /// The radial accelerations with the constraint forces.
    pub a_rs: f64,
    pub a_rc: f64,
}

/// Fills `o` and `sv` from one evaluation (only an evaluation with outputs calls it;
/// inlined into `compute_with`, whose hot path it shares).
#[inline(always)]
pub(super) fn record(p: &Params, e: &Evaluation, o: &mut Outputs, sv: &mut Solver) {
    o.stamp(e.t);
    state(e, o);
    forces(e, o);
    coefficients(e, o);
    geometry(p, e, o);
    derived(e, o);
    solver(p, e, o, sv);
}

/// The state (the schema's `State`).
#[inline(always)]
fn state(e: &Evaluation, o: &mut Outputs) {
    let mode = e.mode;
    let y = e.y;
    let s = &mut o.state;
    s.phase = 2;
    s.reef_stage = mode.stage as u32 + 1;
    s.forebody_position_m = y[SF];
    s.forebody_velocity_m_s = y[VF];
    s.flight_path_angle_rad = y[GAM];
    s.altitude_m = y[H];
    s.downrange_m = y[R];
    s.skirt_position_m = y[SS];
    s.skirt_velocity_m_s = y[VS];
    s.skirt_radius_m = y[RS];
    s.skirt_radial_velocity_m_s = y[US];
    s.canopy_position_m = y[SC];
    s.canopy_velocity_m_s = y[VC];
    s.canopy_radius_m = y[RC];
    s.canopy_radial_velocity_m_s = y[UC];
}

/// Every force term of every equation, the members' totals and the multipliers.
#[inline(always)]
fn forces(e: &Evaluation, o: &mut Outputs) {
    let li = e.lines;
    let fr = e.frustum;
    let re = e.reef;
    let ma = e.masses;
    let ae = e.aero;
    let eq = e.equations;
    let c = e.constrained;
    let (g, _, cos_g) = e.gravity;
    let f = &mut o.forces;
    f.forebody_gravity_n = eq.fb_grav;
    f.forebody_drag_n = -ae.drag_f;
    f.forebody_line_n = eq.fb_line;
    f.path_gravity_n = (ma.m_f + ma.m_p) * g * cos_g;
    f.skirt_canopy_n = eq.sk_canopy;
    f.skirt_line_n = eq.sk_line;
    f.skirt_gravity_n = eq.sk_grav;
    f.skirt_mass_flux_n = eq.sk_flux;
    f.skirt_radial_canopy_n = eq.skr_canopy;
    f.skirt_radial_line_n = eq.skr_line;
    f.skirt_radial_reef_n = eq.skr_reef;
    f.skirt_radial_mass_flux_n = eq.skr_flux;
    f.skirt_radial_added_mass_rate_n = eq.skr_added;
    f.skirt_radial_constraint_n = c.con_rs;
    f.canopy_tension_n = eq.c_tension;
    f.canopy_drag_n = -ae.drag_c;
    f.canopy_gravity_n = eq.c_grav;
    f.canopy_added_mass_rate_n = eq.c_added;
    f.canopy_radial_tension_n = eq.cr_tension;
    f.canopy_radial_added_mass_rate_n = eq.cr_added;
    f.canopy_radial_aero_n = eq.f_r;
    f.canopy_radial_constraint_n = c.con_rc;
    f.line_tension_n = li.t_l;
    if let Some(j) = &e.lines.riser {
        f.riser_tension_n = j.riser_tension_n;
    }
    f.radial_tension_n = fr.t_c;
    f.reef_hoop_tension_n = re.t_r;
    f.reef_radial_n = re.t_rl;
    f.overinflation_multiplier = c.lambda[C_OVER];
    f.skirt_floor_multiplier = c.lambda[C_FLOOR];
    f.crown_limit_multiplier = c.lambda[C_CROWN];
}

/// The force and mass coefficients, the masses and the mass flux.
#[inline(always)]
fn coefficients(e: &Evaluation, o: &mut Outputs) {
    let co = e.coefficients;
    let ma = e.masses;
    let ae = e.aero;
    let eq = e.equations;
    let k = &mut o.coef;
    k.drag_coefficient = co.c_d;
    k.radial_force_coefficient = co.c_r;
    k.radial_ratio = co.k_r;
    k.filling_pressure_ratio = ae.filling.unwrap_or(1.0);
    k.acceleration_pressure_ratio = eq.acceleration;
    k.porosity = co.lam;
    k.overinflation_angle_rad = co.theta_r;
    k.added_mass_axial_kg = ma.m_xc;
    k.added_mass_skirt_radial_kg = ma.m_rs;
    k.added_mass_canopy_radial_kg = ma.m_rc;
    k.added_mass_axial_rate_kg_s = ma.m_xc_dot;
    k.added_mass_skirt_radial_rate_kg_s = ma.m_rs_dot;
    k.added_mass_canopy_radial_rate_kg_s = ma.m_rc_dot;
    k.canopy_mass_flux_kg_s = ma.m_c_dot;
    k.forebody_mass_kg = ma.m_f;
    k.skirt_mass_kg = ma.m_s;
    k.canopy_mass_kg = ma.m_c;
}

/// The geometry: angles, lengths, arcs, strains, the radius ratios, the riser.
#[inline(always)]
fn geometry(p: &Params, e: &Evaluation, o: &mut Outputs) {
    let y = e.y;
    let li = e.lines;
    let fr = e.frustum;
    let re = e.reef;
    let c = e.constrained;
    let r0 = p.nominal_radius_m();
    let ge = &mut o.geom;
    ge.line_angle_rad = angle(y[RS], li.dl);
    ge.canopy_angle_rad = angle(fr.d_r, fr.dc);
    ge.line_length_m = li.ell_l;
    ge.canopy_length_m = fr.ell_c;
    ge.inflated_arc_m = fr.l_i;
    ge.uninflated_arc_m = fr.l_u;
    ge.line_strain = li.eps_l;
    ge.canopy_strain = fr.eps_c;
    ge.reef_strain = if re.eps_r.is_nan() { 0.0 } else { re.eps_r };
    ge.skirt_radius_ratio = y[RS] / r0;
    ge.canopy_radius_ratio = y[RC] / r0;
    ge.overinflation_margin_rad = c.g_val[C_OVER];
    if let Some(j) = &e.lines.riser {
        ge.riser_strain = j.riser_strain;
        ge.riser_length_m = j.riser_length_m;
    }
}

/// The derived signals, as an instrumented test would measure them.
#[inline(always)]
fn derived(e: &Evaluation, o: &mut Outputs) {
    let y = e.y;
    let co = e.coefficients;
    let ma = e.masses;
    let ae = e.aero;
    let eq = e.equations;
    let (g, sin_g, _) = e.gravity;
    let rho = e.air.density_kg_m3;
    let d = &mut o.derived;
    // Axial accelerometer, sensitive axis aft (the schema states the convention).
    d.deceleration_g = -(eq.a_f - g * sin_g) / G0;
    d.parachute_load_n = -eq.fb_line;
    d.dynamic_pressure_pa = 0.5 * rho * y[VF] * y[VF];
    d.mach = y[VF] / e.air.speed_of_sound_m_s;
    d.drag_area_m2 = co.c_d * ae.s_c;
    d.air_density_kg_m3 = rho;
    d.axial_momentum_kg_m_s = ma.m_f * y[VF] + ma.m_s * y[VS] + ma.m_c * y[VC];
    d.total_mass_kg = ma.m_f + ma.m_p;
    d.forebody_acceleration_m_s2 = eq.a_f;
    d.skirt_acceleration_m_s2 = eq.a_s;
    d.skirt_radial_acceleration_m_s2 = e.a_rs;
    d.canopy_acceleration_m_s2 = eq.a_c;
    d.canopy_radial_acceleration_m_s2 = e.a_rc;
    d.flight_path_angle_rate_rad_s = eq.gamma_dot;
}

/// The over-range flags, and the solver's view of the step (its guards).
#[inline(always)]
fn solver(p: &Params, e: &Evaluation, o: &mut Outputs, sv: &mut Solver) {
    let mode = e.mode;
    let y = e.y;
    let li = e.lines;
    let fr = e.frustum;
    let re = e.reef;
    let eq = e.equations;
    let over_riser = e.lines.riser.as_ref().is_some_and(|j| j.riser_over);
    o.over_range =
        li.over_l as u8 | (fr.over_c as u8) << 1 | (re.over_r as u8) << 2 | (over_riser as u8) << 3;
    *sv = Solver::new(
        mode,
        e.constrained,
        Guards {
            line_strain: li.eps_l,
            canopy_strain: fr.eps_c,
            reef_strain: re.eps_r,
            full_open: mode.watch_full_open.then_some(y[UC]),
            mass_span: (fr.l_u - mode.mass_span.0).min(mode.mass_span.1 - fr.l_u),
            forebody_velocity: y[VF],
            height_above_ground: y[H] - p.ground_altitude_m,
            ..Guards::default()
        },
        (eq.m_rad_s, eq.m_rad_c),
    );
}
