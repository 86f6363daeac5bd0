//! What `sweep` makes of its rows besides the table: a Monte Carlo's statistics, and the
//! plot (a factorial's curves; a Monte Carlo's ECDF or scatter), both in the table's units.

use super::super::Failure;
use crate::error::Kind;
use crate::sweep::{self as sw, Cases, Columns};
use crate::units::{parse_unit, units_for, Shown, System};
use std::path::PathBuf;

/// A row's cells as `table::row_cells` makes them (SI) and the same as shown.
pub(super) struct RowCells<'a> {
    pub si: &'a [String],
    pub shown: Vec<String>,
}

impl RowCells<'_> {
    /// Cell `i` as an SI number: a figure, or an input's value with its unit.
    pub fn si(&self, i: usize) -> f64 {
        self.si
            .get(i)
            .and_then(|c| {
                c.parse::<f64>()
                    .ok()
                    .or_else(|| crate::units::parse_quantity(c).ok().map(|q| q.si))
            })
            .unwrap_or(f64::NAN)
    }
}

/// The Monte Carlo's statistics: the figures' ok values (as shown), those printed, and
/// the JSON file.
pub(super) struct Stats {
    cols: Vec<usize>,
    printed: Vec<usize>,
    values: Vec<Vec<f64>>,
    json: Option<PathBuf>,
}

impl Stats {
    /// Every numeric figure of the table (after `reason`), or those `named` (the table's
    /// columns in either system); printed: the peak loads, or those named.
    pub fn new(
        header: &[String],
        shown: &Columns,
        named: &[String],
        stages: usize,
        json: Option<PathBuf>,
    ) -> Result<Stats, Failure> {
        if let Some(s) = &json {
            if s.extension().and_then(|e| e.to_str()) != Some("json") {
                return Err(Failure::input(format!(
                    "--stats {}: expected a .json file",
                    s.display()
                )));
            }
        }
        let first = header
            .iter()
            .position(|h| h == "reason")
            .map_or(header.len(), |i| i + 1);
        let cols: Vec<usize> = if named.is_empty() {
            (first..header.len()).collect()
        } else {
            named
                .iter()
                .map(|f| column(header, shown, "--stats-figure", f))
                .collect::<Result<_, _>>()?
        };
        let printed = if named.is_empty() {
            crate::figures::peak_load_columns(stages)
                .iter()
                .filter_map(|n| header.iter().position(|h| h == n))
                .collect()
        } else {
            cols.clone()
        };
        Ok(Stats {
            cols,
            printed,
            values: vec![vec![]; header.len()],
            json,
        })
    }

    /// An ok case's figures.
    pub fn add(&mut self, row: &RowCells, shown: &Columns) {
        for &c in &self.cols {
            self.values[c].push(shown.value(c, row.si(c)));
        }
    }

    /// Prints the statistics of the printed figures and writes those of all to the JSON.
    pub fn finish(&self, shown: &Columns, n: usize, failed: usize) -> Result<(), Failure> {
        let names = shown.names();
        let figs: Vec<(String, sw::stats::FigureStats)> = self
            .cols
            .iter()
            .filter_map(|&c| sw::stats::figure(&self.values[c]).map(|s| (names[c].clone(), s)))
            .collect();
        let show: Vec<(String, sw::stats::FigureStats)> = figs
            .iter()
            .filter(|(n, _)| self.printed.iter().any(|&c| names[c] == *n))
            .cloned()
            .collect();
        crate::outln!("{}", sw::stats::text(n, failed, &show));
        if let Some(sp) = &self.json {
            let j = sw::stats::json(n, failed, &figs);
            std::fs::write(
                sp,
                serde_json::to_string_pretty(&j).unwrap_or_default() + "\n",
            )
            .map_err(|e| Failure::failed(format!("{}: cannot write: {e}", sp.display())))?;
        }
        Ok(())
    }
}

/// The column `name` (either system) stands for, or exit 2 naming `flag` and the columns.
pub(super) fn column(
    header: &[String],
    shown: &Columns,
    flag: &str,
    name: &str,
) -> Result<usize, Failure> {
    shown.position(header, name).ok_or_else(|| {
        Failure::input(format!(
            "{flag} {name}: not a result column ({})",
            shown.names().join(", ")
        ))
    })
}

/// What the plot flags ask for.
pub(super) struct PlotArgs<'a> {
    pub path: PathBuf,
    pub y: &'a [String],
    pub x: Option<&'a str>,
    pub x_unit: Option<&'a str>,
    pub y_unit: Option<&'a str>,
}

/// The plot: its columns, their units and labels, and the points gathered from the rows
/// (x, series, y), in the plotted units.
pub(super) struct Plot {
    path: PathBuf,
    monte: bool,
    y_cols: Vec<usize>,
    y_units: Vec<Shown>,
    y_labels: Vec<String>,
    /// The x axis when a result column: the column, its unit and its label.
    x: Option<(usize, Shown, String)>,
    /// The factorial's first and second varied inputs (the x axis and the curves).
    inputs: [String; 2],
    points: Vec<(f64, String, f64)>,
}

