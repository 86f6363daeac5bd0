//! Validated, typed parameters of a run, all SI. Only `config` builds them, so the model
//! never re-checks its input.

use crate::atmosphere::Atmosphere;
use crate::table::{Line, LoadStrain, Table1};
use serde::Serialize;

/// An elastic, tension-only member kind: `count` identical members with one load-strain
/// curve and an optional linear damping.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Member {
    pub count: f64,
    #[serde(skip)]
    pub curve: LoadStrain,
    /// Per member, N per unit strain rate (N s). Zero by default.
    pub damping_n_s: f64,
    /// Rated (breaking) strength of one member, N; by default the last load of its
    /// load-strain table.
    pub rated_strength_n: f64,
    /// Design factor the margin of safety is taken with (1 by default).
    pub design_factor: f64,
}

impl Member {
    /// Margin of safety of one member at the peak tension `peak_n` of one member:
    /// `MS = rated / (design factor x peak) - 1` (infinite for a member never loaded).
    pub fn margin_of_safety(&self, peak_n: f64) -> f64 {
        if peak_n > 0.0 {
            self.rated_strength_n / (self.design_factor * peak_n) - 1.0
        } else {
            f64::INFINITY
        }
    }

    /// Total force of all members at strain `eps` and strain rate `eps_dot`, and whether
    /// the strain is past the curve's last point. Tension only.
    #[inline]
    pub fn force(&self, eps: f64, eps_dot: f64) -> (f64, bool) {
        if eps <= 0.0 {
            return (0.0, false);
        }
        let (p, over) = self.curve.load(eps);
        (
            (self.count * (p + self.damping_n_s * eps_dot)).max(0.0),
            over,
        )
    }
}

/// Bag response time: a constant, or a table against dynamic pressure at line stretch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResponseTime {
    #[serde(skip)]
    pub table: Table1,
    pub description: String,
}

/// One segment of the stretched-out linear mass density, linear in `sigma`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Segment {
    pub from_m: f64,
    pub to_m: f64,
    pub rho_from_kg_m: f64,
    pub rho_to_kg_m: f64,
}

impl Segment {
    /// Mass of the part of the segment from its start to `sigma`.
    #[inline]
    pub fn mass_to(&self, sigma: f64) -> f64 {
        let x = (sigma - self.from_m).clamp(0.0, self.to_m - self.from_m);
        let slope = (self.rho_to_kg_m - self.rho_from_kg_m) / (self.to_m - self.from_m);
        self.rho_from_kg_m * x + 0.5 * slope * x * x
    }

    /// Density at `sigma` (inside the segment).
    #[inline]
    pub fn rho_at(&self, sigma: f64) -> f64 {
        let slope = (self.rho_to_kg_m - self.rho_from_kg_m) / (self.to_m - self.from_m);
        self.rho_from_kg_m + slope * (sigma - self.from_m)
    }
}

/// A piecewise-linear mass per unit length with its running integral.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MassLine {
    pub segments: Vec<Segment>,
    /// Mass before each segment.
    pub cumulative_kg: Vec<f64>,
}

impl MassLine {
    /// Builds the running integral; segments must be contiguous and ordered.
    pub fn new(segments: Vec<Segment>) -> MassLine {
        let mut cumulative_kg = Vec::with_capacity(segments.len());
        let mut m = 0.0;
        for s in &segments {
            cumulative_kg.push(m);
            m += s.mass_to(s.to_m);
        }
        MassLine {
            segments,
            cumulative_kg,
        }
    }

    #[inline]
    fn index(&self, sigma: f64) -> usize {
        // Few segments: linear scan.
        let mut i = 0;
        while i + 1 < self.segments.len() && sigma >= self.segments[i].to_m {
            i += 1;
        }
        i
    }

    /// Density at `sigma`; on a boundary, the density of the segment that starts there.
    #[inline]
    pub fn rho(&self, sigma: f64) -> f64 {
        let i = self.index(sigma);
        self.segments[i].rho_at(sigma.clamp(self.segments[i].from_m, self.segments[i].to_m))
    }

    /// Mass from the start up to `sigma`.
    #[inline]
    pub fn mass_to(&self, sigma: f64) -> f64 {
        let i = self.index(sigma);
        self.cumulative_kg[i] + self.segments[i].mass_to(sigma)
    }

    /// Total mass.
    pub fn total(&self) -> f64 {
        self.mass_to(self.end())
    }

    /// End of the last segment.
    pub fn end(&self) -> f64 {
        self.segments.last().map(|s| s.to_m).unwrap_or(0.0)
    }

