//! Quantities with units, as written in input files: `"23.75 ft"`, `"9000 lbf"`,
//! `"2500 psf"`, `"41 slug"`, `"0.35 slug/ft^3"`; and the system figures are shown in (`System`).
//!
//! Hand-written on purpose: the unit crates on crates.io (`uom`, `dimensioned`) type
//! quantities at compile time but do not parse unit *strings* with the aerospace units
//! this field writes (psf, slug, lbf, kt), and none reports "expected force, got mass"
//! in the words an input file needs. The table below is the whole unit system.

mod system;
pub use system::{rounded, Shown, System};

use std::fmt;

/// Physical dimension as exponents of (length, mass, time, angle).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dim {
    pub l: i8,
    pub m: i8,
    pub t: i8,
    pub a: i8,
}

impl Dim {
    pub const NONE: Dim = Dim::new(0, 0, 0, 0);
    pub const LENGTH: Dim = Dim::new(1, 0, 0, 0);
    pub const MASS: Dim = Dim::new(0, 1, 0, 0);
    pub const TIME: Dim = Dim::new(0, 0, 1, 0);
    pub const ANGLE: Dim = Dim::new(0, 0, 0, 1);
    pub const VELOCITY: Dim = Dim::new(1, 0, -1, 0);
    pub const ACCEL: Dim = Dim::new(1, 0, -2, 0);
    pub const FORCE: Dim = Dim::new(1, 1, -2, 0);
    pub const PRESSURE: Dim = Dim::new(-1, 1, -2, 0);
    pub const DENSITY: Dim = Dim::new(-3, 1, 0, 0);
    pub const AREA: Dim = Dim::new(2, 0, 0, 0);
    pub const LINEAR_DENSITY: Dim = Dim::new(-1, 1, 0, 0);
    /// Damping coefficient of a member: force per unit strain rate (N s).
    pub const FORCE_TIME: Dim = Dim::new(1, 1, -1, 0);
    pub const ANGULAR_RATE: Dim = Dim::new(0, 0, -1, 1);
    pub const RATE: Dim = Dim::new(0, 0, -1, 0);

    pub const fn new(l: i8, m: i8, t: i8, a: i8) -> Dim {
        Dim { l, m, t, a }
    }

    fn mul(self, o: Dim, sign: i8) -> Dim {
        Dim::new(
            self.l + sign * o.l,
            self.m + sign * o.m,
            self.t + sign * o.t,
            self.a + sign * o.a,
        )
    }

    fn pow(self, n: i8) -> Dim {
        Dim::new(self.l * n, self.m * n, self.t * n, self.a * n)
    }

    /// Whether a value of dimension `self` may stand where `want` is expected. Angles are
    /// dimensionless in SI, so a bare number is accepted for an angle (radians) and an
    /// angle unit is refused where a plain ratio is expected only if the exponents differ
    /// in length, mass or time.
    pub fn fits(self, want: Dim) -> bool {
        self.l == want.l
            && self.m == want.m
            && self.t == want.t
            && (self.a == want.a || self.a == 0)
    }

    /// The dimension's entry in `NAMED`, if it has one.
    fn named(self) -> Option<&'static (Dim, &'static str, &'static str)> {
        NAMED.iter().find(|(d, _, _)| *d == self)
    }

    /// The SI unit of a dimension, written as the input files read it ("" for a ratio).
    pub fn si_unit(self) -> String {
        if let Some((_, _, unit)) = self.named() {
            return unit.to_string();
        }
        [
            ("m", self.l),
            ("kg", self.m),
            ("s", self.t),
            ("rad", self.a),
        ]
        .iter()
        .filter(|(_, e)| *e != 0)
        .map(|(u, e)| {
            if *e == 1 {
                u.to_string()
            } else {
                format!("{u}^{e}")
            }
        })
        .collect::<Vec<_>>()
        .join("*")
    }

    /// Human name of a dimension, for error messages.
    pub fn name(self) -> String {
        match self.named() {
            Some((_, name, _)) => name.to_string(),
            None => format!("m^{} kg^{} s^{} rad^{}", self.l, self.m, self.t, self.a),
        }
    }
}

/// The dimensions the input files use: their names in messages and their SI units.
const NAMED: [(Dim, &str, &str); 15] = [
    (Dim::NONE, "a plain number", ""),
    (Dim::LENGTH, "a length", "m"),
    (Dim::MASS, "a mass", "kg"),
    (Dim::TIME, "a time", "s"),
    (Dim::ANGLE, "an angle", "rad"),
    (Dim::VELOCITY, "a velocity", "m/s"),
    (Dim::ACCEL, "an acceleration", "m/s^2"),
    (Dim::FORCE, "a force", "N"),
    (Dim::PRESSURE, "a pressure", "Pa"),
    (Dim::DENSITY, "a density", "kg/m^3"),
    (Dim::AREA, "an area", "m^2"),
    (Dim::LINEAR_DENSITY, "a mass per length", "kg/m"),
    (Dim::FORCE_TIME, "a force times time (N s)", "N*s"),
    (Dim::ANGULAR_RATE, "an angular rate", "rad/s"),
    (Dim::RATE, "a rate (1/s)", "1/s"),
];

