//! `chutesim runs`: the recordings under folders, one row per run (see
//! `crate::archive`).

use super::Failure;
use crate::archive::{self, filter, RunRow};
use crate::units::rounded;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct RunsArgs {
    /// Folders (searched recursively) or files (default: recordings/).
    dirs: Vec<PathBuf>,
    /// Keep the runs that satisfy an expression over the columns, e.g.
    /// 'snatch_deceleration_g > 25 and input ~ 76ft' (and, or, not, brackets; < <= > >=
    /// == != ~; numbers may carry units: 'snatch_peak_load_n > 100 kN').
    #[arg(long = "where", value_name = "EXPR")]
    filter: Option<String>,
    /// Sort by these columns (comma-separated; a leading '-' sorts descending).
    #[arg(long, value_name = "COL[,COL]", allow_hyphen_values = true)]
    sort: Option<String>,
    /// Print JSON (one object per run).
    #[arg(long, conflicts_with = "csv")]
    json: bool,
    /// Print CSV.
    #[arg(long)]
    csv: bool,
    #[command(flatten)]
    units: super::Units,
}

/// A run's columns in `sys` (`--units`): a figure with a unit suffix renamed and scaled.
fn in_units(
    c: &[(String, filter::Value)],
    sys: crate::units::System,
) -> Vec<(String, filter::Value)> {
    c.iter()
        .map(|(k, v)| {
            let (name, unit) = sys.column(k);
            let v = match (v, unit) {
                (filter::Value::Num(x), Some(u)) => filter::Value::Num(u.of(*x)),
                _ => v.clone(),
            };
            (name, v)
        })
        .collect()
}

