//! Trade studies and dispersions: full-factorial sweeps of input values, or Monte Carlo
//! cases drawn from distributions in the input file, run in parallel, with one result row
//! per case streamed to disk in case order (bounded memory for any number of cases), and
//! shards for job-array schedulers.

use crate::config::{self, ConfigError, Source};
use crate::record::{NullRecorder, Recorder};
use crate::recording::{McapRecorder, RecordOptions, RunInfo};
use crate::scene::SceneSpec;
use crate::sim;
use crate::units::parse_quantity;
use rand::SeedableRng;
use rand_distr::Distribution;
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One varied input and its values (as strings the input reader takes).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub path: String,
    pub values: Vec<String>,
}

/// A sweep definition error, naming the flag or field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SweepError(pub String);

/// Parses `PATH=v1,v2,...` or `PATH=START..STOP:N` (START and STOP with units; N values
/// evenly spaced, in START's unit).
pub fn parse_axis(spec: &str) -> Result<Axis, SweepError> {
    let (path, rhs) = spec.split_once('=').ok_or_else(|| {
        SweepError(format!(
            "--vary {spec}: expected PATH=LIST or PATH=START..STOP:N"
        ))
    })?;
    let path = path.trim().to_string();
    let rhs = rhs.trim();
    if let Some((range, n)) = rhs.rsplit_once(':').filter(|(r, _)| r.contains("..")) {
        let (a, b) = range.split_once("..").expect("checked");
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| SweepError(format!("--vary {spec}: ':{n}' is not a count")))?;
        if n < 2 {
            return Err(SweepError(format!(
                "--vary {spec}: a range needs at least 2 values"
            )));
        }
        let qa = parse_quantity(a).map_err(|e| SweepError(format!("--vary {spec}: {e}")))?;
        let qb = parse_quantity(b).map_err(|e| SweepError(format!("--vary {spec}: {e}")))?;
        if qa.dim != qb.dim {
            return Err(SweepError(format!(
                "--vary {spec}: the two ends have different dimensions"
            )));
        }
        // Values in the start's unit: number and unit text of START.
        let a = a.trim();
        let split = a
            .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E' | '_')))
            .unwrap_or(a.len());
        let unit = a[split..].trim().to_string();
        let scale = if qa.si != 0.0 {
            a[..split].replace('_', "").parse::<f64>().unwrap_or(qa.si) / qa.si
        } else {
            1.0
        };
        let values = (0..n)
            .map(|i| {
                let si = qa.si + (qb.si - qa.si) * i as f64 / (n - 1) as f64;
                let v = si * scale;
                let v = (v * 1e9).round() / 1e9;
                if unit.is_empty() {
                    format!("{v}")
                } else {
                    format!("{v} {unit}")
                }
            })
            .collect();
        return Ok(Axis { path, values });
    }
    let values: Vec<String> = rhs
        .split(',')
        .map(|v| v.trim().to_string())
        .filter(|v| !v.is_empty())
        .collect();
    if values.is_empty() {
        return Err(SweepError(format!("--vary {spec}: no values")));
    }
    Ok(Axis { path, values })
}

/// A distribution of one input for Monte Carlo cases (`[[sweep.random]]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Random {
    pub path: String,
    pub kind: RandomKind,
    pub min: f64,
    pub max: f64,
}

/// The distributions offered.
#[derive(Debug, Clone, PartialEq)]
pub enum RandomKind {
    Normal { mean: f64, sd: f64 },
    Uniform,
    Triangular { mode: f64 },
}

