//! Phase II's state at full extension.

use super::*;

/// Phase II state at full extension: velocities equal the forebody's, radii the initial
/// ones, and the skirt and canopy points placed so that line and canopy strains equal
/// the phase I column strain `eps` (continuous load); with a riser, the lines measured
/// from the joint, the riser at its phase I strain `riser_eps`.
pub fn initial_state(
    p: &Params,
    y1: &crate::model::phase1::Y,
    eps: f64,
    riser_eps: f64,
) -> Result<Y, ModelError> {
    use crate::model::phase1 as p1;
    let rs = p.initial_skirt_radius_m;
    let rc = p.initial_canopy_radius_m;
    let ell_l = p.line_length_m * (1.0 + eps);
    let dl2 = ell_l * ell_l - rs * rs;
    if not_above(dl2, 0.0) {
        return Err(ModelError::Domain {
            quantity: "initial skirt radius R_s0",
            value: rs,
            why: "longer than the stretched suspension lines",
        });
    }
    let l_u = p.gore_length_m - crown::arc(p.crown_eccentricity, p.vent_radius_m, rc).length_m;
    let ell_c = l_u * (1.0 + eps);
    let dc2 = ell_c * ell_c - (rc - rs) * (rc - rs);
    if not_above(dc2, 0.0) {
        return Err(ModelError::Domain {
            quantity: "initial canopy radius R_c0",
            value: rc,
            why: "R_c0 - R_s0 exceeds the stretched uninflated canopy length",
        });
    }
    let mut y = Y::zeros();
    y[SF] = y1[p1::SF];
    y[VF] = y1[p1::VF];
    let joint = y[SF] - p.riser_length_m() * (1.0 + riser_eps);
    y[SS] = joint - dl2.sqrt();
    y[VS] = y[VF];
    y[RS] = rs;
    y[SC] = y[SS] - dc2.sqrt();
    y[VC] = y[VF];
    y[RC] = rc;
    y[GAM] = y1[p1::GAM];
    y[H] = y1[p1::H];
    y[R] = y1[p1::R];
    Ok(y)
}
