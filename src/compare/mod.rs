//! `replay compare`: a recorded signal against a measured log - alignment, filtering,
//! the metrics of `shared/METRICS.md` and peak comparisons per phase.

pub mod args;
pub mod cfc;
pub mod log;
pub mod metrics;
pub mod report;

use crate::reading::Recording;
use serde::Serialize;

/// A numeric signal taken from a recording.
#[derive(Debug, Clone, Default)]
pub struct SimSignal {
    pub t: Vec<f64>,
    pub v: Vec<f64>,
    /// `TOPIC.FIELD` it came from.
    pub source: String,
    /// True for the default accelerometer signal (deceleration counted positive, in g).
    pub accelerometer: bool,
    /// Events of the run: (name, time, text).
    pub events: Vec<(String, f64, String)>,
}

impl SimSignal {
    /// The default signal (`/derived.deceleration_g`) of a run kept in memory, with its
    /// events, exactly as a recording of it would give it.
    pub fn from_run(steps: &[crate::model::Outputs], events: &[crate::events::Event]) -> SimSignal {
        SimSignal::accelerometer(
            steps.iter().map(|o| o.state.t_s).collect(),
            steps.iter().map(|o| o.derived.deceleration_g).collect(),
            events,
        )
    }

    /// The default signal from its samples and the run's events (sorted by time).
    fn accelerometer(t: Vec<f64>, v: Vec<f64>, events: &[crate::events::Event]) -> SimSignal {
        let mut events: Vec<(String, f64, String)> = events
            .iter()
            .map(|e| (e.name().to_string(), e.t_s, crate::recording::event_text(e)))
            .collect();
        events.sort_by(|a, b| a.1.total_cmp(&b.1));
        SimSignal {
            t,
            v,
            source: DEFAULT_SIGNAL.to_string(),
            accelerometer: true,
            events,
        }
    }
}

/// Keeps, of a run, only what a comparison needs: the accelerometer signal, the flight
/// path and the events (what `fit` runs many times; a fraction of `MemoryRecorder`).
#[derive(Debug, Default, Clone)]
pub struct SignalRecorder {
    t: Vec<f64>,
    v: Vec<f64>,
    gamma: Vec<f64>,
    events: Vec<crate::events::Event>,
}

impl crate::record::Recorder for SignalRecorder {
    fn step(&mut self, s: crate::record::StepView<'_>) -> Result<(), crate::record::RecordError> {
        self.t.push(s.out.state.t_s);
        self.v.push(s.out.derived.deceleration_g);
        self.gamma.push(s.out.state.flight_path_angle_rad);
        Ok(())
    }
    fn event(&mut self, e: &crate::events::Event) -> Result<(), crate::record::RecordError> {
        self.events.push(e.clone());
        Ok(())
    }
    fn finish(&mut self, _: &crate::summary::Summary) -> Result<(), crate::record::RecordError> {
        Ok(())
    }
}

impl SignalRecorder {
    /// The default signal with its events (as `SimSignal::from_run` gives it), and the
    /// flight path (t, gamma).
    pub fn into_signal(self) -> (SimSignal, (Vec<f64>, Vec<f64>)) {
        let sim = SimSignal::accelerometer(self.t.clone(), self.v, &self.events);
        (sim, (self.t, self.gamma))
    }
}

/// The flight-path angle (t, gamma) of a run kept in memory.
pub fn flight_path_of(steps: &[crate::model::Outputs]) -> (Vec<f64>, Vec<f64>) {
    (
        steps.iter().map(|o| o.state.t_s).collect(),
        steps
            .iter()
            .map(|o| o.state.flight_path_angle_rad)
            .collect(),
    )
}

/// Why a signal could not be taken from a recording.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SignalError(pub String);

/// The default signal: the forebody deceleration in g as recorded - an axial
/// accelerometer with its sensitive axis aft (+1 g in steady vertical descent, like a
/// gravity-including accelerometer's magnitude).
pub const DEFAULT_SIGNAL: &str = "/derived.deceleration_g";

