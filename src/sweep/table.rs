//! Running cases into result rows: one row per case, in case order, streamed to a CSV
//! or JSON table whose every row ends with the sweep's identity.

use super::{Cases, SweepError};
use crate::config::{self, Source};
use crate::figures::{self, stage_name};
use crate::record::{NullRecorder, Recorder};
use crate::recording::{McapRecorder, RecordOptions, RunInfo};
use crate::scene::SceneSpec;
use crate::sim;
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// How a case ended: its run's status, or before any run, its input refused or its
/// recording not created. Named in the table by `as_str`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(into = "&'static str")]
pub enum CaseStatus {
    Ran(crate::summary::Status),
    #[default]
    InputError,
    RecordError,
}

impl CaseStatus {
    /// The table's name: a run's status name, `input error`, `record error`.
    pub fn as_str(self) -> &'static str {
        match self {
            CaseStatus::Ran(s) => s.as_str(),
            CaseStatus::InputError => "input error",
            CaseStatus::RecordError => "record error",
        }
    }

    /// Whether the case's run ended `ok`.
    pub fn is_ok(self) -> bool {
        self == CaseStatus::Ran(crate::summary::Status::Ok)
    }
}

impl From<CaseStatus> for &'static str {
    fn from(s: CaseStatus) -> &'static str {
        s.as_str()
    }
}

/// The result row of one case.
#[derive(Debug, Clone, Serialize, Default)]
pub struct Row {
    pub case: usize,
    pub inputs: Vec<String>,
    pub status: CaseStatus,
    pub reason: String,
    /// `figures::SNATCH` of the run.
    pub snatch: [Option<f64>; 3],
    /// Per reefing stage and full open: (peak load N, t s, accel g).
    pub stages: Vec<(f64, f64, f64)>,
    /// `figures::OPENING` of the run.
    pub opening: [Option<f64>; 7],
    /// Per reefing stage and full open: (C_x, fill time s, fill constant, drag area m^2).
    pub stage_design: Vec<[Option<f64>; 4]>,
    /// Per member kind (lines, radials, each reefing line): (peak tension N, margin).
    pub members: Vec<(f64, Option<f64>)>,
    /// `figures::DESCENT` of the run (the touchdown speed where the run reached the ground).
    pub descent: [Option<f64>; 2],
}

/// Where and how each case is recorded (`sweep --record DIR`): `case-NNNNNN.mcap` in
/// `dir`, written as `options` say (`run_cases` sets `writer_thread` from the threads
/// and cores).
#[derive(Debug, Clone)]
pub struct CaseRecording {
    pub dir: PathBuf,
    pub options: RecordOptions,
}

impl CaseRecording {
    /// Into `dir`, with the recorder's defaults.
    pub fn new(dir: &Path) -> CaseRecording {
        CaseRecording {
            dir: dir.to_path_buf(),
            options: RecordOptions::default(),
        }
    }
}

