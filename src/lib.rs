//! chutesim: deployment and inflation of large reefed ribbon parachutes with the
//! momentum-equation model of McVey & Wolf (1974).
//!
//! The layers, each using only those above it in this list (modules on one line do not
//! form a circle):
//! - `units`, `table`, `atmosphere`, `crown`, `dist`, `order_stats`, `minimise`,
//!   `error`, `out`: quantities with units and the reader's units, tables, the
//!   atmosphere, the inflated crown's geometry, distributions, order statistics, the
//!   minimiser, the kinds of failure, standard output;
//! - `params`: the validated, typed parameters of a run (SI), with `full_open` (the
//!   steady full-open shape they imply);
//! - `config`: reads input files into them (serde layout, then one validation pass);
//! - `model`: the equations of motion of each phase as pure functions; their outputs
//!   are the plain `records` structs generated from `schemas/`;
//! - `ode`: the integrators (Dormand-Prince 5(4), RODAS4, SDIRK4 and the automatic
//!   switch between them) with dense output and root finding;
//! - `events`, `design`, `summary`, `figures`: what a run reports;
//! - `record`: the recorder trait;
//! - `sim`: the run loop (one driver, a declaration per phase); `report`: a summary as
//!   text;
//! - the recorders: `recording` (MCAP), `viewer` (Rerun), with `scene` and `fields`;
//! - the commands' library side: `reading`, `check`, `calibrate`, `sweep`, `compare`,
//!   `fit`, `campaign`, `sensitivity`, `archive`;
//! - `cli`: both binaries' commands, argument groups and exit codes (`error::Kind` to a
//!   code); `src/main.rs` and `src/bin/replay.rs` only call it.
//!
//! `tests/it/layers.rs` holds the crate to this list.

/// `Display` for `clap::ValueEnum` types: the value's name as its flag takes it (what a
/// person reads in a text output is what they would type).
macro_rules! display_value_name {
    ($($t:ty),+) => {$(
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                match clap::ValueEnum::to_possible_value(self) {
                    Some(v) => f.write_str(v.get_name()),
                    None => f.write_str("(hidden)"),
                }
            }
        }
    )+};
}

pub mod archive;
pub mod atmosphere;
pub mod calibrate;
pub mod campaign;
pub mod check;
pub mod cli;
pub mod compare;
pub mod config;
pub mod crown;
pub mod design;
pub mod dist;
pub mod error;
pub mod events;
pub mod fields;
pub mod figures;
pub mod fit;
pub mod minimise;
pub mod model;
pub mod ode;
pub mod order_stats;
pub mod out;
pub mod params;
pub mod plotfont;
pub mod reading;
pub mod record;
pub mod recording;
pub mod report;
pub mod scene;
pub mod sensitivity;
pub mod sim;
pub mod summary;
pub mod sweep;
pub mod table;
pub mod units;
#[cfg(feature = "rerun")]
pub mod viewer;

/// Message types generated from `schemas/chutesim.proto`.
pub mod pb {
    #![allow(missing_docs, clippy::all)]
    include!(concat!(env!("OUT_DIR"), "/chutesim.v1.rs"));
}

/// The recorded messages of `schemas/chutesim.proto` as plain Rust structs with the same
/// fields (generated from the schema by `build.rs`), and their conversions to `pb`: the
/// model fills these, the recorders encode them.
pub mod records {
    #![allow(clippy::all)]
    include!(concat!(env!("OUT_DIR"), "/records.rs"));
}

/// Foxglove's scene and log messages, generated from `schemas/foxglove/`.
pub mod foxglove {
    #![allow(missing_docs, clippy::all)]
    include!(concat!(env!("OUT_DIR"), "/foxglove.rs"));
}

/// The compiled FileDescriptorSet of `schemas/` (with imports), for MCAP Schema records.
pub const DESCRIPTOR_SET: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/descriptor_set.bin"));

/// Git commit the binary was built from ("" when unknown).
pub const GIT_COMMIT: &str = env!("CHUTESIM_GIT_COMMIT");
