//! Validated, typed parameters of a run, all SI. Only `config` builds them, so the model
//! never re-checks its input.

pub mod full_open;
mod mass;
mod member;

pub use mass::{MassLine, Segment};
#[cfg(test)]
use member::tanh_of_positive;
pub use member::{Member, Unloading};

use crate::atmosphere::Atmosphere;
use crate::table::{Line, LoadStrain, Table1};
use serde::Serialize;

/// A one-step integration method (`ode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// L-stable Rosenbrock method RODAS, order 4(3).
    Rodas4,
    /// Explicit Dormand-Prince 5(4).
    Dopri5,
    /// L-stable SDIRK of order 4(3), stages by simplified Newton iterations.
    Sdirk4,
    /// Dormand-Prince, switching to SDIRK4 while the step is held by stability
    /// (`ode::Auto`).
    Auto,
}

/// Bag response time: a constant, or a table against dynamic pressure at line stretch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResponseTime {
    #[serde(skip)]
    pub table: Table1,
    pub description: String,
}

/// The area of the canopy the radial force `F_R = q C_R S_R` acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RadialForceArea {
    /// The crown cap's lateral area, `S_R = 2 pi R_c (e_c R_c) = 2 e_c S_c`: the pressure
    /// inside the crown pushes the maximum-radius ring outward over the cap's axial
    /// height, whatever the frustum's angle (docs/full-open.md).
    Crown,
    /// MODEL.md (the paper): `S_R = 2 S_c sin(theta_c) cos(theta_c)`.
    Paper,
}

impl RadialForceArea {
    /// `S_R / S_c` at canopy angle `theta_c` (sin, cos) for crown eccentricity `e_c`.
    #[inline]
    pub fn factor(self, e_c: f64, sin_c: f64, cos_c: f64) -> f64 {
        match self {
            RadialForceArea::Crown => 2.0 * e_c,
            RadialForceArea::Paper => 2.0 * sin_c * cos_c,
        }
    }
}

/// What pressure loads the crown radially (docs/full-open.md, "Unsteady radial pressure").
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "model")]
pub enum RadialPressure {
    /// MODEL.md: quasi-steady, `F_R = q C_R S_R`, whatever the canopy's growth or
    /// acceleration.
    Steady,
    /// The quasi-steady force scaled by two ratios, both 1 in any steady state:
    /// filling (continuity of the air inside the canopy: the inflow through the mouth
    /// feeds the outflow through the cloth and the volume's growth, so a growing canopy
    /// holds less pressure, a shrinking one more) and acceleration (the crown carries the
    /// canopy's net axial air load, drag plus the acceleration reaction of its apparent
    /// mass, not the steady drag alone).
    Unsteady {
        /// Discharge coefficient of the cloth's openings (outflow area = this x
        /// porosity x pressurised cloth area).
        discharge_coefficient: f64,
    },
}

impl RadialPressure {
    /// Filling ratio `p(Q)/p(0)` for mouth area `a_m`, outflow area `a_o` (m^2) and volume rate over
    /// inflow speed `q_area = V_dot / v` (m^2), from `a_m sqrt(1 - p) = a_o sqrt(p) +
    /// q_area` with `p` the internal pressure over the dynamic pressure, clamped to [0, 1]
    /// (no inflow, stagnation). Hand-written: the closed form is the whole model.
    #[inline]
    pub fn filling_ratio(a_m: f64, a_o: f64, q_area: f64) -> f64 {
        let rho2 = a_m * a_m + a_o * a_o;
        if !(a_m > 0.0 && rho2.is_finite()) {
            return 1.0;
        }
        // a_m cos(phi) - a_o sin(phi) = q_area with p = sin^2(phi), i.e. rho_A cos(phi +
        // beta) = q_area, beta = atan2(a_o, a_m): phi = acos(x) - beta with x = q_area /
        // rho_A, whose sine and cosine need no trigonometry (s = sin(acos(x))). In units
        // of a_m (r = a_o / a_m, q = q_area / a_m, k = 1 + r^2 = rho_A^2 / a_m^2):
        // sqrt(k) x = q, sqrt(k) s = sqrt(k - q^2) = d, and
        //   sin(phi) a_m / rho_A ... = (d - q r) / sqrt(k),  cos(phi) ... = (q + d r) / sqrt(k),
        // so p / p_0 = (d - q r)^2 / k: one square root (|x| > 1 clamps d to 0), and the
        // divisions by a_m and k beside it rather than after it (this is on the
        // right-hand side's longest chain of dependent operations).
        let inv_am = 1.0 / a_m;
        let r = a_o * inv_am;
        let q = q_area * inv_am;
        let k = 1.0 + r * r;
        let inv_k = 1.0 / k;
        let d = (k - q * q).max(0.0).sqrt();
        let sin_part = d - q * r;
        if sin_part <= 0.0 {
            0.0 // phi <= 0: no inflow
        } else if q + d * r < 0.0 {
            k // phi > pi/2: stagnation, p = 1 (p_0 = 1 / k)
        } else {
            sin_part * sin_part * inv_k
        }
    }
}

