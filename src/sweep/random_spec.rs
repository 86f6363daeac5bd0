//! Reading `[[sweep.random]]` and `[[sweep.copula]]` entries (`random` holds what they
//! are): from the input file, from a file of their own (`sweep --random FILE`, e.g. a
//! campaign's `dispersions.toml`), or from a campaign file's `[[monte_carlo.random]]`.
//! Errors name the file, line and field they were read from, and every value is checked
//! against the dimension of the field it draws for.

use super::random::{Copula, Draws, Random, RandomKind, Trend, Unit};
use crate::config::file::{CopulaSpec, DistributionKind, RandomSpec, TrendSpace, Untyped};
use crate::config::{self, ConfigError, ConfigErrorKind, Source};
use crate::dist::{Dist, Family};
use crate::units::parse_quantity;
use std::collections::BTreeMap;
use std::path::Path;

/// The SI value of the input at `path` (a number, or text with a unit).
pub fn value_si(src: &Source, path: &str) -> Option<f64> {
    match crate::config::path::value_at(src, path)? {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        // A fraction where a length is read is relative to the canopy: its length.
        toml::Value::String(s) => match parse_quantity(s).ok()? {
            q if q.has_unit && q.dim == crate::units::Dim::new(0, 0, 0, 0) => {
                config::resolved_length(src, path).or(Some(q.si))
            }
            q => Some(q.si),
        },
        _ => None,
    }
}

/// Reads the input file's own `[[sweep.random]]` and `[[sweep.copula]]`.
pub fn draws(src: &Source) -> Result<Draws, ConfigError> {
    let sweep = config::read(src)?.sweep;
    let mut d = parse(&sweep.random, &sweep.copula, "sweep", src, src)?;
    d.resolve_conditions(src)?;
    Ok(d)
}

/// The input's `[[sweep.random]]` entries alone (as `draws`).
pub fn randoms(src: &Source) -> Result<Vec<Random>, ConfigError> {
    Ok(draws(src)?.randoms)
}

/// Reads a file of `[[sweep.random]]` and `[[sweep.copula]]` blocks (nothing else), its
/// values checked against the fields of `input`.
pub fn read_file(path: &Path, input: &Source) -> Result<Draws, ConfigError> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct File {
        sweep: crate::config::file::Sweep,
    }
    let src = Source::from_file(path)?;
    let f: File = config::deserialize(&src)?;
    parse(&f.sweep.random, &f.sweep.copula, "sweep", &src, input)
}

/// Checks and converts `[[<prefix>.random]]` and `[[<prefix>.copula]]` entries read
/// from `errs` (which errors name), their values checked against `input`'s fields.
pub fn parse(
    specs: &[RandomSpec],
    copulas: &[CopulaSpec],
    prefix: &str,
    errs: &Source,
    input: &Source,
) -> Result<Draws, ConfigError> {
    let mut out = vec![];
    for (i, r) in specs.iter().enumerate() {
        let e = Entry {
            i,
            prefix,
            r,
            errs,
            input,
        };
        if out.iter().any(|x: &Random| x.path == r.path) {
            return Err(errs.error(&e.at("path"), format!("'{}' is drawn twice", r.path)));
        }
        out.push(e.random()?);
    }
    // A trend's condition is fixed, or drawn independently and without a trend itself.
    for (i, r) in out.iter().enumerate() {
        if let Some(t) = r.trend() {
            if let Some(c) = out.iter().find(|x| x.path == t.condition) {
                if c.trend().is_some() {
                    return Err(errs.error(
                        &format!("{prefix}.random[{i}].trend.condition"),
                        format!(
                            "'{}' follows a trend itself (a trend's condition must not)",
                            t.condition
                        ),
                    ));
                }
            }
        }
    }
    let mut groups = vec![];
    for (g, c) in copulas.iter().enumerate() {
        let at = |k: &str| format!("{prefix}.copula[{g}].{k}");
        let mut members = vec![];
        for p in &c.paths {
            let k = out.iter().position(|r| r.path == *p).ok_or_else(|| {
                errs.error(
                    &at("paths"),
                    format!("'{p}' has no [[{prefix}.random]] entry"),
                )
            })?;
            if members.contains(&k) || groups.iter().any(|x: &Copula| x.members.contains(&k)) {
                return Err(errs.error(&at("paths"), format!("'{p}' is in a copula twice")));
            }
            members.push(k);
        }
        let n = members.len();
        if n < 2 {
            return Err(errs.error(&at("paths"), "a copula joins at least two inputs"));
        }
        let m = &c.correlation;
        if m.len() != n || m.iter().any(|row| row.len() != n) {
            return Err(errs.error(
                &at("correlation"),
                format!("expected a {n} x {n} matrix (one row and column per path)"),
            ));
        }
        for a in 0..n {
            if (m[a][a] - 1.0).abs() > 1e-12 {
                return Err(errs.error(&at("correlation"), "the diagonal must be 1"));
            }
            for b in 0..n {
                if (m[a][b] - m[b][a]).abs() > 1e-12 || !(m[a][b].abs() <= 1.0) {
                    return Err(errs.error(
                        &at("correlation"),
                        "must be symmetric with entries in -1..1",
                    ));
                }
            }
        }
        let mat = nalgebra::DMatrix::from_fn(n, n, |a, b| m[a][b]);
        let chol = nalgebra::Cholesky::new(mat).ok_or_else(|| {
            errs.error(
                &at("correlation"),
                "is not positive definite (not a correlation matrix)",
            )
        })?;
        let l = chol.l();
        for &k in &members {
            if out
                .iter()
                .any(|r| r.trend().is_some_and(|t| t.condition == out[k].path))
            {
                return Err(errs.error(
                    &at("paths"),
                    format!(
                        "'{}' is a trend's condition: draw it independently",
                        out[k].path
                    ),
                ));
            }
        }
        groups.push(Copula {
            paths: c.paths.clone(),
            members,
            correlation: m.clone(),
            chol: (0..n)
                .map(|a| (0..n).map(|b| l[(a, b)]).collect())
                .collect(),
        });
    }
    Ok(Draws {
        randoms: out,
        copulas: groups,
        conditions: BTreeMap::new(),
    })
}