/// Takes `TOPIC.FIELD` (e.g. `/derived.parachute_load_n`) out of a recording, decoding
/// its protobuf messages with the schema the file carries.
pub fn sim_signal(rec: &Recording, spec: Option<&str>) -> Result<SimSignal, SignalError> {
    let spec = spec.unwrap_or(DEFAULT_SIGNAL);
    let (topic, field) = spec.rsplit_once('.').ok_or_else(|| {
        SignalError(format!(
            "--signal '{spec}': expected TOPIC.FIELD, e.g. /derived.parachute_load_n"
        ))
    })?;
    let topic = if topic.starts_with('/') {
        topic.to_string()
    } else {
        format!("/{topic}")
    };
    let listing = || {
        rec.channels
            .values()
            .map(|c| format!("{} ({})", c.topic, c.schema))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let id = rec.channel_id(&topic).ok_or_else(|| {
        SignalError(format!(
            "the recording has no topic '{topic}'; it has: {}",
            listing()
        ))
    })?;
    let ch = &rec.channels[&id];
    let schema = rec
        .schemas
        .values()
        .find(|s| s.0 == ch.schema)
        .ok_or_else(|| SignalError(format!("topic '{topic}' has no schema")))?;
    let pool = prost_reflect::DescriptorPool::decode(schema.1.as_slice())
        .map_err(|e| SignalError(format!("schema of '{topic}' does not decode: {e}")))?;
    let desc = pool.get_message_by_name(&ch.schema).ok_or_else(|| {
        SignalError(format!(
            "schema '{}' is not in its descriptor set",
            ch.schema
        ))
    })?;
    let numeric: Vec<String> = desc
        .fields()
        .filter(|f| {
            matches!(
                f.kind(),
                prost_reflect::Kind::Double
                    | prost_reflect::Kind::Float
                    | prost_reflect::Kind::Uint32
                    | prost_reflect::Kind::Uint64
                    | prost_reflect::Kind::Int32
                    | prost_reflect::Kind::Int64
            ) && !f.is_list()
        })
        .map(|f| f.name().to_string())
        .collect();
    if !numeric.iter().any(|n| n == field) {
        return Err(SignalError(format!(
            "topic '{topic}' ({}) has no numeric field '{field}'; its fields: {}",
            ch.schema,
            numeric.join(", ")
        )));
    }
    let accelerometer = topic == "/derived" && field == "deceleration_g";
    let mut s = SimSignal {
        source: format!("{topic}.{field}"),
        accelerometer,
        ..Default::default()
    };
    for m in rec.on_topic(&topic) {
        let Ok(msg) = prost_reflect::DynamicMessage::decode(desc.clone(), m.data.as_slice()) else {
            continue;
        };
        let v = msg.get_field_by_name(field).and_then(|v| match v.as_ref() {
            prost_reflect::Value::F64(x) => Some(*x),
            prost_reflect::Value::F32(x) => Some(*x as f64),
            prost_reflect::Value::U32(x) => Some(*x as f64),
            prost_reflect::Value::U64(x) => Some(*x as f64),
            prost_reflect::Value::I32(x) => Some(*x as f64),
            prost_reflect::Value::I64(x) => Some(*x as f64),
            _ => None,
        });
        if let Some(v) = v {
            s.t.push(m.log_time_ns as f64 * 1e-9);
            s.v.push(v);
        }
    }
    if s.t.len() < 2 {
        return Err(SignalError(format!(
            "topic '{topic}' has fewer than two messages"
        )));
    }
    let logs: Vec<crate::foxglove::Log> = rec.decode(crate::recording::EVENTS_TOPIC);
    for l in logs {
        let t = l
            .timestamp
            .map_or(0.0, |t| t.seconds as f64 + t.nanos as f64 * 1e-9);
        s.events.push((l.name.clone(), t, l.message.clone()));
    }
    s.events.sort_by(|a, b| a.1.total_cmp(&b.1));
    Ok(s)
}

/// How the log's time base is put on the recording's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum AlignMethod {
    Auto,
    Xcorr,
    Event,
    None,
    #[value(skip)]
    Offset,
}

