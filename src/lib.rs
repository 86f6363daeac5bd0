//! chutesim: deployment and inflation of large reefed ribbon parachutes with the
//! momentum-equation model of McVey & Wolf (1974).

pub mod atmosphere;
pub mod calibrate;
pub mod check;
pub mod compare;
pub mod config;
pub mod design;
pub mod events;
pub mod fields;
pub mod model;
pub mod ode;
pub mod params;
pub mod reading;
pub mod record;
pub mod recording;
pub mod report;
pub mod scene;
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
