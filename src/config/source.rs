//! An input file as read: its text, the TOML table with `--set` overrides applied,
//! and the errors that name a file, line and field.

use super::path::FieldPath;
use std::collections::BTreeSet;
use std::fmt;
use std::path::Path;

/// A problem with an input file or an override.
#[derive(Debug, Clone)]
pub struct ConfigError {
    pub file: String,
    pub line: Option<usize>,
    /// Dotted field path, e.g. `bag.response_time`.
    pub path: String,
    /// What is wrong, for a caller that acts on it (the message says it in words).
    pub kind: ConfigErrorKind,
    pub message: String,
    /// What went wrong beneath it: the file system's error for a file that cannot be
    /// read (shared, so that the error stays `Clone`).
    pub source: Option<std::sync::Arc<std::io::Error>>,
}

/// What is wrong with an input, for callers that treat one kind differently (a `--free`
/// or `--vary` path that is not a field at all, a value of the wrong form).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConfigErrorKind {
    /// A key the input's schema does not have.
    UnknownField,
    /// A required field that is absent.
    MissingField,
    /// A value of the wrong type, unit or form for its field.
    BadValue,
    /// Anything else: a file that cannot be read or parsed, a value out of range, a rule
    /// between fields.
    Invalid,
}

impl crate::error::HasKind for ConfigError {
    fn kind(&self) -> crate::error::Kind {
        crate::error::Kind::Input
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: ", self.file, l)?,
            None => write!(f, "{}: ", self.file)?,
        }
        if self.path.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.path, self.message)
        }
    }
}

impl std::error::Error for ConfigError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source
            .as_deref()
            .map(|e| e as &(dyn std::error::Error + 'static))
    }
}

/// An input file as read, with overrides applied: the raw table, its text (for line
/// numbers) and where it came from.
#[derive(Debug, Clone)]
pub struct Source {
    pub file: String,
    pub text: String,
    pub table: toml::Table,
    /// Paths set by `--set` (their lines are not in the file).
    pub overridden: BTreeSet<String>,
    pub overrides: Vec<String>,
}

