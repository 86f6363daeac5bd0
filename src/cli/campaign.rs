//! `chutesim campaign`: a test campaign reduced to dispersions and design loads (see
//! `chutesim::campaign`).

use crate::Failure;
use anyhow::anyhow;
use chutesim::campaign::{self, Campaign, RunOptions};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct CampaignArgs {
    /// The campaign file (TOML): input, free parameters and their dispersion models,
    /// log options, tests, Monte Carlo.
    campaign: PathBuf,
    /// Folder of the results (created): estimates.csv, dispersions.toml,
    /// montecarlo.csv, loads.json, loads.txt, exceedance.svg, dispersions.svg, and the
    /// copies of every input with their digests (inputs/, manifest.json).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Fit every test again even where DIR/fits.json holds this campaign's fits.
    #[arg(long)]
    refit: bool,
    /// Monte Carlo cases (replaces monte_carlo.cases).
    #[arg(long, value_name = "N")]
    cases: Option<usize>,
    /// Fit the tests and their dispersions only (fits.json, estimates.csv,
    /// dispersions.toml): the first step before the Monte Carlo's shards.
    #[arg(long, conflicts_with = "shard")]
    no_monte_carlo: bool,
    /// Fly only slice I of N of the Monte Carlo (I/N, or `auto` from a Slurm array or
    /// Kubernetes Indexed Job, as `sweep --shard`) into montecarlo-shard-I-of-N.csv,
    /// reusing DIR/fits.json. A later run without --shard merges the complete set and
    /// gives the loads.
    #[arg(long, value_name = "I/N|auto")]
    shard: Option<String>,
    /// With --shard auto: the number of shards (a Kubernetes Indexed Job's completions).
    #[arg(long, value_name = "N", requires = "shard")]
    shard_count: Option<usize>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

pub(crate) fn campaign(args: CampaignArgs) -> Result<u8, Failure> {
    let fail = |e: campaign::CampaignError| Failure {
        code: e.code(),
        err: anyhow!("{e}"),
    };
    if let Some(t) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .map_err(|e| Failure {
                code: 2,
                err: anyhow!("--threads: {e}"),
            })?;
    }
    if args.cases == Some(0) {
        return Err(Failure {
            code: 2,
            err: anyhow!("--cases: must be at least 1"),
        });
    }
    let shard = match &args.shard {
        None => None,
        Some(spec) => {
            let s =
                chutesim::sweep::parse_shard(spec, args.shard_count, &|k| std::env::var(k).ok())
                    .map_err(|e| Failure {
                        code: 2,
                        err: anyhow!("{}", e.0),
                    })?;
            if spec == "auto" {
                eprintln!(
                    "shard {} of {} (from the scheduler's environment)",
                    s.0, s.1
                );
            }
            Some(s)
        }
    };
    let c = Campaign::read(&args.campaign).map_err(fail)?;
    let bar = indicatif::ProgressBar::new(c.tests.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:>14} {bar:40} {pos}/{len} [{elapsed}, eta {eta}]",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let stage = std::sync::Mutex::new(String::new());
    let progress = |what: &str, done: usize, total: usize| {
        let mut s = stage.lock().expect("progress");
        if *s != what {
            *s = what.to_string();
            bar.reset();
            bar.set_length(total as u64);
            bar.set_message(what.to_string());
        }
        bar.set_position(done as u64);
    };
    let opts = RunOptions {
        out: args.out.clone(),
        refit: args.refit,
        cases: args.cases,
        shard,
        no_monte_carlo: args.no_monte_carlo,
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
    };
    let r = campaign::run(&c, &opts, &progress);
    bar.finish_and_clear();
    let o = r.map_err(fail)?;
    chutesim::out!("{}", campaign::output_text(&c, &o));
    for w in &o.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!(
        "{} tests {} in {:.1} s; Monte Carlo {} in {:.1} s -> {}",
        o.estimates.len(),
        if o.reused_fits {
            "reused from fits.json"
        } else {
            "fitted"
        },
        o.fit_time_s,
        o.monte_carlo,
        o.mc_time_s,
        args.out.display()
    );
    Ok(0)
}
