//! The validation pass: the typed input file into `Params`, every check in one place,
//! each error naming the field (and through `Source`, the file and line).

use super::file::InputFile;
use super::tables::{Aerodynamics, Flight, Integration};
use super::{read, ConfigError, Source};
use crate::crown;
use crate::params::*;
use crate::table::Line;

/// Default strain-rate scale of the loading-to-unloading switch, 1/s: small against the
/// strain rates of a snatch (5-10 /s) or of a member ringing on its load (~10 /s), so
/// that both see the unloading curve, large enough not to make the equations stiff.
pub const DEFAULT_HYSTERESIS_RATE: f64 = 1.0;
/// Default Baumgarte rate of the unilateral shape constraints, 1/s (MODEL.md section 4:
/// a few hundred).
pub const DEFAULT_CONSTRAINT_OMEGA_RAD_S: f64 = 300.0;
/// The deployed length at first motion when the input gives none: nothing out yet (a
/// free pack at the forebody, a bag just leaving it). The model needs a positive length;
/// the runs converge as it shrinks (the 23-ft's snatch: 211.16 kN at 1 cm, 211.31 kN at
/// 1 mm, 211.33 kN at 0.1 mm; the Hedy free pack's full open 694.0 / 694.2 N at 1 cm /
/// 1 mm), so 1 cm stands for the limit.
pub const DEFAULT_INITIAL_LENGTH_M: f64 = 0.01;

/// Builds validated parameters from a source (file plus overrides).
pub fn build(src: &Source) -> Result<Params, ConfigError> {
    let f = read(src)?;
    match f.canopy.drag_area {
        Some(target) => super::drag_area::sized(&Check { src }, &f, target.si()),
        None => Check { src }.params(&f),
    }
}

/// Validation with the source at hand for error locations.
pub(super) struct Check<'a> {
    src: &'a Source,
}

