//! Synthetic flight logs made from runs with known inputs (tests and benchmarks of
//! `replay` and `fit`).
#![allow(dead_code)]

use chutesim::record::MemoryRecorder;
use std::path::Path;

/// How a synthetic log is sampled and what noise it carries.
#[derive(Debug, Clone, Copy)]
pub struct LogSpec {
    /// The log's clock runs this much later than the run's, s.
    pub shift_s: f64,
    pub rate_hz: f64,
    /// Standard deviation of the noise (its marginal one for AR(1)), g.
    pub noise_g: f64,
    /// Lag-1 coefficient of AR(1) noise (0: white).
    pub rho: f64,
    /// Sample-time jitter, as a fraction of the sample period (uniform, +-half).
    pub jitter: f64,
    /// Log before the run's first motion, s (it reads what the run reads at 0).
    pub lead_s: f64,
    pub seed: u64,
}

impl Default for LogSpec {
    fn default() -> Self {
        LogSpec {
            shift_s: 0.0,
            rate_hz: 1000.0,
            noise_g: 0.3,
            rho: 0.0,
            jitter: 0.2,
            lead_s: 0.2,
            seed: 0x9e37_79b9_7f4a_7c15,
        }
    }
}

/// Writes to `out` a log of the run of `config` with `sets` (the hidden truth): its
/// accelerometer signal on another clock (`shift_s` later), at `rate` Hz with jitter,
/// with Gaussian noise of `noise_g`, in m/s^2, from 0.2 s before first motion (where it
/// reads what the run reads at 0).
pub fn accelerometer_log(
    config: &Path,
    sets: &[&str],
    shift_s: f64,
    rate: f64,
    noise_g: f64,
    out: &Path,
) {
    accelerometer_log_with(
        config,
        sets,
        &LogSpec {
            shift_s,
            rate_hz: rate,
            noise_g,
            ..LogSpec::default()
        },
        out,
    )
}

/// The run of `config` with `sets`, as the accelerometer reads it: (t, g) at its steps,
/// integrated more tightly than any fit's runs and with steps of at most 0.5 ms (the
/// log is interpolated linearly between them), so that the truth is the model's.
pub fn run_signal(config: &Path, sets: &[&str]) -> (Vec<f64>, Vec<f64>) {
    let mut src = chutesim::config::Source::from_file(config).unwrap();
    for s in [
        "integrator.rtol=1e-11",
        "integrator.atol=1e-12",
        "integrator.max_step=0.0005 s",
    ] {
        src.set(s).unwrap();
    }
    for s in sets {
        src.set(s).unwrap();
    }
    let p = chutesim::config::build(&src).unwrap();
    let mut rec = MemoryRecorder::default();
    let run = chutesim::sim::run(&p, &mut rec, None);
    assert!(run.error.is_none(), "{:?}", run.error);
    let s = chutesim::compare::SimSignal::from_run(&rec.steps, &rec.events);
    (s.t, s.v)
}

/// `accelerometer_log` with every property of the log given (`spec`).
pub fn accelerometer_log_with(config: &Path, sets: &[&str], spec: &LogSpec, out: &Path) {
    let (t, v) = run_signal(config, sets);
    write_log(&t, &v, spec, out);
}

/// Uniform numbers in [0, 1) from `seed`: xorshift64* started from the splitmix64 of the
/// seed (distinct seeds give distinct, non-zero generator states).
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = {
        let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) | 1
    };
    move || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(2685821657736338717) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Writes the log of the signal (t, v) (g) under `spec`: m/s^2, a header, one row per
/// sample, each the signal's mean over the sample period about its time (a sensor's
/// anti-aliasing; the fit's model of a sample).
pub fn write_log(st: &[f64], sv: &[f64], spec: &LogSpec, out: &Path) {
    // The sensor averages the signal over its sample period (16 points of it).
    let mean = |t: f64| {
        (0..16)
            .map(|k| {
                let tk = t + ((k as f64 + 0.5) / 16.0 - 0.5) / spec.rate_hz;
                chutesim::compare::log::interp(st, sv, tk.max(0.0)).unwrap_or(sv[0])
            })
            .sum::<f64>()
            / 16.0
    };
    write_samples(*st.last().unwrap(), spec, mean, |g| g, out);
}

/// Writes to `out` the samples of `sensor` (g at a time) under `spec`: from `lead_s`
/// before 0 to `t1`, at `rate_hz` with the timing jitter, with Gaussian noise of
/// `noise_g` (AR(1) of lag-1 coefficient `rho`, the first sample drawn from its
/// stationary distribution), then through `range` (a sensor's saturation), in m/s^2 on
/// the log's clock (`shift_s` later).
fn write_samples(
    t1: f64,
    spec: &LogSpec,
    sensor: impl Fn(f64) -> f64,
    range: impl Fn(f64) -> f64,
    out: &Path,
) {
    let mut rnd = uniform(spec.seed);
    let mut text = String::from("time_s,accel_m_s2\n");
    let n = ((t1 + spec.lead_s) * spec.rate_hz) as usize;
    // Innovations of sd noise_g sqrt(1 - rho^2): the marginal sd is noise_g.
    let innov = spec.noise_g * (1.0 - spec.rho * spec.rho).sqrt();
    let mut e = f64::NAN;
    for i in 0..n {
        let t = -spec.lead_s + (i as f64 + spec.jitter * (rnd() - 0.5)) / spec.rate_hz;
        let v = sensor(t);
        // Box-Muller.
        let z = (-2.0 * rnd().max(1e-12).ln()).sqrt() * (2.0 * std::f64::consts::PI * rnd()).cos();
        e = if e.is_nan() {
            spec.noise_g * z
        } else {
            spec.rho * e + innov * z
        };
        text.push_str(&format!(
            "{:.6},{:.5}\n",
            t + spec.shift_s,
            range(v + e) * 9.80665
        ));
    }
    std::fs::write(out, text).unwrap();
}

