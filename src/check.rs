//! Consistency checks of an input beyond validity (MODEL.md section 4, input
//! consistency): warnings for `chutesim check`, and the full-open shape the inputs
//! imply.

use crate::model::crown;
use crate::params::Params;

/// Steady full-open shape implied by the inputs, unstrained: the canopy angle from
/// radial equilibrium `cos^2 theta_c = 1/(2 k_R)`, the line angle from the active
/// over-inflation constraint `theta_l = theta_c - theta_r` (a steady skirt with no
/// reefing line would otherwise put lines and canopy in one line), and the radii from
/// the line length, the gore length and the crown arc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullOpenShape {
    pub theta_c_rad: f64,
    pub theta_l_rad: f64,
    pub skirt_radius_m: f64,
    pub canopy_radius_m: f64,
    pub uninflated_length_m: f64,
    /// D_p / D_0 = R_c / R_0.
    pub dp_d0: f64,
}

/// The full-open equilibrium shape, or `None` when `k_R < 0.5` leaves no equilibrium.
pub fn full_open_shape(p: &Params) -> Option<FullOpenShape> {
    let lam = p.porosity;
    let k_r = p.kr_line.at(lam);
    if k_r < 0.5 {
        return None;
    }
    let theta_c = (1.0 / (2.0 * k_r)).sqrt().acos();
    let theta_l = (theta_c - p.theta_r_line.at(lam).max(0.0)).max(0.0);
    let r_s = p.line_length_m * theta_l.sin();
    // R_c = R_s + L_u(R_c) sin(theta_c): the right side falls as R_c grows (the crown
    // takes more of the gore), so bisection on [R_v, R_s + L_gore].
    let f = |rc: f64| {
        let l_u = p.gore_length_m - crown::arc(p.crown_eccentricity, p.vent_radius_m, rc).length_m;
        rc - r_s - l_u.max(p.min_uninflated_length_m) * theta_c.sin()
    };
    let (mut lo, mut hi) = (p.vent_radius_m.max(r_s) + 1e-9, r_s + p.gore_length_m);
    if f(lo) > 0.0 {
        return None;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let rc = 0.5 * (lo + hi);
    let l_u = p.gore_length_m - crown::arc(p.crown_eccentricity, p.vent_radius_m, rc).length_m;
    Some(FullOpenShape {
        theta_c_rad: theta_c,
        theta_l_rad: theta_l,
        skirt_radius_m: r_s,
        canopy_radius_m: rc,
        uninflated_length_m: l_u,
        dp_d0: rc / p.nominal_radius_m(),
    })
}

/// Warnings about inputs that are valid but physically doubtful.
pub fn warnings(p: &Params) -> Vec<String> {
    let mut w = vec![];
    // k_R must stay above 0.5 over the porosities the run reaches: from the constructed
    // porosity of each stage up to the corrected porosity at the radials' last strain.
    let eps_max = p.radials.curve.last_strain();
    let mut porosities: Vec<(String, f64)> = p
        .stages
        .iter()
        .enumerate()
        .map(|(i, s)| (format!("reefed stage {}", i + 1), s.porosity))
        .collect();
    porosities.push(("full open".into(), p.porosity));
    for (label, lam_g) in porosities {
        let lam_max = (lam_g + eps_max) / (1.0 + eps_max);
        let k_lo = p.kr_line.at(lam_g).min(p.kr_line.at(lam_max));
        if k_lo < 0.5 {
            w.push(format!(
                "{label}: the radial-force ratio k_R falls to {k_lo:.3} (< 0.5) for porosities between {:.1} % and {:.1} % (canopy strain up to {:.1} %): no radial equilibrium exists there (cos^2 theta_c = 1/(2 k_R))",
                lam_g * 100.0,
                lam_max * 100.0,
                eps_max * 100.0
            ));
        }
    }
    match full_open_shape(p) {
        None => w.push("no full-open equilibrium shape: k_R at the constructed porosity is below 0.5 or the geometry admits none".into()),
        Some(s) => {
            if !(0.60..=0.75).contains(&s.dp_d0) {
                w.push(format!(
                    "the full-open equilibrium gives D_p/D_0 = {:.3}; conical ribbon canopies reach about 0.67-0.70",
                    s.dp_d0
                ));
            }
            if s.uninflated_length_m <= p.min_uninflated_length_m * 1.0001 {
                w.push("the full-open equilibrium sits on the crown limit (canopy.min_uninflated_length)".into());
            }
        }
    }
    w
}