/// What separates the bag from the forebody in phase I.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BagLaunch {
    /// A pilot parachute's drag pulls the bag aft (MODEL.md section 3).
    Pilot,
    /// A static line holds the bag to the aircraft, which flies on at the first-motion
    /// velocity along the first-motion flight path; the deployed column spans the
    /// distance from the forebody to it (`model::phase1`).
    StaticLine,
    /// No pilot: the bag leaves with its ejection velocity (mortar, ejector) and no drag.
    Ejection,
}

impl BagLaunch {
    /// How the bag was separated, for the events and the summary.
    pub fn describe(self) -> &'static str {
        match self {
            BagLaunch::Pilot => "pilot parachute",
            BagLaunch::StaticLine => "static line to the aircraft",
            BagLaunch::Ejection => "bag ejected (mortar), no pilot parachute",
        }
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

/// A riser: one elastic member in series between the forebody and the suspension
/// lines' confluence (`model::series`). It leaves the pack first; its mass moves with
/// the forebody once deployed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Riser {
    pub member: Member,
    /// Unstretched length, m.
    pub length_m: f64,
    pub mass_kg: f64,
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
    /// The defaults the input did not state and the build took (what `check` says).
    #[serde(skip)]
    pub defaults: Vec<String>,
    /// `canopy.kind` as given (None: the paper's conical ribbon, whose values the input
    /// states itself).
    #[serde(skip)]
    pub canopy_kind: Option<String>,
    pub gravity_m_s2: f64,
    #[serde(skip)]
    pub atmosphere: Atmosphere,
    pub atmosphere_description: String,

    pub forebody_mass_kg: f64,
    pub forebody_drag_area_m2: f64,
    /// Drag area of the inflated pilot parachute; 0 without one.
    pub pilot_drag_area_m2: f64,
    /// Drag area of the pack itself in phase I (a free pack's streaming canopy), beside
    /// the pilot's; 0 for a bag unless given.
    pub pack_drag_area_m2: f64,
    /// A free pack's canopy mass (what is packed beyond line stretch), kg: as the canopy
    /// strips, its share of `pack_drag_area_m2` goes with it (`pack_drag_share`).
    pub pack_canopy_mass_kg: f64,
    /// What separates the bag from the forebody.
    pub bag_launch: BagLaunch,

    /// No bag: the canopy leaves as a free pack (no mass, internal force, cutter or
    /// response time of a bag).
    pub free_pack: bool,
    /// Mass of the bag and pilot parachute alone (empty), kg.
    pub bag_empty_mass_kg: f64,
    pub bag_internal_force_n: f64,
    pub bag_response_time: ResponseTime,
    /// Canopy-flap cutter station on the lines; None without a cutter (the bag response
    /// time then counts from line stretch).
    pub cutter_station_m: Option<f64>,
    pub initial_length_m: f64,
    /// Floor on v_f - v_b in the strip-rate division, m/s.
    pub strip_velocity_floor_m_s: f64,

    pub lines: Member,
    pub line_length_m: f64,
    pub line_mass_kg: f64,
    /// The riser between the forebody and the lines; None: the lines meet at the
    /// forebody.
    pub riser: Option<Riser>,

    pub nominal_diameter_m: f64,
    pub gore_length_m: f64,
    pub vent_radius_m: f64,
    pub porosity: f64,
    pub radials: Member,
    /// Phase I: stretched-out mass per length of lines and canopy against sigma.
    pub deploy_mass: MassLine,
    /// Phase II: canopy mass per gore length (all gores) against arc length from the
    /// skirt, as the input's distribution places it (the skirt hardware included: over
    /// the skirt width for `average` and `modified_average`).
    pub canopy_mass: MassLine,
    /// Skirt band, reefing lines, rings and cutters (part of `canopy_mass`).
    pub skirt_hardware_kg: f64,
    pub crown_eccentricity: f64,
    /// The crown arc of `crown_eccentricity`, tabulated.
    #[serde(skip)]
    pub crown: crate::crown::CrownTable,
    pub b_xc: f64,
    pub b_rs: f64,
    pub b_rc: f64,
    pub cd_line: Line,
    pub kr_line: Line,
    pub theta_r_line: Line,
    /// The area the radial force acts on (docs/full-open.md).
    pub radial_force_area: RadialForceArea,
    pub radial_pressure: RadialPressure,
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
    /// Altitude of the ground (same datum): a run that reaches it ends (`touchdown`).
    pub ground_altitude_m: f64,
    pub flight_path_angle_rad: f64,

