//! Input files: TOML with a unit on every quantity, read once into validated `Params`
//! in two passes - the file into its typed layout (`file`: serde types that refuse
//! unknown keys and check each quantity's dimension as it is parsed), then one
//! validation pass of the values into `Params` (`build`).
//!
//! Errors name the file, the line and the field path, and say what was expected.

mod build;
mod drag_area;
pub mod file;
mod hardware;
pub mod kinds;
pub mod materials;
mod member;
mod parts;
pub mod path;
pub mod quantity;
mod simulation;
mod size;
pub use size::resolved_length;
mod source;
mod tables;

pub use build::build;
pub use file::InputFile;
pub use source::{ConfigError, ConfigErrorKind, Source};

use serde_path_to_error::Segment;
use std::path::Path;

/// Reads a source (file plus overrides) into the file's typed layout.
pub fn read(src: &Source) -> Result<InputFile, ConfigError> {
    // The canopy's kind lays its values under the input's own (`kinds`).
    let value = toml::Value::Table(kinds::with_kind(src)?);
    serde_path_to_error::deserialize(value).map_err(|e| serde_error(src, e))
}

/// Reads a source into any serde layout, errors naming the file, line and field (the
/// campaign file, a file of Monte Carlo draws).
pub fn deserialize<T: serde::de::DeserializeOwned>(src: &Source) -> Result<T, ConfigError> {
    let value = toml::Value::Table(src.table.clone());
    serde_path_to_error::deserialize(value).map_err(|e| serde_error(src, e))
}

/// A deserialisation error as a `ConfigError` at the dotted path of the value.
fn serde_error(src: &Source, e: serde_path_to_error::Error<toml::de::Error>) -> ConfigError {
    // `a.b[2]`: keys joined by dots, a list index after its key; the position inside a
    // pair (`[x, y]`) is not part of the name.
    let mut path = String::new();
    let mut after_index = false;
    for seg in e.path().iter() {
        match seg {
            Segment::Map { key } => {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(key);
                after_index = false;
            }
            Segment::Seq { index } => {
                if !after_index {
                    path.push_str(&format!("[{index}]"));
                }
                after_index = true;
            }
            Segment::Enum { .. } | Segment::Unknown => {}
        }
    }
    let message = e.inner().message().to_string();
    let join = |path: &str, key: &str| {
        if path.is_empty() || path == key || path.ends_with(&format!(".{key}")) {
            if path.is_empty() {
                key.to_string()
            } else {
                path.to_string()
            }
        } else {
            format!("{path}.{key}")
        }
    };
    let quoted = |rest: &str| rest.split('`').next().unwrap_or("").to_string();
    // serde's own words for the two errors that name a key (`de::Error::unknown_field`
    // and `missing_field`: "unknown field `k`, expected ..."): serde gives no other
    // handle on which key, and the message is reworded here, once, into a kind.
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let key = quoted(rest);
        let path = join(&path, &key);
        let expected = rest.split_once("expected ").map_or("", |(_, k)| k);
        let parent = path.rsplit_once('.').map_or("", |(p, _)| p);
        let names: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
        let hint = names
            .iter()
            .find(|n| strsim::levenshtein(n, &key) <= 2)
            .map_or(String::new(), |n| {
                let full = if parent.is_empty() {
                    n.to_string()
                } else {
                    format!("{parent}.{n}")
                };
                format!(": did you mean '{full}'?")
            });
        let known = if expected.is_empty() {
            String::new()
        } else {
            format!(" (this table takes {expected}; see configs/README.md)")
        };
        return src.error_of(
            ConfigErrorKind::UnknownField,
            &path,
            format!("unknown field{hint}{known}"),
        );
    }
    if let Some(rest) = message.strip_prefix("missing field `") {
        let path = join(&path, &quoted(rest));
        let hint = src.similar_key(&path).map_or(String::new(), |k| {
            format!(" (the file has '{k}': a misspelling?)")
        });
        return src.error_of(
            ConfigErrorKind::MissingField,
            &path,
            format!("missing (this field is required){hint}"),
        );
    }
    // Every other deserialisation error is the value's: its type, unit or form.
    src.error_of(ConfigErrorKind::BadValue, &path, message)
}

/// Reads, overrides and builds: the usual way in from the command line.
pub fn load(path: &Path, sets: &[String]) -> Result<(Source, crate::params::Params), ConfigError> {
    let mut src = Source::from_file(path)?;
    for s in sets {
        src.set(s)?;
    }
    let p = build(&src)?;
    Ok((src, p))
}

/// The file stem of an input, for naming recordings.
pub fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into())
}