pub fn runs(a: RunsArgs) -> Result<u8, Failure> {
    let dirs = if a.dirs.is_empty() {
        vec![PathBuf::from("recordings")]
    } else {
        a.dirs.clone()
    };
    for d in &dirs {
        if !d.exists() {
            // A folder or recording that cannot be read: as every reader says it (1).
            return Err(Failure::failed(format!(
                "{}: no such folder or file",
                d.display()
            )));
        }
    }
    let expr = match &a.filter {
        Some(t) => Some(filter::parse(t).map_err(|e| Failure::input(e.to_string()))?),
        None => None,
    };
    let (rows, warnings) = archive::list(&dirs);
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    // Each row with its named columns, made once.
    let mut rows: Vec<(RunRow, Vec<(String, filter::Value)>)> = rows
        .into_iter()
        .map(|r| {
            let c = r.columns();
            (r, c)
        })
        .collect();
    let names = column_names(&rows);
    if let Some(mut e) = expr {
        let mut notes = vec![];
        filter::renamed_columns(&mut e, &names, &mut notes);
        for n in notes {
            eprintln!("note: {n}");
        }
        let sample = rows.first().map(|r| r.1.clone()).unwrap_or_default();
        let e = filter::check(&e, &sample, &names).map_err(|e| Failure::input(e.to_string()))?;
        rows.retain(|r| filter::eval(&e, &r.1));
    }
    if let Some(s) = &a.sort {
        let keys = archive::sort::keys(s, &names).map_err(|e| Failure::input(e.to_string()))?;
        archive::sort::sort(&mut rows, &keys);
    }
    let cell = |v: &filter::Value| match v {
        filter::Value::Num(x) => format!("{x}"),
        filter::Value::Text(t) => t.clone(),
        filter::Value::Missing => String::new(),
    };
    let sys = a.units.units;
    let used: Vec<String> = names
        .iter()
        .filter(|n| rows.iter().any(|(_, c)| c.iter().any(|(k, _)| k == *n)))
        .map(|n| sys.column(n).0)
        .collect();
    let shown: Vec<Vec<(String, filter::Value)>> =
        rows.iter().map(|(_, c)| in_units(c, sys)).collect();
    if a.json {
        let v: Vec<serde_json::Value> = shown
            .iter()
            .map(|c| {
                serde_json::Value::Object(
                    c.iter()
                        .map(|(k, v)| {
                            let j = match v {
                                filter::Value::Num(x) => serde_json::json!(x),
                                filter::Value::Text(t) => serde_json::json!(t),
                                filter::Value::Missing => serde_json::Value::Null,
                            };
                            (k.clone(), j)
                        })
                        .collect(),
                )
            })
            .collect();
        crate::outln!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else if a.csv {
        let mut w = csv::Writer::from_writer(crate::out::Stdout);
        let _ = w.write_record(used.iter().map(|s| s.as_str()));
        for c in &shown {
            let _ = w.write_record(used.iter().map(|n| {
                c.iter()
                    .find(|(k, _)| k == n)
                    .map_or(String::new(), |(_, v)| cell(v))
            }));
        }
        let _ = w.flush();
    } else {
        print_text(&rows, sys);
        eprintln!("{} run(s)", rows.len());
    }
    Ok(0)
}

type Row = (RunRow, Vec<(String, filter::Value)>);

/// The columns: the union over the rows, in the order they first appear; a stage column
/// any run may have is known even where no listed run has it.
fn column_names(rows: &[Row]) -> Vec<String> {
    let mut names: Vec<String> = RunRow::default()
        .columns()
        .into_iter()
        .map(|c| c.0)
        .collect();
    for (_, c) in rows {
        for (k, _) in c {
            if !names.contains(k) {
                names.push(k.clone());
            }
        }
    }
    for k in 1..=4 {
        for s in [format!("stage{k}"), "full_open".to_string()] {
            for c in [format!("{s}_peak_load_n"), format!("{s}_deceleration_g")] {
                if !names.contains(&c) {
                    names.push(c);
                }
            }
        }
    }
    names
}

/// The text table: a line per run, its loads in `sys`'s force unit to 4 digits.
fn print_text(rows: &[Row], sys: crate::units::System) {
    let force = sys.unit(crate::units::Dim::FORCE);
    let n = |s: &str| format!("{s} ({})", force.symbol);
    crate::outln!(
        "{:<40} {:<20} {:<9} {:<26} {:>8} {:>12} {:>7} {:>12} {:>15} {:>7} {:>8}  {}",
        "file",
        "utc",
        "status",
        "input",
        "end (s)",
        n("snatch"),
        "(g)",
        n("stage1"),
        n("full open"),
        "(g)",
        "min MoS",
        "tags; overrides"
    );
    for (r, c) in rows {
        let num = |n: &str| {
            c.iter().find(|(k, _)| k == n).and_then(|(_, v)| match v {
                filter::Value::Num(x) => Some(*x),
                _ => None,
            })
        };
        let short = |s: String, n: usize| {
            if s.chars().count() > n {
                let tail: String = s
                    .chars()
                    .rev()
                    .take(n - 3)
                    .collect::<Vec<_>>()
                    .into_iter()
                    .rev()
                    .collect();
                format!("...{tail}")
            } else {
                s
            }
        };
        let f = |v: Option<f64>, d: usize| v.map_or(String::new(), |v| format!("{v:.d$}"));
        let load = |v: Option<f64>| v.map_or(String::new(), |v| rounded(force.of(v), 4));
        let margin = r.min_margin_of_safety.map_or(String::new(), |m| {
            format!("{m:+.2} {}", r.min_margin_member)
        });
        let tags: Vec<String> = r.tags.iter().map(|(k, v)| format!("{k}={v}")).collect();
        let said = [tags.join(" "), r.overrides.clone()]
            .into_iter()
            .filter(|x| !x.is_empty())
            .collect::<Vec<_>>()
            .join("; ");
        crate::outln!(
            "{:<40} {:<20} {:<9} {:<26} {:>8} {:>12} {:>7} {:>12} {:>15} {:>7} {:>8}  {}",
            short(r.file.clone(), 40),
            short(r.utc.clone(), 20),
            r.status,
            short(
                format!(
                    "{} {}",
                    r.input,
                    r.input_sha256.chars().take(8).collect::<String>()
                ),
                26
            ),
            f(r.end_time_s, 3),
            load(r.snatch_load_n),
            f(r.snatch_deceleration_g, 2),
            load(num("stage1_peak_load_n")),
            load(num("full_open_peak_load_n")),
            f(num("full_open_deceleration_g"), 2),
            margin,
            said
        );
    }
}
