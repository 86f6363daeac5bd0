//! Streaming a log's rows (`read`'s longest step): the sniffed head first, then the rest
//! of the file through one reader.

use super::read::{errs, is_comment};
use super::LogError;
use std::io::{BufRead, BufReader};
use std::path::Path;

/// The rows read: the (time, value) pairs, and what was skipped and why.
pub(super) struct Rows {
    pub pairs: Vec<(f64, f64)>,
    pub skipped: usize,
    pub missing_rows: usize,
    pub infinite_rows: usize,
    pub largest: (f64, usize),
    pub bad: Vec<usize>,
    pub rows: usize,
    pub unreadable: Vec<usize>,
}

/// Streams the rows from the first data line (after the header and the units row): only
/// the needed cells of each are looked at; the acceleration is the columns' magnitude.
pub(super) fn stream(
    path: &Path,
    file: &str,
    delim: Option<u8>,
    head: &[(usize, String)],
    first_data: usize,
    (tcol, acols): (usize, &[usize]),
) -> Result<Rows, LogError> {
    let err = errs(file);
    let mut out = Rows {
        pairs: vec![],
        skipped: 0,
        missing_rows: 0,
        infinite_rows: 0,
        largest: (0.0, 0),
        bad: vec![],
        rows: 0,
        unreadable: vec![],
    };
    // The rest streams through one reader (a line-by-line split is ten times slower).
    let skip_to = head.get(first_data).map_or(usize::MAX, |(n, _)| *n);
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
                        out.take(line, &mut rec.iter(), (tcol, acols));
                    }
                    Err(e) => out
                        .unreadable
                        .push(e.position().map_or(0, |p| p.line() as usize)),
                }
            }
        }
        None => {
            for (i, l) in BufReader::with_capacity(1 << 16, f).lines().enumerate() {
                let l = l.map_err(|e| err(Some(i + 1), format!("cannot read: {e}")))?;
                if i + 1 < skip_to || l.trim().is_empty() || is_comment(&l) {
                    continue;
                }
                out.take(i + 1, &mut l.split_whitespace(), (tcol, acols));
            }
        }
    }
    Ok(out)
}

impl Rows {
    /// One row's cells: the time and the acceleration (the columns' magnitude) kept, or
    /// the row counted as skipped with why (malformed, an empty or NaN cell, an
    /// infinite one). Only the needed cells are looked at, without collecting the row.
    fn take(
        &mut self,
        lineno: usize,
        fields: &mut dyn Iterator<Item = &str>,
        (tcol, acols): (usize, &[usize]),
    ) {
        self.rows += 1;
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
            self.skipped += 1;
            self.bad.push(lineno);
            return;
        }
        if missing {
            self.skipped += 1;
            self.missing_rows += 1;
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
            if v.abs() > self.largest.0 {
                self.largest = (v.abs(), lineno);
            }
            self.pairs.push((t, v));
        } else {
            self.skipped += 1;
            self.infinite_rows += 1;
        }
    }
}