impl Check<'_> {
    pub(super) fn err(&self, path: &str, message: impl Into<String>) -> ConfigError {
        self.src.error(path, message)
    }

    pub(super) fn positive(&self, path: &str, x: f64) -> Result<f64, ConfigError> {
        if x <= 0.0 {
            return Err(self.err(path, format!("must be positive (got {x})")));
        }
        Ok(x)
    }

    pub(super) fn non_negative(&self, path: &str, x: f64) -> Result<f64, ConfigError> {
        if x < 0.0 {
            return Err(self.err(path, format!("must not be negative (got {x})")));
        }
        Ok(x)
    }

    pub(super) fn fraction(&self, path: &str, x: f64) -> Result<f64, ConfigError> {
        if !(0.0..1.0).contains(&x) {
            return Err(self.err(path, format!("must be a fraction in [0, 1) (got {x})")));
        }
        Ok(x)
    }

    /// A fraction in (0, 1]; `meaning` (with its leading space, or empty) says what it is.
    pub(super) fn unit_fraction(
        &self,
        path: &str,
        x: f64,
        meaning: &str,
    ) -> Result<f64, ConfigError> {
        if !(x > 0.0 && x <= 1.0) {
            return Err(self.err(
                path,
                format!("must be a fraction in (0, 1]{meaning}, got {x}"),
            ));
        }
        Ok(x)
    }

    /// A straight line of a coefficient against porosity, given as two points.
    pub(super) fn line(&self, path: &str, pts: &[(f64, f64)]) -> Result<Line, ConfigError> {
        if pts.len() != 2 || pts[0].0 == pts[1].0 {
            return Err(self.err(
                path,
                "expected two points [porosity, value] at different porosities (a straight line)",
            ));
        }
        Ok(Line::through(pts[0].0, pts[0].1, pts[1].0, pts[1].1))
    }

    pub(super) fn params(&self, f: &InputFile) -> Result<Params, ConfigError> {
        let name = f.name.clone().unwrap_or_else(|| "unnamed".into());

        let Flight {
            gravity_m_s2,
            atmosphere,
            atmosphere_description,
            deployment_altitude_m,
            flight_path_angle_rad,
            ground_altitude_m,
            deployment_velocity_m_s,
            initial_length_m,
            bag_ejection_velocity_m_s,
        } = self.flight(f)?;
        let d = &f.deployment;

        let forebody_mass_kg = self.positive("forebody.mass", f.forebody.mass.si())?;
        let forebody_drag_area_m2 =
            self.non_negative("forebody.drag_area", f.forebody.drag_area.si())?;
        let bag_launch = self.bag_launch(f, bag_ejection_velocity_m_s)?;
        let super::hardware::Pack {
            pilot_drag_area_m2,
            bag_empty_mass_kg,
            bag_internal_force_n,
            bag_response_time,
            strip_velocity_floor_m_s,
        } = self.pack(f, bag_launch)?;

        let c = &f.canopy;
        let size = self.canopy_size(c)?;
        let nominal_diameter_m = size.nominal_diameter_m;
        let gore_length_m = size.gore_length_m;
        let vent_radius_m = size.vent_radius_m;
        let l = &f.lines;
        let n_lines = l.count.0 as f64;
        let mut defaults = vec![];
        if d.initial_length.is_none() {
            defaults.push(format!(
                "deployment.initial_length: {DEFAULT_INITIAL_LENGTH_M} m, nothing out yet at first motion (the limit the runs converge to as the length shrinks; docs/inputs.md)"
            ));
        }
        let gores = match c.gores {
            Some(g) => g.0 as f64,
            None => {
                defaults.push(format!(
                    "canopy.gores: {n_lines} (one gore per suspension line, lines.count; each radial runs on into its line)"
                ));
                n_lines
            }
        };
        let line_length_m = self.positive("lines.length", l.length.of(nominal_diameter_m))?;
        let line_mass_kg = self.positive("lines.mass", l.mass.si())?;
        let lines = self.member("lines", n_lines, l)?;
        let riser = f.riser.as_ref().map(|r| self.riser(r)).transpose()?;
        let riser_length_m = riser.as_ref().map_or(0.0, |r| r.length_m);
        let cutter_station_m =
            self.cutter_station(f, line_length_m, initial_length_m, riser_length_m)?;

        let porosity = self.fraction("canopy.porosity", c.porosity.si())?;
        let radials = match &c.radials {
            Some(r) => self.member("canopy.radials", gores, r)?,
            None => {
                defaults.push(
                    "canopy.radials: the lines' member (their curve, material, strength, hysteresis and design factor), one per gore".into(),
                );
                self.member("lines", gores, l)?
            }
        };
        let (cloth_kg, radial_kg, skirt_hardware_kg, taper) = self.canopy_masses(c)?;
        let crown_eccentricity = self.unit_fraction(
            "canopy.crown_eccentricity",
            c.crown_eccentricity.map_or(0.6, |e| e.si()),
            "",
        )?;
        let (b_xc, b_rs, b_rc) = self.apparent_mass(&c.apparent_mass)?;
        let Aerodynamics {
            cd_line,
            kr_line,
            theta_r_line,
            radial_force_area,
            radial_pressure,
        } = self.aerodynamics(&c.coefficients)?;
        let (min_skirt_radius_m, min_uninflated_length_m) = self.shape_limits(c, &size)?;
        let attach_bag = self.attach_bag(f, bag_launch)?;

        let (deploy_mass, canopy_mass) = self.mass_lines(
            riser.as_ref(),
            (line_length_m, line_mass_kg),
            (&c.mass_distribution, gore_length_m),
            (cloth_kg, radial_kg, skirt_hardware_kg, taper),
        )?;

        let (cut_reference, stages) = self.reefing(f, porosity, nominal_diameter_m)?;
        let constraint_omega_rad_s = f
            .constraint
            .omega
            .map_or(DEFAULT_CONSTRAINT_OMEGA_RAD_S, |w| w.si());
        if constraint_omega_rad_s <= 0.0 {
            return Err(self.err("constraint.omega", "must be positive"));
        }

        let Integration {
            rtol,
            atol,
            max_step_s,
            min_step_s,
            initial_step_s,
            event_tolerance_s,
            deployment_method,
            inflation_method,
            descent_max_step_s,
        } = self.integration(&f.integrator)?;

        let (end_time_s, after_full_open_s, steady_descent_g, steady_hold_s) =
            self.simulation(f.simulation.as_ref(), &mut defaults)?;
        self.anchors(&f.calibration.anchor)?;

        let mut p = Params {
            name,
            defaults,
            canopy_kind: f.canopy.kind.clone(),
            gravity_m_s2,
            atmosphere,
            atmosphere_description,
            forebody_mass_kg,
            forebody_drag_area_m2,
            pilot_drag_area_m2,
            // Set by `pack_drag` below (a free pack's default follows from its canopy).
            pack_drag_area_m2: 0.0,
            pack_canopy_mass_kg: 0.0,
            bag_launch,
            bag_empty_mass_kg,
            bag_internal_force_n,
            bag_response_time,
            cutter_station_m,
            initial_length_m,
            strip_velocity_floor_m_s,
            lines,
            line_length_m,
            line_mass_kg,
            riser,
            free_pack: f.bag.is_none(),
            nominal_diameter_m,
            gore_length_m,
            vent_radius_m,
            porosity,
            radials,
            deploy_mass,
            canopy_mass,
            skirt_hardware_kg,
            crown_eccentricity,
            crown: crown::CrownTable::new(crown_eccentricity, vent_radius_m, nominal_diameter_m),
            b_xc,
            b_rs,
            b_rc,
            cd_line,
            kr_line,
            theta_r_line,
            radial_force_area,
            radial_pressure,
            // Set by `initial_radii` below (their defaults follow from the rest).
            initial_skirt_radius_m: 0.0,
            initial_canopy_radius_m: 0.0,
            min_skirt_radius_m,
            min_uninflated_length_m,
            attach_bag,
            cut_reference,
            stages,
            constraint_omega_rad_s,
            deployment_velocity_m_s,
            bag_ejection_velocity_m_s,
            deployment_altitude_m,
            ground_altitude_m,
            flight_path_angle_rad,
            rtol,
            deployment_method,
            inflation_method,
            atol,
            max_step_s,
            descent_max_step_s,
            min_step_s,
            initial_step_s,
            event_tolerance_s,
            end_time_s,
            after_full_open_s,
            steady_descent_g,
            steady_hold_s,
        };
        self.initial_radii(&f.canopy, &mut p)?;
        self.pack_drag(&f.deployment, &mut p)?;
        let strengths = super::member::strength_defaults(f, &p);
        p.defaults.extend(strengths);
        self.geometry(&p)?;
        Ok(p)
    }
}