/// Reads `[[sweep.random]]` entries: `path`, `distribution` (normal, uniform,
/// triangular), `mean` + `sd`, `mode`, and the bounds `min`, `max` (required for uniform
/// and triangular; a normal is truncated to them when given). Values are quantities with
/// units, like the input file's, and must have the dimension of the field at `path`.
pub fn randoms(src: &Source) -> Result<Vec<Random>, ConfigError> {
    use crate::config::file::{DistributionKind, Untyped};
    let specs = config::read(src)?.sweep.random;
    let mut out = vec![];
    for (i, r) in specs.iter().enumerate() {
        let at = |k: &str| format!("sweep.random[{i}].{k}");
        // A value with a unit is checked against the field it draws for, by setting it
        // there and reading the input: the field's own type checks the dimension.
        let q = |k: &str, v: &Option<Untyped>| -> Result<Option<f64>, ConfigError> {
            let text = match v {
                None => return Ok(None),
                Some(Untyped::Number(x)) => return Ok(Some(*x)),
                Some(Untyped::Text(t)) => t,
            };
            let si = parse_quantity(text)
                .map_err(|e| src.error(&at(k), e.to_string()))?
                .si;
            let mut trial = src.clone();
            trial.set(&format!("{}={}", r.path, toml::Value::String(text.clone())))?;
            if let Err(e) = config::build(&trial) {
                if e.path == r.path {
                    if e.message.starts_with("unknown field") {
                        return Err(src.error(
                            &at("path"),
                            format!("'{}' is not a field of the input file", r.path),
                        ));
                    }
                    if e.message.starts_with("expected ") {
                        return Err(src.error(
                            &at(k),
                            format!("{} (the field {} takes it)", e.message, r.path),
                        ));
                    }
                }
            }
            Ok(Some(si))
        };
        let (min, max) = (q("min", &r.min)?, q("max", &r.max)?);
        let kind = match r.distribution {
            DistributionKind::Normal => {
                let mean = q("mean", &r.mean)?.ok_or_else(|| {
                    src.error(&at("mean"), "missing (a normal needs mean and sd)")
                })?;
                let sd = q("sd", &r.sd)?
                    .ok_or_else(|| src.error(&at("sd"), "missing (a normal needs mean and sd)"))?;
                if sd <= 0.0 {
                    return Err(src.error(&at("sd"), "must be positive"));
                }
                RandomKind::Normal { mean, sd }
            }
            DistributionKind::Uniform => RandomKind::Uniform,
            DistributionKind::Triangular => RandomKind::Triangular {
                mode: q("mode", &r.mode)?.ok_or_else(|| {
                    src.error(
                        &at("mode"),
                        "missing (a triangular needs min, mode and max)",
                    )
                })?,
            },
        };
        for (k, v) in [("mean", &r.mean), ("sd", &r.sd), ("mode", &r.mode)] {
            let used = match kind {
                RandomKind::Normal { .. } => k != "mode",
                RandomKind::Uniform => false,
                RandomKind::Triangular { .. } => k == "mode",
            };
            if v.is_some() && !used {
                return Err(src.error(
                    &at(k),
                    format!("not a parameter of a {:?} distribution", r.distribution)
                        .to_lowercase(),
                ));
            }
        }
        let bounded = !matches!(kind, RandomKind::Normal { .. });
        let (min, max) = match (min, max) {
            (Some(a), Some(b)) if a < b => (a, b),
            (None, None) if !bounded => (f64::NEG_INFINITY, f64::INFINITY),
            _ => {
                return Err(src.error(
                    &format!("sweep.random[{i}]"),
                    "needs min < max (for a normal, both or neither)",
                ))
            }
        };
        if let RandomKind::Triangular { mode } = kind {
            if !(min..=max).contains(&mode) {
                return Err(src.error(&at("mode"), "must lie between min and max"));
            }
        }
        out.push(Random {
            path: r.path.clone(),
            kind,
            min,
            max,
        });
    }
    Ok(out)
}

/// The case list: what each case sets.
#[derive(Debug, Clone, PartialEq)]
pub struct Cases {
    pub columns: Vec<String>,
    pub count: usize,
    kind: CaseKind,
}

#[derive(Debug, Clone, PartialEq)]
enum CaseKind {
    Factorial(Vec<Axis>),
    MonteCarlo { seed: u64, randoms: Vec<Random> },
}

impl Cases {
    /// All combinations of the axes (the last varies fastest).
    pub fn factorial(axes: Vec<Axis>) -> Cases {
        let count = axes.iter().map(|a| a.values.len()).product();
        Cases {
            columns: axes.iter().map(|a| a.path.clone()).collect(),
            count,
            kind: CaseKind::Factorial(axes),
        }
    }

    /// `n` random cases; case `i` draws from its own generator seeded by (seed, i), so
    /// the list is the same whatever the thread count or shard.
    pub fn monte_carlo(n: usize, seed: u64, randoms: Vec<Random>) -> Cases {
        Cases {
            columns: randoms.iter().map(|r| r.path.clone()).collect(),
            count: n,
            kind: CaseKind::MonteCarlo { seed, randoms },
        }
    }

