//! The options that say how a log is read and compared: one definition for the flags of
//! `replay compare` and `chutesim fit` and for a campaign file's `[log]` and
//! `log_options` tables (the same names with `_` for `-`, `accel_col` one or a list;
//! the values read by the flags' own parsers, so they mean the same in both).

use serde::{Deserialize, Deserializer};

use super::log::{AccelUnit, TimeUnit};
use super::logger::{AntiAliasSpec, Sampling};
use super::options::CompareOptions;
use super::AlignMethod;
use super::PolarityChoice;
use std::path::PathBuf;

/// Whether the log includes gravity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum GravityArg {
    #[default]
    /// The log reads 1 g at rest (specific force, like the recorded signal): used as is.
    Keep,
    /// The log reads 0 at rest (the logger subtracted gravity): the component of
    /// gravity along the recorded flight path, g0 sin(gamma(t)), is added back at each
    /// sample's recording time. Exact for a single axis along the path; for a three-axis
    /// magnitude it takes the acceleration as lying along the path (the normal
    /// component g0 cos(gamma) is not part of the axial reading either way).
    Remove,
}

/// How the log is read, aligned and filtered. The defaults are the flags' (`Default` is
/// checked against them by a test).
#[derive(Debug, Clone, PartialEq, clap::Args, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LogArgs {
    /// Time column of the log (name or 0-based index).
    #[arg(long)]
    pub time_col: Option<String>,
    /// Acceleration column(s); three give the magnitude (repeatable).
    #[arg(long = "accel-col")]
    #[serde(rename = "accel_col", deserialize_with = "one_or_many")]
    pub accel_cols: Vec<String>,
    #[arg(long, value_enum)]
    #[serde(deserialize_with = "some_value")]
    pub time_unit: Option<TimeUnit>,
    #[arg(long, value_enum)]
    #[serde(deserialize_with = "some_value")]
    pub accel_unit: Option<AccelUnit>,
    /// Compare the log in its unit as given even where its steady level (1 g at rest,
    /// in a steady descent, or in free fall with gravity removed) is 1 g in another.
    #[arg(long)]
    pub accept_unit: bool,
    /// Whether the log includes gravity (1 g at rest) or had it removed (0 at rest).
    #[arg(long, value_enum, default_value = "keep")]
    #[serde(deserialize_with = "value")]
    pub gravity: GravityArg,
    /// Use the log's signal with its sign flipped (default: both signs are aligned and
    /// the better correlation wins; a magnitude of several axes is used as logged).
    #[arg(long, conflicts_with = "no_invert")]
    pub invert: bool,
    /// Use the log's signal with its sign as logged (no automatic choice).
    #[arg(long)]
    pub no_invert: bool,
    #[arg(long, value_enum, default_value = "auto")]
    #[serde(deserialize_with = "value")]
    pub align: AlignMethod,
    /// Offset added to the log's time (overrides the search).
    #[arg(long, allow_hyphen_values = true)]
    pub offset: Option<f64>,
    /// Half-width of the correlation search around the event seed, s.
    #[arg(long, default_value_t = 0.5)]
    pub search: f64,
    /// Comparison window in recording time, T0:T1 (s).
    #[arg(long, allow_hyphen_values = true)]
    pub window: Option<String>,
    /// Rate of the common grid (default: the log's median rate).
    #[arg(long)]
    pub rate: Option<f64>,
    /// CFC filter class (60, 180, 600, 1000), applied to both signals (SAE J211).
    #[arg(long)]
    pub cfc: Option<u32>,
    /// With --cfc: filter only the log, not the simulated signal.
    #[arg(long, requires = "cfc")]
    pub cfc_log_only: bool,
    /// How the logger takes each sample: `point` (the signal at the sample's time, as
    /// most converters do) or `mean` (its mean over the sample period: an integrating
    /// converter).
    #[arg(long, value_enum, default_value = "point")]
    #[serde(deserialize_with = "value")]
    pub sampling: Sampling,
    /// The logger's analog anti-alias filter, applied to the simulated signal (causal,
    /// with its phase) before it is sampled: none, butterworth:ORDER:FREQ,
    /// bessel:ORDER:FREQ (e.g. butterworth:2:100Hz), fit (a 2-pole Butterworth whose
    /// cutoff `fit` finds, with its interval) or fit:KIND:ORDER.
    #[arg(long, value_name = "SPEC", default_value = "none")]
    pub anti_alias: String,
    /// The sensor's range in the log's unit (both signs): samples at it are censored
    /// (known to be at or beyond it), not compared as values. Without it, runs of 3 or
    /// more samples at the log's extreme value are taken as the rail.
    #[arg(long, value_name = "VALUE", allow_hyphen_values = true)]
    pub range: Option<f64>,
    /// The part of the log to read, T0:T1 in the log's own time (s): the onset search
    /// and the alignment stay inside it (the parachute's opening, not the motor burn).
    #[arg(long, allow_hyphen_values = true, value_name = "T0:T1")]
    pub log_window: Option<String>,
}

