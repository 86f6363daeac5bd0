//! The archive of recorded runs: `chutesim runs` lists the recordings under folders,
//! one row per run, from each file's summary section alone (the footer, the summary
//! records, and the two metadata records they index: a few kilobytes of an 8-MB file),
//! filtered by `--where` (`filter`), sorted, as a table, CSV or JSON.
//!
//! A file without a summary section (a run killed before it finished its file) is read
//! from its start for the run's metadata, which a recording writes first, and listed as
//! truncated. A file that is not an MCAP recording of this program is skipped with a
//! warning.

pub mod diff;
pub mod filter;
pub mod reference;
pub mod sort;

use crate::recording::{RUN_METADATA, SUMMARY_METADATA};
use crate::summary::Summary;
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// One run of the archive.
#[derive(Debug, Clone, Serialize, Default)]
pub struct RunRow {
    pub file: String,
    pub bytes: u64,
    /// complete, truncated, or failed.
    pub status: String,
    /// Why it failed, or what could not be read of a truncated file.
    pub reason: String,
    pub utc: String,
    pub input: String,
    /// The first 12 hex digits of the input's sha256.
    pub input_sha256: String,
    pub version: String,
    pub commit: String,
    pub overrides: String,
    pub end_time_s: Option<f64>,
    pub messages: Option<u64>,
    pub snatch_load_n: Option<f64>,
    pub snatch_deceleration_g: Option<f64>,
    /// Per reefing stage and full open: peak load, N, and deceleration, g.
    pub stages: Vec<(String, f64, f64)>,
    pub full_open_t_s: Option<f64>,
    pub dp_d0: Option<f64>,
    pub q_line_stretch_pa: Option<f64>,
    pub final_velocity_m_s: Option<f64>,
    pub steady_descent_rate_m_s: Option<f64>,
    pub touchdown_velocity_m_s: Option<f64>,
    /// The lowest margin of safety over the members, and which.
    pub min_margin_of_safety: Option<f64>,
    pub min_margin_member: String,
    /// `simulate --tag KEY=VALUE` labels (KEY without its `tag.`).
    pub tags: BTreeMap<String, String>,
}

impl RunRow {
    /// The row's columns by name: (name, value), numbers with their unit in the name.
    pub fn columns(&self) -> Vec<(String, filter::Value)> {
        use filter::Value::{Num, Text};
        let num = |v: Option<f64>| v.map_or(filter::Value::Missing, Num);
        let mut c = vec![
            ("file".to_string(), Text(self.file.clone())),
            ("bytes".into(), Num(self.bytes as f64)),
            ("status".into(), Text(self.status.clone())),
            ("reason".into(), Text(self.reason.clone())),
            ("utc".into(), Text(self.utc.clone())),
            ("input".into(), Text(self.input.clone())),
            ("input_sha256".into(), Text(self.input_sha256.clone())),
            ("version".into(), Text(self.version.clone())),
            ("commit".into(), Text(self.commit.clone())),
            ("overrides".into(), Text(self.overrides.clone())),
            ("end_time_s".into(), num(self.end_time_s)),
            ("messages".into(), num(self.messages.map(|m| m as f64))),
            ("snatch_peak_load_n".into(), num(self.snatch_load_n)),
            (
                "snatch_deceleration_g".into(),
                num(self.snatch_deceleration_g),
            ),
        ];
        for (name, n, g) in &self.stages {
            c.push((format!("{name}_peak_load_n"), Num(*n)));
            c.push((format!("{name}_deceleration_g"), Num(*g)));
        }
        c.extend([
            ("full_open_t_s".to_string(), num(self.full_open_t_s)),
            ("full_open_dp_d0".into(), num(self.dp_d0)),
            ("q_line_stretch_pa".into(), num(self.q_line_stretch_pa)),
            ("final_velocity_m_s".into(), num(self.final_velocity_m_s)),
            (
                "steady_descent_rate_m_s".into(),
                num(self.steady_descent_rate_m_s),
            ),
            (
                "touchdown_velocity_m_s".into(),
                num(self.touchdown_velocity_m_s),
            ),
            (
                "min_margin_of_safety".into(),
                num(self.min_margin_of_safety),
            ),
            (
                "min_margin_member".into(),
                Text(self.min_margin_member.clone()),
            ),
        ]);
        c.extend(
            self.tags
                .iter()
                .map(|(k, v)| (format!("tag.{k}"), Text(v.clone()))),
        );
        c
    }
}

/// Why a file is not listed.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{file}: {why}")]
pub struct Skip {
    pub file: String,
    pub why: String,
}

/// The MCAP magic bytes.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Footer record: opcode, length, summary start, summary offset start, crc; then magic.
const FOOTER_LEN: u64 = 1 + 8 + 8 + 8 + 4 + 8;
/// How much of a truncated file is read for its run metadata (written first).
const HEAD_BYTES: u64 = 4 << 20;