/// Runs one case.
pub fn run_case(base: &Source, cases: &Cases, i: usize, record: Option<&CaseRecording>) -> Row {
    let assign = cases.case(i);
    let mut row = Row {
        case: i,
        inputs: assign.iter().map(|a| a.1.clone()).collect(),
        ..Default::default()
    };
    let mut src = base.clone();
    for (p, v) in &assign {
        if let Err(e) = src.set(&format!("{p}={v}")) {
            row.status = CaseStatus::InputError;
            row.reason = e.to_string();
            return row;
        }
    }
    let p = match config::build(&src) {
        Ok(p) => p,
        Err(e) => {
            row.status = CaseStatus::InputError;
            row.reason = e.to_string();
            return row;
        }
    };
    let out = match record {
        None => sim::run(&p, &mut NullRecorder, None),
        Some(rec) => {
            let info = RunInfo {
                command_line: "chutesim sweep".into(),
                input_file: src.file.clone(),
                input_text: src.text.clone(),
                resolved_toml: src.resolved_toml(),
                overrides: src.overrides.clone(),
                ..Default::default()
            };
            match McapRecorder::create(
                &rec.dir.join(format!("case-{i:06}.mcap")),
                true,
                rec.options,
                &info,
                SceneSpec::new(&p),
            ) {
                Ok(mut r) => sim::run(&p, &mut r as &mut dyn Recorder, None),
                Err(e) => {
                    row.status = CaseStatus::RecordError;
                    row.reason = e.to_string();
                    return row;
                }
            }
        }
    };
    let s = &out.summary;
    row.status = CaseStatus::Ran(s.status);
    row.reason = s.error.clone().unwrap_or_default();
    row.snatch = figures::SNATCH.map(|f| (f.get)(s));
    row.stages = s
        .stages
        .iter()
        .map(|x| (x.peak_load_n, x.t_s, x.deceleration_g))
        .collect();
    row.opening = figures::OPENING.map(|f| (f.get)(s));
    row.stage_design = s
        .stages
        .iter()
        .map(|x| {
            let d = &x.design;
            [
                d.opening_load_factor,
                d.fill_time_s,
                d.fill_constant,
                d.steady_drag_area_m2,
            ]
        })
        .collect();
    row.members = s
        .members
        .iter()
        .map(|m| (m.peak_tension_n, m.margin_of_safety))
        .collect();
    row.descent = figures::DESCENT.map(|f| (f.get)(s));
    row
}

/// Name of stage column group `k` (1-based) of `stages`: `stage<k>`, the last `full_open`.
/// Column names of the result table for `stages` stage columns.
pub fn header(cases: &Cases, stages: usize) -> Vec<String> {
    let mut h = vec!["case".to_string()];
    h.extend(cases.columns.iter().cloned());
    h.extend(results(&Row::default(), stages).into_iter().map(|(n, _)| n));
    h
}

/// A result row's cells, in the order of `header`.
pub fn row_cells(r: &Row, stages: usize) -> Vec<String> {
    let mut c = vec![r.case.to_string()];
    c.extend(r.inputs.iter().cloned());
    c.extend(results(r, stages).into_iter().map(|(_, v)| v));
    c
}

/// The result columns after the case and its inputs, each named beside its cell (one
/// list, so that the header and the cells cannot fall out of step): the run's status,
/// then the figures (`figures`) and the per-stage and per-member groups of `stages`
/// stages (the last full open). A row without a group's value has an empty cell.
fn results(r: &Row, stages: usize) -> Vec<(String, String)> {
    let f = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v}"));
    let mut c = vec![
        ("status".to_string(), r.status.as_str().to_string()),
        ("reason".to_string(), r.reason.clone()),
    ];
    let scalar = |c: &mut Vec<(String, String)>, list: &[figures::Figure], v: &[Option<f64>]| {
        c.extend(
            list.iter()
                .zip(v)
                .map(|(fig, v)| (fig.name.to_string(), f(*v))),
        );
    };
    scalar(&mut c, &figures::SNATCH, &r.snatch);
    // The last stage column is full open: from the run's last stage, when the run has
    // them all.
    let stage_at = |k: usize, n: usize| {
        if k == stages - 1 {
            (n == stages).then(|| n - 1)
        } else {
            (k < n).then_some(k)
        }
    };
    for k in 0..stages {
        let name = stage_name(k + 1, stages);
        let s = stage_at(k, r.stages.len()).map(|i| r.stages[i]);
        let v = s.map(|s| [s.0, s.1, s.2]);
        for (j, col) in figures::STAGE_PEAK.iter().enumerate() {
            c.push((format!("{name}_{col}"), f(v.map(|v| v[j]))));
        }
    }
    scalar(&mut c, &figures::OPENING, &r.opening);
    for k in 0..stages {
        let name = stage_name(k + 1, stages);
        let d = stage_at(k, r.stage_design.len()).map(|i| r.stage_design[i]);
        for (j, col) in figures::STAGE_DESIGN.iter().enumerate() {
            c.push((format!("{name}_{col}"), f(d.and_then(|d| d[j]))));
        }
    }
    let mut members = vec!["suspension_line".to_string(), "radial".to_string()];
    members.extend((1..stages).map(|k| format!("reefing_line_{k}")));
    for (k, m) in members.iter().enumerate() {
        let v = r.members.get(k);
        c.push((format!("{m}_peak_tension_n"), f(v.map(|v| v.0))));
        c.push((format!("{m}_margin_of_safety"), f(v.and_then(|v| v.1))));
    }
    scalar(&mut c, &figures::DESCENT, &r.descent);
    c
}

