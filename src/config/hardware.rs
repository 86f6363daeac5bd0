//! The deployment hardware of the validation pass: what separates the bag from the
//! forebody (a pilot parachute, a static line, an ejected bag) and the canopy-flap
//! cutter, both optional (`configs/README.md`).

use super::build::Check;
use super::file::InputFile;
use super::ConfigError;
use crate::params::BagLaunch;

impl Check<'_> {
    /// The canopy-flap cutter on the lines, beyond the line already out.
    pub(super) fn cutter(
        &self,
        station_m: f64,
        line_length_m: f64,
        initial_length_m: f64,
    ) -> Result<(), ConfigError> {
        if station_m > line_length_m {
            return Err(self.err(
                "bag.cutter_station",
                format!(
                    "the cutter ({station_m:.4} m) must be on the suspension lines (length {line_length_m:.4} m)"
                ),
            ));
        }
        if station_m <= initial_length_m {
            return Err(self.err(
                "bag.cutter_station",
                "must lie beyond deployment.initial_length (the line already out at first motion)",
            ));
        }

        Ok(())
    }

    /// `[riser]`: its length and mass are required (no value is typical of risers from a
    /// 5-m shock cord to a large system's webbing), its curve as every member's.
    pub(super) fn riser(
        &self,
        r: &super::file::Riser,
    ) -> Result<crate::params::Riser, ConfigError> {
        let length_m = match r.length {
            Some(l) => self.positive("riser.length", l.si())?,
            None => {
                return Err(self.err(
                    "riser.length",
                    "required: the riser's unstretched length, forebody to the lines' confluence (e.g. \"5 m\")",
                ))
            }
        };
        let mass_kg = match r.mass {
            Some(m) => self.non_negative("riser.mass", m.si())?,
            None => return Err(self.err(
                "riser.mass",
                "required: the riser's mass (e.g. \"0.2 kg\"; 0 for a riser too light to count)",
            )),
        };
        Ok(crate::params::Riser {
            member: self.member("riser", 1.0, r)?,
            length_m,
            mass_kg,
        })
    }

    /// What separates the bag from the forebody: a pilot parachute, a static line to the
    /// aircraft, or the bag's own ejection velocity (mortar, ejector).
    pub(super) fn bag_launch(
        &self,
        f: &InputFile,
        ejection_m_s: f64,
    ) -> Result<BagLaunch, ConfigError> {
        let static_line = f.deployment.static_line.unwrap_or(false);
        match (f.pilot.is_some(), static_line, ejection_m_s > 0.0) {
            (true, true, _) => Err(self.err(
                "deployment.static_line",
                "a static line holds the bag to the aircraft: remove [pilot] (or the static line)",
            )),
            (_, true, true) => Err(self.err(
                "deployment.bag_ejection_velocity",
                "a bag held by a static line is not ejected: remove one of the two",
            )),
            (true, false, _) => Ok(BagLaunch::Pilot),
            (false, true, false) => Ok(BagLaunch::StaticLine),
            (false, false, true) => Ok(BagLaunch::Ejection),
            (false, false, false) => Err(self.err(
                "pilot",
                "nothing separates the bag from the forebody: give a [pilot] parachute, \
                 deployment.static_line = true, or deployment.bag_ejection_velocity (mortar)",
            )),
        }
    }
}
