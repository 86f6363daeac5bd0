//! How a run is integrated and when it ends: the integrators of its two phases
//! (`[integrator]`), and `[simulation]` - its end time and the conditions that end it
//! earlier; without that table, the run goes on to the ground.

use super::build::Check;
use super::file::{Integrator, Simulation};
use super::ConfigError;
use crate::params::Method;

/// Longest run when the input gives no `[simulation]` (it ends on the ground before,
/// from any altitude a parachute is deployed at: 1 h of descent at 5 m/s is 18 km).
pub const DEFAULT_END_TIME_S: f64 = 3600.0;

impl Check<'_> {
    /// `(end time, after full open, steady descent, steady hold)` of `sim`, the default
    /// (to the ground) said in `defaults` when there is none.
    pub(super) fn simulation(
        &self,
        sim: Option<&Simulation>,
        defaults: &mut Vec<String>,
    ) -> Result<(f64, Option<f64>, Option<f64>, f64), ConfigError> {
        let sim = match sim {
            Some(s) => s.clone(),
            None => {
                defaults.push(format!(
                "[simulation]: none given; the run goes on to the ground (ground_altitude), for at most {DEFAULT_END_TIME_S} s"
            ));
                crate::config::file::Simulation {
                    end_time: crate::config::quantity::Quantity::<0, 0, 1, 0>(DEFAULT_END_TIME_S),
                    after_full_open: None,
                    steady_descent: None,
                    steady_hold: None,
                }
            }
        };
        let end_time_s = self.positive("simulation.end_time", sim.end_time.si())?;
        let after_full_open_s = sim.after_full_open.map(|x| x.si());
        if after_full_open_s.is_some_and(|a| a < 0.0) {
            return Err(self.err("simulation.after_full_open", "must not be negative"));
        }
        let steady_descent_g = sim.steady_descent.map(|x| x.si());
        if steady_descent_g.is_some_and(|s| s <= 0.0) {
            return Err(self.err(
                "simulation.steady_descent",
                "must be positive (an acceleration in g)",
            ));
        }
        let steady_hold_s = sim.steady_hold.map_or(0.5, |x| x.si());
        if steady_hold_s < 0.0 {
            return Err(self.err("simulation.steady_hold", "must not be negative"));
        }
        Ok((
            end_time_s,
            after_full_open_s,
            steady_descent_g,
            steady_hold_s,
        ))
    }

    /// The integrators of phase I and phase II.
    pub(super) fn methods(&self, ig: &Integrator) -> Result<(Method, Method), ConfigError> {
        let deployment_method = match ig.deployment_method.as_deref().unwrap_or("rodas4") {
            "rodas4" => Method::Rodas4,
            "dopri5" => Method::Dopri5,
            other => {
                return Err(self.err(
                    "integrator.deployment_method",
                    format!("unknown method '{other}' (expected rodas4 or dopri5)"),
                ))
            }
        };
        let inflation_method = match ig.inflation_method.as_deref().unwrap_or("auto") {
            "auto" => Method::Auto,
            "dopri5" => Method::Dopri5,
            "sdirk4" => Method::Sdirk4,
            other => {
                return Err(self.err(
                    "integrator.inflation_method",
                    format!("unknown method '{other}' (expected auto, dopri5 or sdirk4)"),
                ))
            }
        };
        Ok((deployment_method, inflation_method))
    }
}
