//! The crate's layers as `src/lib.rs` lists them: a module uses only modules of the
//! lines above its own (read from lib.rs's own list, so the map and the code cannot
//! part), and the modules of one line form no circle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The layers: per line of lib.rs's list, the top-level modules it names.
fn layers(src: &Path) -> Vec<Vec<String>> {
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let start = lib.find("//! The layers").expect("lib.rs lists its layers");
    let mut out: Vec<Vec<String>> = vec![];
    for line in lib[start..].lines().take_while(|l| l.starts_with("//!")) {
        let text = line.trim_start_matches("//!");
        if text.starts_with(" - ") {
            out.push(vec![]);
        } else if !text.starts_with("   ") {
            continue;
        }
        let Some(row) = out.last_mut() else { continue };
        for (i, part) in text.split('`').enumerate() {
            let is_module = src.join(format!("{part}.rs")).is_file() || src.join(part).is_dir();
            if i % 2 == 1 && part.chars().all(|c| c.is_ascii_lowercase() || c == '_') && is_module {
                row.push(part.to_string());
            }
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

/// Per top-level module, the other top-level modules its code (tests and comments left
/// out) names as `crate::X`.
fn uses(src: &Path) -> BTreeMap<String, BTreeMap<String, BTreeSet<String>>> {
    let mut out: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().and_then(|x| x.to_str()) != Some("rs") {
                continue;
            }
            let rel = p.strip_prefix(src).unwrap().to_string_lossy().to_string();
            let top = rel
                .split('/')
                .next()
                .unwrap()
                .trim_end_matches(".rs")
                .to_string();
            if ["lib", "main", "bin"].contains(&top.as_str()) {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap();
            for line in code.lines() {
                let line = line.split("//").next().unwrap();
                for (i, _) in line.match_indices("crate::") {
                    let name: String = line[i + 7..]
                        .chars()
                        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                        .collect();
                    if name != top {
                        out.entry(top.clone())
                            .or_default()
                            .entry(name)
                            .or_default()
                            .insert(rel.clone());
                    }
                }
            }
        }
    }
    out
}

#[test]
fn each_module_uses_only_the_layers_above_its_own_and_no_line_has_a_circle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let layers = layers(&src);
    assert!(layers.len() >= 8, "{layers:?}");
    let level: BTreeMap<&str, usize> = layers
        .iter()
        .enumerate()
        .flat_map(|(i, r)| r.iter().map(move |m| (m.as_str(), i)))
        .collect();
    for m in [
        "units", "params", "config", "model", "ode", "sim", "cli", "compare", "fit",
    ] {
        assert!(
            level.contains_key(m),
            "{m} not in lib.rs's layers: {layers:?}"
        );
    }
    let uses = uses(&src);
    let mut wrong = vec![];
    for (a, used) in &uses {
        let Some(&la) = level.get(a.as_str()) else {
            continue;
        };
        for (b, files) in used {
            if let Some(&lb) = level.get(b.as_str()) {
                if lb > la {
                    wrong.push(format!("{a} (line {la}) uses {b} (line {lb}) in {files:?}"));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "arrows up:\n{}", wrong.join("\n"));
    // No circle among the modules of one line: a depth-first search over their uses.
    for row in &layers {
        let edges = |m: &str| -> Vec<&String> {
            uses.get(m)
                .map(|u| u.keys().filter(|b| row.contains(b)).collect())
                .unwrap_or_default()
        };
        fn visit<'a>(
            m: &'a str,
            edges: &dyn Fn(&str) -> Vec<&'a String>,
            path: &mut Vec<&'a str>,
            done: &mut BTreeSet<&'a str>,
        ) {
            if done.contains(m) {
                return;
            }
            assert!(!path.contains(&m), "a circle: {path:?} -> {m}");
            path.push(m);
            for b in edges(m) {
                visit(b, edges, path, done);
            }
            path.pop();
            done.insert(m);
        }
        let mut done = BTreeSet::new();
        for m in row {
            visit(m, &edges, &mut vec![], &mut done);
        }
    }
}
