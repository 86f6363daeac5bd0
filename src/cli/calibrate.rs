//! `chutesim calibrate`: run an input's calibration anchors against their targets.

use super::{Failure, Input};
use crate::error::Kind;
use crate::{calibrate, config, out, outln};
use clap::Args;

#[derive(Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    input: Input,
    /// Print the table as JSON.
    #[arg(long)]
    json: bool,
}

pub fn calibrate(args: CalibrateArgs) -> Result<u8, Failure> {
    let (src, _p) = config::load(&args.input.config, &args.input.set.sets)?;
    let rows = calibrate::run(&src)?;
    if args.json {
        let text = serde_json::to_string_pretty(&rows)
            .map_err(|e| Failure::new(Kind::Failed, anyhow::anyhow!("serialise: {e}")))?;
        outln!("{text}");
    } else {
        out!("{}", calibrate::table(&rows));
    }
    let outside = rows.iter().filter(|r| !r.pass).count();
    if outside == 0 {
        Ok(0)
    } else {
        Err(Failure::new(
            Kind::Check,
            anyhow::anyhow!("{outside} calibration anchor(s) outside tolerance"),
        ))
    }
}
