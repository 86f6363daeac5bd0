//! Joining the shard tables of a sweep into one, in case order.

use super::{SweepError, SweepId};
use std::path::{Path, PathBuf};

/// Joins shard outputs (CSV) into one table in case order, refusing overlaps, differing
/// headers and shards of different sweeps (naming what differs), and saying which cases
/// are missing.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<Vec<String>, SweepError> {
    let mut header: Option<csv::StringRecord> = None;
    let mut id_at: Vec<usize> = vec![];
    // The identity of the sweep, and the file and row it was first seen in.
    let mut id: Option<(Vec<String>, String)> = None;
    let mut rows: Vec<(usize, csv::StringRecord)> = vec![];
    for p in inputs {
        let mut r = csv::Reader::from_path(p)
            .map_err(|e| SweepError::Input(format!("{}: {e}", p.display())))?;
        let h = r
            .headers()
            .map_err(|e| SweepError::Input(format!("{}: {e}", p.display())))?
            .clone();
        if let Some(h0) = &header {
            if *h0 != h {
                return Err(SweepError::Input(format!(
                    "{}: its columns differ from {}",
                    p.display(),
                    inputs[0].display()
                )));
            }
        } else {
            id_at = SweepId::COLUMNS
                .iter()
                .map(|c| h.iter().position(|x| x == *c))
                .collect::<Option<Vec<usize>>>()
                .ok_or_else(|| {
                    SweepError::Input(format!(
                        "{}: no sweep identity columns ({}): not a chutesim sweep table, or \
                         one written before they were added",
                        p.display(),
                        SweepId::COLUMNS.join(", ")
                    ))
                })?;
            header = Some(h);
        }
        for (k, rec) in r.records().enumerate() {
            let rec =
                rec.map_err(|e| SweepError::Input(format!("{}: row {}: {e}", p.display(), k + 2)))?;
            let case: usize = rec.get(0).and_then(|c| c.parse().ok()).ok_or_else(|| {
                SweepError::Input(format!("{}: row {}: no case number", p.display(), k + 2))
            })?;
            let this: Vec<String> = id_at
                .iter()
                .map(|i| rec.get(*i).unwrap_or("").to_string())
                .collect();
            let here = format!("{} (row {})", p.display(), k + 2);
            match &id {
                None => id = Some((this, here)),
                Some((first, where_first)) if *first != this => {
                    let diffs: Vec<String> = (0..first.len())
                        .filter(|i| first[*i] != this[*i])
                        .map(|i| {
                            format!(
                                "{} ({}: '{}' against '{}')",
                                SweepId::MEANING[i],
                                SweepId::COLUMNS[i],
                                this[i],
                                first[i]
                            )
                        })
                        .collect();
                    return Err(SweepError::Input(format!(
                        "{here} is from another sweep than {where_first}: they differ in {}",
                        diffs.join(", ")
                    )));
                }
                Some(_) => {}
            }
            rows.push((case, rec));
        }
    }
    rows.sort_by_key(|r| r.0);
    for w in rows.windows(2) {
        if w[0].0 == w[1].0 {
            return Err(SweepError::Input(format!(
                "case {} appears in more than one input: shards overlap",
                w[0].0
            )));
        }
    }
    let mut notes = vec![];
    let count: Option<usize> = id.as_ref().and_then(|(v, _)| v[4].parse().ok());
    if let Some(n) = count {
        if let Some(r) = rows.iter().find(|r| r.0 >= n) {
            return Err(SweepError::Input(format!(
                "case {} is past the sweep's {n} cases: the file is not a shard of this sweep",
                r.0
            )));
        }
        let missing: Vec<usize> = {
            let mut have = rows.iter().map(|r| r.0).peekable();
            (0..n)
                .filter(|c| {
                    if have.peek() == Some(c) {
                        have.next();
                        false
                    } else {
                        true
                    }
                })
                .collect()
        };
        if !missing.is_empty() {
            notes.push(format!(
                "warning: {} of the sweep's {n} cases are missing (first missing: {}): a shard \
                 is missing or failed",
                missing.len(),
                missing
                    .iter()
                    .take(10)
                    .map(|c| c.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    let mut w = csv::Writer::from_path(out)
        .map_err(|e| SweepError::Output(format!("{}: {e}", out.display())))?;
    if let Some(h) = header {
        w.write_record(&h)
            .map_err(|e| SweepError::Output(e.to_string()))?;
    }
    for (_, r) in &rows {
        w.write_record(r)
            .map_err(|e| SweepError::Output(e.to_string()))?;
    }
    w.flush().map_err(|e| SweepError::Output(e.to_string()))?;
    notes.push(format!(
        "merged {} cases from {} file(s) into {}",
        rows.len(),
        inputs.len(),
        out.display()
    ));
    Ok(notes)
}
