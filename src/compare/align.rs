//! Putting a log's time base on the run's: the opening load found on both sides (the
//! largest excursion, the load onset), then the correlation searched around the seed.

use super::{metrics, resample, AlignMethod, Alignment, Polarity, SimSignal};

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
    first_rise_of(t, v, &e, thr, (f64::NEG_INFINITY, f64::INFINITY))
}

/// `first_rise` on the excursion `e` already taken, above `thr`, of the stretches that
/// start at times in `[a, b]` (a stretch runs on past `b`).
fn first_rise_of(t: &[f64], v: &[f64], e: &[f64], thr: f64, (a, b): (f64, f64)) -> Option<usize> {
    if !(thr > 0.0) {
        return None;
    }
    let mut i = t.partition_point(|x| *x < a);
    while i < v.len() && t[i] <= b {
        if e[i] >= thr {
            let s = i;
            while i < v.len() && e[i] >= thr {
                i += 1;
            }
            if t[i - 1] - t[s] >= 0.03 {
                return (s..i).max_by(|&x, &y| v[x].total_cmp(&v[y]));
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
        add_load_onsets(&mut candidates, (&wt, &wv), (lt, lv), win);
    }
    let (mut log_p, mut log_on, _, mut label) = candidates[0];
    let mut seed = seed_override.unwrap_or(sim_on - log_on);
    let (lo, hi) = (lt[0], lt[lt.len() - 1]);
    let refine = |center: f64, half: f64| correlate(sim, (lt, lv), dt, win, center, half);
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
    // Several excursions of about one size: which was taken is a choice to state. And
    // the taken one's duration against the run's largest (a burn or a landing lasts
    // far longer than an opening).
    let excursions_s: Vec<f64> = match method {
        AlignMethod::Auto | AlignMethod::Event => {
            let mut p: Vec<f64> = spike_peaks(lt, lv, 6, 0.7)
                .into_iter()
                .map(|i| lt[i])
                .collect();
            p.sort_by(|a, b| a.total_cmp(b));
            if p.len() > 1 {
                p
            } else {
                vec![]
            }
        }
        _ => vec![],
    };
    let widths_s = match method {
        AlignMethod::Auto | AlignMethod::Event => Some((
            width_above_half(lt, &excursion(lt, lv), log_p),
            width_above_half(&wt, &excursion(&wt, &wv), sim_p),
        )),
        _ => None,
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
        polarity_choice: super::PolarityChoice::Auto,
        trusted: true,
        advice: None,
        excursions_s,
        widths_s,
    }
}

/// The load onsets as more candidates, first sustained rise against first sustained
/// rise (a log whose largest excursion is not the run's largest: a reefed opening, a
/// landing after it), each (log peak, log onset, run onset, label).
fn add_load_onsets<'a>(
    candidates: &mut Vec<(usize, f64, f64, &'a str)>,
    (wt, wv): (&[f64], &[f64]),
    (lt, lv): (&[f64], &[f64]),
    win: (f64, f64),
) {
    // The load onsets, first sustained rise against first sustained rise (a log
    // whose largest excursion is not the run's largest: a reefed opening, a landing
    // after it). One threshold for both, from the run's own largest excursion (the
    // log's may be a landing or a pyrotechnic event several times the opening). The
    // log's first rise over all of it, and its first rise within the run's span
    // before each of its largest excursions: what the log holds farther away (a
    // launch before a window that cuts it) then adds a candidate, never removes the
    // one a window shows.
    let se = excursion(&wt, &wv);
    let big = se
        .iter()
        .cloned()
        .filter(|x| x.is_finite())
        .fold(0.0, f64::max);
    let thr = 0.25 * big;
    let span = win.1 - win.0;
    let le = excursion(lt, lv);
    if let Some(sp) = first_rise_of(&wt, &wv, &se, thr, (win.0, win.1)) {
        let son = onset(&wt, &wv, sp);
        let mut rises = vec![first_rise_of(
            lt,
            lv,
            &le,
            thr,
            (f64::NEG_INFINITY, f64::INFINITY),
        )];
        let peaks: Vec<usize> = candidates.iter().map(|c| c.0).collect();
        rises.extend(
            peaks
                .into_iter()
                .map(|p| first_rise_of(lt, lv, &le, thr, (lt[p] - span, lt[p]))),
        );
        for lp in rises.into_iter().flatten() {
            let lon = onset(lt, lv, lp);
            if candidates
                .iter()
                .all(|c| (c.1 - lon).abs() > 0.05 || (c.2 - son).abs() > 0.05)
            {
                candidates.push((lp, lon, son, "the load onset (the first sustained rise)"));
            }
        }
    }
}

/// Correlation of the simulated curve with the log shifted by every offset in
/// [center - half, center + half]: the simulated template is the part of the window
/// that the log covers at every such offset. The best offset (refined between grid
/// points by a parabola) and its correlation (NaN when the log is too short there).
fn correlate(
    sim: &SimSignal,
    (lt, lv): (&[f64], &[f64]),
    dt: f64,
    win: (f64, f64),
    center: f64,
    half: f64,
) -> (f64, f64) {
    let (lo, hi) = (lt[0], lt[lt.len() - 1]);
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
}

/// How long the excursion `e` stands at or above half its value at `i`, around `i`.
fn width_above_half(t: &[f64], e: &[f64], i: usize) -> f64 {
    let half = 0.5 * e[i];
    let mut a = i;
    while a > 0 && e[a - 1] >= half {
        a -= 1;
    }
    let mut b = i;
    while b + 1 < e.len() && e[b + 1] >= half {
        b += 1;
    }
    t[b] - t[a]
}