/// One `[[PREFIX.random]]` entry being read: its index and spec, where errors are
/// reported, and the input its values are checked against.
struct Entry<'a> {
    i: usize,
    prefix: &'a str,
    r: &'a RandomSpec,
    errs: &'a Source,
    input: &'a Source,
}

impl Entry<'_> {
    /// The key `k` of this entry, as an error names it.
    fn at(&self, k: &str) -> String {
        format!("{}.random[{}].{k}", self.prefix, self.i)
    }

    /// A value with a unit is checked against the field it draws for, by setting it
    /// there and reading the input: the field's own type checks the dimension.
    fn check(&self, field: &str, k: &str, value: toml::Value) -> Result<(), ConfigError> {
        let (r, errs, input) = (self.r, self.errs, self.input);
        let mut trial = input.clone();
        trial.set(&format!("{field}={value}"))?;
        if let Err(e) = config::build(&trial) {
            if e.path == field {
                if e.kind == ConfigErrorKind::UnknownField {
                    let key = if field == r.path {
                        self.at("path")
                    } else {
                        self.at(k)
                    };
                    return Err(
                        errs.error(&key, format!("'{field}' is not a field of the input file"))
                    );
                }
                if e.kind == ConfigErrorKind::BadValue {
                    return Err(errs.error(
                        &self.at(k),
                        format!("{} (the field {field} takes it)", e.message),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The value of key `k` (for `field`) in SI, checked by the field's own type.
    fn q_of(&self, field: &str, k: &str, v: &Option<Untyped>) -> Result<Option<f64>, ConfigError> {
        let errs = self.errs;
        let text = match v {
            None => return Ok(None),
            // A bare number: the field's own type says whether it takes one (a
            // plain number, or 0; no unit is assumed for any other).
            Some(Untyped::Number(x)) => {
                self.check(field, k, toml::Value::Float(*x))?;
                return Ok(Some(*x));
            }
            Some(Untyped::Text(t)) => t,
        };
        let si = parse_quantity(text)
            .map_err(|e| errs.error(&self.at(k), e.to_string()))?
            .si;
        self.check(field, k, toml::Value::String(text.to_string()))?;
        Ok(Some(si))
    }

    /// The value of key `k` for this entry's own field.
    fn q(&self, k: &str, v: &Option<Untyped>) -> Result<Option<f64>, ConfigError> {
        self.q_of(&self.r.path, k, v)
    }

    fn missing(&self, k: &str, what: &str) -> ConfigError {
        self.errs.error(&self.at(k), format!("missing ({what})"))
    }

    fn positive(&self, k: &str, v: f64) -> Result<f64, ConfigError> {
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(self.errs.error(&self.at(k), "must be positive"))
        }
    }

    /// The entry's trend, if it has one: its condition another input, its two points
    /// at different conditions (positive in log space).
    fn trend(&self) -> Result<Option<Trend>, ConfigError> {
        let (r, errs) = (self.r, self.errs);
        Ok(match &r.trend {
            None => None,
            Some(t) => {
                if matches!(r.distribution, DistributionKind::Normal) && r.mean.is_some()
                    || r.median.is_some()
                    || r.mode.is_some()
                {
                    return Err(errs.error(
                        &self.at("trend"),
                        "a trend gives the location: leave out mean, median and mode",
                    ));
                }
                if t.condition == r.path {
                    return Err(errs.error(
                        &self.at("trend.condition"),
                        "a trend cannot follow its own input",
                    ));
                }
                let mut through = [[0.0; 2]; 2];
                for (j, pt) in t.through.iter().enumerate() {
                    let c = self
                        .q_of(&t.condition, "trend.through", &Some(pt[0].clone()))?
                        .expect("given");
                    let m = self
                        .q("trend.through", &Some(pt[1].clone()))?
                        .expect("given");
                    through[j] = [c, m];
                }
                if through[0][0] == through[1][0] {
                    return Err(errs.error(
                        &self.at("trend.through"),
                        "the two points need different conditions",
                    ));
                }
                if t.space == TrendSpace::Log && through.iter().any(|p| !(p[0] > 0.0 && p[1] > 0.0))
                {
                    return Err(errs.error(
                        &self.at("trend.through"),
                        "a trend in log space needs positive conditions and values",
                    ));
                }
                Some(Trend {
                    condition: t.condition.clone(),
                    space: t.space,
                    through,
                })
            }
        })
    }

    /// Each key given must be one the distribution (about a trend or not) takes.
    fn check_keys(&self, trend: bool) -> Result<(), ConfigError> {
        let (r, errs) = (self.r, self.errs);
        // Which keys each kind takes.
        let takes: &[&str] = match (r.distribution, trend) {
            (DistributionKind::Normal, false) => &["mean", "sd"],
            (DistributionKind::Normal, true) => &["sd"],
            (DistributionKind::Lognormal, false) => &["median", "log_sd"],
            (DistributionKind::Lognormal, true) => &["log_sd"],
            (DistributionKind::Uniform, false) => &[],
            (DistributionKind::Uniform, true) => &["half_width"],
            (DistributionKind::Triangular, false) => &["mode"],
            (DistributionKind::Triangular, true) => &["below", "above"],
        };
        let given = [
            ("mean", r.mean.is_some()),
            ("sd", r.sd.is_some()),
            ("mode", r.mode.is_some()),
            ("median", r.median.is_some()),
            ("log_sd", r.log_sd.is_some()),
            ("half_width", r.half_width.is_some()),
            ("below", r.below.is_some()),
            ("above", r.above.is_some()),
        ];
        let name = format!("{:?}", r.distribution).to_lowercase();
        for (k, g) in given {
            if g && !takes.contains(&k) {
                return Err(errs.error(
                    &self.at(k),
                    format!(
                        "not a parameter of a {name} distribution{} (it takes {})",
                        if trend { " about a trend" } else { "" },
                        if takes.is_empty() {
                            "min and max".to_string()
                        } else {
                            takes.join(", ")
                        }
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The distribution: its family and parameters, about the trend's location `loc0`
    /// when it has one.
    fn kind(&self, trend: &Option<Trend>, loc0: Option<f64>) -> Result<RandomKind, ConfigError> {
        let r = self.r;
        Ok(match (r.distribution, loc0) {
            (DistributionKind::Normal, None) => {
                let mean = self
                    .q("mean", &r.mean)?
                    .ok_or_else(|| self.missing("mean", "a normal needs mean and sd"))?;
                let sd = self
                    .q("sd", &r.sd)?
                    .ok_or_else(|| self.missing("sd", "a normal needs mean and sd"))?;
                RandomKind::Normal {
                    mean,
                    sd: self.positive("sd", sd)?,
                }
            }
            (DistributionKind::Normal, Some(l)) => {
                let sd = self
                    .q("sd", &r.sd)?
                    .ok_or_else(|| self.missing("sd", "a normal needs sd"))?;
                RandomKind::Located {
                    dist: Dist::new(Family::Normal, l, self.positive("sd", sd)?, 0.0),
                    trend: trend.clone(),
                }
            }
            (DistributionKind::Lognormal, l) => {
                let median = match l {
                    Some(l) => l,
                    None => self.q("median", &r.median)?.ok_or_else(|| {
                        self.missing("median", "a lognormal needs median and log_sd")
                    })?,
                };
                let s = r.log_sd.ok_or_else(|| {
                    self.missing(
                        "log_sd",
                        "a lognormal needs log_sd, the sd of the value's natural log",
                    )
                })?;
                if trend.is_none() {
                    self.positive("median", median)?;
                }
                RandomKind::Located {
                    dist: Dist::new(Family::Lognormal, median, self.positive("log_sd", s)?, 0.0),
                    trend: trend.clone(),
                }
            }
            (DistributionKind::Uniform, None) => RandomKind::Uniform,
            (DistributionKind::Uniform, Some(l)) => {
                let h = self.q("half_width", &r.half_width)?.ok_or_else(|| {
                    self.missing("half_width", "a uniform about a trend needs half_width")
                })?;
                RandomKind::Located {
                    dist: Dist::new(Family::Uniform, l, self.positive("half_width", h)?, 0.0),
                    trend: trend.clone(),
                }
            }
            (DistributionKind::Triangular, None) => RandomKind::Triangular {
                mode: self
                    .q("mode", &r.mode)?
                    .ok_or_else(|| self.missing("mode", "a triangular needs min, mode and max"))?,
            },
            (DistributionKind::Triangular, Some(l)) => {
                let lo = self.q("below", &r.below)?.ok_or_else(|| {
                    self.missing("below", "a triangular about a trend needs below and above")
                })?;
                let hi = self.q("above", &r.above)?.ok_or_else(|| {
                    self.missing("above", "a triangular about a trend needs below and above")
                })?;
                RandomKind::Located {
                    dist: Dist::new(
                        Family::Triangular,
                        l,
                        self.positive("below", lo)?,
                        self.positive("above", hi)?,
                    ),
                    trend: trend.clone(),
                }
            }
        })
    }

    /// The entry read: values, trend, keys, distribution and its bounds.
    fn random(&self) -> Result<Random, ConfigError> {
        let (r, errs, prefix, i) = (self.r, self.errs, self.prefix, self.i);
        let (min, max) = (self.q("min", &r.min)?, self.q("max", &r.max)?);
        let trend = self.trend()?;
        let loc0 = trend.as_ref().map(|t| t.through[0][1]);
        self.check_keys(trend.is_some())?;
        let kind = self.kind(&trend, loc0)?;
        // min and max define uniform and triangular without a trend; otherwise they are
        // optional truncation bounds.
        let bounded = matches!(kind, RandomKind::Uniform | RandomKind::Triangular { .. });
        let (min, max) = match (min, max) {
            (Some(a), Some(b)) if a < b => (a, b),
            (None, None) if !bounded => (f64::NEG_INFINITY, f64::INFINITY),
            (Some(a), None) if !bounded => (a, f64::INFINITY),
            (None, Some(b)) if !bounded => (f64::NEG_INFINITY, b),
            _ => {
                return Err(errs.error(
                    &format!("{prefix}.random[{i}]"),
                    if bounded {
                        "needs min < max"
                    } else {
                        "needs min < max where both are given"
                    },
                ))
            }
        };
        if let RandomKind::Triangular { mode } = kind {
            if !(min..=max).contains(&mode) {
                return Err(errs.error(&self.at("mode"), "must lie between min and max"));
            }
        }
        Ok(Random {
            path: r.path.clone(),
            kind,
            min,
            max,
            unit: unit_of(r),
        })
    }
}

/// The unit a dispersion's draws are written in: that of its first value given with a
/// unit (its field's dimension; `Unit::of_text`), a plain number where none has one.
fn unit_of(r: &RandomSpec) -> Unit {
    let texts = [
        &r.mean,
        &r.sd,
        &r.mode,
        &r.min,
        &r.max,
        &r.median,
        &r.half_width,
        &r.below,
        &r.above,
    ];
    let through = r.trend.iter().flat_map(|t| t.through.iter().map(|p| &p[1]));
    texts
        .into_iter()
        .flatten()
        .chain(through)
        .find_map(|v| match v {
            Untyped::Text(t) => Some(Unit::of_text(t)),
            Untyped::Number(_) => None,
        })
        .unwrap_or_default()
}