/// What makes two result tables parts of one sweep: the input file, the overrides, the
/// seed and the case list. Every row carries it (the last columns), so shards of
/// different sweeps are told apart however their files are named or moved, and a merge
/// can say which of the four differs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepId(pub [String; 5]);

impl SweepId {
    /// The identity columns: sha256 (first 16 hex digits) of the input file's text and of
    /// the `--set` overrides (one per line, in order), the Monte Carlo seed (empty for a
    /// factorial sweep), sha256 of the case list (`Cases::describe`), and the number of
    /// cases in the whole sweep (all shards).
    pub const COLUMNS: [&'static str; 5] = [
        "sweep_input_sha256",
        "sweep_overrides_sha256",
        "sweep_seed",
        "sweep_cases_sha256",
        "sweep_case_count",
    ];
    /// What each column says, for messages.
    pub(super) const MEANING: [&'static str; 5] = [
        "input file",
        "--set overrides",
        "Monte Carlo seed",
        "case list",
        "case count",
    ];

    /// The identity of sweeping `cases` over `src` (with its overrides).
    pub fn new(src: &Source, cases: &Cases) -> SweepId {
        use sha2::Digest;
        let h = |text: &str| {
            let d = sha2::Sha256::digest(text.as_bytes());
            d.iter()
                .take(8)
                .map(|b| format!("{b:02x}"))
                .collect::<String>()
        };
        SweepId([
            h(&src.text),
            h(&src.overrides.join("\n")),
            cases.seed().map_or(String::new(), |s| s.to_string()),
            h(&cases.describe()),
            cases.count.to_string(),
        ])
    }
}

/// Where the rows go (each row followed by the sweep's identity cells).
pub struct Sink {
    out: SinkKind,
    id: [String; 5],
    shown: super::shown::Columns,
}

enum SinkKind {
    Csv(Box<csv::Writer<std::fs::File>>),
    Json {
        w: std::io::BufWriter<std::fs::File>,
        first: bool,
        header: Vec<String>,
    },
}

impl Sink {
    /// Opens `path` (.csv or .json) and writes the header: the columns as `shown`, then
    /// the identity columns of `id`. Each row is written as `shown`.
    pub fn create(
        path: &Path,
        shown: &super::shown::Columns,
        id: &SweepId,
    ) -> Result<Sink, SweepError> {
        let mut header = shown.names().to_vec();
        header.extend(SweepId::COLUMNS.map(String::from));
        let f = std::fs::File::create(path)
            .map_err(|e| SweepError::Output(format!("{}: cannot create: {e}", path.display())))?;
        let out = match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => {
                let mut w = csv::Writer::from_writer(f);
                w.write_record(&header)
                    .map_err(|e| SweepError::Output(e.to_string()))?;
                SinkKind::Csv(Box::new(w))
            }
            Some("json") => {
                use std::io::Write;
                let mut w = std::io::BufWriter::new(f);
                w.write_all(b"[\n")
                    .map_err(|e| SweepError::Output(e.to_string()))?;
                SinkKind::Json {
                    w,
                    first: true,
                    header,
                }
            }
            _ => {
                return Err(SweepError::Input(format!(
                    "-o {}: expected a .csv or .json file",
                    path.display()
                )))
            }
        };
        Ok(Sink {
            out,
            id: id.0.clone(),
            shown: shown.clone(),
        })
    }

    fn write(&mut self, row: &[String]) -> Result<(), SweepError> {
        let mut row = self.shown.cells(row);
        row.extend(self.id.iter().cloned());
        match &mut self.out {
            SinkKind::Csv(w) => w
                .write_record(&row)
                .map_err(|e| SweepError::Output(e.to_string())),
            SinkKind::Json { w, first, header } => {
                use std::io::Write;
                let obj: serde_json::Map<String, serde_json::Value> = header
                    .iter()
                    .zip(&row)
                    .map(|(k, v)| {
                        // Digests stay text (a hex digest can read as a number).
                        let val = v
                            .parse::<f64>()
                            .ok()
                            .filter(|x| x.is_finite() && !k.ends_with("_sha256"))
                            .map_or(
                                if v.is_empty() {
                                    serde_json::Value::Null
                                } else {
                                    serde_json::Value::String(v.clone())
                                },
                                |x| serde_json::json!(x),
                            );
                        (k.clone(), val)
                    })
                    .collect();
                let sep = if *first { "" } else { ",\n" };
                *first = false;
                write!(w, "{sep}{}", serde_json::Value::Object(obj))
                    .map_err(|e| SweepError::Output(e.to_string()))
            }
        }
    }

    /// Completes the file.
    pub fn finish(self) -> Result<(), SweepError> {
        match self.out {
            SinkKind::Csv(mut w) => w.flush().map_err(|e| SweepError::Output(e.to_string())),
            SinkKind::Json { mut w, .. } => {
                use std::io::Write;
                w.write_all(b"\n]\n")
                    .and_then(|_| w.flush())
                    .map_err(|e| SweepError::Output(e.to_string()))
            }
        }
    }
}

