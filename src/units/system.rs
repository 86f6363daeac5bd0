//! The reader's units: every figure a table, CSV or plot shows in one system, SI or US
//! customary (`--units si|us`). The figures are computed and recorded in SI; this is
//! only how they are shown. Times stay in seconds, angles in radians, decelerations in
//! g (standard gravity, not grams) and ratios bare in both systems.

use super::{parse_quantity, parse_unit, Dim};

/// The system figures are shown in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum System {
    /// N, Pa, m, m/s, m^2, kg, kg/m^3.
    #[default]
    Si,
    /// lbf, psf, ft, ft/s, ft^2, lb, slug/ft^3 (the units of the US literature:
    /// Knacke's handbook, the MIL specifications).
    Us,
}

/// A unit a figure is shown in: its symbol and how many SI units one of it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Shown {
    pub symbol: String,
    pub si_per: f64,
}

impl Shown {
    /// `si` in this unit.
    pub fn of(&self, si: f64) -> f64 {
        si / self.si_per
    }
}

/// The US customary unit of each dimension that has one (others are shown in SI).
const US: [(Dim, &str); 10] = [
    (Dim::LENGTH, "ft"),
    (Dim::MASS, "lb"),
    (Dim::VELOCITY, "ft/s"),
    (Dim::ACCEL, "ft/s^2"),
    (Dim::FORCE, "lbf"),
    (Dim::PRESSURE, "psf"),
    (Dim::DENSITY, "slug/ft^3"),
    (Dim::AREA, "ft^2"),
    (Dim::LINEAR_DENSITY, "lb/ft"),
    (Dim::FORCE_TIME, "lbf*s"),
];

/// A column name's unit suffix (the figures' vocabulary, `crate::figures`: the unit
/// last in the name), its dimension and its US counterpart. Longest first: `_m_s`
/// before `_m`.
const SUFFIXES: [(&str, Dim, &str); 7] = [
    ("_m_s", Dim::VELOCITY, "_ft_s"),
    ("_m2", Dim::AREA, "_ft2"),
    ("_kg", Dim::MASS, "_lb"),
    ("_pa", Dim::PRESSURE, "_psf"),
    ("_n", Dim::FORCE, "_lbf"),
    ("_m", Dim::LENGTH, "_ft"),
    ("_s", Dim::TIME, "_s"),
];

impl System {
    /// The unit a value of dimension `dim` is shown in.
    pub fn unit(self, dim: Dim) -> Shown {
        let si = Shown {
            symbol: dim.si_unit(),
            si_per: 1.0,
        };
        match self {
            System::Si => si,
            System::Us => US
                .iter()
                .find(|(d, _)| *d == dim)
                .and_then(|(_, sym)| {
                    parse_unit(sym).ok().map(|(f, _)| Shown {
                        symbol: sym.to_string(),
                        si_per: f,
                    })
                })
                .unwrap_or(si),
        }
    }

    /// The name and unit of the SI column `name` in this system: `snatch_peak_load_n`
    /// is `snatch_peak_load_lbf` in US units; a time (`_s`) is in s in both. A name
    /// without a unit suffix (a deceleration in g, a ratio, a text column) has no unit.
    pub fn column(self, name: &str) -> (String, Option<Shown>) {
        match SUFFIXES.iter().find(|(s, _, _)| name.ends_with(s)) {
            Some((s, dim, us)) => {
                let shown = self.unit(*dim);
                let name = match self {
                    System::Si => name.to_string(),
                    System::Us => format!("{}{us}", &name[..name.len() - s.len()]),
                };
                (name, Some(shown))
            }
            None => (name.to_string(), None),
        }
    }

    /// The SI column a name given in either system stands for (`--plot-y
    /// snatch_peak_load_lbf` is `snatch_peak_load_n`); a name without a US suffix as given.
    pub fn si_column(name: &str) -> String {
        match SUFFIXES.iter().find(|(_, _, us)| name.ends_with(us)) {
            Some((s, _, us)) => format!("{}{s}", &name[..name.len() - us.len()]),
            None => name.to_string(),
        }
    }

    /// A column's name without its unit suffix, SI or US (`snatch_peak_load_n` ->
    /// `snatch_peak_load`), to label it in another unit.
    pub fn base(name: &str) -> &str {
        SUFFIXES
            .iter()
            .flat_map(|(s, _, us)| [*s, *us])
            .find(|s| name.ends_with(s))
            .map_or(name, |s| &name[..name.len() - s.len()])
    }

    /// The unit a column's name says (its SI or US suffix), if it says one.
    pub fn unit_in_name(name: &str) -> Option<Shown> {
        SUFFIXES.iter().find_map(|(s, dim, us)| {
            if name.ends_with(s) {
                Some(System::Si.unit(*dim))
            } else if name.ends_with(us) {
                Some(System::Us.unit(*dim))
            } else {
                None
            }
        })
    }