/// A value converted to SI with the dimension its unit carried.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantity {
    pub si: f64,
    pub dim: Dim,
    /// False for a bare number (SI by convention, dimension taken from the field).
    pub has_unit: bool,
}

/// Why a quantity string could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum UnitError {
    Number(String),
    UnknownUnit(String),
    Syntax(String),
}

impl fmt::Display for UnitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            UnitError::Number(s) => write!(f, "'{s}' does not start with a number"),
            UnitError::UnknownUnit(u) => write!(
                f,
                "unknown unit '{u}' (known: {})",
                UNITS.iter().map(|u| u.0).collect::<Vec<_>>().join(" ")
            ),
            UnitError::Syntax(s) => write!(f, "cannot read unit expression '{s}'"),
        }
    }
}

const FT: f64 = 0.3048;
const LBM: f64 = 0.453_592_37;
/// Standard gravity, m/s^2 (exact by definition).
pub const G0: f64 = 9.80665;
const LBF: f64 = LBM * G0;

/// (symbol, factor to SI, dimension).
const UNITS: &[(&str, f64, Dim)] = &[
    ("m", 1.0, Dim::LENGTH),
    ("km", 1000.0, Dim::LENGTH),
    ("cm", 0.01, Dim::LENGTH),
    ("mm", 0.001, Dim::LENGTH),
    ("ft", FT, Dim::LENGTH),
    ("in", 0.0254, Dim::LENGTH),
    ("kg", 1.0, Dim::MASS),
    ("g", 0.001, Dim::MASS),
    ("lb", LBM, Dim::MASS),
    ("lbm", LBM, Dim::MASS),
    ("oz", LBM / 16.0, Dim::MASS),
    ("slug", LBF / FT, Dim::MASS),
    ("s", 1.0, Dim::TIME),
    ("ms", 1e-3, Dim::TIME),
    ("us", 1e-6, Dim::TIME),
    ("min", 60.0, Dim::TIME),
    ("N", 1.0, Dim::FORCE),
    ("kN", 1000.0, Dim::FORCE),
    ("lbf", LBF, Dim::FORCE),
    ("kgf", G0, Dim::FORCE),
    ("Pa", 1.0, Dim::PRESSURE),
    ("kPa", 1000.0, Dim::PRESSURE),
    ("psf", LBF / (FT * FT), Dim::PRESSURE),
    ("psi", LBF / (0.0254 * 0.0254), Dim::PRESSURE),
    ("kt", 1852.0 / 3600.0, Dim::VELOCITY),
    ("rad", 1.0, Dim::ANGLE),
    ("deg", std::f64::consts::PI / 180.0, Dim::ANGLE),
    ("%", 0.01, Dim::NONE),
];

/// The units a value of dimension `want` may be written in, for a message: the named
/// units of that dimension, else its SI unit and the same in feet and pounds.
pub fn units_for(want: Dim) -> Vec<String> {
    let mut out: Vec<String> = UNITS
        .iter()
        .filter(|u| u.2 == want)
        .map(|u| u.0.to_string())
        .collect();
    let si = want.si_unit();
    if !si.is_empty() && !out.contains(&si) {
        out.insert(0, si.clone());
        let us = si.replace("m", "ft").replace("kg", "lb");
        if us != si && !out.contains(&us) {
            out.push(us);
        }
    }
    out
}

fn base_unit(sym: &str) -> Result<(f64, Dim), UnitError> {
    if sym == "1" {
        return Ok((1.0, Dim::NONE));
    }
    UNITS
        .iter()
        .find(|u| u.0 == sym)
        .map(|u| (u.1, u.2))
        .ok_or_else(|| UnitError::UnknownUnit(sym.to_string()))
}