impl Default for LogArgs {
    fn default() -> Self {
        LogArgs {
            time_col: None,
            accel_cols: vec![],
            time_unit: None,
            accel_unit: None,
            accept_unit: false,
            gravity: GravityArg::Keep,
            invert: false,
            no_invert: false,
            align: AlignMethod::Auto,
            offset: None,
            search: 0.5,
            window: None,
            rate: None,
            cfc: None,
            cfc_log_only: false,
            sampling: Sampling::Point,
            anti_alias: "none".into(),
            range: None,
            log_window: None,
        }
    }
}

/// A flag's value in a file: read by the flag's own parser.
fn value<'de, D: Deserializer<'de>, T: clap::ValueEnum>(d: D) -> Result<T, D::Error> {
    let s = String::deserialize(d)?;
    T::from_str(&s, false).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value().map(|p| p.get_name().to_string()))
            .collect();
        serde::de::Error::custom(format!("'{s}': expected one of {}", names.join(", ")))
    })
}

fn some_value<'de, D: Deserializer<'de>, T: clap::ValueEnum>(d: D) -> Result<Option<T>, D::Error> {
    value(d).map(Some)
}

/// One column or a list of them.
fn one_or_many<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<String>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum OneOrMany {
        One(String),
        Many(Vec<String>),
    }
    Ok(match OneOrMany::deserialize(d)? {
        OneOrMany::One(c) => vec![c],
        OneOrMany::Many(cs) => cs,
    })
}

/// `T0:T1` in seconds, for the flag `flag`.
fn span(flag: &str, w: &str) -> Result<(f64, f64), String> {
    let (a, b) = w
        .split_once(':')
        .ok_or_else(|| format!("{flag} {w}: expected T0:T1 in seconds"))?;
    let p = |x: &str| {
        x.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("{flag} {w}: '{x}' is not a number"))
    };
    let (a, b) = (p(a)?, p(b)?);
    if b <= a {
        return Err(format!("{flag} {w}: expected T0 < T1"));
    }
    Ok((a, b))
}

impl LogArgs {
    /// The comparison these options describe, of `recording` (or a run in memory) with
    /// `log`; an error names the flag.
    pub fn options(
        &self,
        recording: PathBuf,
        log: PathBuf,
        signal: Option<String>,
    ) -> Result<CompareOptions, String> {
        let window = match &self.window {
            None => None,
            Some(w) => Some(span("--window", w)?),
        };
        let log_window = match &self.log_window {
            None => None,
            Some(w) => Some(span("--log-window", w)?),
        };
        let anti_alias: AntiAliasSpec = self
            .anti_alias
            .parse()
            .map_err(|e| format!("--anti-alias {}: {e}", self.anti_alias))?;
        if let Some(r) = self.range {
            if !(r.is_finite() && r > 0.0) {
                return Err(format!(
                    "--range {r}: expected the sensor's positive full-scale value in the log's unit"
                ));
            }
        }
        if self.search.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err("--search: expected a positive half-width in seconds".into());
        }
        Ok(CompareOptions {
            recording,
            log,
            signal,
            time_col: self.time_col.clone(),
            accel_cols: self.accel_cols.clone(),
            time_unit: self.time_unit,
            accel_unit: self.accel_unit,
            accept_unit: self.accept_unit,
            gravity_removed: self.gravity == GravityArg::Remove,
            polarity: match (self.invert, self.no_invert) {
                (true, _) => PolarityChoice::Inverted,
                (_, true) => PolarityChoice::AsLogged,
                _ => PolarityChoice::Auto,
            },
            align: self.align,
            offset_s: self.offset,
            search_s: self.search,
            seed_offset_s: None,
            window,
            rate_hz: self.rate,
            cfc: self.cfc,
            cfc_simulated: !self.cfc_log_only,
            sampling: self.sampling,
            anti_alias,
            range: self.range,
            log_window,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(clap::Parser)]
    struct W {
        #[command(flatten)]
        a: LogArgs,
    }

    #[test]
    fn the_defaults_are_the_flags_defaults() {
        use clap::Parser;
        assert_eq!(W::parse_from(["x"]).a, LogArgs::default());
    }

    #[test]
    fn a_file_and_the_flags_read_the_same_options() {
        use clap::Parser;
        let flags = W::parse_from([
            "x",
            "--accel-col",
            "ax",
            "--time-unit",
            "ms",
            "--gravity",
            "remove",
            "--no-invert",
            "--align",
            "event",
            "--search",
            "0.25",
            "--sampling",
            "mean",
            "--anti-alias",
            "butterworth:2:100Hz",
            "--log-window",
            "1:2",
        ])
        .a;
        let file: LogArgs = toml::from_str(
            r#"
            accel_col = "ax"
            time_unit = "ms"
            gravity = "remove"
            no_invert = true
            align = "event"
            search = 0.25
            sampling = "mean"
            anti_alias = "butterworth:2:100Hz"
            log_window = "1:2"
            "#,
        )
        .unwrap();
        assert_eq!(file, flags);
        let many: LogArgs = toml::from_str(r#"accel_col = ["ax", "ay", "az"]"#).unwrap();
        assert_eq!(many.accel_cols, ["ax", "ay", "az"]);
        let bad = toml::from_str::<LogArgs>(r#"align = "sideways""#).unwrap_err();
        assert!(bad.to_string().contains("expected one of"), "{bad}");
        assert!(toml::from_str::<LogArgs>("acel_col = 1").is_err());
    }
}
