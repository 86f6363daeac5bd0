//! Phase I: deployment, bag strip and snatch (MODEL.md section 3; paper eqs 4-8).

use super::{series, ModelError, Outputs};
use crate::params::{BagLaunch, Params};
use crate::units::G0;
use nalgebra::SVector;

/// State vector length.
pub const N: usize = 8;
/// State vector of phase I.
pub type Y = SVector<f64, N>;
pub const SF: usize = 0;
pub const VF: usize = 1;
pub const SB: usize = 2;
pub const VB: usize = 3;
pub const L: usize = 4;
pub const GAM: usize = 5;
pub const H: usize = 6;
pub const R: usize = 7;
/// Names of the state components, for error messages.
pub const STATE_NAMES: [&str; N] = [
    "forebody position s_f",
    "forebody velocity v_f",
    "bag position s_b",
    "bag velocity v_b",
    "deployed length l",
    "flight path angle gamma",
    "altitude h",
    "downrange r",
];

/// The event functions of phase I at one point (each a discontinuity of the right-hand
/// side where it changes sign); `None` where not watched in the mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guards {
    /// Line force in excess of the bag's internal force, T - F_bag (not while locked).
    pub strip_force: Option<f64>,
    /// Bag speed below the forebody's, less the strip law's velocity resolution (its
    /// floor), v_f - v_b + floor (not while locked): the strip runs while this is
    /// positive and the line force exceeds the bag's internal force. Within the floor of
    /// zero the strip law does not resolve the sign of `v_f - v_b` (it divides by the
    /// floor there): a bag towed at the forebody's speed (`v_f = v_b`, as after a long
    /// bag response time) under a pull above its internal force strips, as it must - the
    /// pull drops to the internal force and the bag falls behind.
    pub strip_velocity: Option<f64>,
    /// `v_f - v_b` less the strip rate's velocity floor, while the strip runs: the strip
    /// law's denominator `max(v_f - v_b, floor)` has a kink there (the strip rate's
    /// slope in `v_f - v_b` jumps), which a linearly implicit step must not straddle.
    pub strip_floor: Option<f64>,
    /// Deployed length past the next station, l - sigma_next.
    pub station: f64,
    /// Strain of the deployed column: the lines go slack or taut through 0 (the line
    /// force's slope jumps there), in every strip mode, the lock included.
    pub line_strain: f64,
    /// The forebody's velocity along its path: through 0 it comes to rest (apogee), where
    /// the model ends.
    pub forebody_velocity: f64,
    /// Altitude above the ground, h - h_ground: through 0 the run ends (touchdown).
    pub height_above_ground: f64,
    /// The pack's distance behind the forebody, s_f - s_b: through 0 the pack has come
    /// back onto the forebody, where the deployment has failed (the model has no contact
    /// between the two).
    pub separation: f64,
}

impl Default for Guards {
    fn default() -> Self {
        Guards {
            strip_force: None,
            strip_velocity: None,
            strip_floor: None,
            station: f64::NAN,
            line_strain: f64::NAN,
            forebody_velocity: f64::NAN,
            height_above_ground: f64::NAN,
            separation: f64::NAN,
        }
    }
}

/// How material leaves the bag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strip {
    /// Line force below the bag's internal force (or bag not slower than the forebody):
    /// dl/dt = 0.
    Idle,
    /// dl/dt = (T - F_bag) / (rho_l (v_f - v_b)).
    Active,
    /// At line stretch before the canopy is released: the packed canopy and bag act as
    /// one concentrated mass on the stretched lines.
    Locked,
}

/// Discrete mode of phase I.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    pub strip: Strip,
    /// Station (sigma, m) whose crossing by `l` is the next event.
    pub next_station_m: f64,
    /// Segment of the mass distribution `l` moves in (`MassLine::on_segment`); its end
    /// is a station.
    pub mass_segment: usize,
}

entry_points!(Guards);

