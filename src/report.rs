//! Human-readable run summaries (the JSON form is `Summary`'s serde serialisation).

use crate::sim::Summary;
use crate::units::{rounded, Dim, Shown, System};
use std::fmt::Write;

/// The units of one report: each dimension's unit in the reader's system, and a value
/// in it rounded for the table.
struct In {
    force: Shown,
    pressure: Shown,
    speed: Shown,
    area: Shown,
    mass: Shown,
    length: Shown,
    density: Shown,
}

impl In {
    fn new(sys: System) -> In {
        In {
            force: sys.unit(Dim::FORCE),
            pressure: sys.unit(Dim::PRESSURE),
            speed: sys.unit(Dim::VELOCITY),
            area: sys.unit(Dim::AREA),
            mass: sys.unit(Dim::MASS),
            length: sys.unit(Dim::LENGTH),
            density: sys.unit(Dim::DENSITY),
        }
    }
}

/// `si` in `u`, to four significant digits (`units::rounded`).
fn r4(u: &Shown, si: f64) -> String {
    rounded(u.of(si), 4)
}

/// The event table and peak loads as text, in the reader's units (`sys`).
pub fn text(s: &Summary, sys: System) -> String {
    let u = In::new(sys);
    let mut o = String::new();
    let _ = writeln!(o, "{}", s.name);
    let _ = writeln!(o, "status: {} ({})", s.status, s.end_reason);
    let _ = writeln!(o);
    let _ = writeln!(o, "{:<20} {:>11}  details", "event", "t (s)");
    let mut events = s.events.clone();
    events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    for e in &events {
        let vals: Vec<String> = e
            .values
            .iter()
            .map(|(k, v)| {
                // A value's name carries its unit: in the reader's system.
                let (k, unit) = sys.column(k);
                format!("{k}={}", fmt_num(unit.map_or(*v, |u| u.of(*v))))
            })
            .collect();
        let mut d = e.detail.clone();
        if !d.is_empty() && !vals.is_empty() {
            d.push_str("; ");
        }
        d.push_str(&vals.join(" "));
        let _ = writeln!(o, "{:<20} {:>11.6}  {}", e.name(), e.t_s, d);
    }
    let _ = writeln!(o);
    let _ = writeln!(
        o,
        "{:<20} {:>11} {:>13} {:>9}",
        "peak",
        "t (s)",
        format!("load ({})", u.force.symbol),
        "decel (g)"
    );
    let peaks = [("riser stretch", &s.riser_stretch), ("snatch", &s.snatch)]
        .into_iter()
        .filter_map(|(l, p)| p.map(|p| (l, p.t_s, p.peak_load_n, p.deceleration_g)))
        .chain(
            s.stages
                .iter()
                .map(|st| (st.label.as_str(), st.t_s, st.peak_load_n, st.deceleration_g)),
        );
    for (label, t, load, g) in peaks {
        let _ = writeln!(
            o,
            "{:<20} {:>11.6} {:>13} {:>9}",
            label,
            t,
            r4(&u.force, load),
            rounded(g, 4)
        );
    }
    let _ = writeln!(o);
    design(&mut o, s, &u);
    if let Some(q) = s.q_line_stretch_pa {
        let _ = writeln!(
            o,
            "dynamic pressure at line stretch: {} {}",
            r4(&u.pressure, q),
            u.pressure.symbol
        );
    }
    if let Some(c) = s.cut_delay_s {
        let _ = writeln!(o, "cut delay: {c:.5} s");
    }
    if let (Some(b), Some(m)) = (s.bag_response_time_s, s.concentrated_interval_s) {
        let _ = writeln!(
            o,
            "bag response time: {b:.5} s (concentrated interval {m:.5} s)"
        );
    }
    if let Some(dp) = s.full_open_dp_d0 {
        let _ = writeln!(
            o,
            "full open: D_p/D_0 = {dp:.3} at t = {:.4} s",
            s.full_open_t_s.unwrap_or(f64::NAN)
        );
    }
    let _ = writeln!(
        o,
        "constraint violation (max): over-inflation {:.4} deg, skirt floor {:.2e} {l}, crown limit {:.2e} {l}",
        s.max_overinflation_violation_deg.max(0.0),
        u.length.of(s.max_skirt_floor_violation_m.max(0.0)),
        u.length.of(s.max_crown_violation_m.max(0.0)),
        l = u.length.symbol
    );
    let _ = writeln!(
        o,
        "end: t = {:.4} s, v = {} {}, h = {} {}; {} steps, {} rhs evaluations, {} rejected",
        s.end_t_s,
        r4(&u.speed, s.final_velocity_m_s),
        u.speed.symbol,
        r4(&u.length, s.final_altitude_m),
        u.length.symbol,
        s.steps,
        s.rhs_evals,
        s.rejected_steps
    );
    if let Some(e) = &s.error {
        let _ = writeln!(o, "error: {e}");
    }
    o
}

