//! A run table in the reader's units (`--units si|us`): the columns' names and cells as
//! written to the CSV or JSON. The rows are made in SI (`table`); this only shows them,
//! at full precision: a result column with a unit suffix renamed and scaled
//! (`snatch_peak_load_n` -> `snatch_peak_load_lbf`), each varied input's value (factorial
//! as typed, Monte Carlo as drawn) written in the system's unit, everything else as is.

use crate::units::{Shown, System};

/// How one column's cells are shown.
#[derive(Debug, Clone, PartialEq)]
enum Col {
    Keep,
    Scale(Shown),
    Input,
}

/// The shown form of a run table's columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    sys: System,
    names: Vec<String>,
    cols: Vec<Col>,
}

impl Columns {
    /// The columns of `header` (SI names: the case, `inputs` varied inputs, then the
    /// results) shown in `sys`.
    pub fn new(header: &[String], inputs: usize, sys: System) -> Columns {
        let (mut names, mut cols) = (vec![], vec![]);
        for (i, h) in header.iter().enumerate() {
            if (1..=inputs).contains(&i) {
                names.push(h.clone());
                cols.push(Col::Input);
                continue;
            }
            let (name, unit) = sys.column(h);
            names.push(name);
            cols.push(unit.map_or(Col::Keep, Col::Scale));
        }
        Columns { sys, names, cols }
    }

    /// The shown names, in the header's order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The column a name stands for, given in either system (`snatch_peak_load_lbf` or
    /// `snatch_peak_load_n`).
    pub fn position(&self, header: &[String], name: &str) -> Option<usize> {
        self.names
            .iter()
            .position(|n| n == name)
            .or_else(|| header.iter().position(|h| *h == System::si_column(name)))
            .or_else(|| header.iter().position(|h| h == name))
    }

    /// The unit column `i`'s values are shown in (None: unscaled).
    pub fn unit(&self, i: usize) -> Option<&Shown> {
        match self.cols.get(i) {
            Some(Col::Scale(u)) => Some(u),
            _ => None,
        }
    }

    /// The SI value `v` of column `i` as shown.
    pub fn value(&self, i: usize, v: f64) -> f64 {
        self.unit(i).map_or(v, |u| u.of(v))
    }

    /// A row's cells (SI, as `table::row_cells` makes them) as shown; cells past the
    /// header (the sweep's identity) as they are.
    pub fn cells(&self, cells: &[String]) -> Vec<String> {
        cells
            .iter()
            .enumerate()
            .map(|(i, c)| match self.cols.get(i) {
                Some(Col::Scale(u)) => match c.parse::<f64>() {
                    Ok(v) => format!("{}", u.of(v)),
                    Err(_) => c.clone(),
                },
                Some(Col::Input) => self.sys.value_text(c),
                _ => c.clone(),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> Vec<String> {
        [
            "case",
            "riser.length",
            "status",
            "snatch_peak_load_n",
            "snatch_peak_t_s",
        ]
        .map(String::from)
        .to_vec()
    }

    #[test]
    fn si_shows_the_inputs_in_si_and_the_results_as_made() {
        let c = Columns::new(&header(), 1, System::Si);
        assert_eq!(c.names(), header().as_slice());
        let row = ["3", "10 ft", "ok", "1000.5", "0.25", "id"].map(String::from);
        let shown = c.cells(&row);
        assert_eq!(shown[1], format!("{} m", 10.0 * 0.3048));
        assert_eq!(&shown[2..], &row[2..]);
    }

    #[test]
    fn us_renames_and_scales_the_loads_and_keeps_times_and_text() {
        let h = header();
        let c = Columns::new(&h, 1, System::Us);
        assert_eq!(c.names()[3], "snatch_peak_load_lbf");
        assert_eq!(c.names()[4], "snatch_peak_t_s");
        let row = ["3", "3.048 m", "ok", "4448.2216152605", "0.25"].map(String::from);
        let shown = c.cells(&row);
        let ft: f64 = shown[1].trim_end_matches(" ft").parse().unwrap();
        assert!((ft - 10.0).abs() < 1e-12, "{}", shown[1]);
        let lbf: f64 = shown[3].parse().unwrap();
        assert!((lbf - 1000.0).abs() < 1e-9);
        assert_eq!(shown[4], "0.25");
        assert_eq!(shown[2], "ok");
        for name in ["snatch_peak_load_lbf", "snatch_peak_load_n"] {
            assert_eq!(c.position(&h, name), Some(3), "{name}");
        }
        assert_eq!(c.position(&h, "riser.length"), Some(1));
        assert_eq!(c.position(&h, "nope"), None);
    }
}
