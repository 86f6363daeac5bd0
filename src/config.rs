//! Input files: TOML with a unit on every quantity, read once into validated `Params`.
//!
//! Errors name the file, the line and the field path, and say what was expected. Every
//! key of the file must be one this reader knows: a misspelt key is an error, never a
//! silently ignored value.

use crate::atmosphere::{Atmosphere, Us76};
use crate::model::crown;
use crate::params::*;
use crate::table::{Line, LoadStrain, Table1};
use crate::units::{parse_quantity, Dim, G0};
use std::collections::BTreeSet;
use std::fmt;
use std::path::Path;

/// A problem with an input file or an override.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub file: String,
    pub line: Option<usize>,
    /// Dotted field path, e.g. `bag.response_time`.
    pub path: String,
    pub message: String,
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

impl std::error::Error for ConfigError {}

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
            message: format!("cannot read the file: {e}"),
        })?;
        Source::from_text(&file, text)
    }

    /// Parses TOML text; `file` names it in errors.
    pub fn from_text(file: &str, text: String) -> Result<Source, ConfigError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| ConfigError {
            file: file.to_string(),
            line: e.span().map(|s| line_of(&text, s.start)),
            path: String::new(),
            message: format!("not valid TOML: {}", e.message()),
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
            message: m,
        };
        let (path, raw) = assignment
            .split_once('=')
            .ok_or_else(|| err("expected PATH=VALUE".into()))?;
        let path = path.trim();
        if path.is_empty() || path.split('.').any(|k| k.trim().is_empty()) {
            return Err(err(
                "the path must be dotted keys, e.g. bag.response_time".into()
            ));
        }
        let raw = raw.trim();
        let value = match format!("v = {raw}").parse::<toml::Table>() {
            Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
            Err(_) => toml::Value::String(raw.to_string()),
        };
        // Segments: table keys, with `key[i]` (or a bare number) indexing an array.
        let mut segs: Vec<Seg> = vec![];
        for k in path.split('.').map(str::trim) {
            match k.split_once('[') {
                Some((name, rest)) => {
                    let i = rest
                        .strip_suffix(']')
                        .and_then(|x| x.parse::<usize>().ok())
                        .ok_or_else(|| err(format!("bad index in '{k}' (expected name[N])")))?;
                    segs.push(Seg::Key(name.to_string()));
                    segs.push(Seg::Index(i));
                }
                None => match k.parse::<usize>() {
                    Ok(i) => segs.push(Seg::Index(i)),
                    Err(_) => segs.push(Seg::Key(k.to_string())),
                },
            }
        }
        let Some(Seg::Key(last)) = segs.pop() else {
            return Err(err("the path must end with a key name".into()));
        };
        let mut cur = &mut self.table;
        let mut i = 0;
        while i < segs.len() {
            let Seg::Key(k) = &segs[i] else {
                return Err(err("an index must follow an array name".into()));
            };
            let entry = cur
                .entry(k.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            let mut v = entry;
            while let Some(Seg::Index(n)) = segs.get(i + 1) {
                let len = v.as_array().map(|a| a.len());
                v = match v {
                    toml::Value::Array(a) if *n < a.len() => &mut a[*n],
                    _ => {
                        return Err(err(format!(
                            "'{k}' has no element {n} (it has {})",
                            len.map_or("no elements: it is not a list".to_string(), |l| format!(
                                "{l}"
                            ))
                        )))
                    }
                };
                i += 1;
            }
            cur = match v {
                toml::Value::Table(tt) => tt,
                _ => return Err(err(format!("'{k}' is not a table in the input"))),
            };
            i += 1;
        }
        // V_0 is given one way or the other: overriding one replaces the other.
        if let Some(other) = match path {
            "deployment.velocity" => Some("dynamic_pressure"),
            "deployment.dynamic_pressure" => Some("velocity"),
            _ => None,
        } {
            cur.remove(other);
        }
        cur.insert(last, value);
        self.overridden.insert(path.replace(' ', ""));
        self.overrides.push(format!("{path}={raw}"));
        Ok(())
    }

    /// The table with overrides applied, as TOML text (what a recording keeps so that
    /// a run can be repeated exactly).
    pub fn resolved_toml(&self) -> String {
        toml::to_string(&self.table).unwrap_or_default()
    }

    fn line_of_path(&self, path: &str) -> Option<usize> {
        if self.overridden.contains(path) {
            return None;
        }
        let doc = toml_edit::Document::parse(self.text.as_str()).ok()?;
        let mut item = doc.as_item();
        let mut best = None;
        for key in path.split('.') {
            let (k, idx) = match key.split_once('[') {
                Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
                None => (key, None),
            };
            if let Some(tl) = item.as_table_like() {
                if let Some((kk, it)) = tl.get_key_value(k) {
                    best = kk.span().or(it.span()).or(best);
                    item = it;
                } else {
                    break;
                }
            } else {
                break;
            }
            if let Some(i) = idx {
                match item.get(i) {
                    Some(it) => {
                        best = it.span().or(best);
                        item = it;
                    }
                    None => break,
                }
            }
        }
        best.map(|s| line_of(&self.text, s.start))
    }
}

/// Levenshtein distance (for "did you mean" hints; a dozen lines, not worth a crate).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

enum Seg {
    Key(String),
    Index(usize),
}

