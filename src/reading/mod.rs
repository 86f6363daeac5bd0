//! Reading recordings back: complete files, and files cut short by a killed run or a
//! full disk, or damaged (read up to the last sound record, saying where and what is
//! missing), with every length the file declares checked against what it can hold.

pub mod fields;
mod scan;

pub use scan::{parse as parse_record, Framed, Records, MAX_CHUNK_BYTES};

use crate::recording::{EVENTS_TOPIC, RUN_METADATA, SUMMARY_METADATA};
use prost::Message;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

/// A channel of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    pub topic: String,
    pub schema: String,
    pub encoding: String,
}

/// One message as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct RawMessage {
    pub channel: u16,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

/// Everything readable in an MCAP file.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub channels: BTreeMap<u16, ChannelInfo>,
    pub schemas: BTreeMap<u16, (String, Vec<u8>)>,
    pub messages: Vec<RawMessage>,
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    pub attachments: Vec<(String, String, Vec<u8>)>,
    /// True when the file ends with its summary and footer (the writer finished).
    pub complete: bool,
    /// Why reading stopped early, if it did.
    pub problem: Option<String>,
    pub bytes: usize,
}

/// The file is not an MCAP recording at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path}: cannot read the file")]
    Io {
        path: String,
        #[source]
        err: std::io::Error,
    },
    #[error("{path}: not an MCAP file ({why})")]
    NotMcap { path: String, why: String },
}

impl crate::error::HasKind for ReadError {
    fn kind(&self) -> crate::error::Kind {
        match self {
            // A file that is there but is not a recording is the wrong input.
            ReadError::NotMcap { .. } => crate::error::Kind::Input,
            ReadError::Io { .. } => crate::error::Kind::Failed,
        }
    }
}

impl Recording {
    /// Reads a recording, tolerating a truncated tail.
    pub fn read(path: &Path) -> Result<Recording, ReadError> {
        let bytes = std::fs::read(path).map_err(|err| ReadError::Io {
            path: path.display().to_string(),
            err,
        })?;
        Recording::from_bytes(&bytes).map_err(|why| ReadError::NotMcap {
            path: path.display().to_string(),
            why,
        })
    }

    /// Reads a recording from memory; `Err` only when it is not MCAP at all (no magic, or
    /// no header record after it). A damaged or cut file is read up to its first
    /// malformed record, and `problem` names that record's byte offset and what is wrong.
    pub fn from_bytes(bytes: &[u8]) -> Result<Recording, String> {
        scan::scan(bytes)
    }

    /// The id of the channel on `topic`.
    pub fn channel_id(&self, topic: &str) -> Option<u16> {
        self.channels
            .iter()
            .find(|(_, c)| c.topic == topic)
            .map(|(id, _)| *id)
    }

    /// Messages on `topic`, in file order.
    pub fn on_topic<'a>(&'a self, topic: &str) -> impl Iterator<Item = &'a RawMessage> + 'a {
        let id = self.channel_id(topic);
        self.messages.iter().filter(move |m| Some(m.channel) == id)
    }

    /// Decodes every message on `topic` as `M`.
    pub fn decode<M: Message + Default>(&self, topic: &str) -> Vec<M> {
        self.on_topic(topic)
            .filter_map(|m| M::decode(m.data.as_slice()).ok())
            .collect()
    }

    /// A metadata record by name.
    pub fn metadata(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, m)| m)
    }
}

/// The report of `chutesim inspect`.
/// A comparison file's contents (`replay compare --out`): what it compared and how
/// they agreed.
fn comparison(o: &mut String, meta: &std::collections::BTreeMap<String, String>) {
    let Some(j) = meta
        .get("report_json")
        .and_then(|j| serde_json::from_str::<serde_json::Value>(j).ok())
    else {
        let _ = writeln!(
            o,
            "\na comparison written by `replay compare --out` (its report does not read)"
        );
        return;
    };
    let s = |v: &serde_json::Value| v.as_str().map_or(v.to_string(), String::from);
    let _ = writeln!(
        o,
        "\na comparison written by `replay compare --out` (not a run: its messages are the two aligned curves)\n  recording              {}\n  log                    {}\n  signal                 {} ({})",
        s(&j["options"]["recording"]),
        s(&j["options"]["log"]),
        s(&j["signal"]),
        s(&j["unit"])
    );
    let a = &j["alignment"];
    let m = &j["metrics"];
    let _ = writeln!(
        o,
        "  offset                 {} s ({}), correlation {}\n  NRMSE                  {}\n  ISO/TS 18571 R         {} ({})",
        a["offset_s"], s(&a["method"]), a["correlation"], m["nrmse"], m["iso18571"]["R"], s(&m["iso18571"]["grade"])
    );
    if let Some(p) = j["peaks"].as_array() {
        for p in p {
            let _ = writeln!(
                o,
                "  peak {:<17} run {} at {} s, log {} at {} s",
                s(&p["phase"]),
                p["run_peak"],
                p["run_peak_t_s"],
                p["measured"],
                p["measured_t_s"]
            );
        }
    }
}

