//! The campaign file: the input, the free parameters with their bounds and dispersion
//! models, the log options, the tests and the Monte Carlo. Read with the input file's
//! machinery, so every error names the campaign file's line and field.

use super::dispersion::Location;
use super::CampaignError;
use crate::compare::args::LogArgs;
use crate::config::file::{CopulaSpec, RandomSpec, TrendSpace};
use crate::config::{self, ConfigErrorKind, Source};
use crate::dist::Family;
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    input: String,
    #[serde(default)]
    set: Vec<String>,
    /// The log options every test takes (`compare::args::LogArgs`, as a table so that a
    /// test's `log_options` can lay its own over it key by key).
    #[serde(default)]
    log: toml::Table,
    #[serde(default)]
    fit: FitSpec,
    #[serde(default)]
    free: Vec<FreeSpec>,
    #[serde(default)]
    test: Vec<TestSpec>,
    monte_carlo: McSpec,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FitSpec {
    seed: Option<u64>,
    explore: Option<usize>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct FreeSpec {
    path: String,
    bounds: String,
    dispersion: DispersionSpec,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "lowercase")]
enum ModelKind {
    Constant,
    Trend,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct DispersionSpec {
    model: ModelKind,
    condition: Option<String>,
    space: Option<TrendSpace>,
    families: Option<Vec<String>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct TestSpec {
    name: String,
    log: String,
    #[serde(default)]
    set: Vec<String>,
    log_options: Option<toml::Table>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct McSpec {
    cases: usize,
    #[serde(default = "one")]
    seed: u64,
    #[serde(default)]
    set: Vec<String>,
    #[serde(default)]
    random: Vec<RandomSpec>,
    #[serde(default)]
    copula: Vec<CopulaSpec>,
}

fn one() -> u64 {
    1
}

/// A free parameter and how it disperses.
#[derive(Debug, Clone)]
pub struct FreeParam {
    pub path: String,
    /// `PATH=LO..HI`, as `fit --free`.
    pub spec: String,
    pub location: Location,
    /// The trend's condition (an input path).
    pub condition: Option<String>,
    pub families: Vec<Family>,
}

/// One test.
#[derive(Debug, Clone)]
pub struct Test {
    pub name: String,
    pub log: PathBuf,
    /// As written in the campaign file (for the copy).
    pub log_text: String,
    pub set: Vec<String>,
    /// The campaign's `[log]` with the test's `log_options` over it.
    pub options: LogArgs,
}

/// The campaign as read.
#[derive(Debug, Clone)]
pub struct Campaign {
    pub path: PathBuf,
    pub src: Source,
    pub input: PathBuf,
    pub input_text: String,
    /// The input with the campaign's `set` applied.
    pub base: Source,
    pub set: Vec<String>,
    pub frees: Vec<FreeParam>,
    pub tests: Vec<Test>,
    pub fit_seed: u64,
    pub explore: Option<usize>,
    pub cases: usize,
    pub seed: u64,
    pub mc_set: Vec<String>,
    pub mc_random: Vec<RandomSpec>,
    pub mc_copula: Vec<CopulaSpec>,
}

/// Fewest tests a campaign may have.
pub const MIN_USABLE: usize = 3;

impl Campaign {
    /// Reads and checks a campaign file: every path a field of the input, every log
    /// present, each trend's condition set by every test.
    pub fn read(path: &Path) -> Result<Campaign, CampaignError> {
        let src = Source::from_file(path)?;
        let f: FileSpec = config::deserialize(&src)?;
        let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
        let err = |at: &str, m: String| CampaignError::Input(src.error(at, m).to_string());
        let input = dir.join(&f.input);
        let mut base =
            Source::from_file(&input).map_err(|e| err("input", crate::error::chain(&e)))?;
        for (i, s) in f.set.iter().enumerate() {
            base.set(s)
                .map_err(|e| err(&format!("set[{i}]"), e.to_string()))?;
        }
        config::build(&base).map_err(|e| err("input", e.to_string()))?;
        if f.free.is_empty() {
            return Err(err(
                "free",
                "missing: the campaign needs at least one [[free]] parameter".into(),
            ));
        }
        // Whether `path` is a field of the input: set it and see if the reader knows it.
        let is_field = |p: &str| -> bool {
            let value = crate::config::path::value_at(&base, p)
                .cloned()
                .unwrap_or(toml::Value::Float(1.0));
            let mut t = base.clone();
            if t.set(&format!("{p}={value}")).is_err() {
                return false;
            }
            !matches!(config::build(&t), Err(e) if e.path == p && e.kind == ConfigErrorKind::UnknownField)
        };
        let mut frees = vec![];
        for (j, fr) in f.free.iter().enumerate() {
            let free = free_param(j, fr, &base, &err, &is_field)?;
            if frees.iter().any(|x: &FreeParam| x.path == fr.path) {
                return Err(err(
                    &format!("free[{j}].path"),
                    format!("'{}' is free twice", fr.path),
                ));
            }
            frees.push(free);
        }
        if f.test.len() < MIN_USABLE {
            return Err(err(
                "test",
                format!(
                    "{} test(s): a campaign needs at least {MIN_USABLE} ([[test]] entries)",
                    f.test.len()
                ),
            ));
        }
        let mut tests = vec![];
        for (k, t) in f.test.iter().enumerate() {
            if tests.iter().any(|x: &Test| x.name == t.name) {
                return Err(err(
                    &format!("test[{k}].name"),
                    format!("'{}' names two tests", t.name),
                ));
            }
            tests.push(test_entry(k, t, &f.log, (&dir, &base), &frees, &err)?);
        }
        if f.monte_carlo.cases == 0 {
            return Err(err("monte_carlo.cases", "must be at least 1".into()));
        }
        let mut mc = base.clone();
        for (i, s) in f.monte_carlo.set.iter().enumerate() {
            mc.set(s)
                .map_err(|e| err(&format!("monte_carlo.set[{i}]"), e.to_string()))?;
        }
        config::build(&mc).map_err(|e| err("monte_carlo.set", e.to_string()))?;
        // The Monte Carlo's own draws, checked now rather than after the fits.
        mc.table.remove("sweep");
        let own = crate::sweep::random::parse(
            &f.monte_carlo.random,
            &f.monte_carlo.copula,
            "monte_carlo",
            &src,
            &mc,
        )?;
        for r in &own.randoms {
            if frees.iter().any(|x| x.path == r.path) {
                return Err(err(
                    "monte_carlo.random",
                    format!(
                        "'{}' is a free parameter: its dispersion is the campaign's",
                        r.path
                    ),
                ));
            }
        }
        let input_text = base.text.clone();
        Ok(Campaign {
            path: path.to_path_buf(),
            input,
            input_text,
            base,
            set: f.set,
            frees,
            tests,
            fit_seed: f.fit.seed.unwrap_or(1),
            explore: f.fit.explore,
            cases: f.monte_carlo.cases,
            seed: f.monte_carlo.seed,
            mc_set: f.monte_carlo.set,
            mc_random: f.monte_carlo.random,
            mc_copula: f.monte_carlo.copula,
            src,
        })
    }

    /// The input of test `k` (the campaign's and the test's `set` applied).
    pub fn test_source(&self, k: usize) -> Result<Source, CampaignError> {
        let mut s = self.base.clone();
        for a in &self.tests[k].set {
            s.set(a)?;
        }
        Ok(s)
    }

    /// The input the Monte Carlo flies (the campaign's and the Monte Carlo's `set`),
    /// without the input file's own [sweep] draws.
    pub fn mc_source(&self) -> Result<Source, CampaignError> {
        let mut s = self.base.clone();
        for a in &self.mc_set {
            s.set(a)?;
        }
        s.table.remove("sweep");
        Ok(s)
    }
}

type Err<'a> = dyn Fn(&str, String) -> CampaignError + 'a;

/// `[[free]]` entry `j`: its path a field of the input, its bounds, its dispersion's
/// model (a trend's condition a field, not itself) and families.
fn free_param(
    j: usize,
    fr: &FreeSpec,
    base: &Source,
    err: &Err,
    is_field: &dyn Fn(&str) -> bool,
) -> Result<FreeParam, CampaignError> {
    let at = |k: &str| format!("free[{j}].{k}");
    if !is_field(&fr.path) {
        return Err(err(
            &at("path"),
            format!("'{}' is not a field of the input file", fr.path),
        ));
    }
    let spec = format!("{}={}", fr.path, fr.bounds);
    crate::fit::free::parse(&spec, &base).map_err(|e| err(&at("bounds"), e.to_string()))?;
    let d = &fr.dispersion;
    let location = match d.model {
        ModelKind::Constant => {
            if d.condition.is_some() || d.space.is_some() {
                return Err(err(
                    &at("dispersion"),
                    "a constant model takes no condition or space (model = \"trend\" does)".into(),
                ));
            }
            Location::Constant
        }
        ModelKind::Trend => {
            let c = d.condition.as_ref().ok_or_else(|| {
                err(
                    &at("dispersion"),
                    "a trend needs its condition, e.g. condition = \"deployment.dynamic_pressure\""
                        .into(),
                )
            })?;
            if !is_field(c) {
                return Err(err(
                    &at("dispersion.condition"),
                    format!("'{c}' is not a field of the input file"),
                ));
            }
            if c == &fr.path {
                return Err(err(
                    &at("dispersion.condition"),
                    "a parameter cannot trend in itself".into(),
                ));
            }
            Location::Trend {
                space: d.space.unwrap_or_default(),
            }
        }
    };
    let families = match &d.families {
        None => Family::ALL.to_vec(),
        Some(names) => {
            let mut v = vec![];
            for n in names {
                v.push(
                    n.parse::<Family>()
                        .map_err(|e| err(&at("dispersion.families"), e))?,
                );
            }
            if v.is_empty() {
                return Err(err(
                    &at("dispersion.families"),
                    "give at least one family".into(),
                ));
            }
            v
        }
    };
    Ok(FreeParam {
        path: fr.path.clone(),
        spec,
        location,
        condition: d.condition.clone(),
        families,
    })
}

/// `[[test]]` entry `k`: its log a file, its `set`s the input takes, each trend's
/// condition set, its log options (the campaign's `[log]` with its own over them).
fn test_entry(
    k: usize,
    t: &TestSpec,
    log_table: &toml::Table,
    (dir, base): (&Path, &Source),
    frees: &[FreeParam],
    err: &Err,
) -> Result<Test, CampaignError> {
    let at = |x: &str| format!("test[{k}].{x}");
    let log = dir.join(&t.log);
    if !log.is_file() {
        return Err(err(&at("log"), format!("{}: no such file", log.display())));
    }
    let mut s = base.clone();
    for (i, a) in t.set.iter().enumerate() {
        s.set(a)
            .map_err(|e| err(&format!("test[{k}].set[{i}]"), e.to_string()))?;
    }
    config::build(&s).map_err(|e| err(&at("set"), e.to_string()))?;
    for fr in frees {
        if let Some(c) = &fr.condition {
            let sets_it = t
                .set
                .iter()
                .any(|a| a.split_once('=').is_some_and(|(p, _)| p.trim() == c));
            if !sets_it {
                return Err(err(
                    &if t.set.is_empty() {
                        format!("test[{k}]")
                    } else {
                        at("set")
                    },
                    format!(
                        "test '{}' does not set {c}, the condition {}'s trend follows",
                        t.name, fr.path
                    ),
                ));
            }
        }
    }
    let mut table = log_table.clone();
    if let Some(o) = &t.log_options {
        table.extend(o.clone());
    }
    let options: LogArgs = toml::Value::Table(table).try_into().map_err(|e| {
        err(
            &if t.log_options.is_some() {
                at("log_options")
            } else {
                "log".into()
            },
            format!("{e} (the log options are replay's flags: accel_col for --accel-col ...)"),
        )
    })?;
    Ok(Test {
        name: t.name.clone(),
        log,
        log_text: t.log.clone(),
        set: t.set.clone(),
        options,
    })
}