/// The alignment found or given.
#[derive(Debug, Clone, Serialize)]
pub struct Alignment {
    /// Added to the log's time to put it on the recording's time base.
    pub offset_s: f64,
    pub method: AlignMethod,
    /// Pearson correlation of the aligned curves on the comparison grid.
    pub correlation: f64,
    pub seed_offset_s: Option<f64>,
    pub sim_onset_s: Option<f64>,
    pub log_onset_s: Option<f64>,
    pub log_peak_t_s: Option<f64>,
    /// What the search was seeded on: the load onset (the first sustained rise) or the
    /// onset of the largest excursion, of the log and of the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<String>,
    /// The log's sign the comparison used.
    pub polarity: Polarity,
    /// How it was chosen.
    pub polarity_choice: report::PolarityChoice,
    /// False when the aligned correlation is too low for the alignment to be trusted.
    pub trusted: bool,
    /// What to try when it is not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub advice: Option<String>,
}

/// The sign of the log as compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Polarity {
    AsLogged,
    Inverted,
}

/// Resamples `(t, v)` on `n` points from `t0` with step `dt` (linear; NaN outside).
pub fn resample(t: &[f64], v: &[f64], t0: f64, dt: f64, n: usize) -> Vec<f64> {
    // Walk once: the grid and the samples are both sorted.
    let mut out = Vec::with_capacity(n);
    let mut j = 1usize;
    for i in 0..n {
        let x = t0 + i as f64 * dt;
        if t.is_empty() || x < t[0] || x > t[t.len() - 1] {
            out.push(f64::NAN);
            continue;
        }
        while j < t.len() - 1 && t[j] < x {
            j += 1;
        }
        let (a, b) = (t[j - 1], t[j]);
        out.push(if b == a {
            v[j]
        } else {
            v[j - 1] + (v[j] - v[j - 1]) * (x - a) / (b - a)
        });
    }
    out
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Moving mean of `v` over a window of `w` seconds centred on each sample.
fn moving_mean(t: &[f64], v: &[f64], w: f64) -> Vec<f64> {
    let n = v.len();
    let mut pre = vec![0.0; n + 1];
    for i in 0..n {
        pre[i + 1] = pre[i] + v[i];
    }
    let (mut lo, mut hi) = (0usize, 0usize);
    (0..n)
        .map(|i| {
            while t[lo] < t[i] - 0.5 * w {
                lo += 1;
            }
            while hi < n && t[hi] <= t[i] + 0.5 * w {
                hi += 1;
            }
            (pre[hi] - pre[lo]) / (hi - lo) as f64
        })
        .collect()
}

/// Index of the opening load's peak in a flight log: the largest excursion of the
/// signal, smoothed over 60 ms, above its 1-s moving mean; then the raw maximum within
/// 60 ms of it. The smoothing passes a parachute opening (tens of ms and longer) and
/// damps pyrotechnic shocks and landing impacts (a few ms); the moving mean removes
/// plateaus (spin under a drogue) and long burns. On the four shipped flight logs this
/// finds the opening their README names, where the raw maximum is the landing or an
/// ejection charge.
pub fn spike_peak(t: &[f64], v: &[f64]) -> usize {
    spike_peaks(t, v, 1, 0.0)[0]
}

/// The opening-load candidates of `spike_peak`, largest excursion first: up to `k`
/// peaks at least 1 s apart whose excursion is at least `min_ratio` of the largest. A
/// reefed canopy's openings can be of about one size, and which one a 60-ms mean ranks
/// first then depends on the sampling (a 200-Hz copy of a 23-ft run: 0.9994); `align`
/// searches around each candidate within 10 % of the largest.
pub fn spike_peaks(t: &[f64], v: &[f64], k: usize, min_ratio: f64) -> Vec<usize> {
    let s = moving_mean(t, v, 0.06);
    let m = moving_mean(t, v, 1.0);
    let e: Vec<f64> = (0..v.len()).map(|i| s[i] - m[i]).collect();
    // k linear scans (k is 1 to 3): the largest excursion at least 1 s from those
    // already taken, the first of equal ones.
    let mut centres: Vec<usize> = vec![];
    while centres.len() < k {
        let mut best: Option<usize> = None;
        for i in 0..v.len() {
            if !e[i].is_nan()
                && best.is_none_or(|b| e[i] > e[b])
                && centres.iter().all(|&c| (t[i] - t[c]).abs() >= 1.0)
            {
                best = Some(i);
            }
        }
        match (best, centres.first()) {
            (Some(b), Some(&c0)) if e[b] >= min_ratio * e[c0] => centres.push(b),
            (Some(b), None) => centres.push(b),
            _ => break,
        }
    }
    if centres.is_empty() {
        centres.push(0);
    }
    centres
        .into_iter()
        .map(|c| {
            (0..v.len())
                .filter(|&i| (t[i] - t[c]).abs() <= 0.06)
                .max_by(|&i, &j| v[i].total_cmp(&v[j]))
                .unwrap_or(c)
        })
        .collect()
}

/// Onset of the load that peaks at index `p`: the start of the last continuous stretch
/// above a threshold before the peak (METRICS.md: the first sustained crossing of a
/// threshold above the pre-event noise). Threshold: the pre-event median plus the larger
/// of a quarter of the rise and five times the pre-event noise (1.4826 MAD); the
/// pre-event window is the 2 s before the peak (what there is of it). The crossing time
/// is interpolated between samples.
pub fn onset(t: &[f64], v: &[f64], p: usize) -> f64 {
    let tp = t[p];
    let pre: Vec<f64> = (0..p)
        .filter(|&i| t[i] >= tp - 2.0 && t[i] <= tp - 0.05)
        .map(|i| v[i])
        .collect();
    let pre = if pre.len() < 5 {
        v[..p.max(1).min(v.len())].iter().take(5).copied().collect()
    } else {
        pre
    };
    let base = median(pre.clone());
    let mad = median(pre.iter().map(|x| (x - base).abs()).collect()) * 1.4826;
    // Above the noise, but never above half the rise (a noisy log must still cross).
    let rise = v[p] - base;
    let thr = base + (0.25 * rise).max(5.0 * mad).min(0.5 * rise);
    let mut i = p;
    while i > 0 && v[i - 1] >= thr {
        i -= 1;
    }
    if i == 0 {
        return t[0];
    }
    // Crossing between i-1 (below) and i (at or above).
    let (a, b) = (v[i - 1], v[i]);
    if b == a {
        t[i]
    } else {
        t[i - 1] + (t[i] - t[i - 1]) * (thr - a) / (b - a)
    }
}

/// The excursion of a signal: smoothed over 60 ms, above its 1-s moving mean (what
/// `spike_peaks` ranks).
pub fn excursion(t: &[f64], v: &[f64]) -> Vec<f64> {
    let s = moving_mean(t, v, 0.06);
    let m = moving_mean(t, v, 1.0);
    (0..v.len()).map(|i| s[i] - m[i]).collect()
}

/// The load onset: the first sustained rise, the first stretch of at least 30 ms where
/// the excursion stands above `threshold` (None: a quarter of the signal's largest);
/// returns the index of the stretch's peak (for `onset`). A reefed opening's first load,
/// where a later disreef or a landing is larger.
pub fn first_rise(t: &[f64], v: &[f64], threshold: Option<f64>) -> Option<usize> {
    let e = excursion(t, v);
    let big = e
        .iter()
        .cloned()
        .filter(|x| x.is_finite())
        .fold(0.0, f64::max);
    let thr = threshold.unwrap_or(0.25 * big);
    if !(thr > 0.0) {
        return None;
    }
    let mut i = 0;
    while i < v.len() {
        if e[i] >= thr {
            let a = i;
            while i < v.len() && e[i] >= thr {
                i += 1;
            }
            if t[i - 1] - t[a] >= 0.03 {
                return (a..i).max_by(|&x, &y| v[x].total_cmp(&v[y]));
            }
        }
        i += 1;
    }
    None
}

/// Pearson correlation of `template` against every full-overlap position of `series`
/// (O((N + M) log) by FFT), as `(position, r)`.
pub fn sliding_pearson(template: &[f64], series: &[f64]) -> Vec<f64> {
    let n = template.len();
    let m = series.len();
    if n < 2 || m < n {
        return vec![];
    }
    let tm = template.iter().sum::<f64>() / n as f64;
    let tc: Vec<f64> = template.iter().map(|x| x - tm).collect();
    let tss: f64 = tc.iter().map(|x| x * x).sum();
    let (xc, _) = metrics::cross_correlation(series, &tc);
    let mut p1 = vec![0.0; m + 1];
    let mut p2 = vec![0.0; m + 1];
    for i in 0..m {
        p1[i + 1] = p1[i] + series[i];
        p2[i + 1] = p2[i] + series[i] * series[i];
    }
    (0..=m - n)
        .map(|k| {
            // sum (s[k+i] - mean_s) * tc[i] = sum s[k+i] tc[i] (tc has zero mean).
            let num = xc[k];
            let s = p1[k + n] - p1[k];
            let ss = p2[k + n] - p2[k] - s * s / n as f64;
            num / (ss * tss).sqrt()
        })
        .collect()
}

/// Finds the offset (added to log times) that best aligns `log` with `sim`.
///
/// `auto`: seed with the load onsets, then maximise the correlation within +-`search_s`
/// of the seed, with parabolic interpolation of the peak for a sub-sample offset;
/// `event`: the seed alone; `xcorr`: the correlation over every offset that keeps the
/// simulated window inside the log.
pub fn align(
    sim: &SimSignal,
    lt: &[f64],
    lv: &[f64],
    dt: f64,
    win: (f64, f64),
    method: AlignMethod,
    search_s: f64,
    seed_override: Option<f64>,
) -> Alignment {
    // The same opening-load detector on both sides; the simulated curve (recorded at the
    // integrator's uneven steps) on the comparison grid over the window first, so that
    // its moving means are means over time.
    let nw = ((win.1 - win.0) / dt).floor() as usize + 1;
    let wt: Vec<f64> = (0..nw).map(|i| win.0 + i as f64 * dt).collect();
    let wv = resample(&sim.t, &sim.v, win.0, dt, nw);
    let sim_p = spike_peak(&wt, &wv);
    let sim_on = onset(&wt, &wv, sim_p);
    // The log's candidates for the same opening (auto: each seeds a search, the best
    // correlation wins).
    // Each candidate: (log peak index, log onset, run onset it is paired with, label).
    let mut candidates: Vec<(usize, f64, f64, &str)> = match (method, seed_override) {
        (AlignMethod::Auto, None) => spike_peaks(lt, lv, 3, 0.9),
        _ => vec![spike_peak(lt, lv)],
    }
    .into_iter()
    .map(|p| {
        (
            p,
            onset(lt, lv, p),
            sim_on,
            "the onset of the largest excursion",
        )
    })
    .collect();
    if let (AlignMethod::Auto, None) = (method, seed_override) {
        // The load onsets, first sustained rise against first sustained rise (a log
        // whose largest excursion is not the run's largest).
        // One threshold for both, from the run's own largest excursion (the log's may
        // be a landing or a pyrotechnic event several times the opening).
        let big = excursion(&wt, &wv)
            .into_iter()
            .filter(|x| x.is_finite())
            .fold(0.0, f64::max);
        let thr = Some(0.25 * big);
        if let (Some(lp), Some(sp)) = (first_rise(lt, lv, thr), first_rise(&wt, &wv, thr)) {
            let lon = onset(lt, lv, lp);
            let son = onset(&wt, &wv, sp);
            if candidates
                .iter()
                .all(|c| (c.1 - lon).abs() > 0.05 || (c.2 - son).abs() > 0.05)
            {
                candidates.push((lp, lon, son, "the load onset (the first sustained rise)"));
            }
        }
    }
    let (mut log_p, mut log_on, _, mut label) = candidates[0];
    let mut seed = seed_override.unwrap_or(sim_on - log_on);
    let (lo, hi) = (lt[0], lt[lt.len() - 1]);
    // Correlation of the simulated curve with the log shifted by every offset in
    // [center - half, center + half]: the simulated template is the part of the window
    // that the log covers at every such offset.
    let refine = |center: f64, half: f64| -> (f64, f64) {
        let a = win.0.max(lo + center + half);
        let b = win.1.min(hi + center - half);
        if (b - a).partial_cmp(&(10.0 * dt)) != Some(std::cmp::Ordering::Greater) {
            return (center, f64::NAN);
        }
        let n = ((b - a) / dt).floor() as usize + 1;
        let s = resample(&sim.t, &sim.v, a, dt, n);
        let k = (half / dt).ceil() as usize;
        let t0 = a - center - k as f64 * dt;
        let series: Vec<f64> = resample(lt, lv, t0, dt, n + 2 * k)
            .into_iter()
            .map(|x| if x.is_finite() { x } else { 0.0 })
            .collect();
        let r = sliding_pearson(&s, &series);
        // Position j lines log samples from t0 + j dt up with the template start:
        // offset = a - (t0 + j dt).
        let mut best = (k.min(r.len().saturating_sub(1)), f64::NEG_INFINITY);
        for (j, &c) in r.iter().enumerate() {
            if c > best.1 {
                best = (j, c);
            }
        }
        let j = best.0;
        let frac = if j > 0 && j + 1 < r.len() {
            let (x, y, z) = (r[j - 1], r[j], r[j + 1]);
            let d = x - 2.0 * y + z;
            if d < 0.0 {
                (0.5 * (x - z) / d).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        } else {
            0.0
        };
        (a - (t0 + (j as f64 + frac) * dt), best.1)
    };
    let offset = match method {
        AlignMethod::None | AlignMethod::Offset => 0.0,
        AlignMethod::Event => seed,
        AlignMethod::Auto => {
            // Narrow the search if the log is too short around the seed for the full one.
            let search = |seed: f64| {
                let mut half = search_s;
                let mut found = refine(seed, half);
                while found.1.is_nan() && half > 4.0 * dt {
                    half *= 0.5;
                    found = refine(seed, half);
                }
                found
            };
            let mut best = search(seed);
            for &(p, on, son, what) in candidates.iter().skip(1) {
                let s = son - on;
                let f = search(s);
                // Strictly better only: ties keep the largest opening.
                if f.1 > best.1 || (best.1.is_nan() && !f.1.is_nan()) {
                    (best, seed, log_p, log_on, label) = (f, s, p, on, what);
                }
            }
            if best.1.is_nan() {
                seed
            } else {
                best.0
            }
        }
        AlignMethod::Xcorr => {
            // Every offset keeping the window inside the log: log time = recording time -
            // offset must stay in [lo, hi] over the window.
            let center = 0.5 * ((win.1 - hi) + (win.0 - lo));
            let half = (0.5 * ((win.0 - lo) - (win.1 - hi))).max(dt);
            let f = refine(center, half);
            if f.1.is_nan() {
                seed
            } else {
                f.0
            }
        }
    };
    Alignment {
        offset_s: offset,
        method,
        correlation: f64::NAN,
        seed_offset_s: Some(seed),
        sim_onset_s: Some(sim_on),
        log_onset_s: Some(log_on),
        log_peak_t_s: Some(lt[log_p]),
        seed: match (method, seed_override) {
            (_, Some(_)) => Some("the given seed offset".into()),
            (AlignMethod::Auto | AlignMethod::Event, None) => {
                Some(format!("{label} (log {:.3} s)", log_on))
            }
            _ => None,
        },
        polarity: Polarity::AsLogged,
        polarity_choice: report::PolarityChoice::Auto,
        trusted: true,
        advice: None,
    }
}

/// A phase of the run (from its events) for peak comparisons.
#[derive(Debug, Clone, Serialize)]
pub struct PhasePeak {
    pub phase: String,
    pub t0_s: f64,
    pub t1_s: f64,
    /// The simulated peak on the comparison grid (what the differences compare).
    pub simulated: f64,
    pub simulated_t_s: f64,
    /// The run's own peak in the phase, at its integration steps (a grid coarser than
    /// the load's rise can miss most of it: a 100-Hz grid reads a 2-g snatch as 0.17 g).
    pub run_peak: f64,
    pub run_peak_t_s: f64,
    pub measured: f64,
    pub measured_t_s: f64,
    pub difference: f64,
    pub relative_difference: f64,
    pub time_difference_s: f64,
}

/// Phase windows from the events: snatch (first motion to full extension), each reefed
/// stage (to its disreef), full open (last disreef to the end).
pub fn phase_windows(sim: &SimSignal) -> Vec<(String, f64, f64)> {
    let ev = |name: &str| {
        sim.events
            .iter()
            .filter(|e| e.0 == name)
            .map(|e| e.1)
            .collect::<Vec<_>>()
    };
    let t_end = *sim.t.last().unwrap_or(&0.0);
    let first = ev("first_motion").first().copied().unwrap_or(sim.t[0]);
    let mut w = vec![];
    let Some(ext) = ev("full_extension").first().copied() else {
        return vec![("snatch".into(), first, t_end)];
    };
    w.push(("snatch".into(), first, ext));
    let dis = ev("disreef");
    let mut start = ext;
    for (i, d) in dis.iter().enumerate() {
        w.push((format!("reefed stage {}", i + 1), start, *d));
        start = *d;
    }
    w.push(("full open".into(), start, t_end));
    w
}

/// Peak of each phase on the common grid.
pub fn phase_peaks(
    sim: &SimSignal,
    windows: &[(String, f64, f64)],
    grid_t: &[f64],
    c: &[f64],
    m: &[f64],
) -> Vec<PhasePeak> {
    let mut out = vec![];
    for (name, a, b) in windows {
        let idx: Vec<usize> = (0..grid_t.len())
            .filter(|&i| grid_t[i] >= *a && grid_t[i] <= *b)
            .collect();
        if idx.is_empty() {
            continue;
        }
        let arg = |v: &[f64]| *idx.iter().max_by(|&&i, &&j| v[i].total_cmp(&v[j])).unwrap();
        let (i, j) = (arg(c), arg(m));
        let own = (0..sim.t.len())
            .filter(|&k| sim.t[k] >= *a && sim.t[k] <= *b)
            .max_by(|&x, &y| sim.v[x].total_cmp(&sim.v[y]));
        out.push(PhasePeak {
            phase: name.clone(),
            t0_s: *a,
            t1_s: *b,
            simulated: c[i],
            simulated_t_s: grid_t[i],
            run_peak: own.map_or(f64::NAN, |k| sim.v[k]),
            run_peak_t_s: own.map_or(f64::NAN, |k| sim.t[k]),
            measured: m[j],
            measured_t_s: grid_t[j],
            difference: c[i] - m[j],
            relative_difference: (c[i] - m[j]) / m[j].abs(),
            time_difference_s: grid_t[i] - grid_t[j],
        });
    }
    out
}