impl Source {
    /// Reads and parses a TOML input file.
    pub fn from_file(path: &Path) -> Result<Source, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            file: file.clone(),
            line: None,
            path: String::new(),
            kind: crate::config::ConfigErrorKind::Invalid,
            message: "cannot read the file".into(),
            source: Some(std::sync::Arc::new(e)),
        })?;
        Source::from_text(&file, text)
    }

    /// Parses TOML text; `file` names it in errors.
    pub fn from_text(file: &str, text: String) -> Result<Source, ConfigError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| ConfigError {
            file: file.to_string(),
            line: e.span().map(|s| line_of(&text, s.start)),
            path: String::new(),
            kind: crate::config::ConfigErrorKind::Invalid,
            message: format!("not valid TOML: {}", e.message()),
            source: None,
        })?;
        Ok(Source {
            file: file.to_string(),
            text,
            table,
            overridden: BTreeSet::new(),
            overrides: Vec::new(),
        })
    }

    /// Applies `path=value`: the value is read as a TOML value when it parses as one,
    /// else as a string (so `x=0.011 s` and `x="11 ms"` mean the same).
    pub fn set(&mut self, assignment: &str) -> Result<(), ConfigError> {
        let err = |m: String| ConfigError {
            file: "--set".into(),
            line: None,
            path: assignment.to_string(),
            kind: crate::config::ConfigErrorKind::Invalid,
            message: m,
            source: None,
        };
        let (path, raw) = assignment
            .split_once('=')
            .ok_or_else(|| err("expected PATH=VALUE".into()))?;
        let path = path.trim();
        let fp = FieldPath::parse(path).map_err(err)?;
        let raw = raw.trim();
        let mut value = match format!("v = {raw}").parse::<toml::Table>() {
            Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
            Err(_) => toml::Value::String(raw.to_string()),
        };
        if fp.scale {
            // `PATH*=F`: the table at PATH with its values multiplied by F.
            let f = match &value {
                toml::Value::Float(x) => *x,
                toml::Value::Integer(i) => *i as f64,
                _ => {
                    return Err(err(format!(
                        "a scale takes a plain number, e.g. {}*=1.1 (got {raw})",
                        fp.body()
                    )))
                }
            };
            if !(f.is_finite() && f > 0.0) {
                return Err(err(format!(
                    "a scale must be a positive number (got {raw})"
                )));
            }
            let table = super::path::get(
                &self.table,
                &FieldPath {
                    scale: false,
                    ..fp.clone()
                },
            )
            .ok_or_else(|| {
                err(format!(
                    "'{}' is not in the input, so it has no scale",
                    fp.body()
                ))
            })?;
            value = super::path::scaled(table, f, &fp.body()).map_err(&err)?;
        }
        let target = FieldPath {
            scale: false,
            ..fp.clone()
        };
        // V_0 is given one way or the other: overriding one replaces the other.
        let other = match target.body().as_str() {
            "deployment.velocity" => Some("dynamic_pressure"),
            "deployment.dynamic_pressure" => Some("velocity"),
            _ => None,
        };
        if let (Some(o), Some(toml::Value::Table(d))) = (other, self.table.get_mut("deployment")) {
            d.remove(o);
        }
        super::path::set(&mut self.table, &target, value).map_err(&err)?;
        self.overridden.insert(target.body());
        self.overrides.push(format!("{path}={raw}"));
        Ok(())
    }

    /// The table with overrides applied, as TOML text (what a recording keeps so that
    /// a run can be repeated exactly).
    pub fn resolved_toml(&self) -> String {
        toml::to_string(&self.table).unwrap_or_default()
    }

    /// An error at `path`: the file (marked when the value came from `--set`) and the
    /// line it is on.
    pub fn error(&self, path: &str, message: impl Into<String>) -> ConfigError {
        self.error_of(ConfigErrorKind::Invalid, path, message)
    }

    /// An error of kind `kind` at `path` (as `error`).
    pub fn error_of(
        &self,
        kind: ConfigErrorKind,
        path: &str,
        message: impl Into<String>,
    ) -> ConfigError {
        // A point of a table set by --set makes the table's value an override too.
        let set_here = self.overridden.contains(path)
            || self.overridden.iter().any(|o| {
                o.strip_prefix(path)
                    .is_some_and(|rest| rest.starts_with('[') || rest.starts_with('.'))
            });
        ConfigError {
            file: if set_here {
                format!("{} (--set)", self.file)
            } else {
                self.file.clone()
            },
            line: self.line_of_path(path),
            path: path.to_string(),
            kind,
            message: message.into(),
            source: None,
        }
    }

    /// A key next to `path`'s place in the file that is spelt almost like it.
    pub fn similar_key(&self, path: &str) -> Option<String> {
        let (parent, name) = path.rsplit_once('.').unwrap_or(("", path));
        let mut t = &self.table;
        for k in parent.split('.').filter(|k| !k.is_empty()) {
            t = t.get(k)?.as_table()?;
        }
        t.keys()
            .filter(|k| k.as_str() != name && strsim::levenshtein(k, name) <= 2)
            .map(|k| {
                if parent.is_empty() {
                    k.clone()
                } else {
                    format!("{parent}.{k}")
                }
            })
            .next()
    }

    /// The line of `path` in the file (None for a value set by `--set`).
    pub fn line_of_path(&self, path: &str) -> Option<usize> {
        if self.overridden.contains(path) {
            return None;
        }
        let doc = toml_edit::Document::parse(self.text.as_str()).ok()?;
        let fp = FieldPath::parse(path).ok()?;
        let mut item = doc.as_item();
        let mut best = None;
        for seg in &fp.segs {
            let next = match seg {
                super::path::Seg::Key(k) => item
                    .as_table_like()
                    .and_then(|tl| tl.get_key_value(k))
                    .map(|(kk, it)| (kk.span().or(it.span()), it)),
                super::path::Seg::Index(i) => item.get(*i).map(|it| (it.span(), it)),
            };
            match next {
                Some((span, it)) => {
                    best = span.or(best);
                    item = it;
                }
                None => break,
            }
        }
        best.map(|s| line_of(&self.text, s.start))
    }
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}