/// Parses a unit expression such as `lbf`, `slug/ft^3`, `N*s`, `m/s^2`.
pub fn parse_unit(expr: &str) -> Result<(f64, Dim), UnitError> {
    let expr = expr.trim();
    if expr.is_empty() {
        return Ok((1.0, Dim::NONE));
    }
    let mut factor = 1.0;
    let mut dim = Dim::NONE;
    let mut sign: i8 = 1;
    let mut rest = expr;
    loop {
        let end = rest.find(['*', '/']).unwrap_or(rest.len());
        let term = rest[..end].trim();
        if term.is_empty() {
            return Err(UnitError::Syntax(expr.to_string()));
        }
        let (sym, pow) = match term.split_once('^') {
            Some((s, p)) => {
                let p: i8 = p
                    .trim()
                    .parse()
                    .map_err(|_| UnitError::Syntax(expr.to_string()))?;
                (s.trim(), p)
            }
            None => {
                // `ft2`, `m3` style exponents
                let digits = term.trim_start_matches(|c: char| !c.is_ascii_digit());
                if !digits.is_empty() && term.len() > digits.len() && digits.len() == 1 {
                    (&term[..term.len() - 1], digits.parse().unwrap_or(1))
                } else {
                    (term, 1)
                }
            }
        };
        let (f, d) = base_unit(sym)?;
        factor *= f.powi((sign * pow) as i32);
        dim = dim.mul(d.pow(pow), sign);
        if end == rest.len() {
            break;
        }
        sign = if rest.as_bytes()[end] == b'/' { -1 } else { 1 };
        rest = &rest[end + 1..];
    }
    Ok((factor, dim))
}

/// Parses `"<number> <unit>"` (the space is optional: `"23%"`, `"11ms"`).
/// A quantity's text split into its number and its unit (both trimmed; the unit may be
/// empty): `"0.05 s"` -> `("0.05", "s")`.
pub fn split_number(text: &str) -> (&str, &str) {
    let t = text.trim();
    let num_end = t
        .char_indices()
        .find(|&(i, c)| {
            !(c.is_ascii_digit()
                || c == '.'
                || c == '_'
                || ((c == '-' || c == '+')
                    && (i == 0 || matches!(t.as_bytes()[i - 1], b'e' | b'E')))
                || ((c == 'e' || c == 'E') && i > 0))
        })
        .map(|(i, _)| i)
        .unwrap_or(t.len());
    // A unit may itself start with 'e'... none in the table does, so the greedy scan is safe.
    (&t[..num_end], t[num_end..].trim())
}

pub fn parse_quantity(text: &str) -> Result<Quantity, UnitError> {
    let (number, unit) = split_number(text);
    let num: f64 = number
        .replace('_', "")
        .parse()
        .map_err(|_| UnitError::Number(text.trim().to_string()))?;
    let (factor, dim) = parse_unit(unit)?;
    Ok(Quantity {
        si: num * factor,
        dim,
        has_unit: !unit.is_empty(),
    })
}

/// Newtons to pounds-force, for reports.
pub fn n_to_lbf(n: f64) -> f64 {
    n / LBF
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_named_si_unit_reads_back_as_its_dimension_with_factor_one() {
        for (d, _, unit) in NAMED.iter().filter(|n| !n.2.is_empty()) {
            let q = parse_quantity(&format!("1 {unit}")).unwrap();
            assert_eq!((q.dim, q.si), (*d, 1.0), "{unit}");
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    #[test]
    fn conversions_match_exact_definitions() {
        // NIST SP 811 exact factors.
        assert!(close(parse_quantity("1 ft").unwrap().si, 0.3048));
        assert!(close(
            parse_quantity("1 lbf").unwrap().si,
            4.448_221_615_260_5
        ));
        assert!(close(
            parse_quantity("1 slug").unwrap().si,
            14.593_902_937_206_4
        ));
        assert!(close(
            parse_quantity("1 psf").unwrap().si,
            47.880_258_980_335_8
        ));
        assert!(close(parse_quantity("23 %").unwrap().si, 0.23));
        assert!(close(parse_quantity("11ms").unwrap().si, 0.011));
        assert!(close(
            parse_quantity("180 deg").unwrap().si,
            std::f64::consts::PI
        ));
    }

    #[test]
    fn compound_units_carry_dimensions() {
        let q = parse_quantity("0.002 slug/ft^3").unwrap();
        assert_eq!(q.dim, Dim::DENSITY);
        assert!(close(
            q.si,
            0.002 * 14.593_902_937_206_4 / 0.3048f64.powi(3)
        ));
        assert_eq!(parse_quantity("3 lb/ft").unwrap().dim, Dim::LINEAR_DENSITY);
        assert_eq!(parse_quantity("3 ft2").unwrap().dim, Dim::AREA);
        assert_eq!(parse_quantity("1 m/s^2").unwrap().dim, Dim::ACCEL);
        assert_eq!(parse_quantity("1 N*s").unwrap().dim, Dim::FORCE_TIME);
        assert_eq!(parse_quantity("-1.5e-3 s").unwrap().si, -1.5e-3);
    }

    #[test]
    fn bad_units_are_named() {
        assert_eq!(
            parse_quantity("3 furlong"),
            Err(UnitError::UnknownUnit("furlong".into()))
        );
        assert!(matches!(parse_quantity("ft"), Err(UnitError::Number(_))));
        assert!(matches!(parse_quantity("1 ft/"), Err(UnitError::Syntax(_))));
    }
}
