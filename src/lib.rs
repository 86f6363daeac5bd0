//! chutesim: deployment and inflation of large reefed ribbon parachutes with the
//! momentum-equation model of McVey & Wolf (1974).

pub mod atmosphere;
pub mod calibrate;
pub mod check;
pub mod config;
pub mod model;
pub mod ode;
pub mod params;
pub mod record;
pub mod report;
pub mod sim;
pub mod table;
pub mod units;

/// Message types generated from `schemas/chutesim.proto`.
pub mod pb {
    #![allow(missing_docs, clippy::all)]
    include!(concat!(env!("OUT_DIR"), "/chutesim.v1.rs"));
}

/// The compiled FileDescriptorSet of `schemas/`, for MCAP Schema records.
pub const DESCRIPTOR_SET: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/chutesim_descriptor.bin"));