    /// Integrator of phase I (its strip law is stiff: `Method::Rodas4` by default).
    pub deployment_method: Method,
    /// Integrator of phase II (`Method::Auto` by default: docs/integrators.md).
    pub inflation_method: Method,
    pub rtol: f64,
    pub atol: f64,
    /// Largest step through deployment and inflation, up to full open.
    pub max_step_s: f64,
    /// Largest step after full open (the descent).
    pub descent_max_step_s: f64,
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
    /// Unstretched length of riser, lines and canopy, m.
    pub fn total_length_m(&self) -> f64 {
        self.riser_length_m() + self.line_length_m + self.gore_length_m
    }

    /// Unstretched riser length (0 without a riser), m.
    pub fn riser_length_m(&self) -> f64 {
        self.riser.as_ref().map_or(0.0, |r| r.length_m)
    }

    /// Riser mass (0 without a riser), kg.
    pub fn riser_mass_kg(&self) -> f64 {
        self.riser.as_ref().map_or(0.0, |r| r.mass_kg)
    }

    /// Station of line stretch along sigma (riser and lines out), m.
    pub fn line_stretch_station_m(&self) -> f64 {
        self.riser_length_m() + self.line_length_m
    }

    /// Mass of the parachute (lines and canopy, without bag and pilot), kg.
    pub fn parachute_mass_kg(&self) -> f64 {
        self.deploy_mass.total()
    }

