//! Accelerometer logs as they come off loggers: CSV with a header, `,` `;` tab or padded
//! whitespace, `#` comment or version lines, an optional units row, quoted fields, BOM,
//! `NaN` or empty cells, duplicate or unsorted timestamps, gaps. Rows stream through;
//! only `(time, value)` pairs are kept (16 bytes a row).

mod guess;
mod read;
pub mod rest;
mod rows;
mod series;

pub use read::read;
pub use series::interp;

display_value_name!(TimeUnit, AccelUnit);

/// Units of the log's time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum TimeUnit {
    S,
    Ms,
    Us,
    Ns,
}

impl TimeUnit {
    fn factor(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
            TimeUnit::Ns => 1e-9,
        }
    }
}

/// Units of the acceleration columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
pub enum AccelUnit {
    #[serde(rename = "g")]
    G,
    #[value(name = "m/s2")]
    #[serde(rename = "m/s2")]
    MS2,
    #[value(name = "ft/s2")]
    #[serde(rename = "ft/s2")]
    FtS2,
}

impl AccelUnit {
    /// The unit as written.
    pub fn label(self) -> &'static str {
        match self {
            AccelUnit::G => "g",
            AccelUnit::MS2 => "m/s2",
            AccelUnit::FtS2 => "ft/s2",
        }
    }

    /// Factor to g.
    pub fn to_g(self) -> f64 {
        match self {
            AccelUnit::G => 1.0,
            AccelUnit::MS2 => 1.0 / crate::units::G0,
            AccelUnit::FtS2 => 0.3048 / crate::units::G0,
        }
    }
}

/// What the user said about the log (anything unset is guessed and reported).
#[derive(Debug, Clone, Default)]
pub struct LogOptions {
    pub time_col: Option<String>,
    pub accel_cols: Vec<String>,
    pub time_unit: Option<TimeUnit>,
    pub accel_unit: Option<AccelUnit>,
    /// Convert to g (the accelerometer signal); false keeps raw values (another signal).
    pub to_g: bool,
    pub invert: bool,
}

/// The largest acceleration a log may hold, g: beyond any accelerometer (shock sensors
/// for pyrotechnic events read up to about 10^5 g). A larger value is a corrupt cell,
/// not a measurement.
pub const MAX_ABS_G: f64 = 1e6;
/// The largest value of a raw (non-acceleration) signal: its square still fits an f64.
pub const MAX_ABS_RAW: f64 = 1e150;
/// The most samples a log may hold at its median rate over its span: the compared and
/// filtered grids are that long (10^7 samples is 80 MB a grid; a 10-kHz logger's 16
/// minutes).
pub const MAX_GRID_SAMPLES: f64 = 1e7;

/// A log read into time (s) and value (g, or raw).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct FlightLog {
    pub t: Vec<f64>,
    pub v: Vec<f64>,
    pub time_col: String,
    pub accel_cols: Vec<String>,
    pub time_unit: Option<TimeUnit>,
    pub accel_unit: Option<AccelUnit>,
    /// What was guessed and why, and what was repaired: for the report.
    pub notes: Vec<String>,
    pub rows: usize,
    pub skipped_rows: usize,
    pub median_dt_s: f64,
    /// Each sample on the sensor's rail: +1 at the upper, -1 at the lower, 0 free (empty:
    /// none); set by the comparison from the logger's range.
    #[serde(skip)]
    pub clip: Vec<i8>,
    /// The acceleration unit was guessed from the log's median level (no flag, units
    /// row or column name gave it).
    #[serde(skip)]
    pub accel_unit_guessed: bool,
}

/// A log that cannot be used, with where and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct LogError {
    pub file: String,
    pub line: Option<usize>,
    pub message: String,
}
