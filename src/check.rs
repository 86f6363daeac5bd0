//! Consistency checks of an input beyond validity (MODEL.md section 4, input
//! consistency): warnings for `chutesim check` (the full-open shape the inputs imply is
//! `params::full_open`'s, named here too).

pub use crate::params::full_open::{full_open_shape, steady_drag_area_m2, FullOpenShape};
use crate::params::Params;

/// Warnings about inputs that are valid but physically doubtful.
pub fn warnings(p: &Params) -> Vec<String> {
    let mut w = radial_ratio_warnings(p);
    w.extend(descent_warning(p));
    match full_open_shape(p) {
        None => w.push("no full-open equilibrium shape: k_R at the constructed porosity admits none (below 0.5 on MODEL.md's area, not positive on the crown's) or the geometry admits none".into()),
        Some(s) => {
            if !(0.60..=0.75).contains(&s.dp_d0) {
                // Knacke, NWC TP 6575 (1992), Table 2-1: flat circular 0.67-0.70,
                // conical ribbon about 0.70 (0.67-0.70 over the ribbon canopies).
                let kind = p.canopy_kind.as_deref().unwrap_or("conical_ribbon").replace('_', " ");
                w.push(format!(
                    "the full-open equilibrium gives D_p/D_0 = {:.3}; {kind} canopies reach about 0.67-0.70 (Knacke, Table 2-1)",
                    s.dp_d0
                ));
            }
            if s.on_crown_limit {
                w.push("the full-open equilibrium sits on the crown limit (canopy.min_uninflated_length)".into());
            }
        }
    }
    w
}

/// The forebody's speed of steady descent along a steep path (drag = the weight's
/// component along it) at the deployment altitude, against the stated deployment
/// velocity: a rocket under its drogue is in steady descent, so a velocity far from that
/// speed says the drag area (or the velocity) is not the system's, and what drag area
/// the stated velocity implies. Paths shallower than 60 deg (an aircraft release, a
/// boost) are not steady and are not checked. Before first motion the pack is in (or
/// on) the forebody: their weight together against the forebody's drag, and with a pilot
/// (a drogue that pulls the main) the pilot's too. Cheap: `simulate` prints it too.
pub fn descent_warning(p: &Params) -> Option<String> {
    let gamma = p.flight_path_angle_rad;
    if gamma < 60f64.to_radians() || !p.atmosphere.covers(p.deployment_altitude_m) {
        return None;
    }
    let rho = p.atmosphere.at(p.deployment_altitude_m).density_kg_m3;
    let pilot = p.bag_launch == crate::params::BagLaunch::Pilot;
    let pilot_cds = if pilot { p.pilot_drag_area_m2 } else { 0.0 };
    let w = (p.forebody_mass_kg + p.bag_mass_kg()) * p.gravity_m_s2 * gamma.sin();
    let v = p.deployment_velocity_m_s;
    if !(rho > 0.0 && w > 0.0 && v > 0.0) {
        return None;
    }
    let implied = 2.0 * w / (rho * v * v) - pilot_cds;
    let cds = p.forebody_drag_area_m2 + pilot_cds;
    let vt = if cds > 0.0 {
        (2.0 * w / (rho * cds)).sqrt()
    } else {
        f64::INFINITY
    };
    let ratio = v / vt;
    if (2.0 / 3.0..=1.5).contains(&ratio) {
        return None;
    }
    let on = if pilot {
        format!(" (with its pilot's {pilot_cds:.4} m^2)")
    } else {
        String::new()
    };
    Some(format!(
        "forebody: with its drag area {cds:.4} m^2{on} at the deployment altitude ({:.0} m, air {rho:.4} kg/m^3) it descends steadily with its pack at {vt:.1} m/s on its {:.0}-deg path (drag = weight along it), and the deployment velocity is {v:.1} m/s ({ratio:.2} of it): if the forebody is in steady descent (a rocket under its drogue) the stated velocity implies a forebody drag area of {implied:.4} m^2 (forebody.drag_area); otherwise it {} from first motion on",
        p.deployment_altitude_m,
        gamma.to_degrees(),
        if ratio < 1.0 { "accelerates" } else { "slows" }
    ))
}

/// The stages whose radial-force ratio admits no radial equilibrium over the porosities
/// they reach (a canopy that cannot hold its crown open). Cheap: `simulate` prints them
/// before it runs, `check` with the rest.
pub fn radial_ratio_warnings(p: &Params) -> Vec<String> {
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
        // MODEL.md's area 2 S_c sin cos needs 2 k_R cos^2 = 1; on the crown's area
        // (tan(theta_c - theta_r) ~ 2 e_c k_R) any positive k_R has an equilibrium.
        let (k_min, bad) = match p.radial_force_area {
            crate::params::RadialForceArea::Paper => (0.5, k_lo < 0.5),
            crate::params::RadialForceArea::Crown => (0.0, k_lo <= 0.0),
        };
        if bad {
            w.push(format!(
                "{label}: the radial-force ratio k_R falls to {k_lo:.3} (<{} {k_min}) for porosities between {:.1} % and {:.1} % (canopy strain up to {:.1} %): no radial equilibrium exists there{}",
                if k_min == 0.0 { "=" } else { "" },
                lam_g * 100.0,
                lam_max * 100.0,
                eps_max * 100.0,
                if k_min == 0.5 { " (cos^2 theta_c = 1/(2 k_R))" } else { "" }
            ));
        }
    }
    w
}