    /// The share of the pack's own drag area the pack still carries when `m2` of it is
    /// left: all of it for a bag, and for a free pack its canopy's packed fraction - the
    /// streaming canopy's drag leaves with the canopy as it strips, onto the deployed
    /// column (which moves with the forebody in phase I), so that the drag per unit mass
    /// of an emptying pack stays finite and the system's drag does not change.
    #[inline]
    pub fn pack_drag_share(&self, m2: f64) -> f64 {
        if self.free_pack && self.pack_canopy_mass_kg > 0.0 {
            ((m2 - self.bag_empty_mass_kg) / self.pack_canopy_mass_kg).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// Bag mass at first motion: everything packed plus bag and pilot.
    pub fn bag_mass_kg(&self) -> f64 {
        self.bag_empty_mass_kg + self.parachute_mass_kg()
    }

    /// R_0 = D_0 / 2.
    pub fn nominal_radius_m(&self) -> f64 {
        0.5 * self.nominal_diameter_m
    }

    /// What separates the bag and whether a cutter holds the canopy in, for the
    /// first-motion event and `check`.
    pub fn deployment_description(&self) -> String {
        if self.free_pack {
            let by = match self.bag_launch {
                BagLaunch::Pilot => "pulled out by its pilot, which stays on the canopy's apex",
                _ => "ejected",
            };
            return format!(
                "a free pack {by} (no bag: nothing holds the canopy in; released at line stretch)"
            );
        }
        let cutter = match self.cutter_station_m {
            Some(c) => format!("canopy-flap cutter at {c:.3} m"),
            None => "no cutter: the bag response time counts from line stretch".into(),
        };
        format!("{}; {cutter}", self.bag_launch.describe())
    }

    /// The system's drag area in phase II with the canopy's `canopy_m2`: canopy,
    /// forebody, and the bag's pilot when attached to the canopy.
    pub fn system_drag_area_m2(&self, canopy_m2: f64) -> f64 {
        canopy_m2
            + self.forebody_drag_area_m2
            + if self.attach_bag {
                self.pilot_drag_area_m2
            } else {
                0.0
            }
    }

    /// Porosity in force in reefing stage `k` (0-based; `k == stages.len()` is full open).
    pub fn stage_porosity(&self, k: usize) -> f64 {
        self.stages
            .get(k)
            .map(|s| s.porosity)
            .unwrap_or(self.porosity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_switch_tanh_is_the_library_tanh_to_a_few_ulp_of_one() {
        // Tiny, moderate, large and saturated arguments; and the identity
        // tanh(2x) = 2 tanh x / (1 + tanh^2 x), which involves no library tanh.
        for k in -300..=60 {
            let x = 1.2f64.powi(k);
            let t = tanh_of_positive(x);
            assert!((t - x.tanh()).abs() <= 4.0 * f64::EPSILON, "x = {x}");
            // Relative accuracy below the rational form's bound (it is used for small x).
            if x < 0.625 {
                assert!((t / x.tanh() - 1.0).abs() <= 4.0 * f64::EPSILON, "x = {x}");
            }
            let t2 = tanh_of_positive(2.0 * x);
            assert!(
                (t2 - 2.0 * t / (1.0 + t * t)).abs() <= 8.0 * f64::EPSILON,
                "x = {x}"
            );
        }
        assert_eq!(tanh_of_positive(1e3), 1.0);
        // Both sides of the switch between the two forms, densely.
        for i in 0..20_000 {
            let x = 0.5 + 0.25 * i as f64 / 20_000.0;
            let t = tanh_of_positive(x);
            assert!((t - x.tanh()).abs() <= 2.0 * f64::EPSILON, "x = {x}");
        }
    }

    #[test]
    fn a_segment_continued_past_its_ends_is_its_linear_piece() {
        // Two segments with a density jump at 2 m: inside each, `on_segment` is `rho` and
        // `mass_to`; past the jump it continues the piece (density linear, mass its
        // integral) instead of taking the next one.
        let line = MassLine::new(vec![
            Segment {
                from_m: 0.0,
                to_m: 2.0,
                rho_from_kg_m: 3.0,
                rho_to_kg_m: 1.0,
            },
            Segment {
                from_m: 2.0,
                to_m: 5.0,
                rho_from_kg_m: 0.5,
                rho_to_kg_m: 0.5,
            },
        ]);
        for sigma in [0.0, 0.7, 1.9999, 2.0, 3.5, 4.99] {
            let i = line.segment_of(sigma);
            let (rho, m) = line.on_segment(i, sigma);
            assert!((rho - line.rho(sigma)).abs() < 1e-12, "{sigma}");
            assert!((m - line.mass_to(sigma)).abs() < 1e-12, "{sigma}");
        }
        assert_eq!(line.segment_of(2.0), 1);
        let (rho, m) = line.on_segment(0, 2.5);
        assert!((rho - 0.5).abs() < 1e-12 && (m - (3.0 * 2.5 - 0.5 * 2.5 * 2.5)).abs() < 1e-12);
        let (rho, m) = line.on_segment(1, 1.0);
        assert!((rho - 0.5).abs() < 1e-12 && (m - (4.0 - 0.5)).abs() < 1e-12);
    }

    #[test]
    fn the_filling_ratio_solves_continuity_and_is_one_when_steady() {
        // A_m sqrt(1 - p) = A_o sqrt(p) + Q, p = p0 f: the solution satisfies it, is 1 at
        // Q = 0, falls as the volume grows faster and rises as it shrinks, and clamps to
        // no inflow (p = 0) and stagnation (p = 1).
        for (a_m, a_o) in [(0.5, 2.0), (12.0, 4.0), (1.0, 1.0)] {
            let p0: f64 = a_m * a_m / (a_m * a_m + a_o * a_o);
            assert!((RadialPressure::filling_ratio(a_m, a_o, 0.0) - 1.0).abs() < 1e-12);
            let mut last = f64::INFINITY;
            for i in -20..=20 {
                let q = i as f64 * 0.1 * a_m.hypot(a_o);
                let f = RadialPressure::filling_ratio(a_m, a_o, q);
                assert!(f <= last + 1e-12, "not monotone at Q = {q}");
                last = f;
                let p = p0 * f;
                assert!((0.0..=1.0 + 1e-12).contains(&p));
                if p > 1e-9 && p < 1.0 - 1e-9 {
                    let r = a_m * (1.0 - p).sqrt() - a_o * p.sqrt() - q;
                    assert!(r.abs() < 1e-9, "continuity residual {r} at Q = {q}");
                }
            }
            assert_eq!(RadialPressure::filling_ratio(a_m, a_o, 10.0 * a_m), 0.0);
            assert!((RadialPressure::filling_ratio(a_m, a_o, -10.0 * a_o) - 1.0 / p0).abs() < 1e-9);
            // Linearised slope: 1 - 2 (A_o / A_m) Q / rho_A.
            let h = 1e-6;
            let slope = (RadialPressure::filling_ratio(a_m, a_o, h)
                - RadialPressure::filling_ratio(a_m, a_o, -h))
                / (2.0 * h);
            let want = -2.0 * a_o / (a_m * a_m.hypot(a_o));
            assert!((slope / want - 1.0).abs() < 1e-5, "{slope} vs {want}");
        }
    }

    fn member(unloading: Unloading) -> Member {
        Member {
            count: 1.0,
            curve: LoadStrain::new(vec![
                (0.0, 0.0),
                (0.05, 6000.0),
                (0.1, 14000.0),
                (0.25, 40000.0),
            ])
            .unwrap(),
            unloading,
            hysteresis_rate_1_s: 1.0,
            hysteresis_time_s: 1.0,
            damping_n_s: 0.0,
            rated_strength_n: 40000.0,
            design_factor: 1.0,
        }
    }

    /// Work done on the member from slack to `top` and back at strain rate +-`rate`
    /// (midpoint rule): (absorbed, returned).
    fn cycle(m: &Member, top: f64, rate: f64) -> (f64, f64) {
        let n = 20_000;
        let de = top / n as f64;
        let (mut w_in, mut w_out) = (0.0, 0.0);
        for i in 0..n {
            let e = (i as f64 + 0.5) * de;
            w_in += m.force(e, rate).0 * de;
            w_out += m.force(e, -rate).0 * de;
        }
        (w_in, w_out)
    }

    #[test]
    fn a_fast_cycle_returns_the_stated_fraction_of_its_energy() {
        let m = member(Unloading::Fraction(0.6));
        // Far above the rate scale: the unloading curve; returned / absorbed = 0.6.
        let (a, r) = cycle(&m, 0.2, 20.0);
        assert!((r / a - 0.6).abs() < 1e-6, "{}", r / a);
        // An unloading table: the ratio of the areas under the two curves.
        let u = LoadStrain::new(vec![(0.0, 0.0), (0.1, 5000.0), (0.25, 30000.0)]).unwrap();
        let m = member(Unloading::Table(u.clone()));
        let (a, r) = cycle(&m, 0.25, 20.0);
        let area = |c: &LoadStrain| {
            let n = 20_000;
            (0..n)
                .map(|i| c.load((i as f64 + 0.5) * 0.25 / n as f64).0 * 0.25 / n as f64)
                .sum::<f64>()
        };
        assert!((r / a - area(&u) / area(&m.curve)).abs() < 1e-9);
    }

    #[test]
    fn loading_follows_the_loading_curve_rest_lies_just_below_and_elastic_members_lose_nothing() {
        let m = member(Unloading::Fraction(0.5));
        let d = member::REST_RATE;
        for e in [0.01, 0.07, 0.2, 0.3] {
            let p = m.curve.load(e).0;
            let pu = 0.5 * p;
            // Loading a few rate scales fast: the loading curve (to the smooth maximum's
            // tail, ~d^2 / (8 x^2) of P_L - P_U); unloading as fast: the unloading curve.
            assert!((m.force(e, 3.0).0 - p).abs() < 1e-6 * p);
            assert!((m.force(e, 1e3).0 - p).abs() < 1e-12 * p);
            assert!((m.force(e, -1e3).0 - pu).abs() < 1e-12 * p);
            // At rest, d/2 - d^2/4 of P_L - P_U below the loading curve (0.5 % of it).
            let rest = p - (p - pu) * (0.5 * d - 0.25 * d * d);
            assert!(
                (m.force(e, 0.0).0 - rest).abs() < 1e-6 * (p - pu) * d,
                "{e}"
            );
        }
        // The weight: 0 to 1, increasing (passive: a cycle never returns more than it
        // took), and smooth through rest - its slope the same from both sides, half the
        // unloading side's tanh slope.
        let w = member::unloading_weight;
        let mut last = -1.0;
        for i in -400..=400 {
            let x = i as f64 * 0.01;
            let v = w(x);
            assert!((0.0..=1.0).contains(&v) && v > last, "w({x}) = {v}");
            last = v;
        }
        let h = 1e-7;
        let left = (w(0.0) - w(-h)) / h;
        let right = (w(h) - w(0.0)) / h;
        assert!(
            (left - 0.5).abs() < 1e-4 && (right - 0.5).abs() < 1e-4,
            "{left} {right}"
        );
        let (a, r) = cycle(&member(Unloading::Elastic), 0.2, 20.0);
        assert!((r - a).abs() < 1e-9 * a);
    }
}
