//! Phase II: inflation with two lumped canopy masses (MODEL.md section 4; paper eqs
//! 9-14), reefing, and the unilateral shape constraints.

mod initial;
mod mode;
mod state;

pub use initial::initial_state;
use mode::Constrained;
pub use mode::{Guards, Mode, Solver, ENGAGE_SLACK};
pub use state::*;

use super::elementary::{angle, not_above};
use super::{ModelError, Outputs};
use crate::crown;
use crate::params::{Params, RadialPressure};
use crate::units::G0;
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

entry_points!(Solver);

fn compute(
    p: &Params,
    t: f64,
    y: &Y,
    mode: &Mode,
    out: Option<&mut (Outputs, Solver)>,
) -> Result<Y, ModelError> {
    // Two instances: the one without a riser has none of its code (measured: with the
    // riser's branch in the one body, the compiler stopped inlining the members' and the
    // crown's helpers, and the 23-ft run took 7 % more instructions with no riser).
    if p.riser.is_some() {
        compute_with::<true>(p, t, y, mode, out)
    } else {
        compute_with::<false>(p, t, y, mode, out)
    }
}

#[inline(never)]
fn compute_with<const RISER: bool>(
    p: &Params,
    t: f64,
    y: &Y,
    mode: &Mode,
    out: Option<&mut (Outputs, Solver)>,
) -> Result<Y, ModelError> {
    let g = p.gravity_m_s2;
    let (sf, vf, ss, vs, rs, us) = (y[SF], y[VF], y[SS], y[VS], y[RS], y[US]);
    let (sc, vc, rc, uc) = (y[SC], y[VC], y[RC], y[UC]);
    let (sin_g, cos_g) = super::elementary::sin_cos(y[GAM]);
    let r0 = p.nominal_radius_m();
    let rv = p.vent_radius_m;
    if not_above(rc, rv) {
        return Err(ModelError::Domain {
            quantity: "canopy radius R_c",
            value: rc,
            why: "must stay above the vent radius",
        });
    }
    let dl = sf - ss;
    if not_above(dl, 0.0) {
        return Err(ModelError::Domain {
            quantity: "forebody-to-skirt distance s_f - s_s",
            value: dl,
            why: "the skirt may not pass the forebody",
        });
    }

    let air = super::air(p, y[H])?;
    let rho = air.density_kg_m3;
    let h_dot = -vf * sin_g;
    let rho_dot = air.density_gradient_kg_m4 * h_dot;

    // Suspension lines, forebody (or the riser's joint on the axis, `model::series`) to
    // skirt. Reciprocals where a denominator is shared: divisions, about thirty per
    // evaluation, are what the evaluation's throughput is bound by.
    // With a riser, the lines start at its joint on the axis: where it is, how fast it
    // moves, and the balance there (plain values, not an `Option` of the balance: this
    // is the evaluation's hot path, and the run without a riser pays nothing for it).
    let (mut dl, mut vk) = (dl, vf);
    let mut riser = None;
    if let (true, Some(r)) = (RISER, &p.riser) {
        let (j, x, x_dot) =
            super::series::phase2(r, &p.lines, p.line_length_m, sf, vf, ss, vs, rs, us);
        if not_above(x - ss, 0.0) {
            return Err(ModelError::Domain {
                quantity: "riser-joint-to-skirt distance",
                value: x - ss,
                why: "the skirt may not pass the lines' confluence",
            });
        }
        (dl, vk) = (x - ss, x_dot);
        riser = Some(j);
    }
    let ell_l = (dl * dl + rs * rs).sqrt(); // moderate lengths: no need of hypot's scaling
    let inv_ell_l = 1.0 / ell_l;
    let inv_len_l = 1.0 / p.line_length_m;
    let (sin_l, cos_l) = (rs * inv_ell_l, dl * inv_ell_l);
    let eps_l = ell_l * inv_len_l - 1.0;
    let ell_l_dot = (dl * (vk - vs) + rs * us) * inv_ell_l;
    let (t_l, over_l) = match &riser {
        None => p.lines.force(eps_l, ell_l_dot * inv_len_l),
        Some(j) => (j.line_force_n, j.line_over),
    };

    // Crown and frustum.
    let arc = p.crown.arc(rc);
    let l_i = arc.length_m;
    let l_u = p.gore_length_m - l_i;
    if not_above(l_u, 0.0) {
        return Err(ModelError::Domain {
            quantity: "uninflated canopy length L_u",
            value: l_u,
            why: "the crown took up the whole gore",
        });
    }
    let dc = ss - sc;
    let d_r = rc - rs;
    let ell_c = (dc * dc + d_r * d_r).sqrt();
    if not_above(ell_c, 0.0) {
        return Err(ModelError::Domain {
            quantity: "frustum length ell_c",
            value: ell_c,
            why: "the skirt met the maximum-radius point",
        });
    }
    let inv_ell_c = 1.0 / ell_c;
    let inv_l_u = 1.0 / l_u;
    let (sin_c, cos_c) = (d_r * inv_ell_c, dc * inv_ell_c);
    let stretch_c = ell_c * inv_l_u;
    let eps_c = stretch_c - 1.0;
    let ell_c_dot = (dc * (vs - vc) + d_r * (uc - us)) * inv_ell_c;
    let l_u_dot = -arc.d_length * uc;
    let eps_c_dot = (ell_c_dot - stretch_c * l_u_dot) * inv_l_u;
    let (t_c, over_c) = p.radials.force(eps_c, eps_c_dot);
    let theta_c_dot = (dc * (uc - us) - d_r * (vs - vc)) * (inv_ell_c * inv_ell_c);

    // Reefing line.
    let reef = p.stages.get(mode.stage);
    let (eps_r, t_r, over_r) = match reef {
        Some(st) => {
            let per_len = 2.0 * PI / st.line_length_m;
            let eps_r = per_len * rs - 1.0;
            let (t_r, over) = st.line.force(eps_r, per_len * us);
            (eps_r, t_r, over)
        }
        None => (f64::NAN, 0.0, false),
    };
    let t_rl = 2.0 * PI * t_r;

    // Porosity and coefficients (strain-corrected porosity, Figs 14, 15, 17).
    let lam_g = p.stage_porosity(mode.stage);
    let e_pos = eps_c.max(0.0);
    let lam = (lam_g + e_pos) / (1.0 + e_pos);
    let c_d = p.cd_line.at(lam);
    let k_r = p.kr_line.at(lam);
    let c_r = c_d * k_r;
    let theta_r_raw = p.theta_r_line.at(lam);
    let theta_r = theta_r_raw.max(0.0);

    // Masses and the skirt-canopy mass exchange.
    let m_half_lines = 0.5 * p.line_mass_kg;
    // The riser's mass moves with the forebody (its joint is massless).
    let m_f = p.forebody_mass_kg + m_half_lines + p.riser_mass_kg();
    // The mass distribution's piece of the mode's interval (`MassLine::on_segment`):
    // smooth through a breakpoint a trial step overshoots; leaving it is an event.
    let seg = if mode.mass_span.0.is_finite() {
        p.canopy_mass.segment_of(mode.mass_span.0)
    } else {
        0
    };
    let (mu, uninflated) = p.canopy_mass.on_segment(seg, l_u);
    let m_bag = if p.attach_bag {
        p.bag_empty_mass_kg
    } else {
        0.0
    };
    let m_c = p.canopy_mass.total() - uninflated + m_bag;
    let m_s = m_half_lines + uninflated;
    let m_c_dot = mu * arc.d_length * uc;
    let m_s_dot = -m_c_dot;
    let m_p = m_s + m_c;

    // Apparent masses and their rates (chain rule, with d(rho)/dt).
    let four_thirds_pi = 4.0 / 3.0 * PI;
    let m_xc = p.b_xc * rho * four_thirds_pi * rc.powi(3);
    let m_xc_dot = p.b_xc * four_thirds_pi * (rho_dot * rc.powi(3) + 3.0 * rho * rc * rc * uc);
    let m_rs = p.b_rs * rho * PI * rs * rs * l_u * cos_c;
    let m_rs_dot = p.b_rs
        * PI
        * (rho_dot * rs * rs * l_u * cos_c
            + rho * 2.0 * rs * us * l_u * cos_c
            + rho * rs * rs * l_u_dot * cos_c
            - rho * rs * rs * l_u * sin_c * theta_c_dot);
    let shape = 4.0 / 3.0 * p.crown_eccentricity + sin_c * cos_c;
    let m_rc = p.b_rc * rho * PI * rc.powi(3) * shape;
    let m_rc_dot = p.b_rc
        * PI
        * (rho_dot * rc.powi(3) * shape
            + 3.0 * rho * rc * rc * uc * shape
            + rho * rc.powi(3) * (cos_c * cos_c - sin_c * sin_c) * theta_c_dot);

    // Aerodynamic forces.
    let s_c = PI * rc * rc;
    let q_c = 0.5 * rho * vc * vc.abs();
    let drag_c = q_c * c_d * s_c
        + if p.attach_bag {
            q_c * p.pilot_drag_area_m2
        } else {
            0.0
        };
    // Filling (docs/full-open.md): the air inside the crown and the frustum, fed
    // through the mouth, leaving through the cloth; the growth of its volume takes inflow.
    let filling = match p.radial_pressure {
        RadialPressure::Steady => None,
        RadialPressure::Unsteady {
            discharge_coefficient,
        } => {
            let e_c = p.crown_eccentricity;
            let v_dot = 2.0 * PI * e_c * rc * rc * uc
                + PI / 3.0
                    * ((vs - vc) * (rs * rs + rs * rc + rc * rc)
                        + dc * ((2.0 * rs + rc) * us + (rs + 2.0 * rc) * uc));
            let a_m = PI * rs * rs;
            let cloth = p.crown.cap_area(rc) + PI * (rs + rc) * ell_c;
            let a_o = discharge_coefficient * lam * cloth;
            Some(RadialPressure::filling_ratio(
                a_m,
                a_o,
                v_dot / vc.abs().max(1e-3),
            ))
        }
    };
    let f_r_qs = q_c
        * c_r
        * s_c
        * p.radial_force_area
            .factor(p.crown_eccentricity, sin_c, cos_c)
        * filling.unwrap_or(1.0);
    let drag_f = 0.5 * rho * vf * vf.abs() * p.forebody_drag_area_m2;

    // Equations of motion without the constraint forces.
    let fb_grav = m_f * g * sin_g;
    // The pull on the forebody: the lines', or the riser's (equal to the lines' along
    // the axis, to the joint's root).
    let fb_line = -riser.as_ref().map_or(t_l * cos_l, |j| j.riser_tension_n);
    let a_f = (fb_grav + fb_line - drag_f) / m_f;
    let gamma_dot = if g == 0.0 {
        0.0
    } else {
        (m_f + m_p) * g * cos_g / ((m_f + m_p + m_xc) * vf)
    };

    let sk_canopy = -t_c * cos_c;
    let sk_line = t_l * cos_l;
    let sk_grav = m_s * g * sin_g;
    let sk_flux = m_s_dot * (vc - vs);
    let a_s = (sk_canopy + sk_line + sk_grav + sk_flux) / m_s;

    let skr_canopy = t_c * sin_c;
    let skr_line = -t_l * sin_l;
    let skr_reef = -t_rl;
    let skr_flux = m_s_dot * (uc - us);
    let skr_added = -m_rs_dot * us;
    let m_rad_s = m_s + m_rs;
    let f_rs = skr_canopy + skr_line + skr_reef + skr_flux + skr_added;

    let c_tension = t_c * cos_c;
    let c_grav = m_c * g * sin_g;
    let c_added = -m_xc_dot * vc;
    // The masses' reciprocals are ready long before the forces: multiplying by them
    // takes the divisions off the end of the chain from the state to the accelerations.
    let inv_m_axial_c = 1.0 / (m_c + m_xc);
    let a_c = (c_tension - drag_c + c_grav + c_added) * inv_m_axial_c;

    // Acceleration (docs/full-open.md): the pressure on the crown is the canopy's net
    // axial air load, drag plus the acceleration reaction m_xc a_c of its apparent mass
    // (a decelerating canopy is pushed forward by the air it carries), not the steady
    // drag alone. a_c does not depend on the radial force.
    let acceleration = match p.radial_pressure {
        RadialPressure::Unsteady { .. } if drag_c > 0.0 => {
            ((drag_c + m_xc * a_c) * (1.0 / drag_c)).max(0.0)
        }
        _ => 1.0,
    };
    let f_r = f_r_qs * acceleration;
    let cr_tension = -t_c * sin_c;
    let cr_added = -m_rc_dot * uc;
    let m_rad_c = m_c + m_rc;
    let f_rc = cr_tension + cr_added + f_r;

    // Unilateral constraints, exact (multipliers) with Baumgarte stabilisation. Each
    // constraint g_i >= 0 acts on the two radial coordinates only, with force
    // lambda_i * dg_i/dR; the multipliers make g_i'' + 2 w g_i' + w^2 g_i = 0 for every
    // active constraint. g_i'' is affine in the radial accelerations with the gradient
    // as coefficients, so it is evaluated once with the unconstrained accelerations.
    // theta_r depends on the state through the canopy strain (strain-corrected
    // porosity), and that dependence is kept in the gradient and both derivatives: it
    // is of the same size as that of theta_c itself.
    // Needed with a constraint active, and by an evaluation with outputs (guards,
    // candidate multipliers); the inner stages of a mode with none active do without:
    // the derivative does not depend on it there.
    let need_constraints = out.is_some() || mode.active.iter().any(|&a| a);
    let c = if !need_constraints {
        Constrained::NONE
    } else {
        let a_rs0 = f_rs / m_rad_s;
        let a_rc0 = f_rc / m_rad_c;
        let theta_l_dot = (dl * us - rs * (vk - vs)) / (ell_l * ell_l);
        let (k_thr, k_thr_dot) = if theta_r_raw > 0.0 && eps_c > 0.0 {
            let k = p.theta_r_line.slope * (1.0 - lam_g) / ((1.0 + eps_c) * (1.0 + eps_c));
            (k, -2.0 * k * eps_c_dot / (1.0 + eps_c))
        } else {
            (0.0, 0.0)
        };
        let theta_r_dot = k_thr * eps_c_dot;
        // theta_c - theta_l with one arctangent: atan2 of sin and cos of the difference.
        let g_over = angle(sin_c * cos_l - cos_c * sin_l, cos_c * cos_l + sin_c * sin_l) - theta_r;
        let g_floor = rs - p.min_skirt_radius_m;
        let g_crown = l_u - p.min_uninflated_length_m;
        let mut lambda = [0.0; 3];
        let (mut con_rs, mut con_rc) = (0.0, 0.0);
        let omega = p.constraint_omega_rad_s;
        let g_val = [g_over, g_floor, g_crown];
        let g_dot = [
            theta_c_dot - theta_l_dot - theta_r_dot,
            us,
            -arc.d_length * uc,
        ];
        // Far from every bound, with none active, the rest (gradients, second
        // derivatives, multipliers) is needed by nothing: the guards take g, the active
        // set and the impacts take their constraints only where g < slack (they
        // evaluate again there).
        if (0..3).all(|i| !mode.active[i] && g_val[i] >= ENGAGE_SLACK[i]) {
            Constrained {
                g_val,
                g_dot,
                ..Constrained::NONE
            }
        } else {
            let violated = |i: usize| !mode.active[i] && g_val[i] < -ENGAGE_SLACK[i];
            let mut lambda_cand = [f64::NAN; 3];
            let grad: [(f64, f64); 3];
            let b_out: [f64; 3];
            {
                // d(eps_c)/dR_s, d(eps_c)/dR_c.
                let de_drs = -sin_c / l_u;
                let de_drc = sin_c / l_u + ell_c * arc.d_length / (l_u * l_u);
                // Gradients (dg/dR_s, dg/dR_c), first derivatives and unconstrained second ones.
                grad = [
                    (
                        -dc / (ell_c * ell_c) - dl / (ell_l * ell_l) - k_thr * de_drs,
                        dc / (ell_c * ell_c) - k_thr * de_drc,
                    ),
                    (1.0, 0.0),
                    (0.0, -arc.d_length),
                ];
                let theta_dd = |x: f64, y: f64, xd: f64, yd: f64, xdd: f64, ydd: f64| {
                    let r2 = x * x + y * y;
                    (x * ydd - y * xdd) / r2
                        - 2.0 * (x * yd - y * xd) * (x * xd + y * yd) / (r2 * r2)
                };
                // eps_c'' with the unconstrained accelerations.
                let (dcd, drd) = (vs - vc, uc - us);
                let (dcdd, drdd) = (a_s - a_c, a_rc0 - a_rs0);
                let ell_dd = (dcd * dcd + dc * dcdd + drd * drd + d_r * drdd) / ell_c
                    - ell_c_dot * ell_c_dot / ell_c;
                let l_u_dd = -arc.d2_length * uc * uc - arc.d_length * a_rc0;
                let eps_dd = ell_dd / l_u
                    - 2.0 * ell_c_dot * l_u_dot / (l_u * l_u)
                    - ell_c * l_u_dd / (l_u * l_u)
                    + 2.0 * ell_c * l_u_dot * l_u_dot / (l_u * l_u * l_u);
                let theta_r_dd = k_thr * eps_dd + k_thr_dot * eps_c_dot;
                let g_dd0 = [
                    theta_dd(dc, d_r, dcd, drd, dcdd, drdd)
                        // With a riser, the joint's acceleration taken as the
                        // forebody's (Baumgarte's terms hold the constraint).
                        - theta_dd(dl, rs, vk - vs, us, a_f - a_s, a_rs0)
                        - theta_r_dd,
                    a_rs0,
                    l_u_dd,
                ];
                let b_all: [f64; 3] = std::array::from_fn(|i| {
                    -(g_dd0[i] + 2.0 * omega * g_dot[i] + omega * omega * g_val[i])
                });
                b_out = b_all;
                // Multipliers of the constraints in `set` (the others 0).
                let solve = |set: [bool; 3]| -> Vector3<f64> {
                    let mass_metric = |i: usize, j: usize| {
                        grad[i].0 * grad[j].0 / m_rad_s + grad[i].1 * grad[j].1 / m_rad_c
                    };
                    // One constraint (the usual case): a scalar division.
                    if set.iter().filter(|&&a| a).count() == 1 {
                        let i = set.iter().position(|&a| a).unwrap_or(0);
                        let mut x = Vector3::zeros();
                        let a = mass_metric(i, i);
                        if a != 0.0 && (b_all[i] / a).is_finite() {
                            x[i] = b_all[i] / a;
                        }
                        return x;
                    }
                    let mut a = Matrix3::<f64>::identity();
                    let mut b = Vector3::<f64>::zeros();
                    for i in (0..3).filter(|&i| set[i]) {
                        for j in (0..3).filter(|&j| set[j]) {
                            a[(i, j)] = mass_metric(i, j);
                        }
                        b[i] = b_all[i];
                    }
                    a.lu()
                        .solve(&b)
                        .filter(|s| s.iter().all(|v| v.is_finite()))
                        .unwrap_or_else(|| {
                            // Three constraints on two coordinates: least squares.
                            a.svd(true, true)
                                .solve(&b, 1e-12)
                                .unwrap_or_else(|_| Vector3::zeros())
                        })
                };
                if mode.active.iter().any(|&a| a) {
                    let sol = solve(mode.active);
                    for i in (0..3).filter(|&i| mode.active[i]) {
                        lambda[i] = sol[i];
                        con_rs += sol[i] * grad[i].0;
                        con_rc += sol[i] * grad[i].1;
                    }
                }
                // What the multiplier of a violated, inactive constraint would be if it were
                // active: it engages when this rises through zero.
                for i in (0..3).filter(|&i| violated(i)) {
                    let mut set = mode.active;
                    set[i] = true;
                    lambda_cand[i] = solve(set)[i];
                }
            }
            Constrained {
                g_val,
                g_dot,
                lambda,
                lambda_cand,
                grad,
                b_out,
                con_rs,
                con_rc,
            }
        }
    };
    let a_rs = (f_rs + c.con_rs) * (1.0 / m_rad_s);
    let a_rc = (f_rc + c.con_rc) * (1.0 / m_rad_c);

    let mut dy = Y::zeros();
    dy[SF] = vf;
    dy[VF] = a_f;
    dy[SS] = vs;
    dy[VS] = a_s;
    dy[RS] = us;
    dy[US] = a_rs;
    dy[SC] = vc;
    dy[VC] = a_c;
    dy[RC] = uc;
    dy[UC] = a_rc;
    dy[GAM] = gamma_dot;
    dy[H] = h_dot;
    dy[R] = vf * cos_g;

    let Some((o, sv)) = out else {
        return Ok(dy);
    };
    o.stamp(t);
    let s = &mut o.state;
    s.phase = 2;
    s.reef_stage = mode.stage as u32 + 1;
    s.forebody_position_m = sf;
    s.forebody_velocity_m_s = vf;
    s.flight_path_angle_rad = y[GAM];
    s.altitude_m = y[H];
    s.downrange_m = y[R];
    s.skirt_position_m = ss;
    s.skirt_velocity_m_s = vs;
    s.skirt_radius_m = rs;
    s.skirt_radial_velocity_m_s = us;
    s.canopy_position_m = sc;
    s.canopy_velocity_m_s = vc;
    s.canopy_radius_m = rc;
    s.canopy_radial_velocity_m_s = uc;

    let f = &mut o.forces;
    f.forebody_gravity_n = fb_grav;
    f.forebody_drag_n = -drag_f;
    f.forebody_line_n = fb_line;
    f.path_gravity_n = (m_f + m_p) * g * cos_g;
    f.skirt_canopy_n = sk_canopy;
    f.skirt_line_n = sk_line;
    f.skirt_gravity_n = sk_grav;
    f.skirt_mass_flux_n = sk_flux;
    f.skirt_radial_canopy_n = skr_canopy;
    f.skirt_radial_line_n = skr_line;
    f.skirt_radial_reef_n = skr_reef;
    f.skirt_radial_mass_flux_n = skr_flux;
    f.skirt_radial_added_mass_rate_n = skr_added;
    f.skirt_radial_constraint_n = c.con_rs;
    f.canopy_tension_n = c_tension;
    f.canopy_drag_n = -drag_c;
    f.canopy_gravity_n = c_grav;
    f.canopy_added_mass_rate_n = c_added;
    f.canopy_radial_tension_n = cr_tension;
    f.canopy_radial_added_mass_rate_n = cr_added;
    f.canopy_radial_aero_n = f_r;
    f.canopy_radial_constraint_n = c.con_rc;
    f.line_tension_n = t_l;
    if let Some(j) = &riser {
        f.riser_tension_n = j.riser_tension_n;
    }
    f.radial_tension_n = t_c;
    f.reef_hoop_tension_n = t_r;
    f.reef_radial_n = t_rl;
    f.overinflation_multiplier = c.lambda[C_OVER];
    f.skirt_floor_multiplier = c.lambda[C_FLOOR];
    f.crown_limit_multiplier = c.lambda[C_CROWN];

    let k = &mut o.coef;
    k.drag_coefficient = c_d;
    k.radial_force_coefficient = c_r;
    k.radial_ratio = k_r;
    k.filling_pressure_ratio = filling.unwrap_or(1.0);
    k.acceleration_pressure_ratio = acceleration;
    k.porosity = lam;
    k.overinflation_angle_rad = theta_r;
    k.added_mass_axial_kg = m_xc;
    k.added_mass_skirt_radial_kg = m_rs;
    k.added_mass_canopy_radial_kg = m_rc;
    k.added_mass_axial_rate_kg_s = m_xc_dot;
    k.added_mass_skirt_radial_rate_kg_s = m_rs_dot;
    k.added_mass_canopy_radial_rate_kg_s = m_rc_dot;
    k.canopy_mass_flux_kg_s = m_c_dot;
    k.forebody_mass_kg = m_f;
    k.skirt_mass_kg = m_s;
    k.canopy_mass_kg = m_c;

    let ge = &mut o.geom;
    ge.line_angle_rad = angle(rs, dl);
    ge.canopy_angle_rad = angle(d_r, dc);
    ge.line_length_m = ell_l;
    ge.canopy_length_m = ell_c;
    ge.inflated_arc_m = l_i;
    ge.uninflated_arc_m = l_u;
    ge.line_strain = eps_l;
    ge.canopy_strain = eps_c;
    ge.reef_strain = if eps_r.is_nan() { 0.0 } else { eps_r };
    ge.skirt_radius_ratio = rs / r0;
    ge.canopy_radius_ratio = rc / r0;
    ge.overinflation_margin_rad = c.g_val[C_OVER];
    if let Some(j) = &riser {
        ge.riser_strain = j.riser_strain;
        ge.riser_length_m = j.riser_length_m;
    }

    let d = &mut o.derived;
    // Axial accelerometer, sensitive axis aft (the schema states the convention).
    d.deceleration_g = -(a_f - g * sin_g) / G0;
    d.parachute_load_n = -fb_line;
    d.dynamic_pressure_pa = 0.5 * rho * vf * vf;
    d.mach = vf / air.speed_of_sound_m_s;
    d.drag_area_m2 = c_d * s_c;
    d.air_density_kg_m3 = rho;
    d.axial_momentum_kg_m_s = m_f * vf + m_s * vs + m_c * vc;
    d.total_mass_kg = m_f + m_p;
    d.forebody_acceleration_m_s2 = a_f;
    d.skirt_acceleration_m_s2 = a_s;
    d.skirt_radial_acceleration_m_s2 = a_rs;
    d.canopy_acceleration_m_s2 = a_c;
    d.canopy_radial_acceleration_m_s2 = a_rc;
    d.flight_path_angle_rate_rad_s = gamma_dot;

    let over_riser = riser.as_ref().is_some_and(|j| j.riser_over);
    o.over_range =
        over_l as u8 | (over_c as u8) << 1 | (over_r as u8) << 2 | (over_riser as u8) << 3;
    *sv = Solver::new(
        mode,
        &c,
        Guards {
            line_strain: eps_l,
            canopy_strain: eps_c,
            reef_strain: eps_r,
            full_open: mode.watch_full_open.then_some(uc),
            mass_span: (l_u - mode.mass_span.0).min(mode.mass_span.1 - l_u),
            forebody_velocity: vf,
            height_above_ground: y[H] - p.ground_altitude_m,
            ..Guards::default()
        },
        (m_rad_s, m_rad_c),
    );
    Ok(dy)
}

pub use super::constraints::{impact, settle_constraints};
