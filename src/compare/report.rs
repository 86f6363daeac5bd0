//! The whole comparison: read both sides, align, filter, score, and the outputs (text
//! table, JSON, plot, MCAP of the aligned series).

use super::log::{self, AccelUnit, FlightLog, LogOptions, TimeUnit};
use super::metrics::{self, Iso18571, Plain, Russell, SpragueGeers};
use super::{
    align, phase_peaks, phase_windows, resample, sim_signal, AlignMethod, Alignment, PhasePeak,
    Polarity, SimSignal,
};
use crate::reading::Recording;
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Everything `replay compare` was told (after defaults).
#[derive(Debug, Clone, Serialize)]
pub struct CompareOptions {
    pub recording: PathBuf,
    pub log: PathBuf,
    pub signal: Option<String>,
    pub time_col: Option<String>,
    pub accel_cols: Vec<String>,
    pub time_unit: Option<TimeUnit>,
    pub accel_unit: Option<AccelUnit>,
    /// The log had gravity removed (reads 0 at rest): the component of gravity along
    /// the recorded flight path, g0 sin(gamma(t)), is added back to it.
    pub gravity_removed: bool,
    /// The log's sign: tried both ways (`auto`), or forced.
    pub polarity: PolarityChoice,
    pub align: AlignMethod,
    pub offset_s: Option<f64>,
    /// Half-width of the correlation search around the event seed, s.
    pub search_s: f64,
    /// A seed for the search given instead of the one the load onsets give (`fit` holds
    /// each trial near the alignment of its start run). Not a flag of `replay`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed_offset_s: Option<f64>,
    pub window: Option<(f64, f64)>,
    pub rate_hz: Option<f64>,
    pub cfc: Option<u32>,
    /// With `cfc`: filter the simulated signal with the same class too (SAE J211
    /// practice); off compares the unfiltered simulation.
    pub cfc_simulated: bool,
}

/// How the log's sign is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PolarityChoice {
    /// Both signs are aligned; the better correlation wins.
    Auto,
    /// As logged (`--no-invert`).
    AsLogged,
    /// Inverted (`--invert`).
    Inverted,
}

/// Aligned correlation below which the alignment is flagged as not to be trusted.
pub const TRUSTED_CORRELATION: f64 = 0.5;

/// All figures of a comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Metrics {
    pub rmse: f64,
    pub mae: f64,
    pub nrmse: f64,
    pub max_abs_error: f64,
    pub max_abs_error_t_s: f64,
    pub correlation: f64,
    pub sprague_geers: SpragueGeers,
    pub russell: Russell,
    pub iso18571: Iso18571,
}

/// The result of a comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub alignment: Alignment,
    pub metrics: Metrics,
    pub peaks: Vec<PhasePeak>,
    pub options: CompareOptions,
    pub signal: String,
    pub unit: String,
    pub grid: Grid,
    pub log: LogInfo,
    #[serde(skip)]
    pub series: Series,
}

/// The common grid.
#[derive(Debug, Clone, Serialize)]
pub struct Grid {
    pub t0_s: f64,
    pub t1_s: f64,
    pub rate_hz: f64,
    pub samples: usize,
}

/// What was read from the log.
#[derive(Debug, Clone, Serialize)]
pub struct LogInfo {
    pub time_col: String,
    pub accel_cols: Vec<String>,
    pub time_unit: Option<TimeUnit>,
    pub accel_unit: Option<AccelUnit>,
    pub rows: usize,
    pub skipped_rows: usize,
    pub median_rate_hz: f64,
    pub notes: Vec<String>,
}

/// The aligned curves on the grid (for the plot and `--out`).
#[derive(Debug, Clone, Default)]
pub struct Series {
    pub t: Vec<f64>,
    pub simulated: Vec<f64>,
    pub measured: Vec<f64>,
    pub events: Vec<(String, f64)>,
}

