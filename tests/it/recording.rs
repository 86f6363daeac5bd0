//! The MCAP archive, read back through the `mcap` crate's own reader: one message per
//! accepted step on every per-step topic, strictly increasing times, values equal to the
//! in-memory record, metadata and attachment, re-runs from the file, truncated and
//! killed files (the checks with independent readers are in `recording_interop`).

use chutesim::config;
use chutesim::pb;
use chutesim::record::{Fanout, MemoryRecorder, Recorder};
use chutesim::recording::{McapRecorder, RecordOptions, RunInfo, RUN_METADATA, STEP_TOPICS};
use chutesim::scene::SceneSpec;
use chutesim::sim;
use prost::Message;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common;
use common::bin;

pub(crate) fn tmp(name: &str) -> PathBuf {
    common::tmp("rec", name)
}

/// Records the 23-ft run into `path` and in memory at once.
pub(crate) fn record_both(path: &Path, sets: &[&str]) -> (MemoryRecorder, sim::Summary) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (src, p) = config::load(Path::new("configs/23ft-ribbon.toml"), &sets).unwrap();
    let info = RunInfo {
        input_file: "configs/23ft-ribbon.toml".into(),
        input_text: src.text.clone(),
        resolved_toml: src.resolved_toml(),
        ..Default::default()
    };
    let mut mcap = McapRecorder::create(
        path,
        true,
        RecordOptions::default(),
        &info,
        SceneSpec::new(&p),
    )
    .unwrap();
    let mut mem = MemoryRecorder::default();
    let out = {
        let mut fan = Fanout {
            sinks: vec![&mut mcap as &mut dyn Recorder, &mut mem],
        };
        sim::run(&p, &mut fan, None)
    };
    assert!(out.error.is_none(), "{:?}", out.error);
    (mem, out.summary)
}

/// All messages through the `mcap` crate's reader: topic -> [(log_time, bytes)].
pub(crate) fn by_topic(bytes: &[u8]) -> BTreeMap<String, Vec<(u64, Vec<u8>)>> {
    let mut m: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    for msg in mcap::MessageStream::new(bytes).unwrap() {
        let msg = msg.unwrap();
        m.entry(msg.channel.topic.clone())
            .or_default()
            .push((msg.log_time, msg.data.into_owned()));
    }
    m
}

