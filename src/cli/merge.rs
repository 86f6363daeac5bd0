//! `chutesim sweep-merge`: join a sweep's shard outputs into one table in case order.

use super::Failure;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct MergeArgs {
    /// Shard outputs (CSV).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    #[arg(short = 'o', long = "output", value_name = "FILE.csv")]
    output: PathBuf,
}

pub fn merge(args: MergeArgs) -> Result<u8, Failure> {
    let notes = crate::sweep::merge(&args.inputs, &args.output).map_err(Failure::of)?;
    for n in notes {
        eprintln!("{n}");
    }
    Ok(0)
}