/// A comparison that cannot be made: which input and why; `code` is the exit code.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct CompareError {
    pub message: String,
}

fn fail(m: impl Into<String>) -> CompareError {
    CompareError { message: m.into() }
}

/// The recorded flight-path angle, (t, gamma), for restoring gravity along the path.
fn flight_path(rec: &Recording) -> Result<(Vec<f64>, Vec<f64>), CompareError> {
    let g = sim_signal(rec, Some("/state.flight_path_angle_rad")).map_err(|e| {
        fail(format!(
            "--gravity remove needs the recorded flight path: {e}"
        ))
    })?;
    Ok((g.t, g.v))
}

/// One way of reading the log (its sign), aligned and put on the common grid.
struct Attempt {
    fl: FlightLog,
    al: Alignment,
    t: Vec<f64>,
    c: Vec<f64>,
    m: Vec<f64>,
    p: Plain,
}

/// Aligns the log read with sign `inverted` (gravity restored, filtered) and puts both
/// curves on the comparison grid.
fn attempt(
    o: &CompareOptions,
    sim: &SimSignal,
    raw: &FlightLog,
    inverted: bool,
    path: Option<&(Vec<f64>, Vec<f64>)>,
    dt: f64,
    win: (f64, f64),
) -> Result<Attempt, CompareError> {
    let prepared = |offset: f64| -> Result<FlightLog, CompareError> {
        let mut fl = raw.clone();
        if inverted {
            for v in fl.v.iter_mut() {
                *v = -*v;
            }
            fl.notes.push("sign: inverted".into());
        }
        if let Some((tg, gam)) = path {
            // The recorded reading carries g0 sin(gamma) along the path: add it back at
            // the recording time of each sample (clamped to the recorded span).
            for (t, v) in fl.t.iter().zip(fl.v.iter_mut()) {
                let tr = (t + offset).clamp(tg[0], tg[tg.len() - 1]);
                *v += log::interp(tg, gam, tr).unwrap_or(0.0).sin();
            }
            fl.notes.push(
                "gravity: g0 sin(gamma) of the recorded flight path added to the log (it reads 0 at rest)"
                    .into(),
            );
        }
        // Filter the measured data on its own uniform grid (CFC needs uniform samples).
        if let Some(c) = o.cfc {
            let (t0, t1) = (fl.t[0], fl.t[fl.t.len() - 1]);
            let n = ((t1 - t0) / dt).floor() as usize + 1;
            let u = resample(&fl.t, &fl.v, t0, dt, n);
            let f = super::cfc::cfc_filter(&u, dt, c).map_err(|e| fail(format!("--cfc: {e}")))?;
            fl.t = (0..n).map(|i| t0 + i as f64 * dt).collect();
            fl.v = f;
            fl.notes.push(format!("CFC {c} applied to the log"));
        }
        Ok(fl)
    };
    let align_on = |fl: &FlightLog| match (o.offset_s, o.align) {
        (Some(off), _) => Alignment {
            offset_s: off,
            method: AlignMethod::Offset,
            correlation: f64::NAN,
            seed_offset_s: None,
            sim_onset_s: None,
            log_onset_s: None,
            log_peak_t_s: None,
            seed: None,
            polarity: Polarity::AsLogged,
            polarity_choice: o.polarity,
            trusted: true,
            advice: None,
        },
        (None, m) => align(sim, &fl.t, &fl.v, dt, win, m, o.search_s, o.seed_offset_s),
    };
    let mut fl = prepared(o.offset_s.unwrap_or(0.0))?;
    let mut al = align_on(&fl);
    if path.is_some() && o.offset_s.is_none() {
        // Gravity along the path depends on the recording time of each sample: once more
        // with the offset found.
        fl = prepared(al.offset_s)?;
        al = align_on(&fl);
    }
    al.polarity = if inverted {
        Polarity::Inverted
    } else {
        Polarity::AsLogged
    };
    al.polarity_choice = o.polarity;
    // The comparison grid: the window, where the shifted log covers it.
    let (lt0, lt1) = (fl.t[0] + al.offset_s, fl.t[fl.t.len() - 1] + al.offset_s);
    let (g0, g1) = (win.0.max(lt0), win.1.min(lt1));
    if (g1 - g0).partial_cmp(&(10.0 * dt)) != Some(std::cmp::Ordering::Greater) {
        return Err(fail(format!(
            "after alignment (offset {:+.6} s) the log covers {:.3}-{:.3} s of recording time, which does not overlap the window {:.3}-{:.3} s; give --offset or --window",
            al.offset_s, lt0, lt1, win.0, win.1
        )));
    }
    let n = ((g1 - g0) / dt).floor() as usize + 1;
    let c = resample(&sim.t, &sim.v, g0, dt, n);
    let shifted_t: Vec<f64> = fl.t.iter().map(|t| t + al.offset_s).collect();
    let m = resample(&shifted_t, &fl.v, g0, dt, n);
    let keep: Vec<usize> = (0..n)
        .filter(|&i| c[i].is_finite() && m[i].is_finite())
        .collect();
    let c: Vec<f64> = keep.iter().map(|&i| c[i]).collect();
    let m: Vec<f64> = keep.iter().map(|&i| m[i]).collect();
    let t: Vec<f64> = keep.iter().map(|&i| g0 + i as f64 * dt).collect();
    if t.len() < 2 {
        return Err(fail("the aligned curves share fewer than two samples"));
    }
    let p: Plain = metrics::plain(&c, &m);
    al.correlation = p.correlation;
    Ok(Attempt { fl, al, t, c, m, p })
}