#[test]
fn every_step_round_trips_through_the_mcap_reader() {
    let path = tmp("roundtrip.mcap");
    let (mem, summary) = record_both(&path, &[]);
    let bytes = std::fs::read(&path).unwrap();
    let topics = by_topic(&bytes);
    let n = mem.steps.len();
    // One record per accepted step, and one more after each velocity jump (the state
    // after it, at the same time, with the impulse).
    let jumps = mem
        .steps
        .iter()
        .filter(|o| {
            o.forces.skirt_radial_impulse_n_s != 0.0 || o.forces.canopy_radial_impulse_n_s != 0.0
        })
        .count();
    assert_eq!(n as u64, summary.steps + jumps as u64);
    for (topic, schema) in STEP_TOPICS {
        let msgs = &topics[topic];
        assert_eq!(msgs.len(), n, "{topic}: one message per recorded step");
        // (The writer keeps log times strictly increasing: the record after a jump is
        // 1 ns after the one before it.)
        assert!(
            msgs.windows(2).all(|w| w[1].0 > w[0].0),
            "{topic}: times strictly increase"
        );
        // Schema and encoding as Foxglove and Rerun expect them.
        let s = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| m.unwrap())
            .find(|m| m.channel.topic == topic)
            .unwrap();
        let sch = s.channel.schema.as_ref().unwrap();
        assert_eq!(
            (
                sch.name.as_str(),
                sch.encoding.as_str(),
                s.channel.message_encoding.as_str()
            ),
            (schema, "protobuf", "protobuf")
        );
    }
    for (i, o) in mem.steps.iter().enumerate() {
        let t = (o.state.t_s * 1e9).round() as u64;
        assert!(topics["/state"][i].0.abs_diff(t) <= 1);
        assert_eq!(
            chutesim::records::State::from(
                &pb::State::decode(topics["/state"][i].1.as_slice()).unwrap()
            ),
            o.state
        );
        assert_eq!(
            chutesim::records::Forces::from(
                &pb::Forces::decode(topics["/forces"][i].1.as_slice()).unwrap()
            ),
            o.forces
        );
        assert_eq!(
            chutesim::records::Coefficients::from(
                &pb::Coefficients::decode(topics["/coefficients"][i].1.as_slice()).unwrap()
            ),
            o.coef
        );
        assert_eq!(
            chutesim::records::Geometry::from(
                &pb::Geometry::decode(topics["/geometry"][i].1.as_slice()).unwrap()
            ),
            o.geom
        );
        assert_eq!(
            chutesim::records::Derived::from(
                &pb::Derived::decode(topics["/derived"][i].1.as_slice()).unwrap()
            ),
            o.derived
        );
        assert_eq!(
            chutesim::records::Diagnostics::from(
                &pb::Diagnostics::decode(topics["/integrator"][i].1.as_slice()).unwrap()
            ),
            mem.diagnostics[i]
        );
    }
    // Events as foxglove.Log, one per event.
    assert_eq!(topics["/events"].len(), mem.events.len());
    let log = chutesim::foxglove::Log::decode(topics["/events"][0].1.as_slice()).unwrap();
    assert!(log.message.starts_with("first_motion"));
    // The 3D view at a decimated rate.
    let scenes = topics["/scene"].len();
    assert!(scenes > 50 && scenes < n / 10, "{scenes}");
    // Summary section, metadata and the input attachment.
    let s = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(
        s.stats.unwrap().message_count as usize,
        6 * n + mem.events.len() + scenes
    );
    let rec = chutesim::reading::Recording::from_bytes(&bytes).unwrap();
    assert!(rec.complete);
    let meta = rec.metadata(RUN_METADATA).unwrap();
    for k in [
        "version",
        "git_commit",
        "command_line",
        "input_file",
        "input_sha256",
        "resolved_input_toml",
        "params_json",
        "wall_clock_start_utc",
    ] {
        assert!(meta.contains_key(k), "metadata {k}");
    }
    let original = std::fs::read("configs/23ft-ribbon.toml").unwrap();
    assert!(rec
        .attachments
        .iter()
        .any(|a| a.0 == "23ft-ribbon.toml" && a.2 == original));
    use sha2::Digest;
    let hex: String = sha2::Sha256::digest(&original)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(meta["input_sha256"], hex);
}

