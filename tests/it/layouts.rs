//! The shipped viewer layouts name only what a recording has: every message path of
//! the Foxglove layout is a topic and numeric field of a real recording (read back with
//! the schema the file carries), and every topic a panel shows is one of its channels.

use crate::common;

use common::{bin, tmp};

#[test]
fn every_message_path_of_the_foxglove_layout_is_in_a_recording() {
    let mcap = tmp("layouts", "run.mcap");
    let o = bin()
        .args([
            "simulate",
            "configs/23ft-ribbon.toml",
            "--force",
            "--set",
            "simulation.end_time=0.5 s",
            "-o",
        ])
        .arg(&mcap)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rec = chutesim::reading::Recording::read(&mcap).unwrap();
    let topics: Vec<String> = rec.channels.values().map(|c| c.topic.clone()).collect();
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("layouts/foxglove.json").unwrap()).unwrap();
    let panels = layout["configById"].as_object().unwrap();
    let (mut paths, mut shown) = (0, 0);
    for (id, cfg) in panels {
        for p in cfg["paths"].as_array().into_iter().flatten() {
            let path = p["value"].as_str().unwrap();
            chutesim::compare::sim_signal(&rec, Some(path))
                .unwrap_or_else(|e| panic!("{id}: {path}: {e}"));
            paths += 1;
        }
        let mut named: Vec<String> = cfg["topics"]
            .as_object()
            .into_iter()
            .flatten()
            .map(|(k, _)| k.clone())
            .collect();
        named.extend(cfg["topicToRender"].as_str().map(String::from));
        for t in named {
            assert!(topics.contains(&t), "{id}: topic {t} not in {topics:?}");
            shown += 1;
        }
    }
    assert!(paths >= 8 && shown >= 2, "{paths} paths, {shown} topics");
    // Every panel of the layout tree is configured, and every configured panel placed.
    fn leaves(v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::String(s) => out.push(s.clone()),
            serde_json::Value::Object(o) => {
                for k in ["first", "second"] {
                    if let Some(x) = o.get(k) {
                        leaves(x, out);
                    }
                }
            }
            _ => {}
        }
    }
    let mut placed = vec![];
    leaves(&layout["layout"], &mut placed);
    placed.sort();
    let mut configured: Vec<String> = panels.keys().cloned().collect();
    configured.sort();
    assert_eq!(placed, configured);
}