    /// Interior breakpoints (where the density may jump or kink).
    pub fn breakpoints(&self) -> Vec<f64> {
        self.segments.iter().skip(1).map(|s| s.from_m).collect()
    }
}

/// The reference event that reefing cut times count from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CutReference {
    FirstMotion,
    LineStretch,
    FullExtension,
}

/// A reefed stage: the reefing line in force until its cut.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReefStage {
    /// Reefing-line length (the circumference it allows), m.
    pub line_length_m: f64,
    pub line: Member,
    /// Cut time after the reference event, s.
    pub cut_time_s: f64,
    /// Geometric porosity in this stage, a fraction.
    pub porosity: f64,
}

/// Everything that defines a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Params {
    pub name: String,
    pub gravity_m_s2: f64,
    #[serde(skip)]
    pub atmosphere: Atmosphere,
    pub atmosphere_description: String,

    pub forebody_mass_kg: f64,
    pub forebody_drag_area_m2: f64,
    pub pilot_drag_area_m2: f64,

    /// Mass of the bag and pilot parachute alone (empty), kg.
    pub bag_empty_mass_kg: f64,
    pub bag_internal_force_n: f64,
    pub bag_response_time: ResponseTime,
    pub cutter_station_m: f64,
    pub initial_length_m: f64,
    /// Floor on v_f - v_b in the strip-rate division, m/s.
    pub strip_velocity_floor_m_s: f64,

    pub lines: Member,
    pub line_length_m: f64,
    pub line_mass_kg: f64,

    pub nominal_diameter_m: f64,
    pub gore_length_m: f64,
    pub vent_radius_m: f64,
    pub porosity: f64,
    pub radials: Member,
    /// Phase I: stretched-out mass per length of lines and canopy against sigma.
    pub deploy_mass: MassLine,
    /// Phase II: canopy mass per gore length (all gores) against arc length from the
    /// skirt, excluding the concentrated skirt hardware.
    pub canopy_mass: MassLine,
    /// Skirt band, reefing lines, rings and cutters, concentrated at the skirt in phase II.
    pub skirt_hardware_kg: f64,
    pub crown_eccentricity: f64,
    /// The crown arc of `crown_eccentricity`, tabulated.
    #[serde(skip)]
    pub crown: crate::model::crown::CrownTable,
    pub b_xc: f64,
    pub b_rs: f64,
    pub b_rc: f64,
    pub cd_line: Line,
    pub kr_line: Line,
    pub theta_r_line: Line,
    pub initial_skirt_radius_m: f64,
    pub initial_canopy_radius_m: f64,
    pub min_skirt_radius_m: f64,
    pub min_uninflated_length_m: f64,
    pub attach_bag: bool,

    pub cut_reference: CutReference,
    pub stages: Vec<ReefStage>,
    pub constraint_omega_rad_s: f64,

    pub deployment_velocity_m_s: f64,
    /// Bag speed rearward relative to the forebody at first motion (mortar or
    /// ejector deployments), m/s. Zero by default.
    pub bag_ejection_velocity_m_s: f64,
    pub deployment_altitude_m: f64,
    pub flight_path_angle_rad: f64,

    pub rtol: f64,
    pub atol: f64,
    pub max_step_s: f64,
    pub min_step_s: f64,
    pub initial_step_s: f64,
    pub event_tolerance_s: f64,

    pub end_time_s: f64,
    pub after_full_open_s: Option<f64>,
    /// Stop at steady descent: |forebody specific force + 1 g along the path| below this (g).
    pub steady_descent_g: Option<f64>,
    /// How long the steady-descent condition must hold before the run ends, s.
    pub steady_hold_s: f64,
}

impl Params {
    /// Unstretched length of lines plus canopy, m.
    pub fn total_length_m(&self) -> f64 {
        self.line_length_m + self.gore_length_m
    }

    /// Mass of the parachute (lines and canopy, without bag and pilot), kg.
    pub fn parachute_mass_kg(&self) -> f64 {
        self.deploy_mass.total()
    }

    /// Bag mass at first motion: everything packed plus bag and pilot.
    pub fn bag_mass_kg(&self) -> f64 {
        self.bag_empty_mass_kg + self.parachute_mass_kg()
    }

    /// R_0 = D_0 / 2.
    pub fn nominal_radius_m(&self) -> f64 {
        0.5 * self.nominal_diameter_m
    }

    /// Porosity in force in reefing stage `k` (0-based; `k == stages.len()` is full open).
    pub fn stage_porosity(&self, k: usize) -> f64 {
        self.stages
            .get(k)
            .map(|s| s.porosity)
            .unwrap_or(self.porosity)
    }
}
