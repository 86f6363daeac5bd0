//! A canopy given by its drag area (`canopy.drag_area`) instead of its size: the nominal
//! diameter whose steady full-open drag area (`params::full_open::steady_drag_area_m2`: `C_D` at the
//! canopy's porosity on the projected area of the steady full-open shape, members
//! unstrained) is the given one. Everything given relative to the canopy (line length
//! ratio, radii in per cent of `R_0`, a relative vent) follows the size found; masses
//! given in kilograms do not.

use super::build::Check;
use super::file::InputFile;
use super::quantity::Quantity;
use super::ConfigError;
use crate::params::full_open::steady_drag_area_m2;
use crate::params::Params;

/// Relative tolerance of the drag area found.
const RTOL: f64 = 1e-10;

/// The parameters of `f` with the nominal diameter that gives the steady full-open drag
/// area `target` (m^2).
pub(super) fn sized(c: &Check, f: &InputFile, target: f64) -> Result<Params, ConfigError> {
    let field = "canopy.drag_area";
    if f.canopy.nominal_diameter.is_some() || f.canopy.gore_length.is_some() {
        return Err(c.err(
            field,
            "gives the canopy's size: leave out canopy.nominal_diameter and canopy.gore_length (or give one of them, not the drag area)",
        ));
    }
    if !(target > 0.0 && target.is_finite()) {
        return Err(c.err(field, format!("must be a positive area (got {target} m^2)")));
    }
    let at = |d0: f64| -> Result<(Params, f64), ConfigError> {
        let mut g = f.clone();
        g.canopy.drag_area = None;
        g.canopy.nominal_diameter = Some(Quantity(d0));
        let p = c.params(&g).map_err(|e| ConfigError {
            kind: crate::config::ConfigErrorKind::Invalid,
            message: format!(
                "{} (with the nominal diameter {d0:.4} m tried for {field} = {target} m^2)",
                e.message
            ),
            ..e
        })?;
        let a = steady_drag_area_m2(&p).ok_or_else(|| {
            c.err(
                field,
                format!("the canopy has no steady full-open shape at D_0 = {d0:.4} m, so no drag area to size it by"),
            )
        })?;
        Ok((p, a))
    };
    // The drag area grows about as D_0^2: a secant on ln(area) against ln(D_0) from the
    // size a nominal drag coefficient of 0.75 would give, kept inside a bracket.
    let mut x0 = (4.0 * target / (std::f64::consts::PI * 0.75)).sqrt().ln();
    let (_, a0) = at(x0.exp())?;
    let mut g0 = a0.ln() - target.ln();
    let mut x1 = x0 - 0.5 * g0;
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for _ in 0..60 {
        let (p, a1) = at(x1.exp())?;
        let g1 = a1.ln() - target.ln();
        if g1.abs() <= RTOL {
            return Ok(p);
        }
        if g1 > 0.0 {
            hi = hi.min(x1);
        } else {
            lo = lo.max(x1);
        }
        let mut next = if g1 != g0 {
            x1 - g1 * (x1 - x0) / (g1 - g0)
        } else {
            x1 - 0.5 * g1
        };
        if !(next > lo && next < hi && next.is_finite()) {
            next = if lo.is_finite() && hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                x1 - 0.5 * g1
            };
        }
        (x0, g0, x1) = (x1, g1, next);
    }
    Err(c.err(
        field,
        format!("no nominal diameter found whose steady full-open drag area is {target} m^2"),
    ))
}
