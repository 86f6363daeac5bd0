//! Accelerometer logs as they come off loggers: CSV with a header, `,` `;` tab or padded
//! whitespace, `#` comment or version lines, an optional units row, quoted fields, BOM,
//! `NaN` or empty cells, duplicate or unsorted timestamps, gaps. Rows stream through;
//! only `(time, value)` pairs are kept (16 bytes a row).

mod guess;
pub mod rest;
mod series;

pub use series::interp;

use guess::{
    guess_accel_cols, guess_time_col, is_number, sniff_delimiter, split_line, unit_from_cell,
    unit_from_name,
};
use std::io::{BufRead, BufReader};
use std::path::Path;

display_value_name!(TimeUnit, AccelUnit);

/// Units of the log's time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum TimeUnit {
    S,
    Ms,
    Us,
    Ns,
}

impl TimeUnit {
    fn factor(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
            TimeUnit::Ns => 1e-9,
        }
    }
}

/// Units of the acceleration columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
pub enum AccelUnit {
    #[serde(rename = "g")]
    G,
    #[value(name = "m/s2")]
    #[serde(rename = "m/s2")]
    MS2,
    #[value(name = "ft/s2")]
    #[serde(rename = "ft/s2")]
    FtS2,
}

impl AccelUnit {
    /// The unit as written.
    pub fn label(self) -> &'static str {
        match self {
            AccelUnit::G => "g",
            AccelUnit::MS2 => "m/s2",
            AccelUnit::FtS2 => "ft/s2",
        }
    }

    /// Factor to g.
    pub fn to_g(self) -> f64 {
        match self {
            AccelUnit::G => 1.0,
            AccelUnit::MS2 => 1.0 / crate::units::G0,
            AccelUnit::FtS2 => 0.3048 / crate::units::G0,
        }
    }
}

/// What the user said about the log (anything unset is guessed and reported).
#[derive(Debug, Clone, Default)]
pub struct LogOptions {
    pub time_col: Option<String>,
    pub accel_cols: Vec<String>,
    pub time_unit: Option<TimeUnit>,
    pub accel_unit: Option<AccelUnit>,
    /// Convert to g (the accelerometer signal); false keeps raw values (another signal).
    pub to_g: bool,
    pub invert: bool,
}

/// The largest acceleration a log may hold, g: beyond any accelerometer (shock sensors
/// for pyrotechnic events read up to about 10^5 g). A larger value is a corrupt cell,
/// not a measurement.
pub const MAX_ABS_G: f64 = 1e6;
/// The largest value of a raw (non-acceleration) signal: its square still fits an f64.
pub const MAX_ABS_RAW: f64 = 1e150;
/// The most samples a log may hold at its median rate over its span: the compared and
/// filtered grids are that long (10^7 samples is 80 MB a grid; a 10-kHz logger's 16
/// minutes).
pub const MAX_GRID_SAMPLES: f64 = 1e7;

/// A log read into time (s) and value (g, or raw).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct FlightLog {
    pub t: Vec<f64>,
    pub v: Vec<f64>,
    pub time_col: String,
    pub accel_cols: Vec<String>,
    pub time_unit: Option<TimeUnit>,
    pub accel_unit: Option<AccelUnit>,
    /// What was guessed and why, and what was repaired: for the report.
    pub notes: Vec<String>,
    pub rows: usize,
    pub skipped_rows: usize,
    pub median_dt_s: f64,
    /// Each sample on the sensor's rail: +1 at the upper, -1 at the lower, 0 free (empty:
    /// none); set by the comparison from the logger's range.
    #[serde(skip)]
    pub clip: Vec<i8>,
    /// The acceleration unit was guessed from the log's median level (no flag, units
    /// row or column name gave it).
    #[serde(skip)]
    pub accel_unit_guessed: bool,
}

/// A log that cannot be used, with where and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct LogError {
    pub file: String,
    pub line: Option<usize>,
    pub message: String,
}