/// Reads values out of a `Source` by dotted path, remembering which keys were read.
struct Reader<'a> {
    src: &'a Source,
    used: BTreeSet<String>,
}

impl<'a> Reader<'a> {
    fn err(&self, path: &str, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: if self.src.overridden.contains(path) {
                format!("{} (--set)", self.src.file)
            } else {
                self.src.file.clone()
            },
            line: self.src.line_of_path(path),
            path: path.to_string(),
            message: message.into(),
        }
    }

    /// The value at a dotted path, without marking it as read.
    fn peek(&self, path: &str) -> Option<&'a toml::Value> {
        let mut parts = path.split('.');
        let mut v = self.src.table.get(parts.next()?)?;
        for k in parts {
            v = v.as_table()?.get(k)?;
        }
        Some(v)
    }

    fn get(&mut self, path: &str) -> Option<&'a toml::Value> {
        self.used.insert(path.to_string());
        self.peek(path)
    }

    fn has(&self, path: &str) -> bool {
        self.peek(path).is_some()
    }

    fn required(&mut self, path: &str) -> Result<&'a toml::Value, ConfigError> {
        match self.get(path) {
            Some(v) => Ok(v),
            None => {
                let hint = self.similar_key(path).map_or(String::new(), |k| {
                    format!(" (the file has '{k}': a misspelling?)")
                });
                Err(self.err(path, format!("missing (this field is required){hint}")))
            }
        }
    }

    /// A key next to `path`'s place in the file that is spelt almost like it.
    fn similar_key(&self, path: &str) -> Option<String> {
        let (parent, name) = path.rsplit_once('.').unwrap_or(("", path));
        let mut t = &self.src.table;
        for k in parent.split('.').filter(|k| !k.is_empty()) {
            t = t.get(k)?.as_table()?;
        }
        t.keys()
            .filter(|k| k.as_str() != name && edit_distance(k, name) <= 2)
            .map(|k| {
                if parent.is_empty() {
                    k.clone()
                } else {
                    format!("{parent}.{k}")
                }
            })
            .next()
    }

    fn value_quantity(&self, path: &str, v: &toml::Value, dim: Dim) -> Result<f64, ConfigError> {
        let q = match v {
            toml::Value::Float(x) => *x,
            toml::Value::Integer(i) => *i as f64,
            toml::Value::String(s) => {
                let q = parse_quantity(s).map_err(|e| self.err(path, format!("{e}")))?;
                if q.has_unit && !q.dim.fits(dim) {
                    let hint = if q.dim == Dim::MASS && dim == Dim::FORCE {
                        " ('lb' is pound-mass: write 'lbf' for a force)"
                    } else {
                        ""
                    };
                    return Err(self.err(
                        path,
                        format!(
                            "expected {}, got {} (\"{s}\"){hint}",
                            dim.name(),
                            q.dim.name()
                        ),
                    ));
                }
                q.si
            }
            other => {
                return Err(self.err(
                    path,
                    format!(
                        "expected {} as a number or a string with a unit, got {}",
                        dim.name(),
                        other.type_str()
                    ),
                ))
            }
        };
        if !q.is_finite() {
            return Err(self.err(path, "must be a finite number"));
        }
        Ok(q)
    }

    fn qty(&mut self, path: &str, dim: Dim) -> Result<f64, ConfigError> {
        let v = self.required(path)?;
        self.value_quantity(path, v, dim)
    }

    fn qty_opt(&mut self, path: &str, dim: Dim) -> Result<Option<f64>, ConfigError> {
        match self.get(path) {
            Some(v) => self.value_quantity(path, v, dim).map(Some),
            None => Ok(None),
        }
    }

    fn qty_or(&mut self, path: &str, dim: Dim, default: f64) -> Result<f64, ConfigError> {
        Ok(self.qty_opt(path, dim)?.unwrap_or(default))
    }

    fn positive(&mut self, path: &str, dim: Dim) -> Result<f64, ConfigError> {
        let x = self.qty(path, dim)?;
        if x <= 0.0 {
            return Err(self.err(path, format!("must be positive (got {x})")));
        }
        Ok(x)
    }

    fn non_negative(&mut self, path: &str, dim: Dim) -> Result<f64, ConfigError> {
        let x = self.qty(path, dim)?;
        if x < 0.0 {
            return Err(self.err(path, format!("must not be negative (got {x})")));
        }
        Ok(x)
    }

    fn fraction(&mut self, path: &str) -> Result<f64, ConfigError> {
        let x = self.qty(path, Dim::NONE)?;
        if !(0.0..1.0).contains(&x) {
            return Err(self.err(path, format!("must be a fraction in [0, 1) (got {x})")));
        }
        Ok(x)
    }

    fn count(&mut self, path: &str) -> Result<f64, ConfigError> {
        match self.required(path)? {
            toml::Value::Integer(i) if *i > 0 => Ok(*i as f64),
            other => Err(self.err(
                path,
                format!("expected a positive whole number, got {other}"),
            )),
        }
    }

    fn string(&mut self, path: &str) -> Result<Option<&'a str>, ConfigError> {
        match self.get(path) {
            None => Ok(None),
            Some(toml::Value::String(s)) => Ok(Some(s)),
            Some(other) => Err(self.err(path, format!("expected a string, got {other}"))),
        }
    }

    fn boolean(&mut self, path: &str, default: bool) -> Result<bool, ConfigError> {
        match self.get(path) {
            None => Ok(default),
            Some(toml::Value::Boolean(b)) => Ok(*b),
            Some(other) => Err(self.err(path, format!("expected true or false, got {other}"))),
        }
    }

    /// A list of `[x, y]` pairs with the given dimensions.
    fn pairs(&mut self, path: &str, dx: Dim, dy: Dim) -> Result<Vec<(f64, f64)>, ConfigError> {
        let v = self.required(path)?;
        let arr = v
            .as_array()
            .ok_or_else(|| self.err(path, "expected a list of [x, y] pairs"))?;
        let mut out = Vec::with_capacity(arr.len());
        for (i, pt) in arr.iter().enumerate() {
            let ip = format!("{path}[{i}]");
            let pair = pt
                .as_array()
                .filter(|a| a.len() == 2)
                .ok_or_else(|| self.err(&ip, "expected a pair [x, y]"))?;
            out.push((
                self.value_quantity(&ip, &pair[0], dx)?,
                self.value_quantity(&ip, &pair[1], dy)?,
            ));
        }
        Ok(out)
    }

    fn load_strain(&mut self, path: &str) -> Result<LoadStrain, ConfigError> {
        let pts = self.pairs(path, Dim::NONE, Dim::FORCE)?;
        LoadStrain::new(pts).map_err(|m| self.err(path, format!("load-strain table {m}")))
    }

    fn member(&mut self, base: &str, count: f64) -> Result<Member, ConfigError> {
        let curve = self.load_strain(&format!("{base}.load_strain"))?;
        let p = format!("{base}.damping");
        let damping_n_s = self.qty_or(&p, Dim::FORCE_TIME, 0.0)?;
        if damping_n_s < 0.0 {
            return Err(self.err(&p, "must not be negative"));
        }
        let p = format!("{base}.rated_strength");
        let rated_strength_n = self.qty_or(&p, Dim::FORCE, curve.last_load_n())?;
        let p2 = format!("{base}.design_factor");
        let design_factor = self.qty_or(&p2, Dim::NONE, 1.0)?;
        let (rated_strength_n, design_factor) =
            self.strength(&p, rated_strength_n, &p2, design_factor)?;
        Ok(Member {
            count,
            curve,
            damping_n_s,
            rated_strength_n,
            design_factor,
        })
    }

    /// A member's rated strength and design factor must be positive (and finite).
    fn strength(
        &self,
        rated_path: &str,
        rated: f64,
        factor_path: &str,
        factor: f64,
    ) -> Result<(f64, f64), ConfigError> {
        if !(rated > 0.0 && rated.is_finite()) {
            return Err(self.err(
                rated_path,
                format!(
                    "must be a positive force (the breaking strength of one member), got {rated} N"
                ),
            ));
        }
        if !(factor > 0.0 && factor.is_finite()) {
            return Err(self.err(
                factor_path,
                format!("must be a positive number (typically 1.5 to 2), got {factor}"),
            ));
        }
        Ok((rated, factor))
    }

    /// A straight line of a coefficient against porosity, given as two points.
    fn line(&mut self, path: &str, dy: Dim) -> Result<Line, ConfigError> {
        let pts = self.pairs(path, Dim::NONE, dy)?;
        if pts.len() != 2 || pts[0].0 == pts[1].0 {
            return Err(self.err(
                path,
                "expected two points [porosity, value] at different porosities (a straight line)",
            ));
        }
        Ok(Line::through(pts[0].0, pts[0].1, pts[1].0, pts[1].1))
    }

    /// Every key in the file must have been read.
    fn check_unused(&self) -> Result<(), ConfigError> {
        fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
            for (k, v) in t {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match v {
                    toml::Value::Table(tt) => walk(&p, tt, out),
                    _ => out.push(p),
                }
            }
        }
        let mut all = vec![];
        walk("", &self.src.table, &mut all);
        for p in all {
            if !self.used.contains(&p) {
                return Err(self.err(
                    &p,
                    "unknown field (check its spelling against configs/README.md)",
                ));
            }
        }
        Ok(())
    }
}

