//! The input file as a user meets it: every key the reader accepts is documented in
//! `configs/README.md` (walked from the reader itself), one source for the canopy's
//! size, optional deployment hardware, the ground, and the README's input example.

use chutesim::config::{self, Source};
use chutesim::record::NullRecorder;
use chutesim::sim;
use std::collections::BTreeSet;
use std::path::Path;

use crate::common;

/// One step of a path into the input file: a table's key, or a key holding a list of
/// tables (its first element).
#[derive(Clone)]
enum Step {
    Key(String),
    List(String),
}

/// A document with `leaf` placed at `path` as nested inline tables.
fn doc_at(path: &[Step], leaf: &str) -> String {
    let mut v = leaf.to_string();
    for s in path.iter().rev() {
        v = match s {
            Step::Key(k) => format!("{{ {k} = {v} }}"),
            Step::List(k) => format!("{{ {k} = [ {v} ] }}"),
        };
    }
    // The outermost inline table's contents are the document.
    v.trim_start_matches('{')
        .trim_end_matches('}')
        .trim()
        .to_string()
}

/// The keys the reader accepts in the table at `path`, from its refusal of an unknown
/// key (serde's `deny_unknown_fields` lists the expected ones); None where the value at
/// `path` is not a table.
fn keys_of(path: &[Step]) -> Option<Vec<String>> {
    let text = if path.is_empty() {
        "zzz_probe = 1".to_string()
    } else {
        doc_at(path, "{ zzz_probe = 1 }")
    };
    let src = Source::from_text("probe.toml", text).expect("a valid TOML probe");
    let e = config::read(&src).err()?.to_string();
    // The reader names the key and lists the table's keys.
    let at = e.find("zzz_probe: unknown field")?;
    let tail = &e[at..];
    Some(
        tail.split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_string)
            .collect(),
    )
}

/// Every key of the input file, dotted, lists of tables as `key[]`.
fn accepted_keys() -> BTreeSet<String> {
    fn walk(path: &mut Vec<Step>, name: &str, out: &mut BTreeSet<String>) {
        for k in keys_of(path).unwrap_or_default() {
            let dotted = if name.is_empty() {
                k.clone()
            } else {
                format!("{name}.{k}")
            };
            path.push(Step::Key(k.clone()));
            let table = keys_of(path).is_some();
            path.pop();
            path.push(Step::List(k.clone()));
            let list = !table && keys_of(path).is_some();
            path.pop();
            if table {
                path.push(Step::Key(k));
                walk(path, &dotted, out);
                path.pop();
            } else if list {
                path.push(Step::List(k));
                walk(path, &format!("{dotted}[]"), out);
                path.pop();
            } else {
                out.insert(dotted);
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(&mut vec![], "", &mut out);
    out
}

#[test]
fn every_key_the_reader_accepts_is_documented_and_every_documented_key_is_accepted() {
    let keys = accepted_keys();
    // The walk itself reaches the nested tables and the lists of tables.
    for k in [
        "canopy.radials.load_strain",
        "canopy.coefficients.drag",
        "reefing.stage[].cut_time",
        "sweep.random[].trend.condition",
        "calibration.anchor[].quantity",
        "environment.ground_altitude",
    ] {
        assert!(keys.contains(k), "the walk misses {k}: {keys:?}");
    }
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/README.md"))
            .unwrap();
    let missing: Vec<&String> = keys
        .iter()
        .filter(|k| !doc.contains(&format!("`{k}`")))
        .collect();
    assert!(
        missing.is_empty(),
        "configs/README.md does not document {} accepted keys: {missing:?}",
        missing.len()
    );
    // The other way: each row of the field table names a key the reader accepts.
    let rows: Vec<&str> = doc
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| l.split('`').nth(1).unwrap())
        .collect();
    assert!(
        rows.len() >= keys.len(),
        "{} rows for {} keys",
        rows.len(),
        keys.len()
    );
    let stale: Vec<&&str> = rows.iter().filter(|r| !keys.contains(**r)).collect();
    assert!(
        stale.is_empty(),
        "configs/README.md documents keys the reader refuses: {stale:?}"
    );
}