/// The member table: per member the peak tension and margin of safety (a negative
/// margin flagged), and which margins are unfactored.
fn members(o: &mut String, s: &Summary, u: &In) {
    let opt = |x: Option<f64>, prec: usize| x.map_or("-".to_string(), |v| format!("{v:.prec$}"));
    let f = &u.force;
    let _ = writeln!(
        o,
        "{:<18} {:>5} {:>13} {:>10} {:>12} {:>5} {:>8}",
        "member",
        "count",
        format!("peak ({})", f.symbol),
        "t (s)",
        format!("rated ({})", f.symbol),
        "DF",
        "MS"
    );
    for m in &s.members {
        let flag = match m.margin_of_safety {
            Some(ms) if ms < 0.0 => "  NEGATIVE MARGIN",
            _ => "",
        };
        let _ = writeln!(
            o,
            "{:<18} {:>5} {:>13} {:>10} {:>12} {:>5.2} {:>8}{flag}",
            m.member,
            m.count,
            r4(f, m.peak_tension_n),
            opt(m.peak_t_s, 5),
            r4(f, m.rated_strength_n),
            m.design_factor,
            opt(m.margin_of_safety, 3),
        );
    }
    // A design factor of 1 (the default) leaves a margin unfactored: say so under the
    // table, not only in `check`'s defaults.
    let unfactored: Vec<&str> = s
        .members
        .iter()
        .filter(|m| m.design_factor == 1.0)
        .map(|m| m.member.as_str())
        .collect();
    if !unfactored.is_empty() {
        let _ = writeln!(
            o,
            "(DF 1: the margins of {} are unfactored; `check` says which rated strengths are the curves' last loads)",
            unfactored.join(", ")
        );
    }
}

/// The design figures: per stage C_x, fill time and constant, drag area; per member the
/// peak tension and margin of safety (a negative margin flagged); the descent rate.
fn design(o: &mut String, s: &Summary, u: &In) {
    let opt = |x: Option<f64>, prec: usize| x.map_or("-".to_string(), |v| format!("{v:.prec$}"));
    let _ = writeln!(
        o,
        "{:<16} {:<24} {:>10} {:>10} {:>9} {:>7} {:>12} {:>7} {:>12}",
        "stage",
        "inflation starts",
        format!("q_s ({})", u.pressure.symbol),
        format!("V_s ({})", u.speed.symbol),
        "t_f (s)",
        "n",
        format!("CdS ({})", u.area.symbol),
        "C_x",
        "disreef (s)"
    );
    // When each reefed stage ended: its disreef event (the stage it ends among its values).
    let disreef = |stage: usize| {
        s.events
            .iter()
            .find(|e| {
                e.kind == crate::events::EventKind::Disreef
                    && e.values.get("stage") == Some(&(stage as f64))
            })
            .map_or("-".to_string(), |e| format!("{:.4}", e.t_s))
    };
    for st in &s.stages {
        let d = &st.design;
        let (start, q, v) = match &d.start {
            Some(x) => (
                format!("{} at {:.4} s", x.event.name(), x.t_s),
                r4(&u.pressure, x.dynamic_pressure_pa),
                r4(&u.speed, x.velocity_m_s),
            ),
            None => ("-".into(), "-".into(), "-".into()),
        };
        let _ = writeln!(
            o,
            "{:<16} {:<24} {:>10} {:>10} {:>9} {:>7} {:>12} {:>7} {:>12}",
            st.label,
            start,
            q,
            v,
            opt(d.fill_time_s, 4),
            opt(d.fill_constant, 2),
            d.steady_drag_area_m2.map_or("-".into(), |a| r4(&u.area, a)),
            opt(d.opening_load_factor, 3),
            disreef(st.stage)
        );
    }
    let _ = writeln!(o);
    members(o, s, u);
    let q = |x: &Shown, si: f64| format!("{} {}", r4(x, si), x.symbol);
    if let Some(d) = &s.steady_descent {
        let _ = writeln!(
            o,
            "steady descent rate at the end conditions: {} (mass {}, air density {}, drag area {})",
            q(&u.speed, d.rate_m_s),
            q(&u.mass, d.mass_kg),
            q(&u.density, d.air_density_kg_m3),
            q(&u.area, d.drag_area_m2)
        );
        if let (Some(v), Some(rho)) = (d.ground_rate_m_s, d.ground_air_density_kg_m3) {
            let _ = writeln!(
                o,
                "steady descent rate at the ground: {} (air density {})",
                q(&u.speed, v),
                q(&u.density, rho)
            );
        }
    }
    if let Some(td) = &s.touchdown {
        let _ = writeln!(
            o,
            "touchdown at {:.3} s: {} (vertical {}) with a drag area of {}",
            td.t_s,
            q(&u.speed, td.velocity_m_s),
            q(&u.speed, td.vertical_velocity_m_s),
            q(&u.area, td.drag_area_m2)
        );
    }
    let _ = writeln!(
        o,
        "deployment: {}; {}",
        s.bag_launch,
        if s.cutter {
            "canopy-flap cutter"
        } else if s.bag_launch.starts_with("a free pack") {
            "released at line stretch"
        } else {
            "no cutter (bag response time from line stretch)"
        }
    );
    let _ = writeln!(o);
}

fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e5 || v.abs() < 1e-3 {
        format!("{v:.4e}")
    } else {
        format!("{v:.4}")
    }
}