/// Builds validated parameters from a source (file plus overrides).
pub fn build(src: &Source) -> Result<Params, ConfigError> {
    let mut r = Reader {
        src,
        used: BTreeSet::new(),
    };
    let r = &mut r;
    // Read by `calibrate`, not by the model.
    r.used.insert("calibration.anchor".into());
    // Read by `sweep --monte-carlo`.
    r.used.insert("sweep.random".into());
    let name = r.string("name")?.unwrap_or("unnamed").to_string();

    let gravity_m_s2 = r.qty_or("environment.gravity", Dim::ACCEL, G0)?;
    if gravity_m_s2 < 0.0 {
        return Err(r.err("environment.gravity", "must not be negative"));
    }
    // `atmosphere.density` overrides the model (0 is a vacuum).
    let model = r.string("atmosphere.model")?.unwrap_or("us1976");
    if model != "us1976" {
        return Err(r.err(
            "atmosphere.model",
            format!("unknown model '{model}' (expected \"us1976\", or give atmosphere.density)"),
        ));
    }
    let (atmosphere, atmosphere_description) =
        match r.qty_opt("atmosphere.density", Dim::DENSITY)? {
            Some(d) if d < 0.0 => return Err(r.err("atmosphere.density", "must not be negative")),
            Some(d) => (
                Atmosphere::Constant { density_kg_m3: d },
                format!("constant density {d} kg/m^3"),
            ),
            None => (
                Atmosphere::Standard1976(Us76::new()),
                "US Standard Atmosphere 1976".into(),
            ),
        };
    let deployment_altitude_m = r.qty("deployment.altitude", Dim::LENGTH)?;
    let flight_path_angle_rad = r.qty("deployment.flight_path_angle", Dim::ANGLE)?;
    if flight_path_angle_rad.abs() > std::f64::consts::FRAC_PI_2 + 1e-12 {
        return Err(r.err(
            "deployment.flight_path_angle",
            "must be between -90 deg and 90 deg (measured below the horizontal)",
        ));
    }
    let rho0 = atmosphere.at(deployment_altitude_m).density_kg_m3;
    let has_v = r.has("deployment.velocity");
    let has_q = r.has("deployment.dynamic_pressure");
    let deployment_velocity_m_s = match (has_v, has_q) {
        (true, true) => {
            return Err(r.err(
                "deployment.velocity",
                "give either deployment.velocity or deployment.dynamic_pressure, not both",
            ))
        }
        (false, false) => {
            return Err(r.err(
                "deployment",
                "missing deployment.velocity or deployment.dynamic_pressure",
            ))
        }
        (true, false) => r.positive("deployment.velocity", Dim::VELOCITY)?,
        (false, true) => {
            let q = r.positive("deployment.dynamic_pressure", Dim::PRESSURE)?;
            if rho0 <= 0.0 {
                return Err(r.err(
                    "deployment.dynamic_pressure",
                    "cannot be turned into a velocity in a vacuum: give deployment.velocity",
                ));
            }
            (2.0 * q / rho0).sqrt()
        }
    };
    let initial_length_m = r.positive("deployment.initial_length", Dim::LENGTH)?;
    let bag_ejection_velocity_m_s =
        r.qty_or("deployment.bag_ejection_velocity", Dim::VELOCITY, 0.0)?;
    if bag_ejection_velocity_m_s < 0.0 || bag_ejection_velocity_m_s >= deployment_velocity_m_s {
        return Err(r.err(
            "deployment.bag_ejection_velocity",
            "must be at least 0 and below the deployment velocity",
        ));
    }

    let forebody_mass_kg = r.positive("forebody.mass", Dim::MASS)?;
    let forebody_drag_area_m2 = r.non_negative("forebody.drag_area", Dim::AREA)?;
    let pilot_drag_area_m2 = r.non_negative("pilot.drag_area", Dim::AREA)?;

    let bag_empty_mass_kg = r.positive("bag.mass", Dim::MASS)?;
    let bag_internal_force_n = r.non_negative("bag.internal_force", Dim::FORCE)?;
    let bag_response_time = response_time(r)?;
    let strip_velocity_floor_m_s = r.qty_or("bag.strip_velocity_floor", Dim::VELOCITY, 0.1)?;
    if strip_velocity_floor_m_s <= 0.0 {
        return Err(r.err("bag.strip_velocity_floor", "must be positive"));
    }

    let n_lines = r.count("lines.count")?;
    let line_length_m = r.positive("lines.length", Dim::LENGTH)?;
    let line_mass_kg = r.positive("lines.mass", Dim::MASS)?;
    let lines = r.member("lines", n_lines)?;
    let cutter_station_m = r.positive("bag.cutter_station", Dim::LENGTH)?;
    if cutter_station_m > line_length_m {
        return Err(r.err(
            "bag.cutter_station",
            format!(
                "the cutter ({cutter_station_m:.4} m) must be on the suspension lines (length {line_length_m:.4} m)"
            ),
        ));
    }
    if cutter_station_m <= initial_length_m {
        return Err(r.err(
            "bag.cutter_station",
            "must lie beyond deployment.initial_length (the line already out at first motion)",
        ));
    }

    let nominal_diameter_m = r.positive("canopy.nominal_diameter", Dim::LENGTH)?;
    let gores = r.count("canopy.gores")?;
    let gore_length_m = r.positive("canopy.gore_length", Dim::LENGTH)?;
    let vent_radius_m = 0.5 * r.non_negative("canopy.vent_diameter", Dim::LENGTH)?;
    let porosity = r.fraction("canopy.porosity")?;
    let radials = r.member("canopy.radials", gores)?;
    let cloth_kg = r.positive("canopy.cloth_mass", Dim::MASS)?;
    let radial_kg = r.non_negative("canopy.radial_mass", Dim::MASS)?;
    let skirt_hardware_kg = r.non_negative("canopy.skirt_mass", Dim::MASS)?;
    let taper = r.qty("canopy.mass_taper", Dim::NONE)?;
    if !(0.0..=1.0).contains(&taper) {
        return Err(r.err(
            "canopy.mass_taper",
            "must be in [0, 1]: cloth mass per length at the vent over that at the skirt",
        ));
    }
    let crown_eccentricity = r.qty_or("canopy.crown_eccentricity", Dim::NONE, 0.6)?;
    if !(crown_eccentricity > 0.0 && crown_eccentricity <= 1.0) {
        return Err(r.err("canopy.crown_eccentricity", "must be in (0, 1]"));
    }
    let b_xc = r.qty_or("canopy.apparent_mass.axial", Dim::NONE, 0.25)?;
    let b_rs = r.qty_or("canopy.apparent_mass.skirt_radial", Dim::NONE, 0.5)?;
    let b_rc = r.qty_or("canopy.apparent_mass.canopy_radial", Dim::NONE, 0.5)?;
    for (p, v) in [
        ("canopy.apparent_mass.axial", b_xc),
        ("canopy.apparent_mass.skirt_radial", b_rs),
        ("canopy.apparent_mass.canopy_radial", b_rc),
    ] {
        if v < 0.0 {
            return Err(r.err(p, "must not be negative"));
        }
    }
    let cd_line = r.line("canopy.coefficients.drag", Dim::NONE)?;
    let kr_line = r.line("canopy.coefficients.radial_ratio", Dim::NONE)?;
    let theta_r_line = r.line("canopy.coefficients.overinflation_angle", Dim::ANGLE)?;
    let initial_skirt_radius_m = r.positive("canopy.initial_skirt_radius", Dim::LENGTH)?;
    let initial_canopy_radius_m = r.positive("canopy.initial_canopy_radius", Dim::LENGTH)?;
    let min_skirt_radius_m = r.positive("canopy.min_skirt_radius", Dim::LENGTH)?;
    let min_uninflated_length_m = r.positive("canopy.min_uninflated_length", Dim::LENGTH)?;
    let attach_bag = r.boolean("canopy.attach_bag", false)?;

    // Phase I distribution along sigma, and the phase II canopy distribution.
    let rho_lines = line_mass_kg / line_length_m;
    let mut seg = vec![Segment {
        from_m: 0.0,
        to_m: line_length_m,
        rho_from_kg_m: rho_lines,
        rho_to_kg_m: rho_lines,
    }];
    let canopy_segments = canopy_distribution(
        r,
        gore_length_m,
        cloth_kg,
        radial_kg,
        skirt_hardware_kg,
        taper,
    )?;
    for s in &canopy_segments {
        seg.push(Segment {
            from_m: s.from_m + line_length_m,
            to_m: s.to_m + line_length_m,
            ..*s
        });
    }
    let deploy_mass = MassLine::new(seg);
    // Phase II: skirt hardware concentrated at the skirt point, the cloth tapering
    // linearly from skirt to vent over the whole gore, radials uniform (the paper's
    // simplified inflation distribution, Fig. 4a; packing effects of phase I are gone
    // once the canopy is out of the bag).
    let rad = radial_kg / gore_length_m;
    let rho_s = 2.0 * cloth_kg / (gore_length_m * (1.0 + taper));
    let canopy_mass = MassLine::new(vec![Segment {
        from_m: 0.0,
        to_m: gore_length_m,
        rho_from_kg_m: rho_s + rad,
        rho_to_kg_m: rho_s * taper + rad,
    }]);

    // Reefing stages.
    let cut_reference = match r.string("reefing.reference")?.unwrap_or("line_stretch") {
        "line_stretch" => CutReference::LineStretch,
        "first_motion" => CutReference::FirstMotion,
        "full_extension" => CutReference::FullExtension,
        other => {
            return Err(r.err(
                "reefing.reference",
                format!(
                "unknown event '{other}' (expected line_stretch, first_motion or full_extension)"
            ),
            ))
        }
    };
    let mut stages = vec![];
    let stage_list = match r.get("reefing.stage") {
        None => vec![],
        Some(toml::Value::Array(a)) => a.clone(),
        Some(_) => return Err(r.err("reefing.stage", "expected [[reefing.stage]] tables")),
    };
    for (i, st) in stage_list.iter().enumerate() {
        let base = format!("reefing.stage[{i}]");
        let t = st
            .as_table()
            .ok_or_else(|| r.err(&base, "expected a table"))?;
        stages.push(reef_stage(r, &base, t, porosity)?);
    }
    for w in stages.windows(2) {
        if w[1].cut_time_s <= w[0].cut_time_s {
            return Err(r.err(
                "reefing.stage",
                "cut times must increase from stage to stage",
            ));
        }
        if w[1].line_length_m <= w[0].line_length_m {
            return Err(r.err(
                "reefing.stage",
                "reefing-line lengths must increase from stage to stage",
            ));
        }
    }
    let constraint_omega_rad_s = r.qty_or("constraint.omega", Dim::ANGULAR_RATE, 300.0)?;
    if constraint_omega_rad_s <= 0.0 {
        return Err(r.err("constraint.omega", "must be positive"));
    }

    let rtol = r.qty_or("integrator.rtol", Dim::NONE, 1e-7)?;
    let atol = r.qty_or("integrator.atol", Dim::NONE, 1e-9)?;
    let max_step_s = r.qty_or("integrator.max_step", Dim::TIME, 0.01)?;
    let min_step_s = r.qty_or("integrator.min_step", Dim::TIME, 1e-12)?;
    let initial_step_s = r.qty_or("integrator.initial_step", Dim::TIME, 1e-5)?;
    let event_tolerance_s = r.qty_or("integrator.event_tolerance", Dim::TIME, 1e-9)?;
    for (p, v) in [
        ("integrator.rtol", rtol),
        ("integrator.atol", atol),
        ("integrator.max_step", max_step_s),
        ("integrator.min_step", min_step_s),
        ("integrator.initial_step", initial_step_s),
        ("integrator.event_tolerance", event_tolerance_s),
    ] {
        if v <= 0.0 {
            return Err(r.err(p, format!("must be positive (got {v})")));
        }
    }
    if event_tolerance_s > 1e-6 {
        return Err(r.err("integrator.event_tolerance", "must be at most 1e-6 s"));
    }
    if min_step_s >= max_step_s {
        return Err(r.err("integrator.min_step", "must be below integrator.max_step"));
    }

    let end_time_s = r.positive("simulation.end_time", Dim::TIME)?;
    let after_full_open_s = r.qty_opt("simulation.after_full_open", Dim::TIME)?;
    if let Some(a) = after_full_open_s {
        if a < 0.0 {
            return Err(r.err("simulation.after_full_open", "must not be negative"));
        }
    }
    let steady_descent_g = r.qty_opt("simulation.steady_descent", Dim::NONE)?;
    if let Some(s) = steady_descent_g {
        if s <= 0.0 {
            return Err(r.err(
                "simulation.steady_descent",
                "must be positive (an acceleration in g)",
            ));
        }
    }
    let steady_hold_s = r.qty_or("simulation.steady_hold", Dim::TIME, 0.5)?;
    if steady_hold_s < 0.0 {
        return Err(r.err("simulation.steady_hold", "must not be negative"));
    }
    r.check_unused()?;

    let p = Params {
        name,
        gravity_m_s2,
        atmosphere,
        atmosphere_description,
        forebody_mass_kg,
        forebody_drag_area_m2,
        pilot_drag_area_m2,
        bag_empty_mass_kg,
        bag_internal_force_n,
        bag_response_time,
        cutter_station_m,
        initial_length_m,
        strip_velocity_floor_m_s,
        lines,
        line_length_m,
        line_mass_kg,
        nominal_diameter_m,
        gore_length_m,
        vent_radius_m,
        porosity,
        radials,
        deploy_mass,
        canopy_mass,
        skirt_hardware_kg,
        crown_eccentricity,
        crown: crown::CrownTable::new(crown_eccentricity),
        b_xc,
        b_rs,
        b_rc,
        cd_line,
        kr_line,
        theta_r_line,
        initial_skirt_radius_m,
        initial_canopy_radius_m,
        min_skirt_radius_m,
        min_uninflated_length_m,
        attach_bag,
        cut_reference,
        stages,
        constraint_omega_rad_s,
        deployment_velocity_m_s,
        bag_ejection_velocity_m_s,
        deployment_altitude_m,
        flight_path_angle_rad,
        rtol,
        atol,
        max_step_s,
        min_step_s,
        initial_step_s,
        event_tolerance_s,
        end_time_s,
        after_full_open_s,
        steady_descent_g,
        steady_hold_s,
    };
    check_geometry(r, &p)?;
    Ok(p)
}