/// Reads `len` bytes at `offset`, both checked against the file's `size` first (a
/// damaged index must not make the reader allocate what the file cannot hold).
fn bytes_at(f: &mut std::fs::File, size: u64, offset: u64, len: u64) -> Result<Vec<u8>, String> {
    if offset.checked_add(len).is_none_or(|e| e > size) {
        return Err(format!(
            "its index points at bytes {offset} to {} of a {size}-byte file",
            offset.saturating_add(len)
        ));
    }
    let mut buf = vec![0u8; len as usize];
    f.seek(SeekFrom::Start(offset))
        .and_then(|_| f.read_exact(&mut buf))
        .map_err(|e| format!("cannot read bytes {offset} to {}: {e}", offset + len))?;
    Ok(buf)
}

/// The run's metadata maps by name and its statistics, from the summary section.
///
/// Read here rather than with `mcap::Summary::read` and `mcap::read::metadata`: both take
/// the whole file as one slice, so listing an archive would read every recording in full
/// (8 MB for a 23-ft run, against the few kilobytes of its footer, summary and two
/// metadata records) or map each file with `unsafe` (a run still writing a file it
/// truncates would end the listing with SIGBUS). The records themselves are parsed by
/// the `mcap` crate (`reading::parse_record`); only the footer's fixed layout and the
/// bounded seeks are this module's.
type Found = (
    BTreeMap<String, BTreeMap<String, String>>,
    Option<(u64, u64)>,
);

fn from_summary(f: &mut std::fs::File, size: u64) -> Result<Option<Found>, String> {
    if size < 8 + FOOTER_LEN {
        return Ok(None);
    }
    let tail = bytes_at(f, size, size - FOOTER_LEN, FOOTER_LEN)?;
    if &tail[FOOTER_LEN as usize - 8..] != MAGIC || tail[0] != 0x02 {
        return Ok(None);
    }
    let summary_start = u64::from_le_bytes(tail[9..17].try_into().expect("8 bytes"));
    if summary_start < 8 || summary_start >= size - FOOTER_LEN {
        return Ok(None);
    }
    let sec = bytes_at(f, size, summary_start, size - FOOTER_LEN - summary_start)?;
    let mut meta = BTreeMap::new();
    let mut stats = None;
    let mut wanted = vec![];
    for r in crate::reading::Records::new(&sec, 0, summary_start) {
        let (at, op, body) = r.map_err(|e| format!("its summary section is damaged: {e}"))?;
        let bad =
            |e: String| format!("its summary section is damaged: the record at byte {at}: {e}");
        match crate::reading::parse_record(op, body).map_err(bad)? {
            mcap::records::Record::MetadataIndex(m) => {
                wanted.push((m.offset, m.length, m.name.clone()))
            }
            mcap::records::Record::Statistics(s) => {
                stats = Some((s.message_count, s.message_end_time))
            }
            _ => {}
        }
    }
    for (offset, length, name) in wanted {
        if name != RUN_METADATA && name != SUMMARY_METADATA {
            continue;
        }
        let record = bytes_at(f, size, offset, length)?;
        if let Some(Ok((_, op, body))) = crate::reading::Records::new(&record, 0, offset).next() {
            if op == mcap::records::op::METADATA {
                if let Ok(mcap::records::Record::Metadata(m)) =
                    crate::reading::parse_record(op, body)
                {
                    meta.insert(m.name.clone(), m.metadata.clone());
                }
            }
        }
    }
    Ok(Some((meta, stats)))
}

/// A truncated file's run metadata, from its head (the records before the first chunk).
fn from_head(f: &mut std::fs::File, size: u64) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut meta = BTreeMap::new();
    let Ok(head) = bytes_at(f, size, 0, size.min(HEAD_BYTES)) else {
        return meta;
    };
    for r in crate::reading::Records::new(&head, 8, 0) {
        let Ok((_, op, body)) = r else { break };
        match op {
            mcap::records::op::CHUNK | mcap::records::op::MESSAGE => break,
            mcap::records::op::METADATA => match crate::reading::parse_record(op, body) {
                Ok(mcap::records::Record::Metadata(m)) => {
                    meta.insert(m.name.clone(), m.metadata.clone());
                }
                _ => break,
            },
            _ => {}
        }
    }
    meta
}

