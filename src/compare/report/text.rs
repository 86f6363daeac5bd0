//! The report as a text table, and a metric of it by name.

use super::*;

/// The report as a text table.
pub fn text(r: &Report) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "signal {} ({}) against {} [{}]",
        r.signal,
        r.unit,
        r.options.log.display(),
        r.log.accel_cols.join(", ")
    );
    for n in &r.log.notes {
        let _ = writeln!(o, "  log: {n}");
    }
    let a = &r.alignment;
    let _ = writeln!(o, "\nalignment");
    let _ = writeln!(
        o,
        "  offset            {:+.6} s (added to log time)",
        a.offset_s
    );
    let _ = writeln!(o, "  method            {}", a.method);
    let _ = writeln!(
        o,
        "  polarity          {} ({})",
        match a.polarity {
            Polarity::AsLogged => "as logged",
            Polarity::Inverted => "inverted",
        },
        match a.polarity_choice {
            PolarityChoice::Auto => "automatic: the better of both signs, a magnitude as logged",
            _ => "forced",
        }
    );
    let _ = writeln!(o, "  correlation       {:.4}", a.correlation);
    if let (Some(s), Some(so), Some(lo)) = (a.seed_offset_s, a.sim_onset_s, a.log_onset_s) {
        let _ = writeln!(
            o,
            "  event seed        {s:+.6} s (load onset {so:.6} s recorded, {lo:.6} s in the log)"
        );
    }
    let _ = writeln!(
        o,
        "  grid              {:.6}-{:.6} s at {:.2} Hz ({} samples)",
        r.grid.t0_s, r.grid.t1_s, r.grid.rate_hz, r.grid.samples
    );
    if let Some(c) = r.log.compared_rate_hz {
        let _ = writeln!(
            o,
            "  log rate          {:.2} Hz median over the compared stretch ({:.2}-{:.2} Hz; the whole log's median {:.2} Hz)",
            c.median, c.min, c.max, r.log.median_rate_hz
        );
    }
    if r.log.clipped_samples > 0 {
        let _ = writeln!(
            o,
            "  left out          {} grid samples on the sensor's rail",
            r.log.clipped_samples
        );
    }
    if a.excursions_s.len() > 1 {
        let _ = writeln!(
            o,
            "  excursions        {} within 30 % of the largest, peaks at log {} s; aligned on {:.3} s",
            a.excursions_s.len(),
            a.excursions_s
                .iter()
                .map(|t| format!("{t:.3}"))
                .collect::<Vec<_>>()
                .join(", "),
            a.log_peak_t_s.unwrap_or(f64::NAN)
        );
    }
    // The aligned opening's peaks: the phase whose measured sample is the largest.
    if let Some(p) = r
        .peaks
        .iter()
        .filter(|p| p.measured.is_finite())
        .max_by(|a, b| a.measured.total_cmp(&b.measured))
    {
        let _ = writeln!(
            o,
            "  peak times        {}: run {:.5} s, log {:.5} s (run - log {:+.5} s)",
            p.phase, p.run_peak_t_s, p.measured_t_s, p.time_difference_s
        );
    }
    let m = &r.metrics;
    let _ = writeln!(o, "\nmetrics ({})", r.unit);
    let _ = writeln!(o, "  RMSE              {:.6}", m.rmse);
    let _ = writeln!(o, "  MAE               {:.6}", m.mae);
    let _ = writeln!(o, "  NRMSE             {:.6}", m.nrmse);
    let _ = writeln!(
        o,
        "  max |error|       {:.6} at {:.6} s",
        m.max_abs_error, m.max_abs_error_t_s
    );
    let _ = writeln!(o, "  correlation       {:.6}", m.correlation);
    let _ = writeln!(
        o,
        "  Sprague & Geers   M {:+.4}  P {:.4}  C {:.4}",
        m.sprague_geers.M, m.sprague_geers.P, m.sprague_geers.C
    );
    let _ = writeln!(
        o,
        "  Russell           RM {:+.4}  RP {:.4}  RC {:.4}",
        m.russell.RM, m.russell.RP, m.russell.RC
    );
    let i = &m.iso18571;
    let _ = writeln!(
        o,
        "  ISO/TS 18571      Z {:.3}  E_P {:.3}  E_M {:.3}  E_S {:.3}  R {:.3} ({})",
        i.Z, i.E_P, i.E_M, i.E_S, i.R, i.grade
    );
    let _ = writeln!(
        o,
        "\npeaks (run: the run's own peak at its steps; measured: the log's own largest sample; grid: each curve's peak on the comparison grid)\n  {:<16} {:>12} {:>11} {:>12} {:>11} {:>11} {:>9} {:>10} {:>12} {:>12}",
        "phase", "run", "t (s)", "measured", "t (s)", "difference", "rel", "dt (s)", "grid sim", "grid meas"
    );
    for p in &r.peaks {
        let _ = writeln!(
            o,
            "  {:<16} {:>12.4} {:>11.5} {:>12.4} {:>11.5} {:>+11.4} {:>+8.1}% {:>+10.5} {:>12.4} {:>12.4}",
            p.phase,
            p.run_peak,
            p.run_peak_t_s,
            p.measured,
            p.measured_t_s,
            p.difference,
            100.0 * p.relative_difference,
            p.time_difference_s,
            p.simulated,
            p.measured_grid
        );
    }
    o
}

/// A metric of the report by name (`rmse`, `nrmse`, `correlation`, `sprague_geers.C`,
/// `russell.RC`, `iso18571.R`, ...).
pub fn metric(r: &Report, name: &str) -> Option<f64> {
    let j = serde_json::to_value(&r.metrics).ok()?;
    let mut v = &j;
    for k in name.split('.') {
        v = v.get(k).or_else(|| v.get(k.to_ascii_uppercase()))?;
    }
    v.as_f64()
}
