//! Nelder-Mead (argmin's) restarted from its own result: the one driver of `fit`'s local
//! searches and the campaign's likelihood fits. Each round starts a new simplex of its
//! own scale at the best point so far (a simplex that collapsed early is not taken for
//! convergence); the caller says the scales, the simplex's shape, what a point found is
//! mapped to (the unit box's projection for `fit`) and when the rounds stop.

use argmin::core::{CostFunction, Executor, State, TerminationReason, TerminationStatus};
use argmin::solver::neldermead::NelderMead;

/// The value an objective's non-finite result is replaced by (the minimiser compares
/// values, and a NaN compares with none).
pub const BAD_POINT: f64 = 1e30;

/// When the rounds stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// After the first round that does not converge (or the last).
    UnlessConverged,
    /// After a round, past the first, that improves the best by no more than 1e-10
    /// (relative, and absolute below 1).
    UnlessImproved,
}

/// How the rounds run.
pub struct Restarts<'a> {
    /// Each round's simplex scale (its length is the most rounds).
    pub scales: &'a [f64],
    /// Nelder-Mead's convergence: the simplex's objectives' standard deviation below it.
    pub sd_tolerance: f64,
    pub max_iters: u64,
    pub stop: Stop,
}

/// Why a round could not run.
#[derive(Debug, Clone, PartialEq)]
pub enum RoundError {
    /// The simplex or the tolerance was refused.
    Setup(String),
    /// The minimiser failed while it ran.
    Run(String),
}

/// What the rounds found.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub x: Vec<f64>,
    pub f: f64,
    /// Whether the last round run converged, and how it ended, in words.
    pub converged: bool,
    pub termination: String,
    /// The round that ended them, counted from 0.
    pub last_round: usize,
    /// A round that could not run (the rounds before it are kept in `x`).
    pub error: Option<RoundError>,
}

/// A round's simplex from the best point and the round's scale.
pub type SimplexAt<'a> = &'a dyn Fn(&[f64], f64) -> Vec<Vec<f64>>;

struct Objective<'a>(&'a (dyn Fn(&[f64]) -> f64 + Sync));

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        Ok((self.0)(p))
    }
}

/// Rounds of Nelder-Mead from `x0` (where `f` is `f0`). `simplex(x, scale)` gives a
/// round's simplex; `on_simplex(round, &simplex)` sees it first (to evaluate it in
/// parallel, or to look at its spread); a round's best point `b` replaces the best so far
/// when `f(b)` is no larger, as `project(b)`.
pub fn rounds(
    f: &(dyn Fn(&[f64]) -> f64 + Sync),
    x0: &[f64],
    f0: f64,
    simplex: SimplexAt,
    on_simplex: &mut dyn FnMut(usize, &[Vec<f64>]),
    project: &dyn Fn(&[f64]) -> Vec<f64>,
    r: &Restarts,
) -> Outcome {
    let mut out = Outcome {
        x: x0.to_vec(),
        f: f0,
        converged: true,
        termination: String::new(),
        last_round: 0,
        error: None,
    };
    for (round, &scale) in r.scales.iter().enumerate() {
        out.last_round = round;
        let s = simplex(&out.x, scale);
        on_simplex(round, &s);
        let solver = match NelderMead::new(s).with_sd_tolerance(r.sd_tolerance) {
            Ok(solver) => solver,
            Err(e) => {
                out.error = Some(RoundError::Setup(e.to_string()));
                break;
            }
        };
        let res = match Executor::new(Objective(f), solver)
            .configure(|st| st.max_iters(r.max_iters))
            .run()
        {
            Ok(res) => res,
            Err(e) => {
                out.error = Some(RoundError::Run(e.to_string()));
                break;
            }
        };
        let status = res.state().get_termination_status().clone();
        let ok = matches!(
            status,
            TerminationStatus::Terminated(TerminationReason::SolverConverged)
        );
        let before = out.f;
        match res.state().get_best_param() {
            Some(b) => {
                let fb = f(b);
                if fb <= out.f {
                    out.x = project(b);
                    out.f = f(&out.x);
                }
            }
            // Nothing found: no round after it can improve on what it started from.
            None if r.stop == Stop::UnlessImproved => break,
            None => {}
        }
        out.converged = ok;
        out.termination = match status {
            TerminationStatus::Terminated(r) => r.text().to_string(),
            TerminationStatus::NotTerminated => "not terminated".into(),
        };
        let stop = match r.stop {
            Stop::UnlessConverged => !ok,
            Stop::UnlessImproved => {
                // (NaN improves on nothing.)
                let improved = out.f < before - 1e-10 * before.abs().max(1.0);
                round > 0 && !improved
            }
        };
        if stop {
            break;
        }
    }
    out
}