fn response_time(r: &mut Reader) -> Result<ResponseTime, ConfigError> {
    let path = "bag.response_time";
    let v = r.required(path)?;
    if v.is_array() {
        let pts = r.pairs(path, Dim::PRESSURE, Dim::TIME)?;
        if pts.iter().any(|p| p.1 < 0.0) {
            return Err(r.err(path, "response times must not be negative"));
        }
        let desc = format!(
            "table of {} points against dynamic pressure at line stretch",
            pts.len()
        );
        let table = Table1::new(pts).map_err(|m| r.err(path, m))?;
        Ok(ResponseTime {
            table,
            description: desc,
        })
    } else {
        let t = r.value_quantity(path, v, Dim::TIME)?;
        if t < 0.0 {
            return Err(r.err(path, "must not be negative"));
        }
        Ok(ResponseTime {
            table: Table1::constant(t),
            description: format!("{t} s"),
        })
    }
}

/// Canopy part of the stretched-out mass distribution, `x` from the skirt (0) to the
/// vent (`gore`), radial mass uniform on top of the named distribution.
fn canopy_distribution(
    r: &mut Reader,
    gore: f64,
    cloth: f64,
    radial: f64,
    skirt: f64,
    taper: f64,
) -> Result<Vec<Segment>, ConfigError> {
    let kind = r
        .string("canopy.mass_distribution.kind")?
        .ok_or_else(|| {
            r.err(
                "canopy.mass_distribution.kind",
                "missing (gross_average, average, modified_average or table)",
            )
        })?
        .to_string();
    let rad = radial / gore;
    // Linear taper of `mass` over [a, b]: density at a is d, at b is taper*d.
    let taper_seg = |a: f64, b: f64, mass: f64| {
        let d = 2.0 * mass / ((b - a) * (1.0 + taper));
        Segment {
            from_m: a,
            to_m: b,
            rho_from_kg_m: d + rad,
            rho_to_kg_m: d * taper + rad,
        }
    };
    let flat = |a: f64, b: f64, mass: f64| Segment {
        from_m: a,
        to_m: b,
        rho_from_kg_m: mass / (b - a) + rad,
        rho_to_kg_m: mass / (b - a) + rad,
    };
    let segs = match kind.as_str() {
        "gross_average" => vec![taper_seg(0.0, gore, cloth + skirt)],
        "average" | "modified_average" => {
            let w = r.positive("canopy.mass_distribution.skirt_width", Dim::LENGTH)?;
            if w >= gore {
                return Err(r.err("canopy.mass_distribution.skirt_width", "must be shorter than the gore"));
            }
            let mut v = vec![flat(0.0, w, skirt)];
            if kind == "average" {
                v.push(taper_seg(w, gore, cloth));
            } else {
                let ls = r.positive("canopy.mass_distribution.stick_length", Dim::LENGTH)?;
                let frac = r.qty_or("canopy.mass_distribution.stick_fraction", Dim::NONE, 2.0 / 3.0)?;
                if !(0.0..1.0).contains(&frac) {
                    return Err(r.err("canopy.mass_distribution.stick_fraction", "must be in [0, 1)"));
                }
                if w + ls >= gore {
                    return Err(r.err(
                        "canopy.mass_distribution.stick_length",
                        "skirt width plus stick length must be shorter than the gore",
                    ));
                }
                v.push(flat(w, w + ls, frac * cloth));
                v.push(taper_seg(w + ls, gore, (1.0 - frac) * cloth));
            }
            v
        }
        "table" => {
            // Mass per length of all canopy parts except radials, against distance from
            // the skirt; its integral must equal cloth + skirt mass.
            let path = "canopy.mass_distribution.points";
            let pts = r.pairs(path, Dim::LENGTH, Dim::LINEAR_DENSITY)?;
            if pts.len() < 2 || pts[0].0 != 0.0 || (pts[pts.len() - 1].0 - gore).abs() > 1e-6 * gore {
                return Err(r.err(path, "must run from 0 (the skirt) to canopy.gore_length (the vent)"));
            }
            let mut v = vec![];
            for w in pts.windows(2) {
                if w[1].0 <= w[0].0 {
                    return Err(r.err(path, "distances must increase"));
                }
                if w[0].1 < 0.0 || w[1].1 < 0.0 {
                    return Err(r.err(path, "densities must not be negative"));
                }
                v.push(Segment {
                    from_m: w[0].0,
                    to_m: w[1].0,
                    rho_from_kg_m: w[0].1 + rad,
                    rho_to_kg_m: w[1].1 + rad,
                });
            }
            let m: f64 = v.iter().map(|s| s.mass_to(s.to_m)).sum::<f64>() - radial;
            if (m - (cloth + skirt)).abs() > 0.01 * (cloth + skirt) {
                return Err(r.err(
                    path,
                    format!(
                        "integrates to {m:.4} kg, but canopy.cloth_mass + canopy.skirt_mass is {:.4} kg",
                        cloth + skirt
                    ),
                ));
            }
            v
        }
        other => {
            return Err(r.err(
                "canopy.mass_distribution.kind",
                format!("unknown distribution '{other}' (expected gross_average, average, modified_average or table)"),
            ))
        }
    };
    if segs
        .iter()
        .any(|s| s.rho_from_kg_m <= 0.0 || s.rho_to_kg_m <= 0.0)
    {
        return Err(r.err(
            "canopy.mass_distribution",
            "the mass per length must stay positive along the whole canopy (the strip rate divides by it)",
        ));
    }
    Ok(segs)
}