/// Runs a comparison.
pub fn compare(o: &CompareOptions) -> Result<Report, CompareError> {
    let rec = Recording::read(&o.recording).map_err(|e| fail(e.to_string()))?;
    let sim: SimSignal = sim_signal(&rec, o.signal.as_deref())
        .map_err(|e| fail(format!("{}: {e}", o.recording.display())))?;
    let path = if o.gravity_removed && sim.accelerometer {
        Some(flight_path(&rec)?)
    } else {
        None
    };
    compare_signal(o, sim, path)
}

/// Runs a comparison of a simulated signal however it was obtained (a recording, or a
/// run kept in memory: `SimSignal::from_run`) with the log `o.log`; `path` is the
/// recorded flight-path angle (t, gamma), needed with `gravity_removed`.
pub fn compare_signal(
    o: &CompareOptions,
    sim: SimSignal,
    path: Option<(Vec<f64>, Vec<f64>)>,
) -> Result<Report, CompareError> {
    let raw = read_log(o, sim.accelerometer)?;
    compare_with_log(o, sim, path, &raw)
}

/// Reads the log `o.log` as `compare` does (in g for the accelerometer signal; its sign
/// is chosen by the comparison).
pub fn read_log(o: &CompareOptions, accelerometer: bool) -> Result<FlightLog, CompareError> {
    let lo = LogOptions {
        time_col: o.time_col.clone(),
        accel_cols: o.accel_cols.clone(),
        time_unit: o.time_unit,
        accel_unit: o.accel_unit,
        to_g: accelerometer,
        // The sign is chosen by the comparison.
        invert: false,
    };
    log::read(&o.log, &lo).map_err(|e| fail(e.to_string()))
}