fn compute(
    p: &Params,
    t: f64,
    y: &Y,
    mode: &Mode,
    out: Option<&mut (Outputs, Guards)>,
) -> Result<Y, ModelError> {
    let l = y[L];
    if l.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(ModelError::Domain {
            quantity: "deployed length l",
            value: l,
            why: "must stay positive",
        });
    }
    let g = p.gravity_m_s2;
    let (sin_g, cos_g) = super::elementary::sin_cos(y[GAM]);
    let air = super::air(p, y[H])?;
    let rho = air.density_kg_m3;
    let (vf, vb) = (y[VF], y[VB]);
    // A bag held by a static line moves with the aircraft: the column spans the distance
    // from the forebody to it (`StaticLine`), computed from the trajectory rather than
    // from the bag's states, whose derivatives follow it.
    let held =
        (p.bag_launch == BagLaunch::StaticLine).then(|| StaticLine::at(p, t, y, vf, sin_g, cos_g));
    let (sep, dv) = match &held {
        Some(h) => (h.distance_m, h.rate_m_s),
        None => (y[SF] - y[SB], vf - vb),
    };

    // Column strain and line tension (eqs 6-7), the strip rate (eq 8).
    let col = column(p, mode, l, sep, dv);
    let Column {
        m_dep,
        tension,
        l_dot,
        net_pull,
        strip_flux,
        ..
    } = col;

    // Equations of motion (eqs 4-5).
    let m1 = p.forebody_mass_kg + m_dep;
    let m2 = p.bag_mass_kg() - m_dep;
    // The pack's own drag (a free pack's streaming canopy) on what is still packed; the
    // share stripped moves with the deployed column, at the forebody's speed.
    let share = p.pack_drag_share(m2);
    let drag_f =
        0.5 * rho * vf * vf.abs() * (p.forebody_drag_area_m2 + (1.0 - share) * p.pack_drag_area_m2);
    let drag_p = 0.5 * rho * vb * vb.abs() * (p.pilot_drag_area_m2 + share * p.pack_drag_area_m2);
    let grav_f = m1 * g * sin_g;
    let grav_b = m2 * g * sin_g;
    let af = (grav_f - drag_f - tension) / m1;
    let gamma_dot = if g == 0.0 { 0.0 } else { g * cos_g / vf };
    // A bag keeps its mass: its sum as it always was (the same run to the last bit).
    let free_sum = if p.free_pack {
        grav_b - drag_p + net_pull
    } else {
        grav_b - drag_p + tension - strip_flux
    };
    // Held: the bag's acceleration is the forebody's less the separation's, and the
    // static line supplies whatever the bag's own terms do not.
    let (ab, static_line_n) = match &held {
        Some(h) => {
            let ab = af - h.acceleration_m_s2(af, vf, gamma_dot, sin_g, cos_g);
            (ab, m2 * ab - free_sum)
        }
        // g sin(gamma) + (the rest) / m2: finite as a free pack empties (m2 -> 0).
        None if p.free_pack => {
            let rest = net_pull - drag_p;
            let ab = g * sin_g + if rest == 0.0 { 0.0 } else { rest / m2 };
            (ab, 0.0)
        }
        None => (free_sum / m2, 0.0),
    };

    let mut dy = Y::zeros();
    dy[SF] = vf;
    dy[VF] = af;
    dy[SB] = vb;
    dy[VB] = ab;
    dy[L] = l_dot;
    dy[GAM] = gamma_dot;
    dy[H] = -vf * sin_g;
    dy[R] = vf * cos_g;

    if let Some((o, guards)) = out {
        let e = Evaluation {
            t,
            y,
            mode,
            air: &air,
            gravity: (g, sin_g, cos_g),
            column: col,
            sep,
            dv,
            masses: (m1, m2),
            drags: (drag_f, drag_p),
            gravities: (grav_f, grav_b),
            accelerations: (af, ab, gamma_dot),
            static_line_n,
        };
        record(p, &e, o, guards);
    }
    Ok(dy)
}

/// The deployed column at one state: its linear density and deployed mass, strain,
/// the line force before any strip (`a`) and what the strip takes off it, the tension,
/// the strip rate and the bag's net pull, the strip's momentum flux.
#[derive(Clone, Copy)]
struct Column {
    rho_l: f64,
    m_dep: f64,
    eps: f64,
    a: f64,
    over: u8,
    joint: Option<series::Joint>,
    tension: f64,
    l_dot: f64,
    net_pull: f64,
    strip_flux: f64,
}