/// Reads a log.
pub fn read(path: &Path, opts: &LogOptions) -> Result<FlightLog, LogError> {
    let file = path.display().to_string();
    let err = |line: Option<usize>, m: String| LogError {
        file: file.clone(),
        line,
        message: m,
    };
    let f = std::fs::File::open(path).map_err(|e| err(None, format!("cannot open: {e}")))?;
    let mut lines = BufReader::with_capacity(1 << 16, f).lines().enumerate();
    // Sniff from the first lines: skip blank and comment lines, but a '#' line that
    // splits like the data is a header with a '#' in front (some loggers do that).
    let mut head: Vec<(usize, String)> = vec![];
    for (i, l) in lines.by_ref() {
        let mut l = l.map_err(|e| err(Some(i + 1), format!("cannot read: {e}")))?;
        if i == 0 {
            l = l.trim_start_matches('\u{feff}').to_string();
        }
        if l.trim().is_empty() {
            continue;
        }
        head.push((i + 1, l));
        if head.len() >= 40 {
            break;
        }
    }
    if head.is_empty() {
        return Err(err(None, "the file is empty".into()));
    }
    // A '#' line is a comment, unless a name follows the '#' at once ("#version,...": a
    // header some loggers write that way).
    let is_comment = |l: &str| {
        let l = l.trim_start();
        l.starts_with('#')
            && l[1..]
                .chars()
                .next()
                .is_none_or(|c| c.is_whitespace() || c == '#')
    };
    head.retain(|(_, l)| !is_comment(l));
    if head.is_empty() {
        return Err(err(None, "the file has only comment lines".into()));
    }
    let data_like: Vec<String> = head
        .iter()
        .filter(|(_, l)| !l.trim_start().starts_with('#'))
        .map(|(_, l)| l.clone())
        .collect();
    let delim = sniff_delimiter(&data_like);
    let nfields = |l: &str| split_line(l, delim).len();
    let typical = {
        let mut c: Vec<usize> = data_like.iter().map(|l| nfields(l)).collect();
        c.sort_unstable();
        c.get(c.len() / 2).copied().unwrap_or(0)
    };
    // Header: the first line (comment or not) with the data's field count that is not
    // all numbers.
    let hpos = head
        .iter()
        .position(|(_, l)| {
            let f = split_line(l, delim);
            f.len() == typical && f.iter().any(|c| !is_number(c.trim_start_matches('#')))
        })
        .ok_or_else(|| {
            err(
                Some(head[0].0),
                format!("no header row found (expected a row of {typical} column names)"),
            )
        })?;
    let header_line = head[hpos].0;
    let header: Vec<String> = split_line(&head[hpos].1, delim)
        .into_iter()
        .map(|s| s.trim_start_matches('#').trim().to_string())
        .collect();
    let mut notes = vec![];
    if hpos > 0 {
        notes.push(format!(
            "skipped {hpos} line(s) before the header (line {header_line})"
        ));
    }
    let find = |name: &str| -> Result<usize, LogError> {
        header
            .iter()
            .position(|h| h == name || h.eq_ignore_ascii_case(name))
            .or_else(|| name.parse::<usize>().ok().filter(|&i| i < header.len()))
            .ok_or_else(|| {
                err(
                    Some(header_line),
                    format!(
                        "no column '{name}' in the header; columns are: {}",
                        header.join(", ")
                    ),
                )
            })
    };
    let tcol = match &opts.time_col {
        Some(n) => find(n)?,
        None => {
            let i = guess_time_col(&header).ok_or_else(|| {
                err(
                    Some(header_line),
                    format!(
                        "no time column recognised; give --time-col (columns: {})",
                        header.join(", ")
                    ),
                )
            })?;
            notes.push(format!(
                "time column: '{}' (guessed from the header)",
                header[i]
            ));
            i
        }
    };
    let acols: Vec<usize> = if opts.accel_cols.is_empty() {
        let g = guess_accel_cols(&header);
        if g.is_empty() {
            return Err(err(
                Some(header_line),
                format!(
                    "no acceleration column recognised; give --accel-col (columns: {})",
                    header.join(", ")
                ),
            ));
        }
        notes.push(format!(
            "acceleration column(s): {} (guessed from the header{})",
            g.iter()
                .map(|&i| format!("'{}'", header[i]))
                .collect::<Vec<_>>()
                .join(", "),
            if g.len() > 1 {
                "; their magnitude is used"
            } else {
                ""
            }
        ));
        g
    } else {
        opts.accel_cols
            .iter()
            .map(|n| find(n))
            .collect::<Result<_, _>>()?
    };
    // Units row: the line after the header, mostly not numbers.
    let mut units_row: Option<Vec<String>> = None;
    let mut first_data = hpos + 1;
    if let Some((_, l)) = head.get(hpos + 1) {
        let f = split_line(l, delim);
        let non_num = f.iter().filter(|c| !is_number(c)).count();
        if f.len() == header.len()
            && non_num * 2 > f.len()
            && f.get(tcol).is_some_and(|c| !is_number(c))
        {
            notes.push("a units row follows the header".into());
            units_row = Some(f);
            first_data += 1;
        }
    }
    let (tu_name, _) = unit_from_name(&header[tcol]);
    let tu_row = units_row.as_ref().and_then(|u| unit_from_cell(&u[tcol]).0);
    let time_unit = opts.time_unit.or(tu_row).or(tu_name).unwrap_or(TimeUnit::S);
    if opts.time_unit.is_none() {
        notes.push(format!(
            "time unit: {} ({})",
            time_unit,
            if tu_row.is_some() {
                "units row"
            } else if tu_name.is_some() {
                "column name"
            } else {
                "assumed"
            }
        ));
    }
    let au_name = unit_from_name(&header[acols[0]]).1;
    let au_row = units_row
        .as_ref()
        .and_then(|u| unit_from_cell(&u[acols[0]]).1);

    // Stream the rows: the sniffed head first, then the rest of the file.
    let mut pairs: Vec<(f64, f64)> = vec![];
    let mut skipped = 0usize;
    // Rows with an empty, NaN or infinite cell; the largest magnitude and its line.
    let mut missing_rows = 0usize;
    let mut infinite_rows = 0usize;
    let mut largest = (0.0f64, 0usize);
    let mut bad: Vec<usize> = vec![];
    let mut rows = 0usize;
    let mut take_fields =
        |lineno: usize, fields: &mut dyn Iterator<Item = &str>, pairs: &mut Vec<(f64, f64)>| {
            rows += 1;
            // Only the needed cells are looked at, without collecting the row.
            let mut cells: [Option<&str>; 4] = [None; 4];
            let last = acols
                .iter()
                .take(3)
                .copied()
                .chain([tcol])
                .max()
                .unwrap_or(0);
            for (i, c) in fields.enumerate() {
                if i == tcol {
                    cells[3] = Some(c);
                }
                for (k, &a) in acols.iter().enumerate().take(3) {
                    if i == a {
                        cells[k] = Some(c);
                    }
                }
                if i >= last {
                    break;
                }
            }
            let parse = |i: usize| -> Result<Option<f64>, ()> {
                let slot = if i == tcol {
                    3
                } else {
                    acols.iter().position(|&a| a == i).unwrap_or(3)
                };
                match cells[slot].map(|s| s.trim()) {
                    None => Err(()),
                    Some("") => Ok(None),
                    Some(x) if x.eq_ignore_ascii_case("nan") => Ok(None),
                    Some(x) => match x.parse::<f64>() {
                        Ok(v) if v.is_finite() => Ok(Some(v)),
                        // inf, 1e999: not a reading; counted and said like NaN.
                        Ok(_) => Ok(Some(f64::INFINITY)),
                        Err(_) => Err(()),
                    },
                }
            };
            let t = parse(tcol);
            let mut vals = [0.0f64; 3];
            let mut ok = t.is_ok();
            let mut missing = matches!(t, Ok(None));
            for (k, &c) in acols.iter().enumerate().take(3) {
                match parse(c) {
                    Ok(Some(v)) => vals[k] = v,
                    Ok(None) => missing = true,
                    Err(()) => ok = false,
                }
            }
            if !ok {
                skipped += 1;
                bad.push(lineno);
                return;
            }
            if missing {
                skipped += 1;
                missing_rows += 1;
                return;
            }
            let n = acols.len().min(3);
            // The magnitude by hypot: no overflow on the way for any finite cells.
            let v = if n == 1 {
                vals[0]
            } else {
                vals[..n].iter().fold(0.0f64, |a, &x| a.hypot(x))
            };
            let t = t.unwrap().unwrap();
            if t.is_finite() && v.is_finite() {
                if v.abs() > largest.0 {
                    largest = (v.abs(), lineno);
                }
                pairs.push((t, v));
            } else {
                skipped += 1;
                infinite_rows += 1;
            }
        };
    // The rest streams through one reader (a line-by-line split is ten times slower).
    let mut unreadable: Vec<usize> = vec![];
    let skip_to = head.get(first_data).map_or(usize::MAX, |(n, _)| *n);
    drop(lines);
    let f = std::fs::File::open(path).map_err(|e| err(None, format!("cannot open: {e}")))?;
    match delim {
        Some(d) => {
            let mut r = csv::ReaderBuilder::new()
                .has_headers(false)
                .delimiter(d)
                .flexible(true)
                .from_reader(BufReader::with_capacity(1 << 16, f));
            let mut rec = csv::StringRecord::new();
            loop {
                match r.read_record(&mut rec) {
                    Ok(false) => break,
                    Ok(true) => {
                        let line = rec.position().map_or(0, |p| p.line() as usize);
                        if line < skip_to {
                            continue;
                        }
                        let first = rec.get(0).unwrap_or("").trim();
                        if rec.len() == 1 && first.is_empty()
                            || first.starts_with('#') && is_comment(first)
                        {
                            continue;
                        }
                        take_fields(line, &mut rec.iter(), &mut pairs);
                    }
                    Err(e) => unreadable.push(e.position().map_or(0, |p| p.line() as usize)),
                }
            }
        }
        None => {
            for (i, l) in BufReader::with_capacity(1 << 16, f).lines().enumerate() {
                let l = l.map_err(|e| err(Some(i + 1), format!("cannot read: {e}")))?;
                if i + 1 < skip_to || l.trim().is_empty() || is_comment(&l) {
                    continue;
                }
                take_fields(i + 1, &mut l.split_whitespace(), &mut pairs);
            }
        }
    }
    skipped += unreadable.len();
    bad.extend(unreadable);
    if !bad.is_empty() {
        notes.push(format!(
            "skipped {} malformed row(s) (lines {}{})",
            bad.len(),
            bad.iter()
                .take(5)
                .map(|l| l.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            if bad.len() > 5 { ", ..." } else { "" }
        ));
    }
    if missing_rows > 0 {
        notes.push(format!(
            "skipped {missing_rows} row(s) with an empty or NaN cell"
        ));
    }
    if infinite_rows > 0 {
        notes.push(format!(
            "skipped {infinite_rows} row(s) with an infinite cell (inf, or beyond the range of a number)"
        ));
    }
    if pairs.len() < 10 {
        return Err(err(None, format!("only {} usable rows (time and acceleration both numeric); check the columns and delimiter", pairs.len())));
    }
    // Sort and de-duplicate timestamps.
    let sorted = pairs.windows(2).all(|w| w[1].0 >= w[0].0);
    if !sorted {
        let inversions = pairs.windows(2).filter(|w| w[1].0 < w[0].0).count();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        notes.push(format!(
            "warning: timestamps go backwards {inversions} time(s); sorted"
        ));
    }
    let before = pairs.len();
    pairs.dedup_by(|b, a| b.0 == a.0);
    if pairs.len() < before {
        notes.push(format!(
            "warning: {} duplicate timestamp(s) removed (first kept)",
            before - pairs.len()
        ));
    }
    if pairs.len() < 10 {
        return Err(err(
            None,
            format!(
                "only {} distinct timestamp(s) among {before} usable rows: a log needs at least 10 samples at different times",
                pairs.len()
            ),
        ));
    }
    let tf = time_unit.factor();
    let mut dts: Vec<f64> = pairs.windows(2).map(|w| (w[1].0 - w[0].0) * tf).collect();
    let mut sorted_dts = dts.clone();
    sorted_dts.sort_by(|a, b| a.total_cmp(b));
    let median_dt = sorted_dts[sorted_dts.len() / 2];
    let span = (pairs[pairs.len() - 1].0 - pairs[0].0) * tf;
    let grid = span / median_dt;
    if !(median_dt > 0.0 && grid.is_finite() && grid <= MAX_GRID_SAMPLES) {
        return Err(err(
            None,
            format!(
                "the log spans {span:.6e} s at a median sample period of {median_dt:.3e} s: {grid:.3e} samples on a uniform grid, beyond the {MAX_GRID_SAMPLES:.0e} this reads (check the time column and --time-unit, or cut the log)"
            ),
        ));
    }
    let gaps: Vec<f64> = dts.drain(..).filter(|&d| d > 5.0 * median_dt).collect();
    if !gaps.is_empty() {
        notes.push(format!(
            "{} gap(s) longer than 5 sample periods (longest {:.3} s)",
            gaps.len(),
            gaps.iter().cloned().fold(0.0, f64::max)
        ));
    }
    // Acceleration unit: flag, units row, column name, or the level at rest.
    let guessed = opts.to_g && opts.accel_unit.or(au_row).or(au_name).is_none();
    let accel_unit = if !opts.to_g {
        None
    } else {
        Some(match opts.accel_unit.or(au_row).or(au_name) {
            Some(u) => {
                if opts.accel_unit.is_none() {
                    notes.push(format!(
                        "acceleration unit: {u} ({})",
                        if au_row.is_some() {
                            "units row"
                        } else {
                            "column name"
                        }
                    ));
                }
                u
            }
            None => {
                let mut mags: Vec<f64> = pairs.iter().map(|p| p.1.abs()).collect();
                mags.sort_by(|a, b| a.total_cmp(b));
                let med = mags[mags.len() / 2];
                let u = if (0.5..1.6).contains(&med) {
                    AccelUnit::G
                } else {
                    AccelUnit::MS2
                };
                notes.push(format!("acceleration unit: {u} (guessed from the median level {med:.3}; give --accel-unit to be sure)"));
                u
            }
        })
    };
    let to_g = accel_unit.map_or(1.0, |u| u.to_g());
    let (limit, what) = match accel_unit {
        Some(_) => (MAX_ABS_G, "g, beyond any accelerometer"),
        None => (MAX_ABS_RAW, "beyond any measurement"),
    };
    if largest.0 * to_g > limit {
        return Err(err(
            Some(largest.1),
            format!(
                "a value of {:.6e}{} ({:.3e} {what}): a corrupt cell, not a reading; remove the row or fix the column's unit",
                largest.0,
                accel_unit.map_or(String::new(), |u| format!(" {}", u.label())),
                largest.0 * to_g
            ),
        ));
    }
    let scale = to_g * if opts.invert { -1.0 } else { 1.0 };
    let (t, v): (Vec<f64>, Vec<f64>) = pairs.into_iter().map(|(t, v)| (t * tf, v * scale)).unzip();
    Ok(FlightLog {
        t,
        v,
        time_col: header[tcol].clone(),
        accel_cols: acols.iter().map(|&i| header[i].clone()).collect(),
        time_unit: Some(time_unit),
        accel_unit,
        notes,
        rows,
        skipped_rows: skipped,
        accel_unit_guessed: guessed,
        median_dt_s: median_dt,
        clip: vec![],
    })
}
