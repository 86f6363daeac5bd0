//! The McVey & Wolf (1974) model as pure functions: `(t, state, params, mode)` in, the
//! derivative and every force term, coefficient and geometry value out. No I/O, no
//! mutation; discrete changes of mode happen in `sim`, at located events only.

pub mod crown;
pub mod phase1;
pub mod phase2;

use crate::pb;

/// Number of event functions ("guards") a phase may watch.
pub const N_GUARDS: usize = 10;

/// Everything one evaluation of the right-hand side computed, in the recorded messages.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outputs {
    pub state: pb::State,
    pub forces: pb::Forces,
    pub coef: pb::Coefficients,
    pub geom: pb::Geometry,
    pub derived: pb::Derived,
    /// Event functions; NaN where not watched in the current mode.
    pub guards: [f64; N_GUARDS],
    /// Members past the last point of their load-strain curve: bit 0 lines, bit 1
    /// radials, bit 2 reefing line.
    pub over_range: u8,
    /// Phase II constraint functions g_i, their rates and multipliers (not recorded
    /// separately; the run loop settles the active set with them).
    pub constraint_g: [f64; 3],
    pub constraint_g_dot: [f64; 3],
    pub constraint_lambda: [f64; 3],
    pub constraint_lambda_candidate: [f64; 3],
    /// Gradients (dg/dR_s, dg/dR_c) of the constraints, where computed.
    pub constraint_grad: [(f64, f64); 3],
    /// Right sides -(g'' + 2 w g' + w^2 g) of the constraints with no constraint force.
    pub constraint_b: [f64; 3],
    /// Radial inertias (m_s + m'_Rs, m_c + m'_Rc).
    pub radial_masses: (f64, f64),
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
pub const MEMBER_NAMES: [&str; 3] = ["suspension lines", "canopy radials", "reefing line"];