#[inline(always)]
fn column(p: &Params, mode: &Mode, l: f64, sep: f64, dv: f64) -> Column {
    let (rho_l, m_dep) = p.deploy_mass.on_segment(mode.mass_segment, l);
    // Strip rate (eq 8). The division uses max(v_f - v_b, floor): as the bag catches up
    // with the forebody the rate would otherwise blow up while T - F_bag is still
    // positive; the floor (an input, default 0.1 m/s) bounds it, and the strip stops
    // anyway when v_f - v_b falls through zero (a located event).
    let dv_div = dv.max(p.strip_velocity_floor_m_s);
    let lines = &p.lines;
    // Strain rate with no strip, dv / l. While stripping, the column is fed from the bag
    // under tension and its members are on their loading curve; otherwise they unload on
    // their unloading curve when the strain falls (hysteresis, `params::Member`).
    let eps_dot_fixed = dv / l;
    // The line force before any strip (`a`: elastic plus damping on the strain rate at
    // no strip) and its fall per unit strip rate (`b`: with stripping, the column's strain
    // rate is (dv - (1 + eps) l_dot) / l, so T = a - b l_dot).
    let (eps, a, b, over, joint) = match &p.riser {
        None => {
            let eps = sep / l - 1.0;
            let (p_eps, over) = if mode.strip == Strip::Active {
                // Continued through the slack kink, the strip-strain guard's (the mode
                // ends there): `LoadStrain::load_continued`.
                lines.curve.load_continued(eps)
            } else {
                lines.hysteretic_load(eps, eps_dot_fixed)
            };
            let c = lines.count * lines.damping_n_s;
            let a = if eps <= 0.0 && mode.strip != Strip::Active {
                0.0
            } else {
                lines.count * p_eps + c * eps_dot_fixed
            };
            (eps, a, c * (1.0 + eps) / l, over as u8, None)
        }
        // The riser first out of the pack, in series with the lines (`model::series`).
        Some(r) => {
            let (j, b) = series::phase1(r, lines, l, sep, dv, mode.strip == Strip::Active);
            let over = j.line_over as u8 | (j.riser_over as u8) << 3;
            (j.line_strain, j.riser_tension_n, b, over, Some(j))
        }
    };
    // Also the bag's net pull T - rho_l l_dot dv, in closed form while stripping: the
    // line pull less the momentum the strip carries off is the bag's internal force (and
    // the floor's excess). For a free pack (no bag: no internal force) it is then an
    // exact 0 as its packed mass runs out at full extension, not a difference of two
    // large forces over a vanishing mass.
    let f_bag = p.bag_internal_force_n;
    let active = mode.strip == Strip::Active;
    let (tension, l_dot, net_pull) = if eps <= 0.0 && !active {
        (0.0, 0.0, 0.0)
    } else if active {
        // Solved together with l_dot = (T - F_bag) / (rho_l dv), linear in l_dot.
        let den = rho_l * dv_div + b;
        let l_dot = (a - f_bag) / den;
        let t = a - b * l_dot;
        // Below zero strain the continued pull (the guard ends the mode there).
        if t >= 0.0 || eps <= 0.0 {
            (
                t,
                l_dot,
                f_bag + (a - f_bag) * (rho_l * (dv_div - dv)) / den,
            )
        } else {
            (0.0, l_dot, -rho_l * l_dot * dv)
        }
    } else {
        (a.max(0.0), 0.0, a.max(0.0))
    };
    let strip_flux = rho_l * l_dot * dv;
    Column {
        rho_l,
        m_dep,
        eps,
        a,
        over,
        joint,
        tension,
        l_dot,
        net_pull,
        strip_flux,
    }
}

/// One evaluation's values, as `compute` made them, for its outputs.
struct Evaluation<'a> {
    t: f64,
    y: &'a Y,
    mode: &'a Mode,
    air: &'a crate::atmosphere::Air,
    gravity: (f64, f64, f64),
    column: Column,
    sep: f64,
    dv: f64,
    masses: (f64, f64),
    drags: (f64, f64),
    gravities: (f64, f64),
    accelerations: (f64, f64, f64),
    static_line_n: f64,
}

/// Fills the outputs and the guards (only an evaluation with outputs calls it;
/// inlined: it shares `compute`'s hot path).
#[inline(always)]
fn record(p: &Params, e: &Evaluation, o: &mut Outputs, guards: &mut Guards) {
    let Evaluation {
        t,
        y,
        mode,
        air,
        gravity: (g, sin_g, cos_g),
        sep,
        dv,
        masses: (m1, m2),
        drags: (drag_f, drag_p),
        gravities: (grav_f, grav_b),
        accelerations: (af, ab, gamma_dot),
        static_line_n,
        ..
    } = *e;
    let Column {
        rho_l,
        eps,
        a,
        over,
        ref joint,
        tension,
        l_dot,
        strip_flux,
        ..
    } = e.column;
    let rho = air.density_kg_m3;
    let (vf, vb, l) = (y[VF], y[VB], y[L]);
    o.stamp(t);
    let s = &mut o.state;
    s.phase = 1;
    s.forebody_position_m = y[SF];
    s.forebody_velocity_m_s = vf;
    s.flight_path_angle_rad = y[GAM];
    s.altitude_m = y[H];
    s.downrange_m = y[R];
    s.bag_position_m = y[SB];
    s.bag_velocity_m_s = vb;
    s.deployed_length_m = l;

    let f = &mut o.forces;
    f.forebody_gravity_n = grav_f;
    f.forebody_drag_n = -drag_f;
    f.forebody_line_n = -tension;
    f.path_gravity_n = (m1 + m2) * g * cos_g;
    f.bag_gravity_n = grav_b;
    f.bag_pilot_drag_n = -drag_p;
    f.bag_line_n = tension;
    f.bag_strip_flux_n = -strip_flux;
    f.bag_static_line_n = static_line_n;
    f.line_tension_n = tension;
    f.riser_tension_n = if joint.is_some() { tension } else { 0.0 };

    let k = &mut o.coef;
    k.strip_rate_m_s = l_dot;
    k.strip_mass_flux_kg_s = rho_l * l_dot;
    k.linear_density_kg_m = rho_l;
    k.forebody_mass_kg = m1;
    k.bag_mass_kg = m2;

    let ge = &mut o.geom;
    ge.line_strain = eps;
    ge.separation_m = sep;
    ge.line_length_m = sep;
    if let Some(j) = &joint {
        ge.riser_strain = j.riser_strain;
        ge.riser_length_m = j.riser_length_m;
    }

    let d = &mut o.derived;
    // Axial accelerometer, sensitive axis aft (the schema states the convention).
    d.deceleration_g = -(af - g * sin_g) / G0;
    d.parachute_load_n = tension;
    d.dynamic_pressure_pa = 0.5 * rho * vf * vf;
    d.mach = vf / air.speed_of_sound_m_s;
    d.drag_area_m2 = p.pilot_drag_area_m2 + p.pack_drag_area_m2;
    d.air_density_kg_m3 = rho;
    d.axial_momentum_kg_m_s = m1 * vf + m2 * vb;
    d.total_mass_kg = m1 + m2;
    d.forebody_acceleration_m_s2 = af;
    d.bag_acceleration_m_s2 = ab;
    d.flight_path_angle_rate_rad_s = gamma_dot;

    o.over_range = over;
    let free = mode.strip != Strip::Locked;
    *guards = Guards {
        strip_force: free.then_some(a - p.bag_internal_force_n),
        strip_velocity: free.then_some(dv + p.strip_velocity_floor_m_s),
        strip_floor: (mode.strip == Strip::Active).then_some(dv - p.strip_velocity_floor_m_s),
        station: l - mode.next_station_m,
        line_strain: eps,
        forebody_velocity: vf,
        height_above_ground: y[H] - p.ground_altitude_m,
        separation: sep,
    };
}

