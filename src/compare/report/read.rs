//! The inputs of a comparison as the options say: the log read (its window, its rail),
//! and the simulated signal as the logger takes it (its filter, its sampling).

use super::{fail, AntiAliasSpec, CompareError, CompareOptions, Sampling};
use crate::compare::log::{self, FlightLog, LogOptions};
use crate::compare::logger::{self, Rail};
use crate::compare::SimSignal;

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
    let mut fl = log::read(&o.log, &lo)?;
    let name = o.log.display();
    if accelerometer {
        unit_at_rest(o, &mut fl)?;
    }
    if let Some((a, b)) = o.log_window {
        let (before, first, last) = (fl.t.len(), fl.t[0], fl.t[fl.t.len() - 1]);
        fl.keep_window(a, b);
        if fl.t.len() < MIN_WINDOW_SAMPLES {
            return Err(fail(format!(
                "--log-window {a}:{b}: leaves {} of the {before} samples of {name} (at least {MIN_WINDOW_SAMPLES} needed; the log runs from {first:.3} s to {last:.3} s)",
                fl.t.len()
            )));
        }
        fl.notes.push(format!(
            "log window {a} s to {b} s of the log's time: {} of {before} samples read",
            fl.t.len()
        ));
    }
    // The rail, on the values in g (a range in the log's unit converted as they were).
    let to_g = if accelerometer {
        fl.accel_unit.map_or(1.0, |u| u.to_g())
    } else {
        1.0
    };
    let rail = Rail::find(&fl.v, o.range.map(|r| r * to_g)).map_err(|e| {
        fail(format!(
            "--range {}: {e} of {name}: expected the sensor's full-scale value, in the log's unit",
            o.range.unwrap_or_default()
        ))
    })?;
    if let Some(n) = rail.note() {
        fl.notes.push(n);
    }
    if rail.count > 0 {
        fl.clip = rail.clip;
    }
    Ok(fl)
}

/// The log's unit checked by its steady level (`log::rest`), over the whole log: a
/// guessed unit is replaced by the one that fits; a given one that does not fit, where
/// another does, is refused unless `--accept-unit`.
fn unit_at_rest(o: &CompareOptions, fl: &mut FlightLog) -> Result<(), CompareError> {
    let Some(u) = fl.accel_unit else {
        return Ok(());
    };
    let Some(r) = log::rest::rest_level(&fl.t, &fl.v) else {
        return Ok(());
    };
    let raw = r.level / u.to_g();
    let seen = format!(
        "the log's steady level {raw:.4} {u} over {} s of 1-s windows (the first from log {:.1} s)",
        r.windows, r.first_t_s
    );
    if log::rest::fits(raw, u) {
        fl.notes.push(format!(
            "unit checked: {seen} is 1 g at rest or in steady descent"
        ));
        return Ok(());
    }
    let Some(v) = log::rest::unit_that_fits(raw) else {
        fl.notes.push(format!(
            "unit not checked: {seen} is 1 g in no unit (a single axis across the path, or a stretch not at rest)"
        ));
        return Ok(());
    };
    if fl.accel_unit_guessed {
        let k = v.to_g() / u.to_g();
        for x in fl.v.iter_mut() {
            *x *= k;
        }
        fl.accel_unit = Some(v);
        fl.accel_unit_guessed = false;
        fl.notes.retain(|n| !n.starts_with("acceleration unit:"));
        fl.notes.push(format!(
            "acceleration unit: {v} ({seen} is 1 g in {v}; give --accel-unit to be sure)"
        ));
        return Ok(());
    }
    if o.accept_unit {
        fl.notes.push(format!(
            "unit {u} accepted as given (--accept-unit), though {seen} is 1 g in {v}"
        ));
        return Ok(());
    }
    Err(fail(format!(
        "{}: {seen}: an accelerometer at rest, in a steady descent or (gravity removed) in free fall reads 1 g, which is {raw:.4} in {v}: the log is likely in {v}, not {u}; give --accel-unit {v}, or --accept-unit to compare it as {u}",
        o.log.display()
    )))
}

/// Fewest samples a `--log-window` may leave.
pub const MIN_WINDOW_SAMPLES: usize = 50;

/// `sim` replaced by what the logger of `o` makes of it before sampling, over the window
/// `win` (and the filter's settling before it); the note that says so. Unchanged (None)
/// for point samples without a filter, or a cutoff to be fitted (`fit` gives each trial
/// its own filter; the alignment that starts it uses the signal as simulated).
pub(super) fn as_the_logger_takes_it(
    o: &CompareOptions,
    sim: &mut SimSignal,
    raw: &FlightLog,
    win: (f64, f64),
) -> Result<Option<String>, CompareError> {
    let period = raw.median_dt_s;
    let filter = match o.anti_alias {
        AntiAliasSpec::Given(a) => {
            a.below_nyquist(period, "the log").map_err(fail)?;
            Some(a)
        }
        AntiAliasSpec::Fit { .. } | AntiAliasSpec::None => None,
    };
    if filter.is_none() && o.sampling == Sampling::Point {
        return Ok(None);
    }
    // Over the window only, from far enough before it for the filter to forget its
    // start (40 time constants: e^-28 of a 2-pole Butterworth's transient left).
    let lead =
        filter.map_or(0.0, |f| 40.0 / (2.0 * std::f64::consts::PI * f.cutoff_hz)) + 2.0 * period;
    let a = sim
        .t
        .partition_point(|&x| x < win.0 - lead)
        .saturating_sub(1);
    let b = (sim.t.partition_point(|&x| x <= win.1 + 2.0 * period) + 1).min(sim.t.len());
    let (t, v) = logger::as_logged(
        &sim.t[a..b],
        &sim.v[a..b],
        filter.as_ref(),
        o.sampling,
        period,
    )
    .map_err(|e| fail(format!("--anti-alias {}: {e}", o.anti_alias)))?;
    sim.t = t;
    sim.v = v;
    Ok(Some(format!(
        "the simulated signal as the logger takes it: {}{} sampling",
        filter.map_or(String::new(), |f| format!("anti-alias {f}, ")),
        match o.sampling {
            Sampling::Point => "point",
            Sampling::Mean => "period-mean",
        }
    )))
}
