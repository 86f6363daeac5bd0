//! The parts of the validation pass with their own rules: the bag response time, the
//! stretched-out mass distribution, the reefing stages and the calibration anchors.

use super::build::Check;
use super::file;
use super::ConfigError;
use crate::params::*;
use crate::table::Table1;

impl Check<'_> {
    pub(super) fn response_time(
        &self,
        spec: &file::ResponseTimeSpec,
    ) -> Result<ResponseTime, ConfigError> {
        let path = "bag.response_time";
        match spec {
            file::ResponseTimeSpec::Table(v) => {
                let pts: Vec<(f64, f64)> = v.iter().map(|p| (p.0.si(), p.1.si())).collect();
                if pts.iter().any(|p| p.1 < 0.0) {
                    return Err(self.err(path, "response times must not be negative"));
                }
                let description = format!(
                    "table of {} points against dynamic pressure at line stretch",
                    pts.len()
                );
                let table = Table1::new(pts).map_err(|m| self.err(path, m))?;
                Ok(ResponseTime { table, description })
            }
            file::ResponseTimeSpec::Constant(t) => {
                let t = t.si();
                if t < 0.0 {
                    return Err(self.err(path, "must not be negative"));
                }
                Ok(ResponseTime {
                    table: Table1::constant(t),
                    description: format!("{t} s"),
                })
            }
        }
    }

    /// Canopy part of the stretched-out mass distribution, `x` from the skirt (0) to the
    /// vent (`gore`), radial mass uniform on top of the named distribution.
    pub(super) fn canopy_distribution(
        &self,
        md: &file::MassDistribution,
        gore: f64,
        cloth: f64,
        radial: f64,
        skirt: f64,
        taper: f64,
    ) -> Result<Vec<Segment>, ConfigError> {
        let kind = md.kind.as_deref().ok_or_else(|| {
            self.err(
                "canopy.mass_distribution.kind",
                "missing (gross_average, average, modified_average or table)",
            )
        })?;
        let rad = radial / gore;
        // Linear taper of `mass` over [a, b]: density at a is d, at b is taper*d.
        let taper_seg = |a: f64, b: f64, mass: f64| {
            let d = 2.0 * mass / ((b - a) * (1.0 + taper));
            Segment {
                from_m: a,
                to_m: b,
                rho_from_kg_m: d + rad,
                rho_to_kg_m: d * taper + rad,
            }
        };
        let flat = |a: f64, b: f64, mass: f64| Segment {
            from_m: a,
            to_m: b,
            rho_from_kg_m: mass / (b - a) + rad,
            rho_to_kg_m: mass / (b - a) + rad,
        };
        let required = |path: &str, v: Option<f64>| {
            v.ok_or_else(|| self.err(path, "missing (this field is required)"))
                .and_then(|x| self.positive(path, x))
        };
        let segs = match kind {
            "gross_average" => vec![taper_seg(0.0, gore, cloth + skirt)],
            "average" | "modified_average" => {
                let path = "canopy.mass_distribution.skirt_width";
                let w = required(path, md.skirt_width.map(|x| x.si()))?;
                if w >= gore {
                    return Err(self.err(path, "must be shorter than the gore"));
                }
                let mut v = vec![flat(0.0, w, skirt)];
                if kind == "average" {
                    v.push(taper_seg(w, gore, cloth));
                } else {
                    let path = "canopy.mass_distribution.stick_length";
                    let ls = required(path, md.stick_length.map(|x| x.si()))?;
                    let frac = md.stick_fraction.map_or(2.0 / 3.0, |x| x.si());
                    if !(0.0..1.0).contains(&frac) {
                        return Err(self.err(
                            "canopy.mass_distribution.stick_fraction",
                            "must be in [0, 1)",
                        ));
                    }
                    if w + ls >= gore {
                        return Err(self.err(
                            path,
                            "skirt width plus stick length must be shorter than the gore",
                        ));
                    }
                    v.push(flat(w, w + ls, frac * cloth));
                    v.push(taper_seg(w + ls, gore, (1.0 - frac) * cloth));
                }
                v
            }
            "table" => {
                // Mass per length of all canopy parts except radials, against distance
                // from the skirt; its integral must equal cloth + skirt mass.
                let path = "canopy.mass_distribution.points";
                let pts: Vec<(f64, f64)> = md
                    .points
                    .as_ref()
                    .ok_or_else(|| self.err(path, "missing (this field is required)"))?
                    .iter()
                    .map(|p| (p.0.si(), p.1.si()))
                    .collect();
                if pts.len() < 2
                    || pts[0].0 != 0.0
                    || (pts[pts.len() - 1].0 - gore).abs() > 1e-6 * gore
                {
                    return Err(self.err(
                        path,
                        "must run from 0 (the skirt) to canopy.gore_length (the vent)",
                    ));
                }
                let mut v = vec![];
                for w in pts.windows(2) {
                    if w[1].0 <= w[0].0 {
                        return Err(self.err(path, "distances must increase"));
                    }
                    if w[0].1 < 0.0 || w[1].1 < 0.0 {
                        return Err(self.err(path, "densities must not be negative"));
                    }
                    v.push(Segment {
                        from_m: w[0].0,
                        to_m: w[1].0,
                        rho_from_kg_m: w[0].1 + rad,
                        rho_to_kg_m: w[1].1 + rad,
                    });
                }
                let m: f64 = v.iter().map(|s| s.mass_to(s.to_m)).sum::<f64>() - radial;
                if (m - (cloth + skirt)).abs() > 0.01 * (cloth + skirt) {
                    return Err(self.err(
                        path,
                        format!(
                            "integrates to {m:.4} kg, but canopy.cloth_mass + canopy.skirt_mass is {:.4} kg",
                            cloth + skirt
                        ),
                    ));
                }
                v
            }
            other => {
                return Err(self.err(
                    "canopy.mass_distribution.kind",
                    format!("unknown distribution '{other}' (expected gross_average, average, modified_average or table)"),
                ))
            }
        };
        if segs
            .iter()
            .any(|s| s.rho_from_kg_m <= 0.0 || s.rho_to_kg_m <= 0.0)
        {
            return Err(self.err(
                "canopy.mass_distribution",
                "the mass per length must stay positive along the whole canopy (the strip rate divides by it)",
            ));
        }
        Ok(segs)
    }

    pub(super) fn reef_stage(
        &self,
        base: &str,
        st: &file::Stage,
        canopy_porosity: f64,
        nominal_diameter_m: f64,
    ) -> Result<ReefStage, ConfigError> {
        let sub = |k: &str| format!("{base}.{k}");
        let line_length_m = st.line_length.of(std::f64::consts::PI * nominal_diameter_m);
        if line_length_m <= 0.0 {
            return Err(self.err(&sub("line_length"), "must be positive"));
        }
        let cut_time_s = st.cut_time.si();
        if cut_time_s < 0.0 {
            return Err(self.err(&sub("cut_time"), "must not be negative"));
        }
        let porosity = match st.porosity {
            Some(x) if !(0.0..1.0).contains(&x.si()) => {
                return Err(self.err(&sub("porosity"), "must be a fraction in [0, 1)"))
            }
            Some(x) => x.si(),
            None => canopy_porosity,
        };
        let line = self.member(base, st.count.0 as f64, st)?;
        Ok(ReefStage {
            line_length_m,
            line,
            cut_time_s,
            porosity,
        })
    }

    /// Each calibration anchor names a target with a tolerance, or a range.
    pub(super) fn anchors(&self, anchors: &[file::AnchorSpec]) -> Result<(), ConfigError> {
        for (i, a) in anchors.iter().enumerate() {
            let base = format!("calibration.anchor[{i}]");
            match (a.target, a.tolerance, a.range) {
                (Some(_), Some(tol), None) if tol >= 0.0 => {}
                (None, None, Some([lo, hi])) if lo <= hi => {}
                (None, None, Some(_)) => {
                    return Err(self.err(
                        &format!("{base}.range"),
                        "range must be [lo, hi] numbers with lo <= hi",
                    ))
                }
                _ => {
                    return Err(self.err(
                        &base,
                        "give either target and tolerance (>= 0), or range = [lo, hi]",
                    ))
                }
            }
        }
        Ok(())
    }
}