fn reef_stage(
    r: &mut Reader,
    base: &str,
    t: &toml::Table,
    canopy_porosity: f64,
) -> Result<ReefStage, ConfigError> {
    // Mark every key of this stage as used under its indexed path, read by position.
    let sub = |k: &str| format!("{base}.{k}");
    let get = |_r: &mut Reader, k: &str| -> Option<toml::Value> { t.get(k).cloned() };
    let need = |r: &mut Reader, k: &str| -> Result<toml::Value, ConfigError> {
        get(r, k).ok_or_else(|| r.err(&sub(k), "missing (this field is required)"))
    };
    let v = need(r, "line_length")?;
    let line_length_m = r.value_quantity(&sub("line_length"), &v, Dim::LENGTH)?;
    if line_length_m <= 0.0 {
        return Err(r.err(&sub("line_length"), "must be positive"));
    }
    let count = match need(r, "count")? {
        toml::Value::Integer(i) if i > 0 => i as f64,
        other => {
            return Err(r.err(
                &sub("count"),
                format!("expected a positive whole number, got {other}"),
            ))
        }
    };
    let v = need(r, "cut_time")?;
    let cut_time_s = r.value_quantity(&sub("cut_time"), &v, Dim::TIME)?;
    if cut_time_s < 0.0 {
        return Err(r.err(&sub("cut_time"), "must not be negative"));
    }
    let porosity = match get(r, "porosity") {
        Some(v) => {
            let x = r.value_quantity(&sub("porosity"), &v, Dim::NONE)?;
            if !(0.0..1.0).contains(&x) {
                return Err(r.err(&sub("porosity"), "must be a fraction in [0, 1)"));
            }
            x
        }
        None => canopy_porosity,
    };
    let ls = need(r, "load_strain")?;
    let arr = ls.as_array().ok_or_else(|| {
        r.err(
            &sub("load_strain"),
            "expected a list of [strain, load] pairs",
        )
    })?;
    let mut pts = vec![];
    for (i, pt) in arr.iter().enumerate() {
        let ip = format!("{}[{i}]", sub("load_strain"));
        let pair = pt
            .as_array()
            .filter(|a| a.len() == 2)
            .ok_or_else(|| r.err(&ip, "expected a pair [strain, load]"))?;
        pts.push((
            r.value_quantity(&ip, &pair[0], Dim::NONE)?,
            r.value_quantity(&ip, &pair[1], Dim::FORCE)?,
        ));
    }
    let curve = LoadStrain::new(pts)
        .map_err(|m| r.err(&sub("load_strain"), format!("load-strain table {m}")))?;
    let damping_n_s = match get(r, "damping") {
        Some(v) => r.value_quantity(&sub("damping"), &v, Dim::FORCE_TIME)?,
        None => 0.0,
    };
    if damping_n_s < 0.0 {
        return Err(r.err(&sub("damping"), "must not be negative"));
    }
    let rated_strength_n = match get(r, "rated_strength") {
        Some(v) => r.value_quantity(&sub("rated_strength"), &v, Dim::FORCE)?,
        None => curve.last_load_n(),
    };
    let design_factor = match get(r, "design_factor") {
        Some(v) => r.value_quantity(&sub("design_factor"), &v, Dim::NONE)?,
        None => 1.0,
    };
    let (rated_strength_n, design_factor) = r.strength(
        &sub("rated_strength"),
        rated_strength_n,
        &sub("design_factor"),
        design_factor,
    )?;
    for k in t.keys() {
        if ![
            "line_length",
            "count",
            "cut_time",
            "porosity",
            "load_strain",
            "damping",
            "rated_strength",
            "design_factor",
        ]
        .contains(&k.as_str())
        {
            return Err(r.err(&sub(k), "unknown field of a reefing stage"));
        }
    }
    Ok(ReefStage {
        line_length_m,
        line: Member {
            count,
            curve,
            damping_n_s,
            rated_strength_n,
            design_factor,
        },
        cut_time_s,
        porosity,
    })
}

