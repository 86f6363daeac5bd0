//! Trade studies and dispersions: full-factorial sweeps of input values, or Monte Carlo
//! cases drawn from distributions in the input file, run in parallel, with one result row
//! per case streamed to disk in case order (bounded memory for any number of cases), and
//! shards for job-array schedulers.
//!
//! `cases` (what each case sets), `table` (running cases into rows), `merge` (joining
//! shards), `shard` (which slice a job runs), `shown` (the table in the reader's units),
//! `plot`.

mod merge;
mod plot;
pub mod random;
mod random_spec;
mod shard;
mod shown;
pub mod stats;
mod table;

pub use merge::merge;
pub use plot::{plot, plot_styled};
pub use random::{draws, randoms, Draws, Random, RandomKind, Unit};
pub use shard::{parse_shard, SHARD_ENV};
pub use shown::Columns;
pub use table::{header, row_cells, run_case, run_cases, CaseRecording, Row, Sink, SweepId};

use crate::units::parse_quantity;

/// One varied input and its values (as strings the input reader takes).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub path: String,
    pub values: Vec<String>,
}

/// A sweep that cannot be set up (naming the flag or field), or a table or plot of it
/// that cannot be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Output(String),
}

impl crate::error::HasKind for SweepError {
    fn kind(&self) -> crate::error::Kind {
        match self {
            SweepError::Input(_) => crate::error::Kind::Input,
            SweepError::Output(_) => crate::error::Kind::Failed,
        }
    }
}

