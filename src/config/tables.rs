//! `Check::params`'s parts by input table: the flight conditions (`[environment]`,
//! `[atmosphere]`, `[deployment]`), the canopy's apparent masses and force coefficients
//! (`[canopy.apparent_mass]`, `[canopy.coefficients]`), the mass along the deployed
//! column and the canopy, the reefing stages (`[reefing]`) and the integrator
//! (`[integrator]`); the others are in `parts.rs`, `hardware.rs`, `simulation.rs`.

use super::build::{Check, DEFAULT_INITIAL_LENGTH_M};
use super::file::{ApparentMass, Canopy, Coefficients, InputFile, Integrator, MassDistribution};
use super::quantity::Ratio;
use super::ConfigError;
use crate::atmosphere::{Atmosphere, Us76};
use crate::params::*;
use crate::table::Line;
use crate::units::G0;

/// The flight conditions at first motion.
pub(super) struct Flight {
    pub gravity_m_s2: f64,
    pub atmosphere: Atmosphere,
    pub atmosphere_description: String,
    pub deployment_altitude_m: f64,
    pub flight_path_angle_rad: f64,
    pub ground_altitude_m: f64,
    pub deployment_velocity_m_s: f64,
    pub initial_length_m: f64,
    pub bag_ejection_velocity_m_s: f64,
}

/// The canopy's force coefficients and how the radial force is taken.
pub(super) struct Aerodynamics {
    pub cd_line: Line,
    pub kr_line: Line,
    pub theta_r_line: Line,
    pub radial_force_area: RadialForceArea,
    pub radial_pressure: RadialPressure,
}

/// The integrator's settings.
pub(super) struct Integration {
    pub rtol: f64,
    pub atol: f64,
    pub max_step_s: f64,
    pub min_step_s: f64,
    pub initial_step_s: f64,
    pub event_tolerance_s: f64,
    pub deployment_method: Method,
    pub inflation_method: Method,
    pub descent_max_step_s: f64,
}

