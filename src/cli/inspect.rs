//! `chutesim inspect`: describe a recording.

use super::Failure;
use crate::{out, reading};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct InspectArgs {
    /// The recording.
    file: PathBuf,
    /// List every event, the integrator's switches too (by default they are one line:
    /// their count and the time in each method).
    #[arg(long)]
    all_events: bool,
    #[command(flatten)]
    units: super::Units,
}

pub fn inspect(args: InspectArgs) -> Result<u8, Failure> {
    let text =
        reading::inspect(&args.file, args.all_events, args.units.units).map_err(Failure::of)?;
    out!("{text}");
    Ok(0)
}