/// `compare_signal` with the log already read (`read_log`): many runs against one log.
pub fn compare_with_log(
    o: &CompareOptions,
    mut sim: SimSignal,
    path: Option<(Vec<f64>, Vec<f64>)>,
    raw: &FlightLog,
) -> Result<Report, CompareError> {
    if o.gravity_removed && !sim.accelerometer {
        return Err(fail(
            "--gravity remove applies to the accelerometer signal only",
        ));
    }
    let path = match (o.gravity_removed, path) {
        (true, None) => return Err(fail("--gravity remove needs the recorded flight path")),
        (true, p) => p,
        (false, _) => None,
    };
    let rate = o.rate_hz.unwrap_or(1.0 / raw.median_dt_s);
    if !(rate > 0.0 && rate.is_finite()) {
        return Err(fail(format!(
            "--rate: expected a positive rate, got {rate}"
        )));
    }
    let dt = 1.0 / rate;
    let (s0, s1) = (sim.t[0], sim.t[sim.t.len() - 1]);
    let win = match o.window {
        Some((a, b)) => {
            if b.partial_cmp(&a) != Some(std::cmp::Ordering::Greater) || b < s0 || a > s1 {
                return Err(fail(format!("--window {a}:{b}: expected T0 < T1 overlapping the recording ({s0:.3} s to {s1:.3} s)")));
            }
            (a.max(s0), b.min(s1))
        }
        None => (s0, s1),
    };
    // SAE J211: both signals through the same filter class.
    let mut sim_note = None;
    if let (Some(c), true) = (o.cfc, o.cfc_simulated) {
        let n = ((s1 - s0) / dt).floor() as usize + 1;
        let u = resample(&sim.t, &sim.v, s0, dt, n);
        sim.v = super::cfc::cfc_filter(&u, dt, c).map_err(|e| fail(format!("--cfc: {e}")))?;
        sim.t = (0..n).map(|i| s0 + i as f64 * dt).collect();
        sim_note = Some(format!("CFC {c} applied to the simulated signal"));
    }
    let signs: &[bool] = match o.polarity {
        // The magnitude of several axes has no sign to get wrong: inverting it can only
        // line a mirror image up with noise.
        PolarityChoice::Auto if raw.accel_cols.len() > 1 => &[false],
        PolarityChoice::Auto => &[false, true],
        PolarityChoice::AsLogged => &[false],
        PolarityChoice::Inverted => &[true],
    };
    let mut best: Option<Attempt> = None;
    let mut first_err = None;
    for &inv in signs {
        match attempt(o, &sim, raw, inv, path.as_ref(), dt, win) {
            Ok(a) => {
                // Ties (a flat log) keep the sign as logged.
                if best
                    .as_ref()
                    .is_none_or(|b| a.p.correlation > b.p.correlation)
                {
                    best = Some(a);
                }
            }
            Err(e) => {
                first_err.get_or_insert(e);
            }
        }
    }
    let Some(Attempt {
        mut fl,
        mut al,
        t,
        c,
        m,
        p,
    }) = best
    else {
        return Err(first_err.unwrap_or_else(|| fail("no alignment")));
    };
    fl.notes.extend(sim_note);
    // A NaN correlation (a flat curve) is not to be trusted either.
    if al.correlation.is_nan() || al.correlation < TRUSTED_CORRELATION {
        al.trusted = false;
        al.advice = Some(format!(
            "the aligned correlation is {:.3} (below {TRUSTED_CORRELATION}): the alignment is not to be trusted; check that the log is the same event, its time unit (--time-unit) and column (--accel-col), narrow --window around the opening, or give --offset",
            al.correlation
        ));
    }
    let metrics = Metrics {
        rmse: p.rmse,
        mae: p.mae,
        nrmse: p.nrmse,
        max_abs_error: p.max_abs_error,
        max_abs_error_t_s: t[p.max_abs_error_index],
        correlation: p.correlation,
        sprague_geers: metrics::sprague_geers(&c, &m),
        russell: metrics::russell(&c, &m),
        iso18571: metrics::iso18571(&c, &m, dt),
    };
    let peaks = phase_peaks(&sim, &phase_windows(&sim), &t, &c, &m);
    let unit = if sim.accelerometer {
        "g".to_string()
    } else {
        "as recorded".to_string()
    };
    Ok(Report {
        alignment: al,
        metrics,
        peaks,
        options: o.clone(),
        signal: sim.source.clone(),
        unit,
        grid: Grid {
            t0_s: t[0],
            t1_s: *t.last().unwrap(),
            rate_hz: rate,
            samples: t.len(),
        },
        log: LogInfo {
            time_col: fl.time_col.clone(),
            accel_cols: fl.accel_cols.clone(),
            time_unit: fl.time_unit,
            accel_unit: fl.accel_unit,
            rows: fl.rows,
            skipped_rows: fl.skipped_rows,
            median_rate_hz: 1.0 / fl.median_dt_s,
            notes: fl.notes.clone(),
        },
        series: Series {
            t,
            simulated: c,
            measured: m,
            events: sim.events.iter().map(|e| (e.0.clone(), e.1)).collect(),
        },
    })
}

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
    let _ = writeln!(o, "  method            {:?}", a.method);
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
        "\npeaks (simulated: on the comparison grid; run: the run's own peak at its steps)\n  {:<16} {:>12} {:>11} {:>12} {:>11} {:>12} {:>11} {:>11} {:>9} {:>10}",
        "phase", "simulated", "t (s)", "run", "t (s)", "measured", "t (s)", "difference", "rel", "dt (s)"
    );
    for p in &r.peaks {
        let _ = writeln!(
            o,
            "  {:<16} {:>12.4} {:>11.5} {:>12.4} {:>11.5} {:>12.4} {:>11.5} {:>+11.4} {:>+8.1}% {:>+10.5}",
            p.phase,
            p.simulated,
            p.simulated_t_s,
            p.run_peak,
            p.run_peak_t_s,
            p.measured,
            p.measured_t_s,
            p.difference,
            100.0 * p.relative_difference,
            p.time_difference_s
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

/// Writes the aligned series and residual into an MCAP file on one time base.
pub fn write_mcap(r: &Report, path: &Path) -> Result<(), CompareError> {
    use prost::Message;
    let f = std::fs::File::create(path)
        .map_err(|e| fail(format!("{}: cannot create: {e}", path.display())))?;
    let mut w = mcap::Writer::new(std::io::BufWriter::new(f))
        .map_err(|e| fail(format!("{}: {e}", path.display())))?;
    let e = |x: mcap::McapError| fail(format!("{}: write failed: {x}", path.display()));
    let sid = w
        .add_schema("chutesim.v1.Comparison", "protobuf", crate::DESCRIPTOR_SET)
        .map_err(e)?;
    let ch = w
        .add_channel(sid, "/comparison", "protobuf", &Default::default())
        .map_err(e)?;
    let s = &r.series;
    let mut buf = vec![];
    for i in 0..s.t.len() {
        buf.clear();
        crate::pb::Comparison {
            t_s: s.t[i],
            simulated: s.simulated[i],
            measured: s.measured[i],
            residual: s.simulated[i] - s.measured[i],
        }
        .encode(&mut buf)
        .expect("encode");
        let ns = crate::recording::to_ns(s.t[i]);
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i as u32,
                log_time: ns,
                publish_time: ns,
            },
            &buf,
        )
        .map_err(e)?;
    }
    w.write_metadata(&mcap::records::Metadata {
        name: "replay.compare".into(),
        metadata: [(
            "report_json".to_string(),
            serde_json::to_string(r).unwrap_or_default(),
        )]
        .into(),
    })
    .map_err(e)?;
    w.finish().map_err(e)?;
    Ok(())
}

