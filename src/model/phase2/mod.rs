//! Phase II: inflation with two lumped canopy masses (MODEL.md section 4; paper eqs
//! 9-14), reefing, and the unilateral shape constraints.

mod initial;
mod mode;
mod record;
mod solve;
mod state;
mod terms;

pub use initial::initial_state;
use mode::Constrained;
pub use mode::{Guards, Mode, Solver, ENGAGE_SLACK};
pub use state::*;

use super::elementary::not_above;
use super::{ModelError, Outputs};
use crate::crown;
use crate::params::Params;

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

    let li = terms::lines::<RISER>(p, dl, (sf, vf, ss, vs, rs, us))?;
    let fr = terms::frustum(p, (ss, vs, rs, us), (sc, vc, rc, uc))?;
    let re = terms::reef(p, mode, rs, us);
    let co = terms::coefficients(p, mode, fr.eps_c);
    let ma = terms::masses(p, mode, &fr, (rho, rho_dot), (rs, us, rc, uc));
    let ae = terms::aero(p, &fr, &co, rho, (vf, vs, rs, us), (vc, rc, uc));
    let eq = terms::equations(
        p,
        (g, sin_g, cos_g),
        &li,
        &fr,
        &re,
        &ma,
        &ae,
        (vf, vs, us, vc, uc),
    );

    // The constraints are needed with one active, and by an evaluation with outputs
    // (guards, candidate multipliers); the inner stages of a mode with none active do
    // without: the derivative does not depend on them there.
    let need_constraints = out.is_some() || mode.active.iter().any(|&a| a);
    let c = if !need_constraints {
        Constrained::NONE
    } else {
        solve::constrain(p, mode, &li, &fr, &co, &eq, (vs, rs, us, vc, uc))
    };
    let a_rs = (eq.f_rs + c.con_rs) * (1.0 / eq.m_rad_s);
    let a_rc = (eq.f_rc + c.con_rc) * (1.0 / eq.m_rad_c);

    let mut dy = Y::zeros();
    dy[SF] = vf;
    dy[VF] = eq.a_f;
    dy[SS] = vs;
    dy[VS] = eq.a_s;
    dy[RS] = us;
    dy[US] = a_rs;
    dy[SC] = vc;
    dy[VC] = eq.a_c;
    dy[RC] = uc;
    dy[UC] = a_rc;
    dy[GAM] = eq.gamma_dot;
    dy[H] = h_dot;
    dy[R] = vf * cos_g;

    if let Some((o, sv)) = out {
        let e = record::Evaluation {
            t,
            y,
            mode,
            air: &air,
            gravity: (g, sin_g, cos_g),
            lines: &li,
            frustum: &fr,
            reef: &re,
            coefficients: &co,
            masses: &ma,
            aero: &ae,
            equations: &eq,
            constrained: &c,
            a_rs,
            a_rc,
        };
        record::record(p, &e, o, sv);
    }
    Ok(dy)
}

pub use super::constraints::{impact, settle_constraints};