    /// The assignments of case `i`, as `PATH=VALUE`.
    pub fn case(&self, i: usize) -> Vec<(String, String)> {
        match &self.kind {
            CaseKind::Factorial(axes) => {
                let mut rem = i;
                let mut out = vec![(String::new(), String::new()); axes.len()];
                for (k, a) in axes.iter().enumerate().rev() {
                    out[k] = (a.path.clone(), a.values[rem % a.values.len()].clone());
                    rem /= a.values.len();
                }
                out
            }
            CaseKind::MonteCarlo { seed, randoms } => {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
                    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ i as u64,
                );
                randoms
                    .iter()
                    .map(|r| {
                        let draw = |rng: &mut rand_chacha::ChaCha8Rng| -> f64 {
                            match r.kind {
                                RandomKind::Normal { mean, sd } => {
                                    rand_distr::Normal::new(mean, sd)
                                        .expect("sd > 0")
                                        .sample(rng)
                                }
                                RandomKind::Uniform => rand_distr::Uniform::new(r.min, r.max)
                                    .expect("min < max")
                                    .sample(rng),
                                RandomKind::Triangular { mode } => {
                                    rand_distr::Triangular::new(r.min, r.max, mode)
                                        .expect("bounds checked")
                                        .sample(rng)
                                }
                            }
                        };
                        // Truncation by rejection (bounded distributions never reject).
                        let mut v = draw(&mut rng);
                        let mut tries = 0;
                        while !(r.min..=r.max).contains(&v) && tries < 1000 {
                            v = draw(&mut rng);
                            tries += 1;
                        }
                        (r.path.clone(), format!("{}", v.clamp(r.min, r.max)))
                    })
                    .collect()
            }
        }
    }

    /// A canonical text of the case list (what each case index means), without the seed:
    /// the axes and their values, or the case count and the distributions.
    pub fn describe(&self) -> String {
        match &self.kind {
            CaseKind::Factorial(axes) => {
                let mut d = format!("factorial; {} cases", self.count);
                for a in axes {
                    d.push_str(&format!("; {}={}", a.path, a.values.join(",")));
                }
                d
            }
            CaseKind::MonteCarlo { randoms, .. } => {
                let mut d = format!("monte-carlo; {} cases", self.count);
                for r in randoms {
                    let kind = match r.kind {
                        RandomKind::Normal { mean, sd } => format!("normal({mean:e},{sd:e})"),
                        RandomKind::Uniform => "uniform".to_string(),
                        RandomKind::Triangular { mode } => format!("triangular({mode:e})"),
                    };
                    d.push_str(&format!("; {}~{kind}[{:e},{:e}]", r.path, r.min, r.max));
                }
                d
            }
        }
    }

    /// The Monte Carlo seed (none for a factorial sweep).
    pub fn seed(&self) -> Option<u64> {
        match &self.kind {
            CaseKind::Factorial(_) => None,
            CaseKind::MonteCarlo { seed, .. } => Some(*seed),
        }
    }

    /// The indices of shard `i` of `n` (1-based; contiguous, disjoint, covering).
    pub fn shard(&self, i: usize, n: usize) -> std::ops::Range<usize> {
        let a = self.count * (i - 1) / n;
        let b = self.count * i / n;
        a..b
    }
}

/// The result row of one case.
#[derive(Debug, Clone, Serialize, Default)]
pub struct Row {
    pub case: usize,
    pub inputs: Vec<String>,
    pub status: String,
    pub reason: String,
    pub snatch_peak_load_n: Option<f64>,
    pub snatch_t_s: Option<f64>,
    pub snatch_accel_g: Option<f64>,
    /// Per reefing stage and full open: (peak load N, t s, accel g).
    pub stages: Vec<(f64, f64, f64)>,
    pub cut_delay_s: Option<f64>,
    pub q_line_stretch_pa: Option<f64>,
    pub strip_time_s: Option<f64>,
    pub full_open_t_s: Option<f64>,
    pub full_open_dp_d0: Option<f64>,
    pub final_velocity_m_s: f64,
    pub steps: u64,
    /// Per reefing stage and full open: (C_x, fill time s, fill constant, drag area m^2).
    pub stage_design: Vec<[Option<f64>; 4]>,
    /// Per member kind (lines, radials, each reefing line): (peak tension N, margin).
    pub members: Vec<(f64, Option<f64>)>,
    pub steady_descent_rate_m_s: Option<f64>,
}

/// Runs one case.
pub fn run_case(base: &Source, cases: &Cases, i: usize, record_dir: Option<&Path>) -> Row {
    let assign = cases.case(i);
    let mut row = Row {
        case: i,
        inputs: assign.iter().map(|a| a.1.clone()).collect(),
        ..Default::default()
    };
    let mut src = base.clone();
    for (p, v) in &assign {
        if let Err(e) = src.set(&format!("{p}={v}")) {
            row.status = "input error".into();
            row.reason = e.to_string();
            return row;
        }
    }
    let p = match config::build(&src) {
        Ok(p) => p,
        Err(e) => {
            row.status = "input error".into();
            row.reason = e.to_string();
            return row;
        }
    };
    let out = match record_dir {
        None => sim::run(&p, &mut NullRecorder, None),
        Some(dir) => {
            let info = RunInfo {
                command_line: "chutesim sweep".into(),
                input_file: src.file.clone(),
                input_text: src.text.clone(),
                resolved_toml: src.resolved_toml(),
                overrides: src.overrides.clone(),
                ..Default::default()
            };
            match McapRecorder::create(
                &dir.join(format!("case-{i:06}.mcap")),
                true,
                RecordOptions::default(),
                &info,
                SceneSpec::new(&p),
            ) {
                Ok(mut r) => sim::run(&p, &mut r as &mut dyn Recorder, None),
                Err(e) => {
                    row.status = "record error".into();
                    row.reason = e.to_string();
                    return row;
                }
            }
        }
    };
    let s = &out.summary;
    row.status = s.status.clone();
    row.reason = s.error.clone().unwrap_or_default();
    if let Some(sn) = s.snatch {
        row.snatch_peak_load_n = Some(sn.peak_load_n);
        row.snatch_t_s = Some(sn.t_s);
        row.snatch_accel_g = Some(sn.accel_g);
    }
    row.stages = s
        .stages
        .iter()
        .map(|x| (x.peak_load_n, x.t_s, x.accel_g))
        .collect();
    row.cut_delay_s = s.cut_delay_s;
    row.q_line_stretch_pa = s.q_line_stretch_pa;
    row.strip_time_s = s.full_extension_t_s;
    row.full_open_t_s = s.full_open_t_s;
    row.full_open_dp_d0 = s.full_open_dp_d0;
    row.final_velocity_m_s = s.final_velocity_m_s;
    row.steps = s.steps;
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
    row.steady_descent_rate_m_s = s.steady_descent.map(|d| d.rate_m_s);
    row
}

