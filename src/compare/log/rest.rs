//! The log's unit checked by its level at rest: an accelerometer at rest on the pad, in
//! a steady descent (drag = weight) or - with gravity removed - in free fall reads 1 g
//! in magnitude; a level that steady which is 1 g only in another unit names the unit
//! the log is really in.

use super::AccelUnit;

/// Length of the windows the level is read over, s.
const WINDOW_S: f64 = 1.0;
/// Fewest samples a window needs.
const MIN_SAMPLES: usize = 5;
/// A window is steady when its robust spread (1.4826 MAD) is at most this fraction of
/// its level: the pad (0.1 %), a descent under a drogue (a few %); not a boost or an
/// opening, whose level moves by more within a second.
const STEADY_SPREAD: f64 = 0.1;
/// Windows of one level: within this factor of each other.
const CLUSTER_FACTOR: f64 = 1.1;
/// Fewest steady windows of one level (seconds) for it to say anything.
pub const MIN_STEADY_WINDOWS: usize = 5;
/// A level of 1 g within this band (0.7 to 1.4 g: the pad, a descent under a spinning
/// drogue, a tilted single axis); the three units' 1 g (1, 9.807, 32.17) lie more than a
/// factor of 3 apart, so one level fits at most one unit.
const FITS: (f64, f64) = (0.7, 1.4);

/// The log's steady level: the most common level of its steady 1-s windows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestLevel {
    /// Magnitude, in the values' unit as read.
    pub level: f64,
    /// How many steady windows (seconds) share it.
    pub windows: usize,
    /// The first such window's start, in the log's time.
    pub first_t_s: f64,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// The level most of the log's steady windows share, when at least
/// `MIN_STEADY_WINDOWS` do (None: the log never holds still long enough to say).
pub fn rest_level(t: &[f64], v: &[f64]) -> Option<RestLevel> {
    let (Some(&first), Some(&last)) = (t.first(), t.last()) else {
        return None;
    };
    let mut steady: Vec<(f64, f64)> = vec![];
    let mut j = 0;
    let mut t0 = first;
    while t0 + WINDOW_S <= last {
        let i0 = j;
        while j < t.len() && t[j] < t0 + WINDOW_S {
            j += 1;
        }
        let mut w: Vec<f64> = v[i0..j].iter().copied().filter(|x| x.is_finite()).collect();
        if w.len() >= MIN_SAMPLES {
            let m = median(&mut w);
            let mut dev: Vec<f64> = w.iter().map(|x| (x - m).abs()).collect();
            let spread = 1.4826 * median(&mut dev);
            if m != 0.0 && spread <= STEADY_SPREAD * m.abs() {
                steady.push((m.abs(), t0));
            }
        }
        t0 += WINDOW_S;
    }
    let mut best: Option<RestLevel> = None;
    for &(a, _) in &steady {
        let mut same: Vec<(f64, f64)> = steady
            .iter()
            .copied()
            .filter(|&(b, _)| b >= a / CLUSTER_FACTOR && b <= a * CLUSTER_FACTOR)
            .collect();
        if best.is_none_or(|b| same.len() > b.windows) {
            let first_t_s = same.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
            let mut levels: Vec<f64> = same.iter_mut().map(|s| s.0).collect();
            best = Some(RestLevel {
                level: median(&mut levels),
                windows: same.len(),
                first_t_s,
            });
        }
    }
    best.filter(|b| b.windows >= MIN_STEADY_WINDOWS)
}

/// Whether a level, read in `unit`, is 1 g.
pub fn fits(level: f64, unit: AccelUnit) -> bool {
    let g = level * unit.to_g();
    g >= FITS.0 && g <= FITS.1
}

/// The unit in which the raw level `level` is 1 g, when it is one unit alone.
pub fn unit_that_fits(level: f64) -> Option<AccelUnit> {
    [AccelUnit::G, AccelUnit::MS2, AccelUnit::FtS2]
        .into_iter()
        .find(|&u| fits(level, u))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pad of 20 s at 1 g in `unit`, a 3-s boost, 30 s of coast at 0 and a descent of
    /// 40 s at 1 g with 5 % vibration, at 100 Hz.
    fn flight(unit: AccelUnit) -> (Vec<f64>, Vec<f64>) {
        let one = 1.0 / unit.to_g();
        let mut t = vec![];
        let mut v = vec![];
        for i in 0..9300 {
            let ti = i as f64 * 0.01;
            let wobble = (ti * 37.0).sin();
            let x = if ti < 20.0 {
                one * (1.0 + 0.001 * wobble)
            } else if ti < 23.0 {
                one * (8.0 + 2.0 * (ti - 20.0) + 0.3 * wobble)
            } else if ti < 53.0 {
                0.02 * one * wobble
            } else {
                one * (1.0 + 0.05 * wobble)
            };
            t.push(ti);
            v.push(x);
        }
        (t, v)
    }

    #[test]
    fn a_flight_at_rest_and_in_descent_reads_one_g_in_its_own_unit_and_in_no_other() {
        for unit in [AccelUnit::G, AccelUnit::MS2, AccelUnit::FtS2] {
            let (t, v) = flight(unit);
            let r = rest_level(&t, &v).expect("a steady level");
            assert!(r.windows >= 50, "{unit:?}: {r:?}");
            assert_eq!(unit_that_fits(r.level), Some(unit), "{unit:?}: {r:?}");
            for other in [AccelUnit::G, AccelUnit::MS2, AccelUnit::FtS2] {
                assert_eq!(fits(r.level, other), other == unit);
            }
        }
    }

    #[test]
    fn a_log_that_never_holds_still_says_nothing() {
        let t: Vec<f64> = (0..3000).map(|i| i as f64 * 0.01).collect();
        let v: Vec<f64> = t.iter().map(|x| 5.0 * (x * 3.0).sin() + 0.1 * x).collect();
        assert_eq!(rest_level(&t, &v), None);
        // Steady for 3 s only: too short.
        let v: Vec<f64> = t
            .iter()
            .map(|&x| if x < 3.0 { 9.8 } else { 5.0 * (x * 3.0).sin() })
            .collect();
        assert_eq!(rest_level(&t, &v), None);
        assert_eq!(rest_level(&[], &[]), None);
    }
}
