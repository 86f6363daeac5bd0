//! What a fit reports: per parameter, per case (offset, noise, verdict), the objective.

use super::verdict::CaseVerdict;
use super::{CaseRun, Objective, PhaseChoice};
use crate::compare::Polarity;
use serde::Serialize;

/// What one case came to at the best point.
#[derive(Debug, Clone, Serialize)]
pub struct CaseOut {
    pub log: String,
    pub sets: Vec<String>,
    /// Added to the log's time to put it on the run's (fitted).
    pub offset_s: f64,
    /// Its standard error and 95 % interval (from the likelihood's curvature).
    pub offset_sd_s: Option<f64>,
    pub offset_ci95_s: Option<[f64; 2]>,
    /// The window the offset was searched in, and whether it ended on its edge.
    pub offset_window_s: [f64; 2],
    pub offset_at_bound: bool,
    pub polarity: Polarity,
    /// Replay's aligned correlation at the best point.
    pub correlation: f64,
    /// Replay's metric (the objective's kind, nrmse for the likelihood) at the start and
    /// the best point.
    pub objective_start: f64,
    pub objective_end: f64,
    pub nrmse_end: f64,
    /// The compared part of the run (run time).
    pub window_s: [f64; 2],
    /// Autoregressive order of the noise (0: white).
    pub noise_order: usize,
    pub verdict: CaseVerdict,
    /// With no `--anti-alias` (the likelihood): a low-pass on the logger tried beside
    /// none.
    pub logger_check: Option<super::logger_check::LoggerCheck>,
}

/// One fitted parameter.
#[derive(Debug, Clone, Serialize)]
pub struct ParamOut {
    pub path: String,
    pub value_si: f64,
    pub unit: String,
    /// The value in the unit its bounds were written in.
    pub value: String,
    pub start_si: f64,
    pub bounds_si: [f64; 2],
    /// The 95 % profile-likelihood interval, within the bounds (null: no interval for
    /// this objective).
    pub ci95_si: Option<[f64; 2]>,
    /// Whether each end is where the profile crossed (false: the end is the bound, the
    /// log does not resolve that side).
    pub ci95_resolved: [bool; 2],
    /// "two-sided", "lower limit only", "upper limit only", "unbounded", "not computed".
    pub interval: String,
    /// Standard error: half the two-sided interval over 1.96 (null otherwise).
    pub sd_si: Option<f64>,
    /// Both ends of the interval resolved by the log.
    pub informed: bool,
    /// The best value lies on a bound.
    pub at_bound: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct ObjectiveOut {
    pub kind: Objective,
    pub phase: PhaseChoice,
    pub start: f64,
    pub end: f64,
}

/// Everything a fit found.
#[derive(Debug, Clone, Serialize)]
pub struct FitResult {
    pub parameters: Vec<ParamOut>,
    pub objective: ObjectiveOut,
    pub evaluations: usize,
    pub failed_evaluations: usize,
    pub wall_time_s: f64,
    /// The minimiser converged (Nelder-Mead's spread criterion in its last round).
    pub converged: bool,
    pub termination: String,
    /// The residuals at the optimum are consistent with the log's own noise (every case).
    pub explains_log: bool,
    pub explains_reason: String,
    /// Correlation matrix of the parameters, in their order (null where not informed).
    pub correlation: Vec<Vec<Option<f64>>>,
    pub design_points: usize,
    /// Evaluations of the objective by stage (design, local searches, noise order,
    /// profiles).
    pub evaluations_by_stage: Vec<(String, usize)>,
    pub starts: usize,
    pub cases: Vec<CaseOut>,
    pub warnings: Vec<String>,
    /// What the search did (starts on a plateau, how logs were aligned).
    pub notes: Vec<String>,
    #[serde(skip)]
    pub start_runs: Vec<CaseRun>,
    #[serde(skip)]
    pub best_runs: Vec<CaseRun>,
    #[serde(skip)]
    pub best_theta: Vec<f64>,
}

impl ParamOut {
    /// The interval in words (`show` writes a value in the bounds' unit); the text
    /// summary, the fitted input's comments and the warnings say the same.
    pub fn interval_text(&self, show: &dyn Fn(f64) -> String) -> String {
        let [lo, hi] = self.bounds_si;
        match (self.ci95_si, self.interval.as_str()) {
            (Some([a, b]), "two-sided") => format!("{} .. {}", show(a), show(b)),
            (Some([a, _]), "lower limit only") => {
                format!(
                    "above {} (not resolved up to the bound {})",
                    show(a),
                    show(hi)
                )
            }
            (Some([_, b]), "upper limit only") => {
                format!(
                    "below {} (not resolved down to the bound {})",
                    show(b),
                    show(lo)
                )
            }
            (Some(_), _) => format!("not informed: anywhere in {} .. {}", show(lo), show(hi)),
            (None, _) => "no interval (objective without a noise model)".into(),
        }
    }
}
