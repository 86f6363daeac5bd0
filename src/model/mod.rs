//! The McVey & Wolf (1974) model as pure functions: `(t, state, params, mode)` in, the
//! derivative and every force term, coefficient and geometry value out. No I/O, no
//! mutation; discrete changes of mode happen in `sim`, at located events only.

/// `eval` (the right-hand side with everything it computes) and `deriv` (the
/// derivative alone, for the integrator's inner stages) of a phase module, from its
/// `compute(p, t, y, mode, out)` and the type of its solver data.
macro_rules! entry_points {
    ($solver:ty) => {
        /// The right-hand side at `(t, y)` in `mode`, with the recorded outputs and what
        /// the run loop needs of it (boxed: a kilobyte that the integrator and the run
        /// loop hand on several times per step).
        pub fn eval(
            p: &Params,
            t: f64,
            y: &Y,
            mode: &Mode,
        ) -> Result<(Y, Box<(Outputs, $solver)>), ModelError> {
            let mut o = Box::new((Outputs::default(), <$solver>::default()));
            let dy = compute(p, t, y, mode, Some(&mut o))?;
            Ok((dy, o))
        }

        /// The derivative alone.
        pub fn deriv(p: &Params, t: f64, y: &Y, mode: &Mode) -> Result<Y, ModelError> {
            compute(p, t, y, mode, None)
        }
    };
}

mod constraints;
pub use crate::crown;
pub mod elementary;
pub mod phase1;
pub mod phase2;
pub mod series;

use crate::records as rec;

/// The air at altitude `h_m` for either phase's right-hand side: an altitude outside the
/// atmosphere's range is a domain error (naming it), not an extrapolation.
#[inline(always)]
fn air(p: &crate::params::Params, h_m: f64) -> Result<crate::atmosphere::Air, ModelError> {
    if !p.atmosphere.covers(h_m) {
        return Err(ModelError::Domain {
            quantity: "altitude h",
            value: h_m,
            why: "the US Standard Atmosphere 1976 covers -5 000 m to 86 000 m",
        });
    }
    Ok(p.atmosphere.at(h_m))
}

/// Everything one evaluation of the right-hand side computed that is recorded: the
/// plain structs of the schema's per-step messages (`records`), and which members are
/// past their load-strain tables. What only the run loop needs (event functions,
/// constraint data) is returned beside it by each phase.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outputs {
    pub state: rec::State,
    pub forces: rec::Forces,
    pub coef: rec::Coefficients,
    pub geom: rec::Geometry,
    pub derived: rec::Derived,
    /// Members past the last point of their load-strain curve: bit 0 lines, bit 1
    /// radials, bit 2 reefing line.
    pub over_range: u8,
}

impl Outputs {
    fn stamp(&mut self, t: f64) {
        self.state.t_s = t;
        self.forces.t_s = t;
        self.coef.t_s = t;
        self.geom.t_s = t;
        self.derived.t_s = t;
    }
}

/// A state the model cannot evaluate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A geometric quantity left its domain (a length through zero, a radius below the
    /// vent...). Names the quantity and its value.
    #[error("{quantity} = {value} is outside its domain ({why})")]
    Domain {
        quantity: &'static str,
        value: f64,
        why: &'static str,
    },
}

/// Names of the member bits in `Outputs::over_range`.
pub const MEMBER_NAMES: [&str; 4] = [
    "suspension lines",
    "canopy radials",
    "reefing line",
    "riser",
];
