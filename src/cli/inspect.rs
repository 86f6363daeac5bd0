//! `chutesim inspect`: describe a recording.

use super::Failure;
use crate::{out, reading};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct InspectArgs {
    /// The recording.
    file: PathBuf,
}

pub fn inspect(args: InspectArgs) -> Result<u8, Failure> {
    let text = reading::inspect(&args.file).map_err(Failure::of)?;
    out!("{text}");
    Ok(0)
}