#[test]
fn a_recording_re_runs_to_identical_results() {
    let first = tmp("first.mcap");
    let o = bin()
        .args(["simulate", "configs/23ft-ribbon.toml", "--json", "-o"])
        .arg(&first)
        .args([
            "--set",
            "bag.response_time=0.011 s",
            "--set",
            "reefing.stage[0].cut_time=1.5 s",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let second = tmp("second.mcap");
    let o2 = bin()
        .args(["simulate", "--json", "--from"])
        .arg(&first)
        .arg("-o")
        .arg(&second)
        .output()
        .unwrap();
    assert!(
        o2.status.success(),
        "{}",
        String::from_utf8_lossy(&o2.stderr)
    );
    let a: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let b: serde_json::Value = serde_json::from_slice(&o2.stdout).unwrap();
    assert_eq!(a["events"], b["events"]);
    assert_eq!(a["stages"], b["stages"]);
    assert_eq!(a["snatch"], b["snatch"]);
    assert_eq!(a["steps"], b["steps"]);
    // And the per-step data is identical byte for byte.
    let (ta, tb) = (
        by_topic(&std::fs::read(&first).unwrap()),
        by_topic(&std::fs::read(&second).unwrap()),
    );
    for (topic, _) in STEP_TOPICS {
        assert_eq!(ta[topic], tb[topic], "{topic}");
    }
    // `chutesim diff` says the same: every message identical, the inputs the same.
    let d = bin()
        .arg("diff")
        .arg(&first)
        .arg(&second)
        .arg("--fail-on-difference")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&d.stdout);
    assert_eq!(d.status.code(), Some(0), "{text}");
    assert!(
        text.starts_with("identical: every message") && text.contains("inputs: the same"),
        "{text}"
    );
}

#[test]
fn a_truncated_recording_reads_up_to_the_cut() {
    let path = tmp("cut.mcap");
    record_both(&path, &[]);
    let bytes = std::fs::read(&path).unwrap();
    let full = by_topic(&bytes);
    let mut last = 0;
    for frac in [0.1, 0.35, 0.6, 0.9, 0.999] {
        let cut = &bytes[..(bytes.len() as f64 * frac) as usize];
        let rec = chutesim::reading::Recording::from_bytes(cut).unwrap();
        assert!(!rec.complete && rec.problem.is_some());
        let states: Vec<_> = rec
            .on_topic("/state")
            .map(|m| (m.log_time_ns, m.data.clone()))
            .collect();
        // What is read is exactly the start of the full record, and grows with the cut.
        assert!(!states.is_empty(), "cut at {frac}");
        assert_eq!(states[..], full["/state"][..states.len()]);
        assert!(states.len() >= last);
        last = states.len();
        // inspect says it is incomplete and still reports.
        let f = tmp(&format!("cut-{frac}.mcap"));
        std::fs::write(&f, cut).unwrap();
        let o = bin().arg("inspect").arg(&f).output().unwrap();
        assert!(o.status.success());
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(
            text.contains("INCOMPLETE") && text.contains("missing:") && text.contains("/state"),
            "{text}"
        );
    }
    assert!(last > full["/state"].len() * 8 / 10);
}

/// Starts a long run recording into `path` and returns once `min_bytes` reached the file.
fn long_run(path: &Path, min_bytes: u64) -> std::process::Child {
    let child = bin()
        .args(["simulate", "configs/23ft-ribbon.toml", "--force"])
        .args(common::LONG_RUN)
        .arg("-o")
        .arg(path)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    common::wait_for_size(path, min_bytes, std::time::Duration::from_secs(60));
    child
}

#[test]
fn a_killed_run_leaves_a_readable_file() {
    let path = tmp("killed.mcap");
    // Wait until a few flushes have reached the file, then SIGKILL.
    let mut child = long_run(&path, 3_000_000);
    child.kill().unwrap();
    child.wait().unwrap();
    let rec = chutesim::reading::Recording::read(&path).unwrap();
    assert!(!rec.complete);
    let states: Vec<pb::State> = rec.decode("/state");
    assert!(states.len() > 1000, "{}", states.len());
    // Simulated time never goes back (a velocity jump records the state after it at the
    // same time); the log times, one per message, strictly increase.
    assert!(states.windows(2).all(|w| w[1].t_s >= w[0].t_s));
    let log: Vec<u64> = rec.on_topic("/state").map(|m| m.log_time_ns).collect();
    assert_eq!(log.len(), states.len());
    assert!(log.windows(2).all(|w| w[1] > w[0]));
    assert!(rec.metadata(RUN_METADATA).is_some());
}

#[test]
fn sigterm_finishes_the_recording() {
    let path = tmp("term.mcap");
    let mut child = long_run(&path, 2_000_000);
    Command::new("kill")
        .arg("-TERM")
        .arg(child.id().to_string())
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    let rec = chutesim::reading::Recording::read(&path).unwrap();
    assert!(rec.complete, "{:?}", rec.problem);
    let logs: Vec<chutesim::foxglove::Log> = rec.decode("/events");
    assert!(logs.last().unwrap().message.contains("interrupted"));
}

#[test]
fn a_failed_run_finishes_its_file_with_the_reason() {
    let path = tmp("failed.mcap");
    let o = bin()
        .args(["simulate", "configs/23ft-ribbon.toml", "--force"])
        .args(common::FAILING_RUN)
        .arg("-o")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let rec = chutesim::reading::Recording::read(&path).unwrap();
    assert!(rec.complete);
    let logs: Vec<chutesim::foxglove::Log> = rec.decode("/events");
    let last = logs.last().unwrap();
    assert!(
        last.message.starts_with("end: error")
            && last.level == chutesim::foxglove::log::Level::Error as i32,
        "{}",
        last.message
    );
}

#[test]
fn existing_files_unwritable_paths_and_no_record_are_handled() {
    let path = tmp("exists.mcap");
    std::fs::write(&path, b"keep me").unwrap();
    let o = bin()
        .args(["simulate", "configs/23ft-ribbon.toml", "-o"])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert_eq!(std::fs::read(&path).unwrap(), b"keep me");
    let o = bin()
        .args([
            "simulate",
            "configs/23ft-ribbon.toml",
            "-o",
            "/proc/chutesim/x.mcap",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/proc/chutesim"));
    // --no-record prints the same summary as a recorded run.
    let a = bin()
        .args([
            "simulate",
            "configs/23ft-ribbon.toml",
            "--json",
            "--no-record",
        ])
        .output()
        .unwrap();
    let f = tmp("same.mcap");
    let b = bin()
        .args([
            "simulate",
            "configs/23ft-ribbon.toml",
            "--json",
            "--force",
            "-o",
        ])
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(a.stdout, b.stdout);
    // Not an MCAP file: a clear error.
    let o = bin()
        .args(["inspect", "configs/23ft-ribbon.toml"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not an MCAP file"));
}

#[test]
fn compression_choices_all_read_back() {
    let mut states = vec![];
    for (c, level) in [
        ("zstd", None),
        ("zstd", Some("3")),
        ("zstd", Some("-100")),
        ("lz4", None),
        ("lz4", Some("9")),
        ("none", None),
    ] {
        let f = tmp(&format!("c-{c}-{}.mcap", level.unwrap_or("default")));
        let mut cmd = bin();
        cmd.args([
            "simulate",
            "configs/23ft-ribbon.toml",
            "--force",
            "--set",
            "simulation.end_time=0.3 s",
            "--compression",
            c,
        ]);
        if let Some(l) = level {
            cmd.arg(format!("--compression-level={l}"));
        }
        let o = cmd.arg("-o").arg(&f).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&f).unwrap();
        let rec = chutesim::reading::Recording::from_bytes(&bytes).unwrap();
        assert!(rec.complete);
        let s = mcap::Summary::read(&bytes).unwrap().unwrap();
        let name = if c == "none" { "" } else { c };
        assert!(s.chunk_indexes.iter().all(|ci| ci.compression == name));
        states.push(by_topic(&bytes).remove("/state").unwrap());
    }
    // The same messages whatever the compression.
    assert!(states.len() == 6 && states[0].len() > 100);
    assert!(states.iter().all(|s| *s == states[0]));
}

#[test]
fn compression_flags_without_a_recording_are_refused() {
    for flags in [
        &["--compression", "lz4"][..],
        &["--compression-level", "-5"],
    ] {
        let o = bin()
            .args(["simulate", "configs/23ft-ribbon.toml", "--no-record"])
            .args(flags)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {err}");
        assert!(err.contains("--no-record"), "{err}");
    }
}

#[test]
fn a_compression_level_out_of_range_is_refused() {
    for (c, level, says) in [
        ("zstd", "23", "zstd levels run from -100"),
        ("zstd", "-101", "zstd levels run from -100"),
        ("lz4", "-1", "lz4 levels run from 0"),
        ("lz4", "13", "lz4 levels run from 0"),
        ("none", "1", "uncompressed chunks take no level"),
    ] {
        let f = tmp(&format!("refused-{c}{level}.mcap"));
        let o = bin()
            .args(["simulate", "configs/23ft-ribbon.toml", "--compression", c])
            .arg(format!("--compression-level={level}"))
            .arg("-o")
            .arg(&f)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("--compression-level") && err.contains(says),
            "{err}"
        );
        assert!(!f.exists(), "nothing written");
    }
}

#[test]
fn a_run_written_in_its_own_thread_or_on_a_writer_thread_records_the_same() {
    let (src, p) = config::load(Path::new("configs/23ft-ribbon.toml"), &[]).unwrap();
    let info = RunInfo {
        input_file: "configs/23ft-ribbon.toml".into(),
        input_text: src.text.clone(),
        ..Default::default()
    };
    let mut files = vec![];
    for writer_thread in [true, false] {
        let path = tmp(&format!("thread-{writer_thread}.mcap"));
        let opts = RecordOptions {
            writer_thread,
            ..Default::default()
        };
        let mut rec = McapRecorder::create(&path, true, opts, &info, SceneSpec::new(&p)).unwrap();
        let out = sim::run(&p, &mut rec, None);
        assert!(out.error.is_none());
        let steps = rec.stats().unwrap().steps as usize;
        files.push(std::fs::read(&path).unwrap());
        assert_eq!(by_topic(files.last().unwrap())["/state"].len(), steps);
    }
    // Every message on every topic, the metadata and the attachment alike.
    let (a, b) = (by_topic(&files[0]), by_topic(&files[1]));
    assert_eq!(a.len(), STEP_TOPICS.len() + 2);
    assert_eq!(a, b);
    let meta = |f: &[u8]| {
        let r = chutesim::reading::Recording::from_bytes(f).unwrap();
        assert!(r.complete);
        (r.metadata.clone(), r.attachments.clone())
    };
    assert_eq!(meta(&files[0]), meta(&files[1]));
}
