//! Everything `replay compare` (and `fit`, per log) is told about one comparison.

use super::log::{AccelUnit, TimeUnit};
use super::logger::{AntiAliasSpec, Sampling};
use super::{AlignMethod, PolarityChoice};
use serde::Serialize;
use std::path::PathBuf;

/// Everything `replay compare` was told (after defaults).
#[derive(Debug, Clone, Serialize)]
pub struct CompareOptions {
    pub recording: PathBuf,
    pub log: PathBuf,
    pub signal: Option<String>,
    pub time_col: Option<String>,
    pub accel_cols: Vec<String>,
    pub time_unit: Option<TimeUnit>,
    pub accel_unit: Option<AccelUnit>,
    /// The unit as given, whatever the log's steady level says.
    pub accept_unit: bool,
    /// The log had gravity removed (reads 0 at rest): the component of gravity along
    /// the recorded flight path, g0 sin(gamma(t)), is added back to it.
    pub gravity_removed: bool,
    /// The log's sign: tried both ways (`auto`), or forced.
    pub polarity: PolarityChoice,
    pub align: AlignMethod,
    pub offset_s: Option<f64>,
    /// Half-width of the correlation search around the event seed, s.
    pub search_s: f64,
    /// A seed for the search given instead of the one the load onsets give (`fit` holds
    /// each trial near the alignment of its start run). Not a flag of `replay`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed_offset_s: Option<f64>,
    pub window: Option<(f64, f64)>,
    pub rate_hz: Option<f64>,
    pub cfc: Option<u32>,
    /// With `cfc`: filter the simulated signal with the same class too (SAE J211
    /// practice); off compares the unfiltered simulation.
    pub cfc_simulated: bool,
    /// How the logger takes a sample.
    pub sampling: Sampling,
    /// The logger's anti-alias filter, applied to the simulated signal.
    pub anti_alias: AntiAliasSpec,
    /// The sensor's range, in the log's unit (both signs).
    pub range: Option<f64>,
    /// The part of the log read, in its own time.
    pub log_window: Option<(f64, f64)>,
}
