//! Phase II's discrete mode, the event functions and constraint data one evaluation
//! hands the run loop, and the constraints' working values within an evaluation.

/// The event functions of phase II at one point; `None` where not watched in the mode.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Guards {
    /// Strains of the suspension lines, the radials and the reefing line (slack/taut).
    pub line_strain: f64,
    pub canopy_strain: f64,
    pub reef_strain: f64,
    /// The canopy's radial velocity u_c, while full open is watched (its first maximum
    /// of R_c after the last disreef).
    pub full_open: Option<f64>,
    /// Distance of L_u inside its mass-distribution interval (`Mode::mass_span`).
    pub mass_span: f64,
    /// The forebody's velocity along its path: through 0 it comes to rest (apogee), where
    /// the model ends.
    pub forebody_velocity: f64,
    /// Altitude above the ground, h - h_ground: through 0 the run ends (touchdown).
    pub height_above_ground: f64,
    /// `g_i + slack_i` of each constraint while it is inactive (engages falling through 0).
    pub engage: [Option<f64>; 3],
    /// The multiplier of each constraint while active (releases falling through 0); while
    /// inactive, the multiplier it would have (engages rising through 0 when violated).
    pub multiplier: [f64; 3],
}

/// What the run loop needs of one evaluation besides the recorded outputs: the event
/// functions and the constraint data it settles the active set and impacts with.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Solver {
    pub guards: Guards,
    /// Constraint functions g_i, their rates and multipliers.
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

impl Solver {
    /// What an evaluation hands the run loop: its `guards` with the constraints' own
    /// (from `c` in `mode`) filled in, the constraint data, the radial inertias.
    pub(super) fn new(
        mode: &Mode,
        c: &Constrained,
        guards: Guards,
        radial_masses: (f64, f64),
    ) -> Solver {
        // Inactive: g + slack (engage when it falls through 0). Active: the multiplier
        // (release when it falls through 0). Inactive and violated beyond the slack
        // (just released while lagging): the multiplier it would have (engage when it
        // rises through 0).
        let engage =
            std::array::from_fn(|i| (!mode.active[i]).then(|| c.g_val[i] + ENGAGE_SLACK[i]));
        let multiplier = std::array::from_fn(|i| {
            if mode.active[i] {
                c.lambda[i]
            } else {
                c.lambda_cand[i]
            }
        });
        Solver {
            guards: Guards {
                engage,
                multiplier,
                ..guards
            },
            constraint_g: c.g_val,
            constraint_g_dot: c.g_dot,
            constraint_lambda: c.lambda,
            constraint_lambda_candidate: c.lambda_cand,
            constraint_grad: c.grad,
            constraint_b: c.b_out,
            radial_masses,
        }
    }
}

/// An inactive constraint engages when its function falls to `-slack`, not 0: a
/// constraint just released sits at g = 0 to rounding, and must not re-engage at once
/// (rad for over-inflation, m for the other two). The engagement point is then pulled
/// back to g = 0 by the stabilisation.
pub const ENGAGE_SLACK: [f64; 3] = [1e-6, 1e-7, 1e-7];

/// Discrete mode of phase II.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Reefing stage in force, 0-based; `stages.len()` is full open.
    pub stage: usize,
    pub active: [bool; 3],
    /// Watch for the first maximum of R_c (after the last disreef).
    pub watch_full_open: bool,
    /// The interval of the canopy mass distribution's breakpoints that L_u is in (its
    /// density jumps or kinks at the ends: leaving it is an event).
    pub mass_span: (f64, f64),
}

/// The unilateral constraints at one evaluation: functions, rates, multipliers (of the
/// active set, and the candidates of violated inactive ones), gradients, right sides,
/// and the constraint forces on the two radial coordinates.
pub(super) struct Constrained {
    pub(super) g_val: [f64; 3],
    pub(super) g_dot: [f64; 3],
    pub(super) lambda: [f64; 3],
    pub(super) lambda_cand: [f64; 3],
    pub(super) grad: [(f64, f64); 3],
    pub(super) b_out: [f64; 3],
    pub(super) con_rs: f64,
    pub(super) con_rc: f64,
}

impl Constrained {
    /// None active and none asked for.
    pub(super) const NONE: Constrained = Constrained {
        g_val: [f64::NAN; 3],
        g_dot: [f64::NAN; 3],
        lambda: [0.0; 3],
        lambda_cand: [f64::NAN; 3],
        grad: [(f64::NAN, f64::NAN); 3],
        b_out: [f64::NAN; 3],
        con_rs: 0.0,
        con_rc: 0.0,
    };
}