pub fn inspect(
    path: &Path,
    all_events: bool,
    sys: crate::units::System,
) -> Result<String, ReadError> {
    Ok(describe_with(
        path,
        &Recording::read(path)?,
        all_events,
        sys,
    ))
}

/// The report of `chutesim inspect` on a recording read from `path` (the integrator's
/// switches as one line).
pub fn describe(path: &Path, r: &Recording) -> String {
    describe_with(path, r, false, crate::units::System::Si)
}

/// The integrator's switches in one line: how many, and the time in each method (the
/// automatic method starts on Dormand-Prince; each switch names the method it goes to),
/// over the recording's span `t_min..t_max` (ns).
fn switch_line(switches: &[&crate::foxglove::Log], t_min: u64, t_max: u64) -> String {
    let secs = |e: &crate::foxglove::Log| {
        e.timestamp
            .map_or(0.0, |t| t.seconds as f64 + t.nanos as f64 * 1e-9)
    };
    let end = t_max as f64 * 1e-9;
    let mut time: Vec<(String, f64)> = vec![];
    let mut add = |m: &str, dt: f64| match time.iter_mut().find(|x| x.0 == m) {
        Some(x) => x.1 += dt,
        None => time.push((m.to_string(), dt)),
    };
    let (mut method, mut from) = ("dopri5".to_string(), t_min as f64 * 1e-9);
    for e in switches {
        let to = e
            .message
            .split(" to ")
            .nth(1)
            .and_then(|x| x.split(':').next())
            .unwrap_or("?")
            .trim()
            .to_string();
        add(&method, secs(e) - from);
        (method, from) = (to, secs(e));
    }
    add(&method, end - from);
    format!(
        "  integrator: {} switch(es); time in each method: {} (--all-events lists them)",
        switches.len(),
        time.iter()
            .map(|(m, t)| format!("{m} {t:.6} s"))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// `describe`, every event listed when `all_events`, the loads in `sys`'s unit.
pub fn describe_with(
    path: &Path,
    r: &Recording,
    all_events: bool,
    sys: crate::units::System,
) -> String {
    let force = sys.unit(crate::units::Dim::FORCE);
    let load = |n: f64| format!("{} {}", crate::units::rounded(force.of(n), 4), force.symbol);
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{}: {} bytes, {}",
        path.display(),
        r.bytes,
        if r.complete { "complete" } else { "INCOMPLETE" }
    );
    if let Some(p) = &r.problem {
        let _ = writeln!(o, "  {p}; what follows is what could be read");
    }
    if let Some(m) = r.metadata(RUN_METADATA) {
        let _ = writeln!(o, "\nrun");
        for k in [
            "program",
            "version",
            "git_commit",
            "input_file",
            "input_sha256",
            "command_line",
            "overrides",
            "wall_clock_start_utc",
        ] {
            if let Some(v) = m.get(k).filter(|v| !v.is_empty()) {
                let _ = writeln!(o, "  {k:<22} {}", v.replace('\n', "; "));
            }
        }
        // The run's labels (`simulate --tag`).
        for (k, v) in m.iter().filter(|(k, _)| k.starts_with("tag.")) {
            let _ = writeln!(o, "  {k:<22} {v}");
        }
    } else if let Some(c) = r.metadata("replay.compare") {
        comparison(&mut o, c);
    } else {
        let _ = writeln!(
            o,
            "\nno run metadata (not written by chutesim, or cut before it)"
        );
    }
    for (name, media, data) in &r.attachments {
        let _ = writeln!(o, "  attachment {name} ({media}, {} bytes)", data.len());
    }
    let _ = writeln!(
        o,
        "\n{:<16} {:<26} {:>9} {:>12} {:>12}",
        "topic", "schema", "messages", "first (s)", "last (s)"
    );
    let mut t_min = u64::MAX;
    let mut t_max = 0;
    for (id, c) in &r.channels {
        let times: Vec<u64> = r
            .messages
            .iter()
            .filter(|m| m.channel == *id)
            .map(|m| m.log_time_ns)
            .collect();
        let (a, b) = (times.first().copied(), times.last().copied());
        if let (Some(a), Some(b)) = (a, b) {
            t_min = t_min.min(a);
            t_max = t_max.max(b);
        }
        let f = |x: Option<u64>| x.map_or("-".to_string(), |v| format!("{:.6}", v as f64 * 1e-9));
        let _ = writeln!(
            o,
            "{:<16} {:<26} {:>9} {:>12} {:>12}",
            c.topic,
            c.schema,
            times.len(),
            f(a),
            f(b)
        );
    }
    if t_min <= t_max {
        let _ = writeln!(
            o,
            "time span: {:.6} s to {:.6} s",
            t_min as f64 * 1e-9,
            t_max as f64 * 1e-9
        );
    }
    let mut events: Vec<crate::foxglove::Log> = r.decode(EVENTS_TOPIC);
    // In time order (a peak is written when its window closes, after later events).
    let at = |e: &crate::foxglove::Log| {
        e.timestamp
            .map_or(0, |t| t.seconds * 1_000_000_000 + t.nanos as i64)
    };
    events.sort_by_key(|e| at(e));
    let secs = |e: &crate::foxglove::Log| {
        e.timestamp
            .map_or(0.0, |t| t.seconds as f64 + t.nanos as f64 * 1e-9)
    };
    let switches: Vec<&crate::foxglove::Log> = events
        .iter()
        .filter(|e| e.name == "integrator_switch")
        .collect();
    let shown: Vec<&crate::foxglove::Log> = events
        .iter()
        .filter(|e| all_events || e.name != "integrator_switch")
        .collect();
    let _ = writeln!(o, "\nevents ({})", events.len());
    for e in &shown {
        let _ = writeln!(o, "  {:>11.6}  {}", secs(e), e.message);
    }
    if !all_events && !switches.is_empty() {
        let _ = writeln!(o, "{}", switch_line(&switches, t_min, t_max));
    }
    let derived: Vec<crate::pb::Derived> = r.decode("/derived");
    if let Some(pk) = derived
        .iter()
        .max_by(|a, b| a.parachute_load_n.total_cmp(&b.parachute_load_n))
    {
        let acc = derived
            .iter()
            .max_by(|a, b| a.deceleration_g.total_cmp(&b.deceleration_g))
            .unwrap_or(pk);
        let _ = writeln!(
            o,
            "\npeaks\n  parachute load {} at {:.6} s\n  forebody deceleration {:.2} g at {:.6} s",
            load(pk.parachute_load_n),
            pk.t_s,
            acc.deceleration_g,
            acc.t_s
        );
    }
    match r.metadata(SUMMARY_METADATA) {
        Some(m) => {
            if let Some(s) = m
                .get("summary_json")
                .and_then(|j| serde_json::from_str::<serde_json::Value>(j).ok())
            {
                let _ = writeln!(o, "\nsummary: status {}, {}", s["status"], s["end_reason"]);
                if let Some(st) = s["stages"].as_array() {
                    if let Some(sn) = s["snatch"].as_object() {
                        let _ = writeln!(
                            o,
                            "  snatch          {:>14} at {:.6} s",
                            load(sn["peak_load_n"].as_f64().unwrap_or(f64::NAN)),
                            sn["t_s"].as_f64().unwrap_or(f64::NAN)
                        );
                    }
                    for x in st {
                        let _ = writeln!(
                            o,
                            "  {:<15} {:>14} at {:.6} s",
                            x["label"].as_str().unwrap_or(""),
                            load(x["peak_load_n"].as_f64().unwrap_or(f64::NAN)),
                            x["t_s"].as_f64().unwrap_or(f64::NAN)
                        );
                    }
                }
            }
        }
        None => {
            let _ = writeln!(o, "\nmissing: the run summary (written when the run ends)");
        }
    }
    if !r.complete {
        let _ = writeln!(
            o,
            "missing: what follows the cut or the damage; message counts above are what could be read"
        );
    }
    o
}