    /// An input's value as written in a table (`"8 m"`, `"2500 psf"`) in this system at
    /// full precision: `"26.246719160104988 ft"`. A value without a unit, dimensionless
    /// (`"12 %"`), a time or an angle, already in the system's unit, or not a quantity
    /// at all (a table, a name), is kept as written.
    pub fn value_text(self, text: &str) -> String {
        match parse_quantity(text) {
            Ok(q) if q.has_unit && ![Dim::NONE, Dim::TIME, Dim::ANGLE].contains(&q.dim) => {
                let u = self.unit(q.dim);
                if super::split_number(text).1 == u.symbol {
                    // Already in the unit (not through SI and back: "1000 psf" stays).
                    return text.trim().to_string();
                }
                format!("{} {}", u.of(q.si), u.symbol)
            }
            _ => text.to_string(),
        }
    }
}

/// `v` rounded to `digits` significant digits for a text table (the model agrees with
/// an independent implementation to about 1 %: four digits say all it knows), without
/// an exponent below 1e9 and without trailing zeros after the point.
pub fn rounded(v: f64, digits: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..9).contains(&mag) {
        return format!("{:.*e}", digits.saturating_sub(1), v);
    }
    let decimals = digits as i32 - 1 - mag;
    if decimals >= 0 {
        let s = format!("{v:.*}", decimals as usize);
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let p = 10f64.powi(-decimals);
        format!("{:.0}", (v / p).round() * p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_column_renamed_to_us_and_back_is_the_si_column_and_its_unit_reads_back() {
        for name in [
            "snatch_peak_load_n",
            "q_line_stretch_pa",
            "final_velocity_m_s",
            "stage1_drag_area_m2",
            "riser_length_m",
            "pack_mass_kg",
        ] {
            let (us, unit) = System::Us.column(name);
            assert_ne!(us, name);
            assert_eq!(System::si_column(&us), name);
            let unit = unit.unwrap();
            let (f, _) = parse_unit(&unit.symbol).unwrap();
            assert_eq!(f, unit.si_per, "{name}");
            let (si, unit) = System::Si.column(name);
            assert_eq!((si.as_str(), unit.map(|u| u.si_per)), (name, Some(1.0)));
        }
        assert_eq!(System::Us.column("snatch_peak_t_s").1.unwrap().symbol, "s");
        assert_eq!(System::base("snatch_peak_load_lbf"), "snatch_peak_load");
        assert_eq!(System::base("final_velocity_m_s"), "final_velocity");
        assert_eq!(
            System::unit_in_name("x_peak_load_lbf").unwrap().symbol,
            "lbf"
        );
        assert_eq!(
            System::unit_in_name("x_velocity_ft_s").unwrap().symbol,
            "ft/s"
        );
        assert_eq!(
            System::unit_in_name("x_drag_area_m2").unwrap().symbol,
            "m^2"
        );
        for name in ["snatch_deceleration_g", "full_open_dp_d0", "status"] {
            assert_eq!(System::Us.column(name), (name.to_string(), None));
        }
    }

    #[test]
    fn us_units_are_the_exact_definitions() {
        // NIST SP 811: 1 lbf = 4.4482216152605 N, 1 psf = 47.880258980336 Pa, 1 ft = 0.3048 m.
        let f = |d| System::Us.unit(d).si_per;
        assert!((f(Dim::FORCE) - 4.448_221_615_260_5).abs() < 1e-12);
        assert!((f(Dim::PRESSURE) - 47.880_258_980_335_8).abs() < 1e-9);
        assert_eq!(f(Dim::LENGTH), 0.3048);
        assert_eq!(f(Dim::MASS), 0.453_592_37);
        assert_eq!(System::Us.unit(Dim::TIME).symbol, "s");
    }

    #[test]
    fn a_value_in_another_system_is_the_same_quantity() {
        for text in [
            "8 m", "2500 psf", "23.75 ft", "9000 lbf", "41 slug", "3 ft^2",
        ] {
            let si = parse_quantity(text).unwrap().si;
            for sys in [System::Si, System::Us] {
                let q = parse_quantity(&sys.value_text(text)).unwrap();
                assert!((q.si - si).abs() <= 1e-12 * si.abs(), "{text} {sys:?}");
            }
        }
        for kept in ["12 %", "0.5 s", "20 deg", "1.7", "conical"] {
            assert_eq!(System::Us.value_text(kept), kept);
        }
        assert!(System::Us.value_text("8 m").ends_with(" ft"));
        assert_eq!(System::Us.value_text("1000 psf"), "1000 psf");
        assert!(System::Si.value_text("2500 psf").ends_with(" Pa"));
    }

    #[test]
    fn rounding_keeps_the_significant_digits_asked_for() {
        assert_eq!(rounded(1_204_321.0, 4), "1204000");
        assert_eq!(rounded(113.754, 4), "113.8");
        assert_eq!(rounded(0.012345, 3), "0.0123");
        assert_eq!(rounded(2.5, 4), "2.5");
        assert_eq!(rounded(-550_000.0, 4), "-550000");
        assert_eq!(rounded(0.0, 4), "0");
        // Within half a unit of the last digit kept.
        for &v in &[1.0e-3, 0.37, 7.7777, 12345.678, 9.9996e5] {
            let r: f64 = rounded(v, 4).parse().unwrap();
            let half = 0.5 * 10f64.powi(v.log10().floor() as i32 - 3);
            assert!((r - v).abs() <= half * (1.0 + 1e-9), "{v} {r}");
        }
    }
}
