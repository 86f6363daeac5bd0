//! A read log as a series: its window, its rates, its value between samples.

use super::FlightLog;

impl FlightLog {
    /// Keeps the samples at log times in `[t0, t1]` only.
    pub fn keep_window(&mut self, t0: f64, t1: f64) {
        let a = self.t.partition_point(|&t| t < t0);
        let b = self.t.partition_point(|&t| t <= t1);
        self.t = self.t[a..b].to_vec();
        self.v = self.v[a..b].to_vec();
        if !self.clip.is_empty() {
            self.clip = self.clip[a..b].to_vec();
        }
        let mut dts: Vec<f64> = self.t.windows(2).map(|w| w[1] - w[0]).collect();
        dts.sort_by(|a, b| a.total_cmp(b));
        if let Some(&m) = dts.get(dts.len() / 2) {
            self.median_dt_s = m;
        }
    }

    /// Median, lowest and highest sample rate of the samples at log times in `[t0, t1]`
    /// (Hz); None with fewer than two there.
    pub fn rates_in(&self, t0: f64, t1: f64) -> Option<(f64, f64, f64)> {
        let a = self.t.partition_point(|&t| t < t0);
        let b = self.t.partition_point(|&t| t <= t1);
        let mut dts: Vec<f64> = self.t[a..b].windows(2).map(|w| w[1] - w[0]).collect();
        if dts.is_empty() {
            return None;
        }
        dts.sort_by(|a, b| a.total_cmp(b));
        let median = dts[dts.len() / 2];
        Some((1.0 / median, 1.0 / dts[dts.len() - 1], 1.0 / dts[0]))
    }
}

/// Linear interpolation of `(t, v)` (sorted) at `x`; `None` outside.
pub fn interp(t: &[f64], v: &[f64], x: f64) -> Option<f64> {
    if t.is_empty() || x < t[0] || x > t[t.len() - 1] {
        return None;
    }
    let i = t.partition_point(|&ti| ti <= x).max(1).min(t.len() - 1);
    let (t0, t1) = (t[i - 1], t[i]);
    if t1 == t0 {
        return Some(v[i]);
    }
    Some(v[i - 1] + (v[i] - v[i - 1]) * (x - t0) / (t1 - t0))
}