/// The static line's anchor: the aircraft flies on at the first-motion velocity V_0
/// along the first-motion flight path, from a point `l_0` behind the forebody (so that
/// the column's initial length is `l_0`), in the plane of downrange `r` and altitude `h`.
/// The deployed column spans the distance `d` from the forebody to it; `d` and its
/// rates follow from the two trajectories (the forebody's is the model's own).
struct StaticLine {
    /// Forebody less aircraft, (downrange, altitude), m.
    rel: (f64, f64),
    /// Its rate, m/s.
    rel_v: (f64, f64),
    distance_m: f64,
    /// d(d)/dt, m/s.
    rate_m_s: f64,
}

impl StaticLine {
    fn at(p: &Params, t: f64, y: &Y, vf: f64, sin_g: f64, cos_g: f64) -> StaticLine {
        let (s0, c0) = super::elementary::sin_cos(p.flight_path_angle_rad);
        let (v0, l0) = (p.deployment_velocity_m_s, p.initial_length_m);
        let aircraft = (
            (v0 * t - l0) * c0,
            p.deployment_altitude_m - (v0 * t - l0) * s0,
        );
        let rel = (y[R] - aircraft.0, y[H] - aircraft.1);
        let rel_v = (vf * cos_g - v0 * c0, -vf * sin_g + v0 * s0);
        let distance_m = rel.0.hypot(rel.1);
        let rate_m_s = (rel.0 * rel_v.0 + rel.1 * rel_v.1) / distance_m;
        StaticLine {
            rel,
            rel_v,
            distance_m,
            rate_m_s,
        }
    }

    /// d^2(d)/dt^2 with the forebody's acceleration `af` along its path and its path
    /// turning at `gamma_dot` (the aircraft does not accelerate).
    fn acceleration_m_s2(&self, af: f64, vf: f64, gamma_dot: f64, sin_g: f64, cos_g: f64) -> f64 {
        let turn = vf * gamma_dot;
        let acc = (af * cos_g - turn * sin_g, -af * sin_g - turn * cos_g);
        let (r, v) = (self.rel, self.rel_v);
        (v.0 * v.0 + v.1 * v.1 + r.0 * acc.0 + r.1 * acc.1 - self.rate_m_s * self.rate_m_s)
            / self.distance_m
    }
}

/// State at first motion (MODEL.md section 3, initial state; the bag may leave with an
/// ejection velocity relative to the forebody).
pub fn initial_state(p: &Params) -> Y {
    let mut y = Y::zeros();
    y[SF] = 0.0;
    y[VF] = p.deployment_velocity_m_s;
    y[SB] = -p.initial_length_m;
    y[VB] = p.deployment_velocity_m_s - p.bag_ejection_velocity_m_s;
    y[L] = p.initial_length_m;
    y[GAM] = p.flight_path_angle_rad;
    y[H] = p.deployment_altitude_m;
    y[R] = 0.0;
    y
}