/// Name of stage column group `k` (1-based) of `stages`: `stage<k>`, the last `full_open`.
fn stage_name(k: usize, stages: usize) -> String {
    if k == stages {
        "full_open".to_string()
    } else {
        format!("stage{k}")
    }
}

/// Column names of the result table for `stages` stage columns.
pub fn header(cases: &Cases, stages: usize) -> Vec<String> {
    let mut h = vec!["case".to_string()];
    h.extend(cases.columns.iter().cloned());
    h.extend(
        [
            "status",
            "reason",
            "snatch_peak_load_n",
            "snatch_t_s",
            "snatch_accel_g",
        ]
        .map(String::from),
    );
    for k in 1..=stages {
        let name = stage_name(k, stages);
        h.push(format!("{name}_peak_load_n"));
        h.push(format!("{name}_t_s"));
        h.push(format!("{name}_accel_g"));
    }
    h.extend(
        [
            "cut_delay_s",
            "q_line_stretch_pa",
            "strip_time_s",
            "full_open_t_s",
            "full_open_dp_d0",
            "final_velocity_m_s",
            "steps",
        ]
        .map(String::from),
    );
    for k in 1..=stages {
        let name = stage_name(k, stages);
        for col in ["cx", "fill_time_s", "fill_constant", "drag_area_m2"] {
            h.push(format!("{name}_{col}"));
        }
    }
    let mut members = vec!["suspension_line".to_string(), "radial".to_string()];
    members.extend((1..stages).map(|k| format!("reefing_line_{k}")));
    for m in members {
        h.push(format!("{m}_peak_tension_n"));
        h.push(format!("{m}_margin_of_safety"));
    }
    h.push("steady_descent_rate_m_s".into());
    h
}

/// A result row's cells, in the order of `header`.
pub fn row_cells(r: &Row, stages: usize) -> Vec<String> {
    let f = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v}"));
    let mut c = vec![r.case.to_string()];
    c.extend(r.inputs.iter().cloned());
    c.push(r.status.clone());
    c.push(r.reason.clone());
    c.extend([
        f(r.snatch_peak_load_n),
        f(r.snatch_t_s),
        f(r.snatch_accel_g),
    ]);
    for k in 0..stages {
        match r.stages.get(k) {
            // The last stage column is full open: take the run's last stage for it.
            _ if k == stages - 1 => match r.stages.last() {
                Some(s) if r.stages.len() == stages => {
                    c.extend([s.0, s.1, s.2].map(|v| format!("{v}")))
                }
                _ => c.extend([String::new(), String::new(), String::new()]),
            },
            Some(s) => c.extend([s.0, s.1, s.2].map(|v| format!("{v}"))),
            None => c.extend([String::new(), String::new(), String::new()]),
        }
    }
    c.extend([
        f(r.cut_delay_s),
        f(r.q_line_stretch_pa),
        f(r.strip_time_s),
        f(r.full_open_t_s),
        f(r.full_open_dp_d0),
        format!("{}", r.final_velocity_m_s),
        r.steps.to_string(),
    ]);
    for k in 0..stages {
        // As above: the last group is full open, from the run's last stage.
        let d = if k == stages - 1 {
            r.stage_design
                .last()
                .filter(|_| r.stage_design.len() == stages)
        } else {
            r.stage_design.get(k)
        };
        match d {
            Some(d) => c.extend(d.map(f)),
            None => c.extend(std::iter::repeat_n(String::new(), 4)),
        }
    }
    for k in 0..stages + 1 {
        match r.members.get(k) {
            Some((peak, ms)) => {
                c.push(format!("{peak}"));
                c.push(f(*ms));
            }
            None => c.extend([String::new(), String::new()]),
        }
    }
    c.push(f(r.steady_descent_rate_m_s));
    c
}

