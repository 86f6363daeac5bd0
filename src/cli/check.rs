//! `chutesim check`: validate an input file without running it, and print the sizes as
//! the model uses them.

use super::{Failure, Input};
use crate::{calibrate, config, outln};
use clap::Args;

#[derive(Args)]
pub struct CheckArgs {
    #[command(flatten)]
    input: Input,
}

pub fn check(args: CheckArgs) -> Result<u8, Failure> {
    let input = args.input;
    let (src, p) = config::load(&input.config, &input.set.sets)?;
    // The anchors' overrides and the Monte Carlo distributions are part of the input:
    // check them too.
    calibrate::check_anchors(&src)?;
    crate::sweep::draws(&src)?;
    for w in crate::check::warnings(&p) {
        eprintln!("warning: {w}");
    }
    outln!("{}: ok ({})", input.config.display(), p.name);
    // What the input left to the defaults, each once.
    for d in &p.defaults {
        outln!("default: {d}");
    }
    // The sizes as the model uses them (derived or relative ones resolved).
    outln!(
        "canopy: D_0 = {:.4} m, gore length {:.4} m, vent radius {:.4} m, lines {:.4} m; initial radii R_s0 = {:.4} m, R_c0 = {:.4} m; skirt floor {:.4} m, crown limit {:.4} m",
        p.nominal_diameter_m,
        p.gore_length_m,
        p.vent_radius_m,
        p.line_length_m,
        p.initial_skirt_radius_m,
        p.initial_canopy_radius_m,
        p.min_skirt_radius_m,
        p.min_uninflated_length_m
    );
    outln!("deployment: {}", p.deployment_description());
    if let Some(f) = crate::check::full_open_shape(&p) {
        outln!(
            "steady full-open shape (descent, unstrained): D_p/D_0 = {:.3}, theta_c = {:.1} deg, theta_l = {:.1} deg, R_s/R_0 = {:.3}, L_u = {:.3} m",
            f.dp_d0,
            f.theta_c_rad.to_degrees(),
            f.theta_l_rad.to_degrees(),
            f.skirt_radius_m / p.nominal_radius_m(),
            f.uninflated_length_m
        );
    }
    if let Some(a) = crate::check::steady_drag_area_m2(&p) {
        outln!(
            "steady full-open drag area: {a:.4} m^2 (C_D {:.3} on the projected area; what canopy.drag_area sizes the canopy to)",
            p.cd_line.at(p.porosity)
        );
    }
    Ok(0)
}