impl Check<'_> {
    /// `[environment]`, `[atmosphere]` and `[deployment]`'s conditions.
    pub(super) fn flight(&self, f: &InputFile) -> Result<Flight, ConfigError> {
        let gravity_m_s2 = f.environment.gravity.map_or(G0, |g| g.si());
        if gravity_m_s2 < 0.0 {
            return Err(self.err("environment.gravity", "must not be negative"));
        }
        // `atmosphere.density` overrides the model (0 is a vacuum).
        let model = f.atmosphere.model.as_deref().unwrap_or("us1976");
        if model != "us1976" {
            return Err(self.err(
                "atmosphere.model",
                format!(
                    "unknown model '{model}' (expected \"us1976\", or give atmosphere.density)"
                ),
            ));
        }
        let (atmosphere, atmosphere_description) = match f.atmosphere.density.map(|d| d.si()) {
            Some(d) if d < 0.0 => {
                return Err(self.err("atmosphere.density", "must not be negative"))
            }
            Some(d) => (
                Atmosphere::Constant { density_kg_m3: d },
                format!("constant density {d} kg/m^3"),
            ),
            None => (
                Atmosphere::Standard1976(Us76::new()),
                "US Standard Atmosphere 1976".into(),
            ),
        };
        let d = &f.deployment;
        let deployment_altitude_m = d.altitude.si();
        let flight_path_angle_rad = d.flight_path_angle.si();
        if flight_path_angle_rad.abs() > std::f64::consts::FRAC_PI_2 + 1e-12 {
            return Err(self.err(
                "deployment.flight_path_angle",
                "must be between -90 deg and 90 deg (measured below the horizontal)",
            ));
        }
        let ground_altitude_m = f.environment.ground_altitude.map_or(0.0, |g| g.si());
        if ground_altitude_m >= deployment_altitude_m {
            return Err(self.err(
                "environment.ground_altitude",
                format!(
                "{ground_altitude_m} m is not below deployment.altitude ({deployment_altitude_m} m)"
            ),
            ));
        }
        if let Atmosphere::Standard1976(_) = atmosphere {
            let (lo, hi) = crate::atmosphere::US76_RANGE_M;
            if ground_altitude_m < lo {
                return Err(self.err(
                "environment.ground_altitude",
                format!(
                    "{ground_altitude_m} m is below the US Standard Atmosphere 1976 ({lo} m to {hi} m)"
                ),
            ));
            }
            if deployment_altitude_m > hi {
                return Err(self.err(
                "deployment.altitude",
                format!(
                    "{deployment_altitude_m} m is above the US Standard Atmosphere 1976 ({lo} m to {hi} m)"
                ),
            ));
            }
        }
        let rho0 = atmosphere.at(deployment_altitude_m).density_kg_m3;
        let deployment_velocity_m_s = match (d.velocity, d.dynamic_pressure) {
            (Some(_), Some(_)) => {
                return Err(self.err(
                    "deployment.velocity",
                    "give either deployment.velocity or deployment.dynamic_pressure, not both",
                ))
            }
            (None, None) => {
                return Err(self.err(
                    "deployment",
                    "missing deployment.velocity or deployment.dynamic_pressure",
                ))
            }
            (Some(v), None) => self.positive("deployment.velocity", v.si())?,
            (None, Some(q)) => {
                let q = self.positive("deployment.dynamic_pressure", q.si())?;
                if rho0 <= 0.0 {
                    return Err(self.err(
                        "deployment.dynamic_pressure",
                        "cannot be turned into a velocity in a vacuum: give deployment.velocity",
                    ));
                }
                (2.0 * q / rho0).sqrt()
            }
        };
        let initial_length_m = match d.initial_length {
            Some(l) => self.positive("deployment.initial_length", l.si())?,
            None => DEFAULT_INITIAL_LENGTH_M,
        };
        let bag_ejection_velocity_m_s = d.bag_ejection_velocity.map_or(0.0, |v| v.si());
        // A charge or mortar gives the pack its speed relative to the forebody, faster
        // than the descent included (the pack then moves against the flight direction).
        if !(bag_ejection_velocity_m_s >= 0.0 && bag_ejection_velocity_m_s.is_finite()) {
            return Err(self.err(
                "deployment.bag_ejection_velocity",
                format!("must be a finite speed of at least 0 (got {bag_ejection_velocity_m_s})"),
            ));
        }
        Ok(Flight {
            gravity_m_s2,
            atmosphere,
            atmosphere_description,
            deployment_altitude_m,
            flight_path_angle_rad,
            ground_altitude_m,
            deployment_velocity_m_s,
            initial_length_m,
            bag_ejection_velocity_m_s,
        })
    }

    /// `[canopy.apparent_mass]`: the coefficients B_xc, B_Rs, B_Rc (MODEL.md's defaults).
    pub(super) fn apparent_mass(&self, am: &ApparentMass) -> Result<(f64, f64, f64), ConfigError> {
        let b_xc = am.axial.map_or(0.25, |x| x.si());
        let b_rs = am.skirt_radial.map_or(0.5, |x| x.si());
        let b_rc = am.canopy_radial.map_or(0.5, |x| x.si());
        for (p, v) in [
            ("canopy.apparent_mass.axial", b_xc),
            ("canopy.apparent_mass.skirt_radial", b_rs),
            ("canopy.apparent_mass.canopy_radial", b_rc),
        ] {
            if v < 0.0 {
                return Err(self.err(p, "must not be negative"));
            }
        }
        Ok((b_xc, b_rs, b_rc))
    }

    /// `[canopy.coefficients]`: the drag, radial-ratio and over-inflation lines, the
    /// radial force's area and pressure.
    pub(super) fn aerodynamics(&self, co: &Coefficients) -> Result<Aerodynamics, ConfigError> {
        let pts = |v: &[(Ratio, Ratio)]| v.iter().map(|p| (p.0.si(), p.1.si())).collect::<Vec<_>>();
        let cd_line = self.line("canopy.coefficients.drag", &pts(&co.drag))?;
        let kr_line = self.line("canopy.coefficients.radial_ratio", &pts(&co.radial_ratio))?;
        let theta_r_line = self.line(
            "canopy.coefficients.overinflation_angle",
            &co.overinflation_angle
                .iter()
                .map(|p| (p.0.si(), p.1.si()))
                .collect::<Vec<_>>(),
        )?;
        let radial_force_area = match co.radial_force_area.as_deref().unwrap_or("paper") {
            "crown" => RadialForceArea::Crown,
            "paper" => RadialForceArea::Paper,
            other => {
                return Err(self.err(
                    "canopy.coefficients.radial_force_area",
                    format!("unknown area '{other}' (expected crown or paper)"),
                ))
            }
        };
        // The discharge coefficient is checked whenever given (a file may carry it for a
        // switch to "unsteady" by --set), and used by "unsteady" alone.
        let discharge = co
            .discharge_coefficient
            .map(|c| self.unit_fraction("canopy.coefficients.discharge_coefficient", c.si(), ""))
            .transpose()?;
        let radial_pressure = match (co.radial_pressure.as_deref().unwrap_or("steady"), discharge) {
        ("steady", _) => RadialPressure::Steady,
        ("unsteady", Some(c)) => RadialPressure::Unsteady {
            discharge_coefficient: c,
        },
        ("unsteady", None) => {
            return Err(self.err(
                "canopy.coefficients.discharge_coefficient",
                "is required with radial_pressure = \"unsteady\" (the discharge coefficient of the cloth's openings, e.g. 0.6)",
            ))
        }
        (other, _) => {
            return Err(self.err(
                "canopy.coefficients.radial_pressure",
                format!("unknown pressure '{other}' (expected steady or unsteady)"),
            ))
        }
    };
        Ok(Aerodynamics {
            cd_line,
            kr_line,
            theta_r_line,
            radial_force_area,
            radial_pressure,
        })
    }

    /// The mass along the deployed column in phase I (riser, lines, canopy along sigma)
    /// and the canopy's along its gore in phase II.
    pub(super) fn mass_lines(
        &self,
        riser: Option<&Riser>,
        (line_length_m, line_mass_kg): (f64, f64),
        (distribution, gore_length_m): (&MassDistribution, f64),
        (cloth_kg, radial_kg, skirt_hardware_kg, taper): (f64, f64, f64, f64),
    ) -> Result<(MassLine, MassLine), ConfigError> {
        let riser_length_m = riser.map_or(0.0, |r| r.length_m);
        // Phase I distribution along sigma, and the phase II canopy distribution.
        let rho_lines = line_mass_kg / line_length_m;
        let mut seg = vec![];
        if let Some(r) = riser {
            let rho = r.mass_kg / r.length_m;
            seg.push(Segment {
                from_m: 0.0,
                to_m: r.length_m,
                rho_from_kg_m: rho,
                rho_to_kg_m: rho,
            });
        }
        seg.push(Segment {
            from_m: riser_length_m,
            to_m: riser_length_m + line_length_m,
            rho_from_kg_m: rho_lines,
            rho_to_kg_m: rho_lines,
        });
        let canopy_segments = self.canopy_distribution(
            distribution,
            gore_length_m,
            cloth_kg,
            radial_kg,
            skirt_hardware_kg,
            taper,
        )?;
        for s in &canopy_segments {
            seg.push(Segment {
                from_m: s.from_m + riser_length_m + line_length_m,
                to_m: s.to_m + riser_length_m + line_length_m,
                ..*s
            });
        }
        let deploy_mass = MassLine::new(seg);
        // Phase II: the canopy's mass along the gore as the chosen distribution places it
        // (the same as phase I's canopy part, measured from the skirt): the skirt point
        // carries what lies below the inflated arc, the crown the rest.
        let canopy_mass = MassLine::new(canopy_segments);
        Ok((deploy_mass, canopy_mass))
    }

    /// `[reefing]`: the cut times' reference and the stages, in order.
    pub(super) fn reefing(
        &self,
        f: &InputFile,
        porosity: f64,
        nominal_diameter_m: f64,
    ) -> Result<(CutReference, Vec<ReefStage>), ConfigError> {
        // Reefing stages.
        let cut_reference = match f.reefing.reference.as_deref().unwrap_or("line_stretch") {
        "line_stretch" => CutReference::LineStretch,
        "first_motion" => CutReference::FirstMotion,
        "full_extension" => CutReference::FullExtension,
        other => {
            return Err(self.err(
                "reefing.reference",
                format!(
                    "unknown event '{other}' (expected line_stretch, first_motion or full_extension)"
                ),
            ))
        }
    };
        let stages = f
            .reefing
            .stage
            .iter()
            .enumerate()
            .map(|(i, st)| {
                self.reef_stage(
                    &format!("reefing.stage[{i}]"),
                    st,
                    porosity,
                    nominal_diameter_m,
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        for w in stages.windows(2) {
            if w[1].cut_time_s <= w[0].cut_time_s {
                return Err(self.err(
                    "reefing.stage",
                    "cut times must increase from stage to stage",
                ));
            }
            if w[1].line_length_m <= w[0].line_length_m {
                return Err(self.err(
                    "reefing.stage",
                    "reefing-line lengths must increase from stage to stage",
                ));
            }
        }
        Ok((cut_reference, stages))
    }

    /// `[integrator]`: tolerances, steps and methods.
    pub(super) fn integration(&self, ig: &Integrator) -> Result<Integration, ConfigError> {
        let rtol = ig.rtol.map_or(1e-7, |x| x.si());
        let atol = ig.atol.map_or(1e-9, |x| x.si());
        let max_step_s = ig.max_step.map_or(0.01, |x| x.si());
        let min_step_s = ig.min_step.map_or(1e-12, |x| x.si());
        let initial_step_s = ig.initial_step.map_or(1e-5, |x| x.si());
        let event_tolerance_s = ig.event_tolerance.map_or(1e-9, |x| x.si());
        for (p, v) in [
            ("integrator.rtol", rtol),
            ("integrator.atol", atol),
            ("integrator.max_step", max_step_s),
            ("integrator.min_step", min_step_s),
            ("integrator.initial_step", initial_step_s),
            ("integrator.event_tolerance", event_tolerance_s),
        ] {
            if v <= 0.0 {
                return Err(self.err(p, format!("must be positive (got {v})")));
            }
        }
        let (deployment_method, inflation_method) = self.methods(ig)?;
        let descent_max_step_s = ig.descent_max_step.map_or(1.0, |x| x.si());
        if !(descent_max_step_s > 0.0) {
            return Err(self.err(
                "integrator.descent_max_step",
                format!("must be positive (got {descent_max_step_s})"),
            ));
        }
        if event_tolerance_s > 1e-6 {
            return Err(self.err("integrator.event_tolerance", "must be at most 1e-6 s"));
        }
        if min_step_s >= max_step_s {
            return Err(self.err("integrator.min_step", "must be below integrator.max_step"));
        }
        if min_step_s >= descent_max_step_s {
            return Err(self.err(
                "integrator.min_step",
                "must be below integrator.descent_max_step",
            ));
        }
        Ok(Integration {
            rtol,
            atol,
            max_step_s,
            min_step_s,
            initial_step_s,
            event_tolerance_s,
            deployment_method,
            inflation_method,
            descent_max_step_s,
        })
    }

    /// `bag.cutter_station`, checked against the lines and the initial length, as a
    /// station along sigma (the riser comes out first).
    pub(super) fn cutter_station(
        &self,
        f: &InputFile,
        line_length_m: f64,
        initial_length_m: f64,
        riser_length_m: f64,
    ) -> Result<Option<f64>, ConfigError> {
        let cutter_station_m = f
            .bag
            .as_ref()
            .and_then(|b| b.cutter_station)
            .map(|c| self.positive("bag.cutter_station", c.of(line_length_m)))
            .transpose()?;
        if let Some(cutter_station_m) = cutter_station_m {
            self.cutter(
                cutter_station_m,
                line_length_m,
                initial_length_m - riser_length_m,
            )?;
        }
        // The cutter's station along sigma: the riser comes out first.
        let cutter_station_m = cutter_station_m.map(|c| c + riser_length_m);
        Ok(cutter_station_m)
    }

    /// The canopy's masses: cloth, radials, skirt hardware, and the cloth's taper.
    pub(super) fn canopy_masses(&self, c: &Canopy) -> Result<(f64, f64, f64, f64), ConfigError> {
        let cloth_kg = self.positive("canopy.cloth_mass", c.cloth_mass.si())?;
        let radial_kg = self.non_negative("canopy.radial_mass", c.radial_mass.si())?;
        let skirt_hardware_kg = self.non_negative("canopy.skirt_mass", c.skirt_mass.si())?;
        let taper = c.mass_taper.si();
        if !(0.0..=1.0).contains(&taper) {
            return Err(self.err(
                "canopy.mass_taper",
                "must be in [0, 1]: cloth mass per length at the vent over that at the skirt",
            ));
        }
        Ok((cloth_kg, radial_kg, skirt_hardware_kg, taper))
    }
}