/// What makes two result tables parts of one sweep: the input file, the overrides, the
/// seed and the case list. Every row carries it (the last columns), so shards of
/// different sweeps are told apart however their files are named or moved, and a merge
/// can say which of the four differs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepId {
    /// sha256 of the input file's text (first 16 hex digits).
    pub input_sha256: String,
    /// sha256 of the `--set` overrides, one per line in order (first 16 hex digits).
    pub overrides_sha256: String,
    /// The Monte Carlo seed; empty for a factorial sweep.
    pub seed: String,
    /// sha256 of `Cases::describe` (first 16 hex digits).
    pub cases_sha256: String,
    /// Number of cases in the whole sweep (all shards).
    pub case_count: String,
}

impl SweepId {
    /// The identity columns' names, in the order of `cells`.
    pub const COLUMNS: [&'static str; 5] = [
        "sweep_input_sha256",
        "sweep_overrides_sha256",
        "sweep_seed",
        "sweep_cases_sha256",
        "sweep_case_count",
    ];
    /// What the columns say, for messages.
    const MEANING: [&'static str; 5] = [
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
        SweepId {
            input_sha256: h(&src.text),
            overrides_sha256: h(&src.overrides.join("\n")),
            seed: cases.seed().map_or(String::new(), |s| s.to_string()),
            cases_sha256: h(&cases.describe()),
            case_count: cases.count.to_string(),
        }
    }

    /// The identity's cells, in the order of `COLUMNS`.
    pub fn cells(&self) -> [String; 5] {
        [
            self.input_sha256.clone(),
            self.overrides_sha256.clone(),
            self.seed.clone(),
            self.cases_sha256.clone(),
            self.case_count.clone(),
        ]
    }
}

