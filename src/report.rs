//! Human-readable run summaries (the JSON form is `Summary`'s serde serialisation).

use crate::sim::Summary;
use crate::units::{n_to_lbf, pa_to_psf};
use std::fmt::Write;

/// The event table and peak loads as text.
pub fn text(s: &Summary) -> String {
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
            .map(|(k, v)| format!("{k}={}", fmt_num(*v)))
            .collect();
        let mut d = e.detail.clone();
        if !d.is_empty() && !vals.is_empty() {
            d.push_str("; ");
        }
        d.push_str(&vals.join(" "));
        let _ = writeln!(o, "{:<20} {:>11.6}  {}", e.name, e.t_s, d);
    }
    let _ = writeln!(o);
    let _ = writeln!(
        o,
        "{:<20} {:>11} {:>13} {:>13} {:>9}",
        "peak", "t (s)", "load (N)", "load (lbf)", "accel (g)"
    );
    if let Some(p) = &s.snatch {
        let _ = writeln!(
            o,
            "{:<20} {:>11.6} {:>13.1} {:>13.1} {:>9.2}",
            "snatch", p.t_s, p.peak_load_n, p.peak_load_lbf, p.accel_g
        );
    }
    for st in &s.stages {
        let _ = writeln!(
            o,
            "{:<20} {:>11.6} {:>13.1} {:>13.1} {:>9.2}",
            st.label,
            st.t_s,
            st.peak_load_n,
            n_to_lbf(st.peak_load_n),
            st.accel_g
        );
    }
    let _ = writeln!(o);
    if let Some(q) = s.q_line_stretch_pa {
        let _ = writeln!(
            o,
            "dynamic pressure at line stretch: {:.0} Pa ({:.0} psf)",
            q,
            pa_to_psf(q)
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
        "constraint violation (max): over-inflation {:.4} deg, skirt floor {:.2e} m, crown limit {:.2e} m",
        s.max_overinflation_violation_deg.max(0.0),
        s.max_skirt_floor_violation_m.max(0.0),
        s.max_crown_violation_m.max(0.0)
    );
    let _ = writeln!(
        o,
        "end: t = {:.4} s, v = {:.2} m/s, h = {:.1} m; {} steps, {} rhs evaluations, {} rejected",
        s.end_t_s, s.final_velocity_m_s, s.final_altitude_m, s.steps, s.rhs_evals, s.rejected_steps
    );
    if let Some(e) = &s.error {
        let _ = writeln!(o, "error: {e}");
    }
    o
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
