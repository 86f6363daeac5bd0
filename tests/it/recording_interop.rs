//! The MCAP archive read by independent readers (ignored by default; `.ci/run` installs
//! the tools and runs them): Python's `mcap` with protobuf decoding, Foxglove's
//! TypeScript `@mcap/core`, and `rerun mcap convert`.

use crate::common::{bin, text};
use crate::recording::{by_topic, record_both, tmp};
use chutesim::recording::RUN_METADATA;
use std::path::PathBuf;
use std::process::Command;

/// Interop: Python `mcap` with protobuf decoding reads and decodes every channel
/// (`.ci/run` installs mcap and mcap-protobuf-support).
#[test]
#[ignore]
fn interop_python_mcap_decodes_every_channel() {
    let f = tmp("py.mcap");
    record_both(&f, &["simulation.end_time=0.5 s"]);
    let script = r#"
import sys
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
counts = {}
with open(sys.argv[1], "rb") as fh:
    reader = make_reader(fh, decoder_factories=[DecoderFactory()])
    for schema, channel, message, proto in reader.iter_decoded_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.topic == "/derived":
            assert proto.total_mass_kg > 0
        if channel.topic == "/scene":
            assert len(proto.entities) >= 3
for k in sorted(counts):
    print(k, counts[k])
"#;
    let o = Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(&f)
        .output()
        .expect("python3");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    for t in [
        "/state",
        "/forces",
        "/coefficients",
        "/geometry",
        "/derived",
        "/integrator",
        "/events",
        "/scene",
    ] {
        assert!(out.contains(t), "{t} not decoded: {out}");
    }
}

/// Interop: Foxglove's own MCAP library (TypeScript `@mcap/core`, what the Foxglove
/// app reads files with) opens each compression's file through its summary and reads
/// every record with the chunk CRCs checked. `.ci/run` installs the pinned packages
/// into `target/ci-node` (or `CHUTESIM_FOXGLOVE_NODE` names such a folder).
#[test]
#[ignore]
fn interop_foxglove_reader_reads_every_record() {
    let dir = std::env::var("CHUTESIM_FOXGLOVE_NODE")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from("target/ci-node"));
    assert!(
        dir.join("node_modules/@mcap/core").is_dir(),
        "{}: no @mcap/core (.ci/run installs it)",
        dir.display()
    );
    // The script beside its packages, so that node resolves them.
    let script = dir.join("check.mjs");
    std::fs::copy("tests/it/foxglove/check.mjs", &script).unwrap();
    for c in ["zstd", "lz4", "none"] {
        let f = tmp(&format!("fox-{c}.mcap"));
        let o = bin()
            .args([
                "simulate",
                "configs/23ft-ribbon.toml",
                "--force",
                "--set",
                "simulation.end_time=0.6 s",
                "--compression",
                c,
                "-o",
            ])
            .arg(&f)
            .output()
            .unwrap();
        assert!(o.status.success());
        let o = Command::new("node")
            .arg(&script)
            .arg(&f)
            .output()
            .expect("node");
        assert!(
            o.status.success(),
            "{c}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let got: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        // What the mcap crate reads from the same file.
        let bytes = std::fs::read(&f).unwrap();
        let topics = by_topic(&bytes);
        let s = mcap::Summary::read(&bytes).unwrap().unwrap();
        for (topic, msgs) in &topics {
            assert_eq!(got["indexed"][topic], msgs.len(), "{c} {topic}: {got}");
        }
        let n: usize = topics.values().map(|m| m.len()).sum();
        assert_eq!(got["message_count"], n);
        assert_eq!(got["records"]["Message"], n, "{c}: {got}");
        assert_eq!(got["chunks"], s.chunk_indexes.len());
        assert!(s.chunk_indexes.len() > 1);
        assert_eq!(
            got["records"]["Chunk"],
            serde_json::Value::Null,
            "chunks are opened"
        );
        assert_eq!(got["ordered"], true);
        assert_eq!(got["done"], true, "{c}: the stream reader reached the end");
        assert_eq!(
            got["metadata"],
            serde_json::json!([RUN_METADATA, chutesim::recording::SUMMARY_METADATA])
        );
        assert_eq!(got["attachments"][0][0], "23ft-ribbon.toml");
    }
}

/// Interop: `rerun mcap convert` (PyPI rerun-sdk 0.36.3) converts the file and decodes
/// the protobuf channels.
#[test]
#[ignore]
fn interop_rerun_converts_the_recording() {
    let f = tmp("rr.mcap");
    record_both(&f, &["simulation.end_time=0.5 s"]);
    let out = tmp("rr.rrd");
    let o = Command::new("rerun")
        .args(["mcap", "convert"])
        .arg(&f)
        .arg("-o")
        .arg(&out)
        .output()
        .expect("rerun on PATH");
    assert!(o.status.success(), "{}", text(&o));
    let o = Command::new("rerun")
        .args(["rrd", "stats"])
        .arg(&out)
        .output()
        .unwrap();
    let text = text(&o);
    assert!(o.status.success(), "{text}");
    // Decoded as protobuf messages (not raw bytes), events as text log entries.
    for w in [
        "chutesim.v1.State:message",
        "chutesim.v1.Forces:message",
        "foxglove.SceneUpdate:message",
        "TextLog:text",
    ] {
        assert!(text.contains(w), "no {w} in: {text}");
    }
}