/// Where the rows go (each row followed by the sweep's identity cells).
pub struct Sink {
    out: SinkKind,
    id: [String; 5],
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
    /// Opens `path` (.csv or .json) and writes the header: `header`, then the identity
    /// columns of `id`.
    pub fn create(path: &Path, header: &[String], id: &SweepId) -> Result<Sink, SweepError> {
        let mut header = header.to_vec();
        header.extend(SweepId::COLUMNS.map(String::from));
        let f = std::fs::File::create(path)
            .map_err(|e| SweepError(format!("{}: cannot create: {e}", path.display())))?;
        let out = match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => {
                let mut w = csv::Writer::from_writer(f);
                w.write_record(&header)
                    .map_err(|e| SweepError(e.to_string()))?;
                SinkKind::Csv(Box::new(w))
            }
            Some("json") => {
                use std::io::Write;
                let mut w = std::io::BufWriter::new(f);
                w.write_all(b"[\n").map_err(|e| SweepError(e.to_string()))?;
                SinkKind::Json {
                    w,
                    first: true,
                    header,
                }
            }
            _ => {
                return Err(SweepError(format!(
                    "-o {}: expected a .csv or .json file",
                    path.display()
                )))
            }
        };
        Ok(Sink {
            out,
            id: id.cells(),
        })
    }

    fn write(&mut self, row: &[String]) -> Result<(), SweepError> {
        let mut row = row.to_vec();
        row.extend(self.id.iter().cloned());
        match &mut self.out {
            SinkKind::Csv(w) => w.write_record(&row).map_err(|e| SweepError(e.to_string())),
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
                    .map_err(|e| SweepError(e.to_string()))
            }
        }
    }

    /// Completes the file.
    pub fn finish(self) -> Result<(), SweepError> {
        match self.out {
            SinkKind::Csv(mut w) => w.flush().map_err(|e| SweepError(e.to_string())),
            SinkKind::Json { mut w, .. } => {
                use std::io::Write;
                w.write_all(b"\n]\n")
                    .and_then(|_| w.flush())
                    .map_err(|e| SweepError(e.to_string()))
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
    record_dir: Option<&Path>,
    mut each: impl FnMut(&Row),
) -> Result<(usize, usize), SweepError> {
    let block = 64 * rayon::current_num_threads().max(1);
    let mut failed = 0;
    let mut start = range.start;
    while start < range.end {
        let end = (start + block).min(range.end);
        let rows: Vec<Row> = (start..end)
            .into_par_iter()
            .map(|i| run_case(base, cases, i, record_dir))
            .collect();
        for r in &rows {
            if r.status != "ok" {
                failed += 1;
            }
            sink.write(&row_cells(r, stages))?;
            each(r);
        }
        start = end;
    }
    Ok((range.len(), failed))
}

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
        let mut r =
            csv::Reader::from_path(p).map_err(|e| SweepError(format!("{}: {e}", p.display())))?;
        let h = r
            .headers()
            .map_err(|e| SweepError(format!("{}: {e}", p.display())))?
            .clone();
        if let Some(h0) = &header {
            if *h0 != h {
                return Err(SweepError(format!(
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
                    SweepError(format!(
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
                rec.map_err(|e| SweepError(format!("{}: row {}: {e}", p.display(), k + 2)))?;
            let case: usize = rec.get(0).and_then(|c| c.parse().ok()).ok_or_else(|| {
                SweepError(format!("{}: row {}: no case number", p.display(), k + 2))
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
                    return Err(SweepError(format!(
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
            return Err(SweepError(format!(
                "case {} appears in more than one input: shards overlap",
                w[0].0
            )));
        }
    }
    let mut notes = vec![];
    let count: Option<usize> = id.as_ref().and_then(|(v, _)| v[4].parse().ok());
    if let Some(n) = count {
        if let Some(r) = rows.iter().find(|r| r.0 >= n) {
            return Err(SweepError(format!(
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
    let mut w =
        csv::Writer::from_path(out).map_err(|e| SweepError(format!("{}: {e}", out.display())))?;
    if let Some(h) = header {
        w.write_record(&h).map_err(|e| SweepError(e.to_string()))?;
    }
    for (_, r) in &rows {
        w.write_record(r).map_err(|e| SweepError(e.to_string()))?;
    }
    w.flush().map_err(|e| SweepError(e.to_string()))?;
    notes.push(format!(
        "merged {} cases from {} file(s) into {}",
        rows.len(),
        inputs.len(),
        out.display()
    ));
    Ok(notes)
}

/// Plots `y` against the first varied input, one curve per value of the second.
pub fn plot(
    points: &[(f64, String, f64)],
    x_label: &str,
    series_label: &str,
    y_label: &str,
    path: &Path,
) -> Result<(), SweepError> {
    use plotters::prelude::*;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    fn draw<DB: DrawingBackend>(
        root: DrawingArea<DB, plotters::coord::Shift>,
        points: &[(f64, String, f64)],
        xl: &str,
        sl: &str,
        yl: &str,
    ) -> Result<(), Box<dyn std::error::Error>>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let pts: Vec<_> = points
            .iter()
            .filter(|p| p.0.is_finite() && p.2.is_finite())
            .collect();
        let (x0, x1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.0), a.1.max(p.0))
        });
        let (y0, y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.2), a.1.max(p.2))
        });
        let pad = 0.05 * (y1 - y0).max(1e-9);
        let mut ch = ChartBuilder::on(&root)
            .caption(
                format!("{yl} against {xl}, one curve per {sl}"),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1.max(x0 + 1e-9), (y0 - pad)..(y1 + pad))?;
        ch.configure_mesh().x_desc(xl).y_desc(yl).draw()?;
        let mut series: Vec<String> = vec![];
        for p in &pts {
            if !series.contains(&p.1) {
                series.push(p.1.clone());
            }
        }
        for (k, s) in series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let mut line: Vec<(f64, f64)> = pts
                .iter()
                .filter(|p| &p.1 == s)
                .map(|p| (p.0, p.2))
                .collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            ch.draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))?
                .label(if s.is_empty() {
                    yl.to_string()
                } else {
                    format!("{sl} = {s}")
                })
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            ch.draw_series(
                line.into_iter()
                    .map(|(x, y)| Circle::new((x, y), 3, color.filled())),
            )?;
        }
        ch.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()?;
        root.present()?;
        Ok(())
    }
    let r = match ext.as_str() {
        "svg" => draw(
            SVGBackend::new(path, (1000, 700)).into_drawing_area(),
            points,
            x_label,
            series_label,
            y_label,
        ),
        "png" => draw(
            BitMapBackend::new(path, (1000, 700)).into_drawing_area(),
            points,
            x_label,
            series_label,
            y_label,
        ),
        _ => {
            return Err(SweepError(format!(
                "--plot {}: expected a .svg or .png file",
                path.display()
            )))
        }
    };
    r.map_err(|e| SweepError(format!("--plot {}: {e}", path.display())))
}

/// The job-array variables `--shard auto` reads.
pub const SHARD_ENV: [&str; 6] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
    "SLURM_ARRAY_TASK_COUNT",
    "JOB_COMPLETION_INDEX",
];

/// The slice `--shard SPEC` names, as (I, N), 1-based: `I/N`, or `auto` for the
/// scheduler's job-array environment (read through `env`): a Slurm array task
/// (`SLURM_ARRAY_TASK_ID` relative to `SLURM_ARRAY_TASK_MIN` in steps of
/// `SLURM_ARRAY_TASK_STEP`, of `SLURM_ARRAY_TASK_COUNT`) or a Kubernetes Indexed Job
/// (`JOB_COMPLETION_INDEX`, 0-based, of `shard_count`, which the pod is not told).
/// `shard_count` (`--shard-count`) is only taken with `auto`; with Slurm it must agree.
pub fn parse_shard(
    spec: &str,
    shard_count: Option<usize>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<(usize, usize), SweepError> {
    if spec.trim() != "auto" {
        if shard_count.is_some() {
            return Err(SweepError(format!(
                "--shard-count goes with --shard auto, not --shard {spec}"
            )));
        }
        let parse = || -> Option<(usize, usize)> {
            let (i, n) = spec.split_once('/')?;
            Some((i.trim().parse().ok()?, n.trim().parse().ok()?))
        };
        let (i, n) =
            parse().ok_or_else(|| SweepError(format!("--shard {spec}: expected I/N or auto")))?;
        if n == 0 || i == 0 || i > n {
            return Err(SweepError(format!(
                "--shard {spec}: I must be between 1 and N"
            )));
        }
        return Ok((i, n));
    }
    let read: Vec<(&str, Option<String>)> = SHARD_ENV.iter().map(|k| (*k, env(k))).collect();
    let said = || {
        read.iter()
            .map(|(k, v)| format!("{k}={}", v.as_deref().unwrap_or("(unset)")))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let fail = |why: String| SweepError(format!("--shard auto: {why} (read {})", said()));
    let get = |k: &str| read.iter().find(|r| r.0 == k).and_then(|r| r.1.clone());
    let int = |k: &str| -> Result<Option<i64>, SweepError> {
        match get(k) {
            None => Ok(None),
            Some(v) => v
                .trim()
                .parse::<i64>()
                .map(Some)
                .map_err(|_| fail(format!("{k}={v} is not a whole number"))),
        }
    };
    let slurm = get("SLURM_ARRAY_TASK_ID").is_some();
    let k8s = get("JOB_COMPLETION_INDEX").is_some();
    match (slurm, k8s) {
        (true, true) => Err(fail(
            "both a Slurm array task and a Kubernetes Indexed Job are described; unset one".into(),
        )),
        (false, false) => Err(fail(
            "no job-array environment: run it as a Slurm array task (sbatch --array) or a \
             Kubernetes Indexed Job (with --shard-count N), or give --shard I/N"
                .into(),
        )),
        (true, false) => {
            let id = int("SLURM_ARRAY_TASK_ID")?.expect("present");
            let (Some(min), Some(count)) =
                (int("SLURM_ARRAY_TASK_MIN")?, int("SLURM_ARRAY_TASK_COUNT")?)
            else {
                return Err(fail(
                    "SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT are needed with SLURM_ARRAY_TASK_ID"
                        .into(),
                ));
            };
            let step = int("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
            if count < 1 || step < 1 {
                return Err(fail("the task count and step must be at least 1".into()));
            }
            if let Some(max) = int("SLURM_ARRAY_TASK_MAX")? {
                // A list such as --array=1,2,7 has no index from its task id alone.
                if max != min + (count - 1) * step {
                    return Err(fail(
                        "the array is not an evenly spaced range (MIN + (COUNT-1) STEP != MAX): \
                         submit it as --array=A-B or A-B:S"
                            .into(),
                    ));
                }
            }
            let off = id - min;
            if off < 0 || off % step != 0 || off / step >= count {
                return Err(fail(format!(
                    "task {id} is not one of the {count} tasks from {min} in steps of {step}"
                )));
            }
            let (i, n) = ((off / step) as usize + 1, count as usize);
            if let Some(c) = shard_count.filter(|c| *c != n) {
                return Err(fail(format!(
                    "--shard-count {c} disagrees with SLURM_ARRAY_TASK_COUNT={n}"
                )));
            }
            Ok((i, n))
        }
        (false, true) => {
            let idx = int("JOB_COMPLETION_INDEX")?.expect("present");
            let Some(n) = shard_count else {
                return Err(fail(
                    "a Kubernetes Indexed Job does not tell the pod its completion count: give \
                     --shard-count N (the Job's spec.completions)"
                        .into(),
                ));
            };
            if n == 0 || idx < 0 || idx as usize >= n {
                return Err(fail(format!(
                    "JOB_COMPLETION_INDEX={idx} is outside 0..{n} (--shard-count {n})"
                )));
            }
            Ok((idx as usize + 1, n))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env_of<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| vars.iter().find(|v| v.0 == k).map(|v| v.1.to_string())
    }

    fn slurm<'a>(
        id: &'a str,
        min: &'a str,
        max: &'a str,
        step: &'a str,
        count: &'a str,
    ) -> [(&'a str, &'a str); 5] {
        [
            ("SLURM_ARRAY_TASK_ID", id),
            ("SLURM_ARRAY_TASK_MIN", min),
            ("SLURM_ARRAY_TASK_MAX", max),
            ("SLURM_ARRAY_TASK_STEP", step),
            ("SLURM_ARRAY_TASK_COUNT", count),
        ]
    }

    #[test]
    fn explicit_shards_are_checked() {
        let none = env_of(&[]);
        assert_eq!(parse_shard("3/8", None, &none).unwrap(), (3, 8));
        assert!(parse_shard("0/8", None, &none).is_err());
        assert!(parse_shard("9/8", None, &none).is_err());
        assert!(parse_shard("x", None, &none).is_err());
        assert!(parse_shard("3/8", Some(8), &none)
            .unwrap_err()
            .0
            .contains("--shard-count"));
    }

    #[test]
    fn a_slurm_array_task_is_its_position_in_the_array() {
        // --array=1-50: task 1 is the first shard.
        let v = slurm("1", "1", "50", "1", "50");
        assert_eq!(parse_shard("auto", None, &env_of(&v)).unwrap(), (1, 50));
        // --array=0-9: ids from 0.
        let v = slurm("9", "0", "9", "1", "10");
        assert_eq!(parse_shard("auto", None, &env_of(&v)).unwrap(), (10, 10));
        // --array=3-9:3 is tasks 3, 6, 9 (as Slurm 22.05 sets them).
        let v = slurm("6", "3", "9", "3", "3");
        assert_eq!(parse_shard("auto", None, &env_of(&v)).unwrap(), (2, 3));
        assert_eq!(parse_shard("auto", Some(3), &env_of(&v)).unwrap(), (2, 3));
    }

    #[test]
    fn inconsistent_slurm_values_name_the_variables() {
        for (v, word) in [
            // --array=1,2,7: a list, not a range.
            (slurm("7", "1", "7", "1", "3"), "evenly spaced"),
            (slurm("12", "1", "10", "1", "10"), "not one of"),
            (slurm("4", "3", "9", "3", "3"), "not one of"),
            (slurm("x", "1", "10", "1", "10"), "whole number"),
            (slurm("1", "1", "0", "1", "0"), "at least 1"),
        ] {
            let e = parse_shard("auto", None, &env_of(&v)).unwrap_err().0;
            assert!(e.contains(word), "{e}");
            assert!(e.contains("SLURM_ARRAY_TASK_ID="), "{e}");
        }
        let v = slurm("2", "1", "4", "1", "4");
        let e = parse_shard("auto", Some(5), &env_of(&v)).unwrap_err().0;
        assert!(e.contains("disagrees"), "{e}");
        let e = parse_shard("auto", None, &env_of(&[("SLURM_ARRAY_TASK_ID", "1")]))
            .unwrap_err()
            .0;
        assert!(e.contains("SLURM_ARRAY_TASK_MIN"), "{e}");
    }

    #[test]
    fn a_kubernetes_indexed_job_needs_its_count() {
        let v = [("JOB_COMPLETION_INDEX", "0")];
        assert_eq!(parse_shard("auto", Some(4), &env_of(&v)).unwrap(), (1, 4));
        let v = [("JOB_COMPLETION_INDEX", "3")];
        assert_eq!(parse_shard("auto", Some(4), &env_of(&v)).unwrap(), (4, 4));
        assert!(parse_shard("auto", None, &env_of(&v))
            .unwrap_err()
            .0
            .contains("--shard-count"));
        assert!(parse_shard("auto", Some(3), &env_of(&v))
            .unwrap_err()
            .0
            .contains("outside"));
    }

    #[test]
    fn no_or_two_schedulers_is_an_error_saying_what_was_read() {
        let e = parse_shard("auto", None, &env_of(&[])).unwrap_err().0;
        assert!(
            e.contains("no job-array environment") && e.contains("JOB_COMPLETION_INDEX=(unset)"),
            "{e}"
        );
        let v = [("JOB_COMPLETION_INDEX", "0"), ("SLURM_ARRAY_TASK_ID", "1")];
        let e = parse_shard("auto", Some(2), &env_of(&v)).unwrap_err().0;
        assert!(e.contains("both"), "{e}");
    }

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
        assert_ne!(a.cases_sha256, b.cases_sha256);
        assert_eq!(a.input_sha256, b.input_sha256);
        let mut src2 = src.clone();
        src2.overrides.push("y=2".into());
        let c = SweepId::new(&src2, &Cases::factorial(vec![axis("0 s,1 s")]));
        assert_ne!(a.overrides_sha256, c.overrides_sha256);
        let m1 = SweepId::new(&src, &Cases::monte_carlo(5, 1, vec![]));
        let m2 = SweepId::new(&src, &Cases::monte_carlo(5, 2, vec![]));
        assert_eq!(m1.cases_sha256, m2.cases_sha256);
        assert_ne!(m1.seed, m2.seed);
    }
}