/// One recording's row (a file that is not a recording of this program: `Skip`).
pub fn read_row(path: &Path) -> Result<RunRow, Skip> {
    let skip = |why: String| Skip {
        file: path.display().to_string(),
        why,
    };
    let mut f = std::fs::File::open(path).map_err(|e| skip(format!("cannot open: {e}")))?;
    let size = f.metadata().map_err(|e| skip(e.to_string()))?.len();
    let mut magic = [0u8; 8];
    if f.read_exact(&mut magic).is_err() || &magic != MAGIC {
        return Err(skip("not an MCAP file".into()));
    }
    let found = from_summary(&mut f, size).map_err(skip)?;
    let truncated = found.is_none();
    let (meta, stats) = match found {
        Some(x) => x,
        None => (from_head(&mut f, size), None),
    };
    let run = meta.get(RUN_METADATA).ok_or_else(|| {
        skip("an MCAP file without chutesim's run metadata: not a recording of chutesim".into())
    })?;
    let get = |k: &str| run.get(k).cloned().unwrap_or_default();
    let mut row = RunRow {
        file: path.display().to_string(),
        bytes: size,
        utc: get("wall_clock_start_utc"),
        input: get("input_file"),
        input_sha256: get("input_sha256").chars().take(12).collect(),
        version: get("version"),
        commit: get("git_commit").chars().take(12).collect(),
        overrides: get("overrides").replace('\n', " "),
        tags: run
            .iter()
            .filter_map(|(k, v)| k.strip_prefix("tag.").map(|k| (k.to_string(), v.clone())))
            .collect(),
        messages: stats.map(|s| s.0),
        end_time_s: stats.map(|s| s.1 as f64 * 1e-9),
        ..Default::default()
    };
    let summary: Option<Summary> = meta
        .get(SUMMARY_METADATA)
        .and_then(|m| m.get("summary_json"))
        .and_then(|j| serde_json::from_str(j).ok());
    match (truncated, summary) {
        (true, _) => {
            row.status = "truncated".into();
            row.reason = "no summary section (the run did not finish its file): what is listed is its run metadata".into();
        }
        (false, None) => {
            row.status = "truncated".into();
            row.reason = "finished without a run summary".into();
        }
        (false, Some(s)) => {
            row.status = if s.status == crate::summary::Status::Ok {
                "complete".into()
            } else {
                "failed".into()
            };
            row.reason = s.error.clone().unwrap_or_default();
            row.end_time_s = Some(s.end_t_s);
            if let Some(p) = s.snatch {
                row.snatch_load_n = Some(p.peak_load_n);
                row.snatch_deceleration_g = Some(p.deceleration_g);
            }
            let n = s.stages.len();
            row.stages = s
                .stages
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    let name = if k + 1 == n && s.full_open_t_s.is_some() {
                        "full_open".to_string()
                    } else {
                        format!("stage{}", k + 1)
                    };
                    (name, p.peak_load_n, p.deceleration_g)
                })
                .collect();
            row.full_open_t_s = s.full_open_t_s;
            row.dp_d0 = s.full_open_dp_d0;
            row.q_line_stretch_pa = s.q_line_stretch_pa;
            row.final_velocity_m_s = Some(s.final_velocity_m_s);
            row.steady_descent_rate_m_s = s.steady_descent.map(|d| d.rate_m_s);
            row.touchdown_velocity_m_s = s.touchdown.map(|d| d.velocity_m_s);
            if let Some(m) = s
                .members
                .iter()
                .filter_map(|m| m.margin_of_safety.map(|v| (v, m.member.clone())))
                .min_by(|a, b| a.0.total_cmp(&b.0))
            {
                row.min_margin_of_safety = Some(m.0);
                row.min_margin_member = m.1;
            }
        }
    }
    Ok(row)
}

/// The `.mcap` files under `dirs` (recursively), sorted by path.
pub fn find(dirs: &[PathBuf]) -> (Vec<PathBuf>, Vec<String>) {
    let (mut files, mut warnings) = (vec![], vec![]);
    let mut stack: Vec<PathBuf> = dirs.to_vec();
    while let Some(d) = stack.pop() {
        if d.is_file() {
            files.push(d);
            continue;
        }
        match std::fs::read_dir(&d) {
            Err(e) => warnings.push(format!("{}: cannot read the folder: {e}", d.display())),
            Ok(rd) => {
                for e in rd.flatten() {
                    let p = e.path();
                    if p.is_dir() {
                        stack.push(p);
                    } else if p.extension().is_some_and(|x| x == "mcap") {
                        files.push(p);
                    }
                }
            }
        }
    }
    files.sort();
    (files, warnings)
}

/// Lists the recordings under `dirs`: the rows (in parallel), and a warning per file
/// skipped.
pub fn list(dirs: &[PathBuf]) -> (Vec<RunRow>, Vec<String>) {
    use rayon::prelude::*;
    let (files, mut warnings) = find(dirs);
    let rows: Vec<Result<RunRow, Skip>> = files.par_iter().map(|f| read_row(f)).collect();
    let mut out = vec![];
    for r in rows {
        match r {
            Ok(r) => out.push(r),
            Err(s) => warnings.push(format!("skipped {s}")),
        }
    }
    (out, warnings)
}