/// Runs the cases of `range` in parallel, `block` at a time, writing rows in case order;
/// `each` sees every row (progress, plot data). Returns (cases run, cases failed).
pub fn run_cases(
    base: &Source,
    cases: &Cases,
    range: std::ops::Range<usize>,
    stages: usize,
    sink: &mut Sink,
    record: Option<&CaseRecording>,
    mut each: impl FnMut(&Row),
) -> Result<(usize, usize), SweepError> {
    let threads = rayon::current_num_threads().max(1);
    // When the cases keep every core busy, a writer thread per case would only take
    // turns with them: each case then writes its file in its own thread
    // (docs/recording.md).
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let record = record.map(|r| CaseRecording {
        dir: r.dir.clone(),
        options: RecordOptions {
            writer_thread: threads < cores,
            ..r.options
        },
    });
    let record = record.as_ref();
    let block = 64 * threads;
    let mut failed = 0;
    let mut start = range.start;
    while start < range.end {
        let end = (start + block).min(range.end);
        let rows: Vec<Row> = (start..end)
            .into_par_iter()
            .map(|i| run_case(base, cases, i, record))
            .collect();
        for r in &rows {
            if !r.status.is_ok() {
                failed += 1;
            }
            sink.write(&row_cells(r, stages))?;
            each(r);
        }
        start = end;
    }
    Ok((range.len(), failed))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::{Axis, Cases};

    #[test]
    fn the_sweep_identity_tells_sweeps_apart() {
        let src = Source::from_text("a.toml", "x = 1\n".into()).unwrap();
        let axis = |v: &str| Axis {
            path: "bag.response_time".into(),
            values: v.split(',').map(String::from).collect(),
        };
        let a = SweepId::new(&src, &Cases::factorial(vec![axis("0 s,1 s")]));
        assert_eq!(
            a,
            SweepId::new(&src, &Cases::factorial(vec![axis("0 s,1 s")]))
        );
        let b = SweepId::new(&src, &Cases::factorial(vec![axis("0 s,2 s")]));
        assert_ne!(a.0[3], b.0[3]);
        assert_eq!(a.0[0], b.0[0]);
        let mut src2 = src.clone();
        src2.overrides.push("y=2".into());
        let c = SweepId::new(&src2, &Cases::factorial(vec![axis("0 s,1 s")]));
        assert_ne!(a.0[1], c.0[1]);
        let m1 = SweepId::new(&src, &Cases::monte_carlo(5, 1, vec![]));
        let m2 = SweepId::new(&src, &Cases::monte_carlo(5, 2, vec![]));
        assert_eq!(m1.0[3], m2.0[3]);
        assert_ne!(m1.0[2], m2.0[2]);
    }
}
