//! The steady full-open shape the inputs imply (MODEL.md section 4, input consistency):
//! a pure function of the parameters, below `config` (which sizes a canopy to its drag
//! area) and `check` (which warns of it).

use super::Params;
use crate::crown;

/// Steady full-open shape implied by the inputs, with the members taken as unstrained.
///
/// Steady descent at full open: drag carries the weight, the over-inflation constraint
/// is active (`theta_c = theta_l + theta_r`: with no reefing line a steady skirt would
/// otherwise put lines and canopy in one line), and its multiplier, which acts on both
/// radii with force `lambda dg/dR`, must be the same from the skirt's radial balance and
/// from the canopy's. The axial balances give the tensions: the canopy's weight comes
/// off its radials and the skirt's off the lines, so `T_c cos theta_c` is less than the
/// drag by a few per cent. The shape is very sensitive to that (and so to a run's
/// deceleration): near `k_R = 0.5` a per cent in the force ratio moves `theta_c` by
/// about a degree. `cos^2 theta_c = 1/(2 k_R)` is the limit of a long frustum and a
/// massless canopy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullOpenShape {
    pub theta_c_rad: f64,
    pub theta_l_rad: f64,
    pub skirt_radius_m: f64,
    pub canopy_radius_m: f64,
    pub uninflated_length_m: f64,
    /// D_p / D_0 = R_c / R_0.
    pub dp_d0: f64,
    /// True when no interior equilibrium exists and the shape sits on the crown limit.
    pub on_crown_limit: bool,
}

struct Shape {
    rs: f64,
    theta_c: f64,
    theta_l: f64,
    l_u: f64,
    residual: f64,
}

fn shape_at(p: &Params, rc: f64, theta_r: f64, k_r: f64) -> Option<Shape> {
    let l_u = p.gore_length_m - crown::arc(p.crown_eccentricity, p.vent_radius_m, rc).length_m;
    if l_u <= 0.0 {
        return None;
    }
    let ll = p.line_length_m;
    // g(R_s) = theta_c - theta_l - theta_r falls as R_s grows: bisection.
    let g = |rs: f64| -> Option<(f64, f64, f64)> {
        let dr = rc - rs;
        if dr.abs() >= l_u || rs >= ll {
            return None;
        }
        let theta_c = dr.atan2((l_u * l_u - dr * dr).sqrt());
        let theta_l = rs.atan2((ll * ll - rs * rs).sqrt());
        Some((theta_c - theta_l - theta_r, theta_c, theta_l))
    };
    let (mut lo, mut hi) = ((rc - l_u).max(0.0) + 1e-9, rc.min(ll) - 1e-9);
    let g_lo = g(lo)?.0;
    let g_hi = g(hi)?.0;
    if g_lo < 0.0 || g_hi > 0.0 {
        return None;
    }
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if g(mid)?.0 > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let rs = 0.5 * (lo + hi);
    let (_, theta_c, theta_l) = g(rs)?;
    let dc = l_u * theta_c.cos();
    let dl = ll * theta_l.cos();
    let g_rs = -dc / (l_u * l_u) - dl / (ll * ll);
    let g_rc = dc / (l_u * l_u);
    // Steady descent, in units of g: drag carries the whole weight; the canopy's own
    // weight comes off its radials, the skirt's off the lines.
    let m_f = p.forebody_mass_kg + 0.5 * p.line_mass_kg;
    let m_c = p.canopy_mass.total() - p.canopy_mass.mass_to(l_u);
    let m_s = 0.5 * p.line_mass_kg + p.canopy_mass.mass_to(l_u);
    let drag = m_f + m_s + m_c;
    let t_c = (m_f + m_s) / theta_c.cos();
    let t_l = m_f / theta_l.cos();
    let f_r = k_r
        * drag
        * p.radial_force_area
            .factor(p.crown_eccentricity, theta_c.sin(), theta_c.cos());
    // lambda from the skirt's radial balance and from the canopy's must agree.
    let lhs = (t_l * theta_l.sin() - t_c * theta_c.sin()) / g_rs;
    let rhs = (t_c * theta_c.sin() - f_r) / g_rc;
    Some(Shape {
        rs,
        theta_c,
        theta_l,
        l_u,
        residual: lhs - rhs,
    })
}

/// The steady full-open drag area of the canopy, m^2: `C_D` at the canopy's porosity on
/// the projected area of the steady full-open shape (`full_open_shape`, members
/// unstrained). What `canopy.drag_area` sizes the canopy to.
pub fn steady_drag_area_m2(p: &Params) -> Option<f64> {
    let f = full_open_shape(p)?;
    let r = f.canopy_radius_m;
    Some(p.cd_line.at(p.porosity) * std::f64::consts::PI * r * r)
}

/// The full-open equilibrium shape, or `None` when the inputs admit none.
pub fn full_open_shape(p: &Params) -> Option<FullOpenShape> {
    let lam = p.porosity;
    let k_r = p.kr_line.at(lam);
    let theta_r = p.theta_r_line.at(lam).max(0.0);
    // R_c at the crown limit.
    let rc_max = crown::radius_for_arc(
        p.crown_eccentricity,
        p.vent_radius_m,
        p.gore_length_m - p.min_uninflated_length_m,
    );
    let n = 400;
    let mut prev: Option<(f64, Shape)> = None;
    let mut found = None;
    for i in 1..=n {
        let rc = p.vent_radius_m + (rc_max - p.vent_radius_m) * i as f64 / n as f64;
        let Some(sh) = shape_at(p, rc, theta_r, k_r) else {
            continue;
        };
        if let Some((rc0, s0)) = &prev {
            if (s0.residual > 0.0) != (sh.residual > 0.0) {
                // Refine the sign change by bisection.
                let (mut a, mut b, ra) = (*rc0, rc, s0.residual);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    match shape_at(p, m, theta_r, k_r) {
                        Some(sm) if (sm.residual > 0.0) == (ra > 0.0) => a = m,
                        Some(_) => b = m,
                        None => break,
                    }
                }
                found = Some(0.5 * (a + b));
            }
        }
        prev = Some((rc, sh));
    }
    let (rc, on_crown_limit) = match found {
        Some(rc) => (rc, false),
        None => (rc_max, true),
    };
    let sh = shape_at(p, rc, theta_r, k_r)?;
    Some(FullOpenShape {
        theta_c_rad: sh.theta_c,
        theta_l_rad: sh.theta_l,
        skirt_radius_m: sh.rs,
        canopy_radius_m: rc,
        uninflated_length_m: sh.l_u,
        dp_d0: rc / p.nominal_radius_m(),
        on_crown_limit,
    })
}