impl Plot {
    pub fn new(
        a: PlotArgs,
        header: &[String],
        shown: &Columns,
        cases: &Cases,
    ) -> Result<Plot, Failure> {
        let y_cols =
            a.y.iter()
                .map(|y| column(header, shown, "--plot-y", y))
                .collect::<Result<Vec<_>, _>>()?;
        let x = match a.x {
            Some(x) => {
                let i = column(header, shown, "--plot-x", x)?;
                let u = axis_unit(shown, i, &header[i], a.x_unit, "--plot-x-unit")?;
                let label = labelled(&shown.names()[i], &u);
                Some((i, u, label))
            }
            None => None,
        };
        let y_units = y_cols
            .iter()
            .map(|&i| axis_unit(shown, i, &header[i], a.y_unit, "--plot-y-unit"))
            .collect::<Result<Vec<_>, _>>()?;
        // Each plotted column's name and unit, as its curve and axis say it.
        let y_labels = y_cols
            .iter()
            .zip(&y_units)
            .map(|(&c, u)| labelled(&shown.names()[c], u))
            .collect();
        let input = |k: usize| cases.columns.get(k).cloned().unwrap_or_default();
        Ok(Plot {
            path: a.path,
            monte: cases.seed().is_some(),
            y_cols,
            y_units,
            y_labels,
            x,
            inputs: [input(0), input(1)],
            points: vec![],
        })
    }

    /// A row's points: each plotted figure against the x axis (a result column, else the
    /// factorial's first input as shown), a Monte Carlo's only for an ok case.
    pub fn add(&mut self, row: &RowCells, ok: bool) {
        if self.monte && !ok {
            return;
        }
        let x = match &self.x {
            Some((i, u, _)) => u.of(row.si(*i)),
            None if self.monte => f64::NAN,
            None => row.shown.get(1).map_or(f64::NAN, |v| super::num_prefix(v)),
        };
        let second = if self.inputs[1].is_empty() {
            String::new()
        } else {
            row.shown.get(2).cloned().unwrap_or_default()
        };
        let one = self.y_cols.len() == 1;
        for (k, &yc) in self.y_cols.iter().enumerate() {
            let series = match (self.monte || second.is_empty(), one) {
                (true, _) => self.y_labels[k].clone(),
                (false, true) => second.clone(),
                (false, false) => format!("{}, {} = {second}", self.y_labels[k], self.inputs[1]),
            };
            self.points
                .push((x, series, self.y_units[k].of(row.si(yc))));
        }
    }

    /// Draws the plot: a Monte Carlo's scatter against --plot-x, or the ECDF of each
    /// figure; a factorial's curves against its first input (in the table's unit, `sys`)
    /// or --plot-x, one per value of the second.
    pub fn draw(&self, cases: &Cases, sys: System) -> Result<(), Failure> {
        let yl = self.y_labels.join(", ");
        let fail = |e| Failure::new(Kind::Failed, e);
        let xl = match &self.x {
            Some((_, _, label)) => label.clone(),
            None => {
                let typed = cases
                    .case(0)
                    .first()
                    .map(|a| a.1.clone())
                    .unwrap_or_default();
                let unit = sys.value_text(&typed);
                match crate::units::split_number(&unit).1 {
                    "" => self.inputs[0].clone(),
                    u => format!("{} ({u})", self.inputs[0]),
                }
            }
        };
        if !self.monte {
            let sl = if self.y_cols.len() == 1 {
                self.inputs[1].as_str()
            } else {
                ""
            };
            return sw::plot(&self.points, &xl, sl, &yl, &self.path).map_err(fail);
        }
        if self.x.is_some() {
            return sw::plot_styled(&self.points, &xl, "", &yl, &self.path, false).map_err(fail);
        }
        // The ECDF of each figure: each ok case's value against the fraction of ok cases
        // at or below it.
        let mut ecdf = vec![];
        for name in &self.y_labels {
            let mut v: Vec<f64> = self
                .points
                .iter()
                .filter(|p| &p.1 == name && p.2.is_finite())
                .map(|p| p.2)
                .collect();
            v.sort_by(f64::total_cmp);
            let m = v.len() as f64;
            ecdf.extend(
                v.iter()
                    .enumerate()
                    .map(|(i, &x)| (x, name.clone(), (i + 1) as f64 / m)),
            );
        }
        let frac = "fraction of the ok cases at or below";
        sw::plot_styled(&ecdf, &yl, "", frac, &self.path, true).map_err(fail)
    }
}

/// A plotted column's axis label: its name and unit (the name without its unit suffix
/// when shown in another unit: `full_open_peak_load (kN)`).
fn labelled(c: &str, unit: &Shown) -> String {
    if !unit.symbol.is_empty() {
        let same = System::unit_in_name(c).is_some_and(|u| u.symbol == unit.symbol);
        let name = if same { c } else { System::base(c) };
        return format!("{name} ({})", unit.symbol);
    }
    match c.ends_with("_g") {
        true => format!("{c} (g)"),
        false => c.to_string(),
    }
}

/// The unit a plotted column `i` (SI name `si_name`) is shown in: `given` (a unit of the
/// column's dimension, else exit 2 naming `flag`), else the table's (`shown`).
fn axis_unit(
    shown: &Columns,
    i: usize,
    si_name: &str,
    given: Option<&str>,
    flag: &str,
) -> Result<Shown, Failure> {
    let table = shown.unit(i).cloned().unwrap_or(Shown {
        symbol: String::new(),
        si_per: 1.0,
    });
    let Some(u) = given else { return Ok(table) };
    // The column's dimension: that of its table unit (none: a deceleration in g, a ratio).
    let want = parse_unit(&table.symbol).map(|x| x.1).ok();
    match parse_unit(u) {
        Ok((f, d)) if f > 0.0 && Some(d) == want && !table.symbol.is_empty() => Ok(Shown {
            symbol: u.to_string(),
            si_per: f,
        }),
        Ok(_) if table.symbol.is_empty() => Err(Failure::input(format!(
            "{flag} {u}: {si_name} has no unit to convert (a deceleration in g or a ratio)"
        ))),
        Ok(_) => Err(Failure::input(format!(
            "{flag} {u}: {si_name} is {} (in {})",
            want.map_or("?".into(), |d| d.name()),
            want.map_or(vec![], units_for).join(", ")
        ))),
        Err(e) => Err(Failure::input(format!("{flag} {u}: {e}"))),
    }
}
