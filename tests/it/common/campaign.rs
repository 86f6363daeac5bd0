//! A synthetic test campaign with a known hidden distribution (the campaign example and
//! its tests): logs of runs of the 23-ft input whose bag response time follows Fig. 6's
//! trend in dynamic pressure (a power law through 0.020 s at 300 psf and 0.008 s at
//! 2500 psf) with lognormal scatter, and whose first reefing line varies normally.
#![allow(dead_code)]

use super::synthetic::{accelerometer_log_with, LogSpec};
use std::fmt::Write as _;
use std::path::Path;

/// The hidden truth of a synthetic campaign.
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    /// Log sd of the response time's scatter about the trend.
    pub log_sd: f64,
    /// The first reefing line: mean and sd, ft.
    pub line_mean_ft: f64,
    pub line_sd_ft: f64,
    /// The trend: (psf, s) at its two ends.
    pub through: [(f64, f64); 2],
}

impl Default for Truth {
    fn default() -> Self {
        Truth {
            log_sd: 0.15,
            line_mean_ft: 9.0,
            line_sd_ft: 0.5,
            through: [(300.0, 0.020), (2500.0, 0.008)],
        }
    }
}

impl Truth {
    /// The trend's median response time at `q` psf, s.
    pub fn median_s(&self, q: f64) -> f64 {
        let [(q1, t1), (q2, t2)] = self.through;
        let b = (t2 / t1).ln() / (q2 / q1).ln();
        t1 * (q / q1).powf(b)
    }
}

/// A generator of N(0, 1) draws (splitmix64 and Box-Muller: the same on every machine).
struct Normal(u64);

impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn draw(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// Writes into `dir` a campaign of `tests` tests of `truth` (dynamic pressures evenly
/// spread over 300-2500 psf), from `seed`: the input (`23ft-ribbon.toml`, copied from
/// `input`), `logs/tNN.csv`, `campaign.toml` (Monte Carlo of `cases` at 2000 psf) and
/// `truth.toml` (the hidden distribution as [[sweep.random]] blocks). Returns each
/// test's (psf, response time s, line ft).
pub fn write_campaign(
    input: &Path,
    dir: &Path,
    tests: usize,
    truth: &Truth,
    seed: u64,
    cases: usize,
) -> Vec<(f64, f64, f64)> {
    std::fs::create_dir_all(dir.join("logs")).unwrap();
    std::fs::copy(input, dir.join("23ft-ribbon.toml")).unwrap();
    let mut rng = Normal(seed);
    let mut drawn = vec![];
    let mut camp = String::new();
    let _ = writeln!(
        camp,
        "# A synthetic campaign of {tests} drop tests of the 23-ft parachute (see truth.toml).
input = \"23ft-ribbon.toml\"

# The synthetic logs are period means.
[log]
sampling = \"mean\"

[[free]]
path = \"bag.response_time\"
bounds = \"0 s..0.03 s\"
dispersion = {{ model = \"trend\", condition = \"deployment.dynamic_pressure\", space = \"log\" }}

[[free]]
path = \"reefing.stage[0].line_length\"
bounds = \"6 ft..12 ft\"
dispersion = {{ model = \"constant\" }}

[monte_carlo]
cases = {cases}
seed = 1
set = [\"deployment.dynamic_pressure=2000 psf\"]
"
    );
    for k in 0..tests {
        let q = 300.0 + 2200.0 * k as f64 / (tests - 1).max(1) as f64;
        let t = (truth.median_s(q) * (truth.log_sd * rng.draw()).exp()).clamp(0.0005, 0.0295);
        let l = (truth.line_mean_ft + truth.line_sd_ft * rng.draw()).clamp(6.2, 11.8);
        let name = format!("t{:02}", k + 1);
        let sets = [
            format!("deployment.dynamic_pressure={q} psf"),
            format!("bag.response_time={t} s"),
            format!("reefing.stage[0].line_length={l} ft"),
        ];
        let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
        let spec = LogSpec {
            shift_s: 50.0,
            lead_s: 1.0,
            seed: seed.wrapping_mul(1000).wrapping_add(k as u64),
            ..LogSpec::default()
        };
        accelerometer_log_with(input, &sets, &spec, &dir.join(format!("logs/{name}.csv")));
        let _ = writeln!(
            camp,
            "[[test]]\nname = \"{name}\"\nlog = \"logs/{name}.csv\"\nset = [\"deployment.dynamic_pressure={q} psf\"]\n"
        );
        drawn.push((q, t, l));
    }
    std::fs::write(dir.join("campaign.toml"), camp).unwrap();
    let [(q1, t1), (q2, t2)] = truth.through;
    let truth_toml = format!(
        "# The hidden distribution of the synthetic campaign (what a campaign should recover).
[[sweep.random]]
path = \"bag.response_time\"
distribution = \"lognormal\"
log_sd = {}
min = \"0 s\"
max = \"0.03 s\"
trend = {{ condition = \"deployment.dynamic_pressure\", space = \"log\", through = [[\"{q1} psf\", \"{t1} s\"], [\"{q2} psf\", \"{t2} s\"]] }}

[[sweep.random]]
path = \"reefing.stage[0].line_length\"
distribution = \"normal\"
mean = \"{} ft\"
sd = \"{} ft\"
min = \"6 ft\"
max = \"12 ft\"
",
        truth.log_sd, truth.line_mean_ft, truth.line_sd_ft
    );
    std::fs::write(dir.join("truth.toml"), truth_toml).unwrap();
    drawn
}