/// Geometric consistency of the initial shape (MODEL.md section 4).
fn check_geometry(r: &mut Reader, p: &Params) -> Result<(), ConfigError> {
    let (rs, rc) = (p.initial_skirt_radius_m, p.initial_canopy_radius_m);
    if rc <= p.vent_radius_m {
        return Err(r.err(
            "canopy.initial_canopy_radius",
            format!(
                "R_c0 = {rc:.4} m must exceed the vent radius {:.4} m",
                p.vent_radius_m
            ),
        ));
    }
    if rs < p.min_skirt_radius_m {
        return Err(r.err(
            "canopy.initial_skirt_radius",
            format!(
                "R_s0 = {rs:.4} m is below canopy.min_skirt_radius ({:.4} m)",
                p.min_skirt_radius_m
            ),
        ));
    }
    if p.min_uninflated_length_m >= p.gore_length_m {
        return Err(r.err(
            "canopy.min_uninflated_length",
            "must be shorter than the gore",
        ));
    }
    let l_u0 = p.gore_length_m - crown::arc(p.crown_eccentricity, p.vent_radius_m, rc).length_m;
    if l_u0 < p.min_uninflated_length_m {
        return Err(r.err(
            "canopy.initial_canopy_radius",
            format!(
                "R_c0 = {rc:.4} m leaves an uninflated length {l_u0:.4} m, below canopy.min_uninflated_length ({:.4} m)",
                p.min_uninflated_length_m
            ),
        ));
    }
    if rs >= p.line_length_m {
        return Err(r.err(
            "canopy.initial_skirt_radius",
            "must be shorter than the suspension lines",
        ));
    }
    let margin = |rc: f64| -> Option<f64> {
        let l_u = p.gore_length_m - crown::arc(p.crown_eccentricity, p.vent_radius_m, rc).length_m;
        let dc2 = l_u * l_u - (rc - rs) * (rc - rs);
        if dc2 <= 0.0 || l_u <= 0.0 {
            return None;
        }
        let theta_c = (rc - rs).atan2(dc2.sqrt());
        let theta_l = rs.atan2((p.line_length_m.powi(2) - rs * rs).sqrt());
        let theta_r = p.theta_r_line.at(p.stage_porosity(0)).max(0.0);
        Some(theta_c - theta_l - theta_r)
    };
    let ok = margin(rc).map(|m| m >= 0.0).unwrap_or(false);
    if !ok {
        // Smallest R_c0 that satisfies the constraint (margin grows with R_c).
        let (mut lo, mut hi) = (rs.max(p.vent_radius_m) * 1.000001, p.gore_length_m * 2.0);
        let feasible_hi = (0..200)
            .map(|i| lo + (hi - lo) * i as f64 / 199.0)
            .find(|&x| margin(x).map(|m| m >= 0.0).unwrap_or(false));
        let hint = match feasible_hi {
            Some(h) => {
                hi = h;
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if margin(mid).map(|m| m >= 0.0).unwrap_or(false) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                format!("the minimum R_c0 for this R_s0 is {hi:.4} m")
            }
            None => "no R_c0 satisfies it for this R_s0: reduce the skirt radius".into(),
        };
        return Err(r.err(
            "canopy.initial_canopy_radius",
            format!(
                "initial radii R_s0 = {rs:.4} m, R_c0 = {rc:.4} m violate the over-inflation constraint theta_c >= theta_l + theta_r; {hint}"
            ),
        ));
    }
    Ok(())
}

/// Reads, overrides and builds: the usual way in from the command line.
pub fn load(path: &Path, sets: &[String]) -> Result<(Source, Params), ConfigError> {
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