/// Overlay of both curves with event markers, and the residual below (SVG or PNG by
/// the file's extension).
pub fn plot(r: &Report, path: &Path) -> Result<(), CompareError> {
    plot_overlay(r, &[], path)
}

/// `plot` with further curves on the report's grid (name, values), drawn thin and grey
/// behind the simulated one (`fit` shows its start run this way).
pub fn plot_overlay(
    r: &Report,
    extra: &[(String, Vec<f64>)],
    path: &Path,
) -> Result<(), CompareError> {
    use plotters::prelude::*;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let res = match ext.as_str() {
        "svg" => draw(
            r,
            extra,
            SVGBackend::new(path, (1200, 800)).into_drawing_area(),
        ),
        "png" => draw(
            r,
            extra,
            BitMapBackend::new(path, (1200, 800)).into_drawing_area(),
        ),
        other => {
            return Err(fail(format!(
                "--plot {}: expected a .svg or .png file, not '.{other}'",
                path.display()
            )))
        }
    };
    res.map_err(|e| fail(format!("--plot {}: {e}", path.display())))
}

fn draw<DB: plotters::prelude::DrawingBackend>(
    r: &Report,
    extra: &[(String, Vec<f64>)],
    root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    use plotters::prelude::*;
    {
        root.fill(&WHITE)?;
        let (top, bottom) = root.split_vertically((68).percent());
        let s = &r.series;
        let (t0, t1) = (s.t[0], *s.t.last().unwrap());
        let lo = s
            .simulated
            .iter()
            .chain(&s.measured)
            .chain(extra.iter().flat_map(|e| e.1.iter()))
            .cloned()
            .filter(|v| v.is_finite())
            .fold(f64::INFINITY, f64::min);
        let hi = s
            .simulated
            .iter()
            .chain(&s.measured)
            .chain(extra.iter().flat_map(|e| e.1.iter()))
            .cloned()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        let pad = 0.05 * (hi - lo).max(1e-9);
        let mut ch = ChartBuilder::on(&top)
            .caption(
                format!(
                    "{}: simulated (blue) and measured (red), aligned by {:+.4} s",
                    r.signal, r.alignment.offset_s
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))?;
        ch.configure_mesh()
            .x_desc("recording time (s)")
            .y_desc(r.unit.as_str())
            .draw()?;
        ch.draw_series(LineSeries::new(
            s.t.iter().cloned().zip(s.measured.iter().cloned()),
            RED.stroke_width(1),
        ))?
        .label("measured")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        for (name, v) in extra {
            let grey = RGBColor(110, 110, 110);
            ch.draw_series(LineSeries::new(
                s.t.iter()
                    .cloned()
                    .zip(v.iter().cloned())
                    .filter(|(_, y)| y.is_finite()),
                grey.stroke_width(1),
            ))?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey));
        }
        ch.draw_series(LineSeries::new(
            s.t.iter().cloned().zip(s.simulated.iter().cloned()),
            BLUE.stroke_width(2),
        ))?
        .label("simulated")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        for (name, te) in &s.events {
            if *te >= t0
                && *te <= t1
                && !matches!(
                    name.as_str(),
                    "first_motion" | "end" | "stage_peak" | "snatch_peak"
                )
            {
                ch.draw_series(std::iter::once(PathElement::new(
                    vec![(*te, lo - pad), (*te, hi + pad)],
                    BLACK.mix(0.3),
                )))?;
                ch.draw_series(std::iter::once(Text::new(
                    name.clone(),
                    (*te, hi),
                    ("sans-serif", 12).into_font(),
                )))?;
            }
        }
        ch.configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()?;
        let res: Vec<f64> = s
            .simulated
            .iter()
            .zip(&s.measured)
            .map(|(a, b)| a - b)
            .collect();
        let rl = res.iter().cloned().fold(f64::INFINITY, f64::min);
        let rh = res.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let rp = 0.05 * (rh - rl).max(1e-9);
        let mut ch2 = ChartBuilder::on(&bottom)
            .caption("residual: simulated - measured", ("sans-serif", 14))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, (rl - rp)..(rh + rp))?;
        ch2.configure_mesh()
            .x_desc("recording time (s)")
            .y_desc(r.unit.as_str())
            .draw()?;
        ch2.draw_series(LineSeries::new(s.t.iter().cloned().zip(res), BLACK))?;
        root.present()?;
        Ok(())
    }
}
