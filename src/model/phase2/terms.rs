//! Phase II's terms at one state, in the order the equations need them: the lines
//! (through the riser's joint), the frustum and crown, the reefing line, the
//! coefficients, the masses, the air loads and the unconstrained equations. Each part
//! is a plain struct of what `compute_with` held as locals; every function is inlined
//! into it (the evaluation is the run's hot path), so the arithmetic is the same.

use super::super::elementary::not_above;
use super::super::series::Joint;
use super::super::ModelError;
use super::Mode;
use crate::crown::CrownArc;
use crate::params::{Params, RadialPressure};
use std::f64::consts::PI;

/// The suspension lines, forebody (or the riser's joint) to skirt.
pub(super) struct Lines {
    /// Axial distance from the lines' root to the skirt, and the root's velocity.
    pub dl: f64,
    pub vk: f64,
    pub riser: Option<Joint>,
    pub ell_l: f64,
    pub sin_l: f64,
    pub cos_l: f64,
    pub eps_l: f64,
    pub t_l: f64,
    pub over_l: bool,
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn lines<const RISER: bool>(
    p: &Params,
    dl: f64,
    (sf, vf, ss, vs, rs, us): (f64, f64, f64, f64, f64, f64),
) -> Result<Lines, ModelError> {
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
            super::super::series::phase2(r, &p.lines, p.line_length_m, sf, vf, ss, vs, rs, us);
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
    Ok(Lines {
        dl,
        vk,
        riser,
        ell_l,
        sin_l,
        cos_l,
        eps_l,
        t_l,
        over_l,
    })
}

/// The crown and the frustum (skirt to the maximum radius), with the radials.
pub(super) struct Frustum {
    pub arc: CrownArc,
    pub l_i: f64,
    pub l_u: f64,
    pub dc: f64,
    pub d_r: f64,
    pub ell_c: f64,
    pub sin_c: f64,
    pub cos_c: f64,
    pub eps_c: f64,
    pub ell_c_dot: f64,
    pub l_u_dot: f64,
    pub eps_c_dot: f64,
    pub t_c: f64,
    pub over_c: bool,
    pub theta_c_dot: f64,
}

#[inline(always)]
pub(super) fn frustum(
    p: &Params,
    (ss, vs, rs, us): (f64, f64, f64, f64),
    (sc, vc, rc, uc): (f64, f64, f64, f64),
) -> Result<Frustum, ModelError> {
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
    Ok(Frustum {
        arc,
        l_i,
        l_u,
        dc,
        d_r,
        ell_c,
        sin_c,
        cos_c,
        eps_c,
        ell_c_dot,
        l_u_dot,
        eps_c_dot,
        t_c,
        over_c,
        theta_c_dot,
    })
}

/// The reefing line of the mode's stage (none at full open: strain NaN, no force).
pub(super) struct Reef {
    pub eps_r: f64,
    pub t_r: f64,
    pub over_r: bool,
    pub t_rl: f64,
}

#[inline(always)]
pub(super) fn reef(p: &Params, mode: &Mode, rs: f64, us: f64) -> Reef {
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
    Reef {
        eps_r,
        t_r,
        over_r,
        t_rl,
    }
}

/// The strain-corrected porosity and the force coefficients at it.
pub(super) struct Coefficients {
    pub lam_g: f64,
    pub lam: f64,
    pub c_d: f64,
    pub k_r: f64,
    pub c_r: f64,
    pub theta_r_raw: f64,
    pub theta_r: f64,
}

#[inline(always)]
pub(super) fn coefficients(p: &Params, mode: &Mode, eps_c: f64) -> Coefficients {
    // Porosity and coefficients (strain-corrected porosity, Figs 14, 15, 17).
    let lam_g = p.stage_porosity(mode.stage);
    let e_pos = eps_c.max(0.0);
    let lam = (lam_g + e_pos) / (1.0 + e_pos);
    let c_d = p.cd_line.at(lam);
    let k_r = p.kr_line.at(lam);
    let c_r = c_d * k_r;
    let theta_r_raw = p.theta_r_line.at(lam);
    let theta_r = theta_r_raw.max(0.0);
    Coefficients {
        lam_g,
        lam,
        c_d,
        k_r,
        c_r,
        theta_r_raw,
        theta_r,
    }
}

/// The masses, the skirt-canopy mass exchange and the apparent masses with their rates.
pub(super) struct Masses {
    pub m_f: f64,
    pub m_c: f64,
    pub m_s: f64,
    pub m_c_dot: f64,
    pub m_s_dot: f64,
    pub m_p: f64,
    pub m_xc: f64,
    pub m_xc_dot: f64,
    pub m_rs: f64,
    pub m_rs_dot: f64,
    pub m_rc: f64,
    pub m_rc_dot: f64,
}

#[inline(always)]
pub(super) fn masses(
    p: &Params,
    mode: &Mode,
    fr: &Frustum,
    (rho, rho_dot): (f64, f64),
    (rs, us, rc, uc): (f64, f64, f64, f64),
) -> Masses {
    let Frustum {
        ref arc,
        l_u,
        sin_c,
        cos_c,
        l_u_dot,
        theta_c_dot,
        ..
    } = *fr;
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
    Masses {
        m_f,
        m_c,
        m_s,
        m_c_dot,
        m_s_dot,
        m_p,
        m_xc,
        m_xc_dot,
        m_rs,
        m_rs_dot,
        m_rc,
        m_rc_dot,
    }
}

/// The air loads: canopy drag (and the pilot's, attached), the quasi-steady radial
/// force before the acceleration's factor, the filling ratio, the forebody's drag.
pub(super) struct Aero {
    pub s_c: f64,
    pub drag_c: f64,
    pub filling: Option<f64>,
    pub f_r_qs: f64,
    pub drag_f: f64,
}

#[inline(always)]
pub(super) fn aero(
    p: &Params,
    fr: &Frustum,
    co: &Coefficients,
    rho: f64,
    (vf, vs, rs, us): (f64, f64, f64, f64),
    (vc, rc, uc): (f64, f64, f64),
) -> Aero {
    let Frustum {
        dc,
        ell_c,
        sin_c,
        cos_c,
        ..
    } = *fr;
    let Coefficients { lam, c_d, c_r, .. } = *co;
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
    Aero {
        s_c,
        drag_c,
        filling,
        f_r_qs,
        drag_f,
    }
}

/// The equations of motion's terms without the constraint forces, and the accelerations
/// they give (the radial ones before the constraints: `f_rs`, `f_rc` over `m_rad_*`).
pub(super) struct Equations {
    pub fb_grav: f64,
    pub fb_line: f64,
    pub a_f: f64,
    pub gamma_dot: f64,
    pub sk_canopy: f64,
    pub sk_line: f64,
    pub sk_grav: f64,
    pub sk_flux: f64,
    pub a_s: f64,
    pub skr_canopy: f64,
    pub skr_line: f64,
    pub skr_reef: f64,
    pub skr_flux: f64,
    pub skr_added: f64,
    pub m_rad_s: f64,
    pub f_rs: f64,
    pub c_tension: f64,
    pub c_grav: f64,
    pub c_added: f64,
    pub a_c: f64,
    pub acceleration: f64,
    pub f_r: f64,
    pub cr_tension: f64,
    pub cr_added: f64,
    pub m_rad_c: f64,
    pub f_rc: f64,
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn equations(
    p: &Params,
    (g, sin_g, cos_g): (f64, f64, f64),
    li: &Lines,
    fr: &Frustum,
    re: &Reef,
    ma: &Masses,
    ae: &Aero,
    (vf, vs, us, vc, uc): (f64, f64, f64, f64, f64),
) -> Equations {
    let Lines {
        ref riser,
        t_l,
        cos_l,
        sin_l,
        ..
    } = *li;
    let Frustum {
        t_c, cos_c, sin_c, ..
    } = *fr;
    let t_rl = re.t_rl;
    let Masses {
        m_f,
        m_s,
        m_s_dot,
        m_c,
        m_p,
        m_xc,
        m_xc_dot,
        m_rs,
        m_rs_dot,
        m_rc,
        m_rc_dot,
        ..
    } = *ma;
    let Aero {
        drag_c,
        f_r_qs,
        drag_f,
        ..
    } = *ae;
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
    Equations {
        fb_grav,
        fb_line,
        a_f,
        gamma_dot,
        sk_canopy,
        sk_line,
        sk_grav,
        sk_flux,
        a_s,
        skr_canopy,
        skr_line,
        skr_reef,
        skr_flux,
        skr_added,
        m_rad_s,
        f_rs,
        c_tension,
        c_grav,
        c_added,
        a_c,
        acceleration,
        f_r,
        cr_tension,
        cr_added,
        m_rad_c,
        f_rc,
    }
}
