//! Reading a log, by its steps: sniffing its first lines (delimiter, comment lines), the
//! header and the columns, the units row and the time unit, streaming the rows, putting
//! the timestamps in order, checking the sampling, and the acceleration's unit.

use super::guess::{
    guess_accel_cols, guess_time_col, is_number, sniff_delimiter, split_line, unit_from_cell,
    unit_from_name,
};
use super::rows::{stream, Rows};
use super::{
    AccelUnit, FlightLog, LogError, LogOptions, TimeUnit, MAX_ABS_G, MAX_ABS_RAW, MAX_GRID_SAMPLES,
};
use std::io::{BufRead, BufReader};
use std::path::Path;

/// Reads a log.
pub fn read(path: &Path, opts: &LogOptions) -> Result<FlightLog, LogError> {
    let file = path.display().to_string();
    let err = errs(&file);
    let mut notes = vec![];
    let (head, delim, typical) = sniff(path, &file)?;
    let Columns {
        hpos,
        header,
        tcol,
        acols,
    } = columns(&head, delim, typical, opts, &file, &mut notes)?;
    let Units {
        first_data,
        time_unit,
        au_name,
        au_row,
    } = units(
        &head,
        hpos,
        delim,
        &header,
        (tcol, &acols),
        opts,
        &mut notes,
    );
    let Rows {
        mut pairs,
        mut skipped,
        missing_rows,
        infinite_rows,
        largest,
        mut bad,
        rows,
        unreadable,
    } = stream(path, &file, delim, &head, first_data, (tcol, &acols))?;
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
    order(&mut pairs, &file, &mut notes)?;
    let (tf, median_dt) = sampling(&pairs, time_unit, &file, &mut notes)?;
    let (accel_unit, guessed) = accel_unit(
        opts,
        au_row.or(au_name),
        au_row.is_some(),
        &pairs,
        &mut notes,
    );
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

/// The error maker of `file`: a line (if known) and a message.
pub(super) fn errs(file: &str) -> impl Fn(Option<usize>, String) -> LogError + '_ {
    move |line, m| LogError {
        file: file.to_string(),
        line,
        message: m,
    }
}

/// A '#' line is a comment, unless a name follows the '#' at once ("#version,...": a
/// header some loggers write that way).
pub(super) fn is_comment(l: &str) -> bool {
    let l = l.trim_start();
    l.starts_with('#')
        && l[1..]
            .chars()
            .next()
            .is_none_or(|c| c.is_whitespace() || c == '#')
}

/// The first 40 non-blank lines but comments (numbered from 1), the delimiter they
/// share (None: whitespace) and their typical field count.
fn sniff(path: &Path, file: &str) -> Result<(Vec<(usize, String)>, Option<u8>, usize), LogError> {
    let err = errs(file);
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
    Ok((head, delim, typical))
}

/// The header and the columns read.
struct Columns {
    hpos: usize,
    header: Vec<String>,
    tcol: usize,
    acols: Vec<usize>,
}

/// The header (the first line with the data's field count that is not all numbers) and
/// the time and acceleration columns, given or guessed from it (said in `notes`).
fn columns(
    head: &[(usize, String)],
    delim: Option<u8>,
    typical: usize,
    opts: &LogOptions,
    file: &str,
    notes: &mut Vec<String>,
) -> Result<Columns, LogError> {
    let err = errs(file);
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
    Ok(Columns {
        hpos,
        header,
        tcol,
        acols,
    })
}

/// What the units row and the header say of the units.
struct Units {
    first_data: usize,
    time_unit: TimeUnit,
    au_name: Option<AccelUnit>,
    au_row: Option<AccelUnit>,
}

/// The units row (the line after the header, mostly not numbers), the time unit (the
/// flag, the units row, the column's name, else s) and what the row and the name say of
/// the acceleration's unit.
fn units(
    head: &[(usize, String)],
    hpos: usize,
    delim: Option<u8>,
    header: &[String],
    (tcol, acols): (usize, &[usize]),
    opts: &LogOptions,
    notes: &mut Vec<String>,
) -> Units {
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
    Units {
        first_data,
        time_unit,
        au_name,
        au_row,
    }
}

/// The timestamps sorted (said) and de-duplicated (the first kept, said): at least 10
/// distinct ones.
fn order(pairs: &mut Vec<(f64, f64)>, file: &str, notes: &mut Vec<String>) -> Result<(), LogError> {
    let err = errs(file);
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
    Ok(())
}

/// The time unit's factor to s and the median sample period, s: a log whose span at
/// that period would be more than `MAX_GRID_SAMPLES` is refused; gaps are said.
fn sampling(
    pairs: &[(f64, f64)],
    time_unit: TimeUnit,
    file: &str,
    notes: &mut Vec<String>,
) -> Result<(f64, f64), LogError> {
    let err = errs(file);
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
    Ok((tf, median_dt))
}

/// The acceleration's unit when the log is read into g: the flag, else what the units
/// row or the column's name say (`said`, `from_row`), else guessed from the median
/// level (said); and whether it was guessed.
fn accel_unit(
    opts: &LogOptions,
    said: Option<AccelUnit>,
    from_row: bool,
    pairs: &[(f64, f64)],
    notes: &mut Vec<String>,
) -> (Option<AccelUnit>, bool) {
    let guessed = opts.to_g && opts.accel_unit.or(said).is_none();
    let accel_unit = if !opts.to_g {
        None
    } else {
        Some(match opts.accel_unit.or(said) {
            Some(u) => {
                if opts.accel_unit.is_none() {
                    notes.push(format!(
                        "acceleration unit: {u} ({})",
                        if from_row { "units row" } else { "column name" }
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
    (accel_unit, guessed)
}