/// Parses `PATH=v1,v2,...` or `PATH=START..STOP:N` (START and STOP with units; N values
/// evenly spaced, in START's unit).
pub fn parse_axis(spec: &str) -> Result<Axis, SweepError> {
    let (path, rhs) = spec.split_once('=').ok_or_else(|| {
        SweepError::Input(format!(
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
            .map_err(|_| SweepError::Input(format!("--vary {spec}: ':{n}' is not a count")))?;
        if n < 2 {
            return Err(SweepError::Input(format!(
                "--vary {spec}: a range needs at least 2 values"
            )));
        }
        let qa = parse_quantity(a).map_err(|e| SweepError::Input(format!("--vary {spec}: {e}")))?;
        let qb = parse_quantity(b).map_err(|e| SweepError::Input(format!("--vary {spec}: {e}")))?;
        if qa.dim != qb.dim {
            return Err(SweepError::Input(format!(
                "--vary {spec}: the two ends have different dimensions"
            )));
        }
        // Values in the start's unit: number and unit text of START.
        let (number, unit) = crate::units::split_number(a);
        let unit = unit.to_string();
        let scale = if qa.si != 0.0 {
            number.replace('_', "").parse::<f64>().unwrap_or(qa.si) / qa.si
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
    let values: Vec<String> = split_values(rhs)
        .map_err(|e| SweepError::Input(format!("--vary {spec}: {e}")))?
        .into_iter()
        .map(|v| v.trim().to_string())
        .filter(|v| !v.is_empty())
        .collect();
    if values.is_empty() {
        return Err(SweepError::Input(format!("--vary {spec}: no values")));
    }
    Ok(Axis { path, values })
}

/// Splits a `--vary` list at its top-level commas: a value may itself be a TOML array
/// or a quoted string holding commas (a line of the input such as
/// `[["10 %", 0.245], ["40 %", 0.245]]`). Hand-written: it is the one place the list
/// syntax meets TOML's, and a TOML parser would not know where one value ends.
fn split_values(list: &str) -> Result<Vec<&str>, String> {
    let (mut depth, mut quote, mut start) = (0i32, None::<char>, 0);
    let mut out = vec![];
    for (i, c) in list.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[') => depth += 1,
            (None, ']') => {
                depth -= 1;
                if depth < 0 {
                    return Err(format!("unbalanced ']' at character {}", i + 1));
                }
            }
            (None, ',') if depth == 0 => {
                out.push(&list[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    if quote.is_some() {
        return Err("unterminated quote".into());
    }
    if depth != 0 {
        return Err("unbalanced '['".into());
    }
    out.push(&list[start..]);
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
    MonteCarlo {
        seed: u64,
        draws: Draws,
    },
    /// Each case's values (SI) given (a sensitivity design), with its description and
    /// seed.
    Listed {
        values: Vec<Vec<f64>>,
        /// Each column's unit to write its values in.
        units: Vec<Unit>,
        describe: String,
        seed: u64,
    },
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

    /// `n` random cases of independent `randoms` (as `monte_carlo_draws`).
    pub fn monte_carlo(n: usize, seed: u64, randoms: Vec<Random>) -> Cases {
        Cases::monte_carlo_draws(
            n,
            seed,
            Draws {
                randoms,
                ..Default::default()
            },
        )
    }

    /// `n` random cases; case `i` draws from its own generators seeded by (seed, i), so
    /// the list is the same whatever the thread count or shard.
    pub fn monte_carlo_draws(n: usize, seed: u64, draws: Draws) -> Cases {
        Cases {
            columns: draws.randoms.iter().map(|r| r.path.clone()).collect(),
            count: n,
            kind: CaseKind::MonteCarlo { seed, draws },
        }
    }

    /// Cases whose values (SI, one per column) are given: `describe` is the design's
    /// canonical text (its identity), `seed` the one it was drawn with.
    pub fn listed(
        columns: Vec<String>,
        units: Vec<Unit>,
        values: Vec<Vec<f64>>,
        describe: String,
        seed: u64,
    ) -> Cases {
        Cases {
            columns,
            count: values.len(),
            kind: CaseKind::Listed {
                units,
                values,
                describe,
                seed,
            },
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
            CaseKind::MonteCarlo { seed, draws } => draws
                .randoms
                .iter()
                .zip(draws.case(*seed, i))
                .map(|(r, v)| (r.path.clone(), r.unit.write(v)))
                .collect(),
            CaseKind::Listed { values, units, .. } => self
                .columns
                .iter()
                .zip(&values[i])
                .zip(units)
                .map(|((p, v), u)| (p.clone(), u.write(*v)))
                .collect(),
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
            CaseKind::MonteCarlo { draws, .. } => {
                format!("monte-carlo; {} cases{}", self.count, draws.describe())
            }
            CaseKind::Listed { describe, .. } => describe.clone(),
        }
    }

    /// The Monte Carlo seed (none for a factorial sweep).
    pub fn seed(&self) -> Option<u64> {
        match &self.kind {
            CaseKind::Factorial(_) => None,
            CaseKind::MonteCarlo { seed, .. } | CaseKind::Listed { seed, .. } => Some(*seed),
        }
    }

    /// The indices of shard `i` of `n` (1-based; contiguous, disjoint, covering).
    pub fn shard(&self, i: usize, n: usize) -> std::ops::Range<usize> {
        let a = self.count * (i - 1) / n;
        let b = self.count * i / n;
        a..b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_list_splits_at_its_top_level_commas_only() {
        assert_eq!(
            split_values("1 s,2 s, 3 s").unwrap(),
            ["1 s", "2 s", " 3 s"]
        );
        let a = r#"[["10 %", 0.233], ["40 %", 0.233]],[["10 %", 0.245], ["40 %", 0.245]]"#;
        assert_eq!(
            split_values(a).unwrap(),
            [
                r#"[["10 %", 0.233], ["40 %", 0.233]]"#,
                r#"[["10 %", 0.245], ["40 %", 0.245]]"#
            ]
        );
        assert_eq!(split_values(r#""a, b",c"#).unwrap(), [r#""a, b""#, "c"]);
        assert!(split_values("[1, 2").is_err());
        assert!(split_values("1]").is_err());
        assert!(split_values(r#""a, b"#).is_err());
        let axis = parse_axis(&format!("canopy.coefficients.radial_ratio={a}")).unwrap();
        assert_eq!(axis.values.len(), 2);
    }
}