/// The logger a synthetic log is made through (`write_logged`): an analog 2-pole
/// Butterworth anti-alias filter of cutoff `cutoff_hz` (None: none), the converter
/// taking the filter's output at each sample's instant, and a sensor that saturates at
/// `range_g` (both signs).
#[derive(Debug, Clone, Copy, Default)]
pub struct LoggerSpec {
    pub cutoff_hz: Option<f64>,
    pub range_g: Option<f64>,
}

/// Writes to `out` a log of the signal (t, v) (g) as the logger `logger` makes it under
/// `spec` (rate, jitter, noise, lead, clock shift): the signal through the filter,
/// simulated here on its own on a 2-us grid by RK4 of the filter's differential
/// equation, `y'' + sqrt 2 w y' + w^2 y = w^2 u` (not the library's discretisation),
/// from rest at the signal's first value; the output taken at each sample's instant;
/// the noise added; the sum clipped at the range.
pub fn write_logged(st: &[f64], sv: &[f64], spec: &LogSpec, logger: &LoggerSpec, out: &Path) {
    let u = |t: f64| chutesim::compare::log::interp(st, sv, t.max(0.0)).unwrap_or(sv[sv.len() - 1]);
    let t1 = *st.last().unwrap();
    let t_start = -spec.lead_s - 0.01;
    let t_end = t1 + 0.05;
    // The filter's output on its fine grid (or the signal itself).
    let hf = 2e-6;
    let nf = ((t_end - t_start) / hf) as usize + 2;
    let fine: Option<Vec<f64>> = logger.cutoff_hz.map(|fc| {
        let w = 2.0 * std::f64::consts::PI * fc;
        let f =
            |t: f64, y: f64, yd: f64| (yd, w * w * (u(t) - y) - std::f64::consts::SQRT_2 * w * yd);
        let (mut y, mut yd) = (u(t_start), 0.0);
        let mut out = Vec::with_capacity(nf);
        for k in 0..nf {
            out.push(y);
            let t = t_start + k as f64 * hf;
            let (a1, b1) = f(t, y, yd);
            let (a2, b2) = f(t + 0.5 * hf, y + 0.5 * hf * a1, yd + 0.5 * hf * b1);
            let (a3, b3) = f(t + 0.5 * hf, y + 0.5 * hf * a2, yd + 0.5 * hf * b2);
            let (a4, b4) = f(t + hf, y + hf * a3, yd + hf * b3);
            y += hf / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
            yd += hf / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
        }
        out
    });
    let at = |t: f64| -> f64 {
        match &fine {
            None => u(t),
            Some(y) => {
                let x = ((t - t_start) / hf).clamp(0.0, (nf - 2) as f64);
                let k = x.floor() as usize;
                y[k] + (x - k as f64) * (y[k + 1] - y[k])
            }
        }
    };
    let range = |g: f64| logger.range_g.map_or(g, |r| g.clamp(-r, r));
    write_samples(t1, spec, at, range, out);
}

/// Writes to `out` a log of the signal (t, v) (g) taken through a first-order RC
/// low-pass at `cutoff_hz` (`tau y' + y = u`, `tau = 1 / (2 pi f_c)`), solved exactly for
/// a signal linear between fine-grid nodes 2 us apart, from rest at the signal's first
/// value: a filter whose family and order the fit's check (a 2-pole Butterworth) does
/// not share.
pub fn write_rc_logged(st: &[f64], sv: &[f64], spec: &LogSpec, cutoff_hz: f64, out: &Path) {
    let u = |t: f64| chutesim::compare::log::interp(st, sv, t.max(0.0)).unwrap_or(sv[sv.len() - 1]);
    let t1 = *st.last().unwrap();
    let t_start = -spec.lead_s - 0.01;
    let hf = 2e-6;
    let nf = ((t1 + 0.05 - t_start) / hf) as usize + 2;
    let tau = 1.0 / (2.0 * std::f64::consts::PI * cutoff_hz);
    let (e, b) = ((-hf / tau).exp(), tau / hf * (1.0 - (-hf / tau).exp()));
    let mut y = Vec::with_capacity(nf);
    let mut yk = u(t_start);
    for k in 0..nf {
        y.push(yk);
        let t = t_start + k as f64 * hf;
        let (u0, u1) = (u(t), u(t + hf));
        // The exact step of tau y' + y = u for u linear over the step.
        yk = e * yk + (1.0 - e) * u0 + (u1 - u0) * (1.0 - b);
    }
    let at = |t: f64| -> f64 {
        let x = ((t - t_start) / hf).clamp(0.0, (nf - 2) as f64);
        let k = x.floor() as usize;
        y[k] + (x - k as f64) * (y[k + 1] - y[k])
    };
    write_samples(t1, spec, at, |g| g, out);
}
