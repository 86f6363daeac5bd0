//! Error metrics between a computed curve `C` (simulated) and a test curve `T` (measured)
//! sampled on one uniform grid. Definitions: `shared/METRICS.md` (plain errors; Sprague &
//! Geers 2004; Russell 1997; ISO/TS 18571 objective rating).
//!
//! Hand-written: no maintained crate implements ISO/TS 18571 or the Sprague & Geers and
//! Russell measures; the cross-correlation of the phase search uses `rustfft`.

use rustfft::{num_complex::Complex, FftPlanner};
use serde::Serialize;

/// Plain error measures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Plain {
    pub rmse: f64,
    pub mae: f64,
    /// RMSE over the peak of |T|.
    pub nrmse: f64,
    pub max_abs_error: f64,
    /// Index of the largest error on the grid.
    pub max_abs_error_index: usize,
    /// Pearson correlation coefficient.
    pub correlation: f64,
}

/// Sprague & Geers (2004): magnitude, phase and comprehensive errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct SpragueGeers {
    pub M: f64,
    pub P: f64,
    pub C: f64,
}

/// Russell (1997): magnitude, phase and comprehensive errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct Russell {
    pub RM: f64,
    pub RP: f64,
    pub RC: f64,
}

/// ISO/TS 18571 objective rating with its sub-scores.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct Iso18571 {
    pub Z: f64,
    pub E_P: f64,
    pub E_M: f64,
    pub E_S: f64,
    pub R: f64,
    pub grade: String,
    /// The phase shift found, in samples (positive: C is late).
    pub shift_samples: isize,
}

/// Plain errors (METRICS.md, "Plain errors").
pub fn plain(c: &[f64], t: &[f64]) -> Plain {
    let n = c.len().min(t.len()).max(1) as f64;
    let mut se = 0.0;
    let mut ae = 0.0;
    let mut max = 0.0;
    let mut imax = 0;
    let mut peak: f64 = 0.0;
    for (i, (a, b)) in c.iter().zip(t).enumerate() {
        let e = (a - b).abs();
        se += e * e;
        ae += e;
        if e > max {
            max = e;
            imax = i;
        }
        peak = peak.max(b.abs());
    }
    let rmse = (se / n).sqrt();
    Plain {
        rmse,
        mae: ae / n,
        nrmse: if peak > 0.0 { rmse / peak } else { f64::NAN },
        max_abs_error: max,
        max_abs_error_index: imax,
        correlation: pearson(c, t),
    }
}

/// Pearson correlation coefficient (NaN for a constant curve).
pub fn pearson(c: &[f64], t: &[f64]) -> f64 {
    let n = c.len().min(t.len());
    if n < 2 {
        return f64::NAN;
    }
    let (mc, mt) = (
        c[..n].iter().sum::<f64>() / n as f64,
        t[..n].iter().sum::<f64>() / n as f64,
    );
    let (mut sct, mut scc, mut stt) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (a, b) = (c[i] - mc, t[i] - mt);
        sct += a * b;
        scc += a * a;
        stt += b * b;
    }
    sct / (scc * stt).sqrt()
}

fn sums(c: &[f64], t: &[f64]) -> (f64, f64, f64) {
    let mut icc = 0.0;
    let mut itt = 0.0;
    let mut ict = 0.0;
    for (a, b) in c.iter().zip(t) {
        icc += a * a;
        itt += b * b;
        ict += a * b;
    }
    (icc, itt, ict)
}

/// Phase error shared by Sprague & Geers and Russell: acos(I_ct / sqrt(I_cc I_tt)) / pi,
/// the argument clamped to [-1, 1].
fn phase_error(icc: f64, itt: f64, ict: f64) -> f64 {
    (ict / (icc * itt).sqrt()).clamp(-1.0, 1.0).acos() / std::f64::consts::PI
}

/// Sprague & Geers (2004): `M = sqrt(I_cc/I_tt) - 1` (with the square root),
/// `P` the phase error, `C = sqrt(M^2 + P^2)`.
pub fn sprague_geers(c: &[f64], t: &[f64]) -> SpragueGeers {
    let (icc, itt, ict) = sums(c, t);
    let m = (icc / itt).sqrt() - 1.0;
    let p = phase_error(icc, itt, ict);
    SpragueGeers {
        M: m,
        P: p,
        C: (m * m + p * p).sqrt(),
    }
}

/// Russell (1997): `m = (I_cc - I_tt)/sqrt(I_cc I_tt)`, `RM = sign(m) log10(1 + |m|)`,
/// `RP` the phase error, `RC = sqrt(pi/4 (RM^2 + RP^2))`.
pub fn russell(c: &[f64], t: &[f64]) -> Russell {
    let (icc, itt, ict) = sums(c, t);
    let m = (icc - itt) / (icc * itt).sqrt();
    let rm = m.signum() * (1.0 + m.abs()).log10();
    let rm = if m == 0.0 { 0.0 } else { rm };
    let rp = phase_error(icc, itt, ict);
    Russell {
        RM: rm,
        RP: rp,
        RC: (std::f64::consts::FRAC_PI_4 * (rm * rm + rp * rp)).sqrt(),
    }
}

/// ISO/TS 18571 corridor score Z: half-widths from the whole unshifted reference,
/// inner 0.05 max|T|, outer 0.5 max|T|; per sample 1 inside, 0 outside, else
/// ((d_o - |C - T|)/(d_o - d_i))^2; Z is the mean.
pub fn corridor(c: &[f64], t: &[f64]) -> f64 {
    let peak = t.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let (di, d0) = (0.05 * peak, 0.5 * peak);
    let n = c.len().min(t.len());
    let mut s = 0.0;
    for i in 0..n {
        let e = (c[i] - t[i]).abs();
        s += if e < di {
            1.0
        } else if e > d0 {
            0.0
        } else {
            ((d0 - e) / (d0 - di)).powi(2)
        };
    }
    s / n as f64
}

/// Linear cross-correlation by FFT: `r[k] = sum_i x[i + k] y[i]` for lags `k >= 0` at
/// index `k`, and for `k < 0` at index `len + k`; returns `(r, len)`, `len` a power of
/// two at least `x.len() + y.len()` (so nothing wraps into the lags used).
pub fn cross_correlation(x: &[f64], y: &[f64]) -> (Vec<f64>, usize) {
    let len = (x.len() + y.len()).next_power_of_two();
    let mut planner = FftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(len);
    let inv = planner.plan_fft_inverse(len);
    let pad = |v: &[f64]| -> Vec<Complex<f64>> {
        (0..len)
            .map(|i| Complex::new(v.get(i).copied().unwrap_or(0.0), 0.0))
            .collect()
    };
    let (mut a, mut b) = (pad(x), pad(y));
    fwd.process(&mut a);
    fwd.process(&mut b);
    for (p, q) in a.iter_mut().zip(&b) {
        *p *= q.conj();
    }
    inv.process(&mut a);
    (a.into_iter().map(|c| c.re / len as f64).collect(), len)
}

/// Pearson correlation of `C` shifted by every lag in `-max..=max` against `T`,
/// truncated to the overlap (`C[i + k]` against `T[i]`): sums of products by FFT
/// cross-correlation, overlap means and variances by prefix sums, O(N log N) in all.
pub fn shifted_correlations(c: &[f64], t: &[f64], max: usize) -> Vec<(isize, f64)> {
    let n = c.len().min(t.len());
    let (c, t) = (&c[..n], &t[..n]);
    let (xc, m) = cross_correlation(c, t);
    // xc[k] = sum_i C[i + k] T[i] (k >= 0); xc[m - k] for -k.
    let prefix = |v: &[f64], sq: bool| {
        let mut p = Vec::with_capacity(v.len() + 1);
        p.push(0.0);
        let mut s = 0.0;
        for &x in v {
            s += if sq { x * x } else { x };
            p.push(s);
        }
        p
    };
    let (pc, pc2, pt, pt2) = (
        prefix(c, false),
        prefix(c, true),
        prefix(t, false),
        prefix(t, true),
    );
    let mut out = Vec::with_capacity(2 * max + 1);
    for k in -(max as isize)..=(max as isize) {
        let len = n as isize - k.abs();
        if len < 2 {
            continue;
        }
        // Overlap: C[i + k], T[i] for i in [i0, i0 + len).
        let (c0, t0) = if k >= 0 {
            (k as usize, 0usize)
        } else {
            (0, (-k) as usize)
        };
        let l = len as usize;
        let sct = if k >= 0 {
            xc[k as usize]
        } else {
            xc[(m as isize + k) as usize]
        };
        let sc = pc[c0 + l] - pc[c0];
        let scc = pc2[c0 + l] - pc2[c0];
        let st = pt[t0 + l] - pt[t0];
        let stt = pt2[t0 + l] - pt2[t0];
        let lf = l as f64;
        let cov = sct - sc * st / lf;
        let vc = scc - sc * sc / lf;
        let vt = stt - st * st / lf;
        out.push((k, cov / (vc * vt).sqrt()));
    }
    out
}

/// Dynamic time warping of `a` against `b` (squared-difference local cost, Sakoe-Chiba
/// band of `band` samples, steps (i-1, j), (i, j-1), (i-1, j-1); ties go diagonal) and
/// the L1 norms ISO/TS 18571 needs along the optimal path: `(sum |a_i - b_j|, sum |b_j|)`
/// over the warped pairs. The path's sums travel with its cost, so two rows of the band
/// are all the memory it takes: O(N band) time, O(band) memory.
pub fn dtw_l1(a: &[f64], b: &[f64], band: usize) -> (f64, f64) {
    let (n, m) = (a.len(), b.len());
    if n == 0 || m == 0 {
        return (0.0, 0.0);
    }
    let band = band.max(n.abs_diff(m));
    let w = 2 * band + 1;
    let inf = f64::INFINITY;
    // Row i holds columns j = i - band + k, k in 0..w; one spare slot on the right so
    // that "the same column one row up" (k + 1) is always in range. Cost, path L1 of
    // a - b and path L1 of b, each in its own array (the inner loop is the whole cost).
    let mut pc = vec![inf; w + 1];
    let mut pd = vec![0.0; w + 1];
    let mut pb = vec![0.0; w + 1];
    let mut cc = vec![inf; w + 1];
    let mut cd = vec![0.0; w + 1];
    let mut cb = vec![0.0; w + 1];
    for (i, &ai) in a.iter().enumerate() {
        let lo = i as isize - band as isize;
        let k0 = (-lo).max(0) as usize;
        let k1 = ((m as isize - lo) as usize).min(w);
        // Left of the first cell, and the spare slots: unreachable.
        if k0 > 0 {
            cc[k0 - 1] = inf;
        }
        for c in cc[k1..].iter_mut() {
            *c = inf;
        }
        let mut k = k0;
        if i == 0 {
            // First row: only left moves (column 0 is k = band).
            let j = 0usize;
            let d = ai - b[j];
            cc[k] = d * d;
            cd[k] = d.abs();
            cb[k] = b[j].abs();
            k += 1;
            while k < k1 {
                let j = (lo + k as isize) as usize;
                let d = ai - b[j];
                cc[k] = cc[k - 1] + d * d;
                cd[k] = cd[k - 1] + d.abs();
                cb[k] = cb[k - 1] + b[j].abs();
                k += 1;
            }
        } else {
            let bj = &b[(lo + k0 as isize) as usize..(lo + k1 as isize) as usize];
            for (x, &bv) in bj.iter().enumerate() {
                let k = k0 + x;
                let d = ai - bv;
                // Diagonal (k), up (k + 1), left (k - 1); ties go diagonal. At j = 0 the
                // diagonal and the left are outside the band's reach (inf).
                let (mut bc, mut bd, mut bb) = (pc[k], pd[k], pb[k]);
                if lo + (k as isize) == 0 {
                    bc = inf;
                }
                if pc[k + 1] < bc {
                    bc = pc[k + 1];
                    bd = pd[k + 1];
                    bb = pb[k + 1];
                }
                if k > 0 && cc[k - 1] < bc {
                    bc = cc[k - 1];
                    bd = cd[k - 1];
                    bb = cb[k - 1];
                }
                cc[k] = bc + d * d;
                cd[k] = bd + d.abs();
                cb[k] = bb + bv.abs();
            }
        }
        std::mem::swap(&mut pc, &mut cc);
        std::mem::swap(&mut pd, &mut cd);
        std::mem::swap(&mut pb, &mut cb);
    }
    let k = ((m - 1) as isize - (n - 1) as isize + band as isize) as usize;
    (pd[k], pb[k])
}

/// Central-difference derivative smoothed by a 9-point moving average (1-, 3-, 5- and
/// 7-point averages for the first and last four samples), per ISO/TS 18571.
pub fn smoothed_derivative(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    if n < 3 {
        return vec![0.0; n];
    }
    let mut d = vec![0.0; n];
    d[0] = (x[1] - x[0]) / dt;
    d[n - 1] = (x[n - 1] - x[n - 2]) / dt;
    for i in 1..n - 1 {
        d[i] = (x[i + 1] - x[i - 1]) / (2.0 * dt);
    }
    let mut out = vec![0.0; n];
    for i in 0..n {
        let half = i.min(n - 1 - i).min(4);
        let s: f64 = d[i - half..=i + half].iter().sum();
        out[i] = s / (2 * half + 1) as f64;
    }
    out
}

/// ISO/TS 18571 objective rating `R = 0.4 Z + 0.2 E_P + 0.2 E_M + 0.2 E_S`.
pub fn iso18571(c: &[f64], t: &[f64], dt: f64) -> Iso18571 {
    let n = c.len().min(t.len());
    let (c, t) = (&c[..n], &t[..n]);
    let z = corridor(c, t);
    // Phase: best-correlated shift up to 0.2 N samples each way (shift 0 the baseline).
    let max_shift = (0.2 * n as f64).floor() as usize;
    let corr = shifted_correlations(c, t, max_shift);
    let base = corr.iter().find(|x| x.0 == 0).map_or(f64::NAN, |x| x.1);
    let mut best = (0isize, base);
    for &(k, r) in &corr {
        if r > best.1 + 1e-12 || (best.1.is_nan() && r.is_finite()) {
            best = (k, r);
        }
    }
    let k = best.0;
    let lim = 0.2 * n as f64;
    let e_p = if k == 0 {
        1.0
    } else if (k.unsigned_abs() as f64) >= lim {
        0.0
    } else {
        (lim - k.unsigned_abs() as f64) / lim
    };
    // Shifted, truncated curves: C[i + k] against T[i].
    let (cs, ts): (Vec<f64>, Vec<f64>) = if k >= 0 {
        (c[k as usize..].to_vec(), t[..n - k as usize].to_vec())
    } else {
        (c[..n - (-k) as usize].to_vec(), t[(-k) as usize..].to_vec())
    };
    // Magnitude: DTW of the shifted curves, Sakoe-Chiba band ceil(0.1 n).
    let band = (0.1 * cs.len() as f64).ceil() as usize;
    let (num, den) = dtw_l1(&cs, &ts, band);
    let em = num / den;
    let e_m = if em == 0.0 {
        1.0
    } else if em > 0.5 {
        0.0
    } else {
        (0.5 - em) / 0.5
    };
    // Slope.
    let (dc, dtt) = (smoothed_derivative(&cs, dt), smoothed_derivative(&ts, dt));
    let num: f64 = dc.iter().zip(&dtt).map(|(a, b)| (a - b).abs()).sum();
    let den: f64 = dtt.iter().map(|b| b.abs()).sum();
    let es = num / den;
    let e_s = ((2.0 - es) / 2.0).clamp(0.0, 1.0);
    let r = 0.4 * z + 0.2 * e_p + 0.2 * e_m + 0.2 * e_s;
    let grade = if r > 0.94 {
        "excellent"
    } else if r > 0.80 {
        "good"
    } else if r > 0.58 {
        "fair"
    } else {
        "poor"
    };
    Iso18571 {
        Z: z,
        E_P: e_p,
        E_M: e_m,
        E_S: e_s,
        R: r,
        grade: grade.into(),
        shift_samples: k,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn curve(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let x = i as f64 / n as f64;
                (-(x - 0.4).powi(2) / 0.01).exp() * 10.0 + 0.5 * (x * 9.0).sin()
            })
            .collect()
    }

    #[test]
    fn identical_curves_give_zero_errors_and_perfect_scores() {
        let t = curve(500);
        let p = plain(&t, &t);
        assert!(
            p.rmse == 0.0
                && p.mae == 0.0
                && p.max_abs_error == 0.0
                && (p.correlation - 1.0).abs() < 1e-12
        );
        let sg = sprague_geers(&t, &t);
        assert!(sg.M.abs() < 1e-15 && sg.P.abs() < 1e-7 && sg.C.abs() < 1e-7);
        let r = russell(&t, &t);
        assert!(r.RM == 0.0 && r.RP.abs() < 1e-7);
        let iso = iso18571(&t, &t, 0.001);
        assert_eq!(
            (iso.Z, iso.E_P, iso.E_M, iso.E_S, iso.R),
            (1.0, 1.0, 1.0, 1.0, 1.0)
        );
        assert_eq!(iso.grade, "excellent");
    }

    #[test]
    fn a_ten_percent_larger_curve_has_sprague_geers_m_0_1_and_no_phase_error() {
        let t = curve(400);
        let c: Vec<f64> = t.iter().map(|v| 1.1 * v).collect();
        let sg = sprague_geers(&c, &t);
        assert!((sg.M - 0.1).abs() < 1e-12, "{}", sg.M);
        assert!(sg.P.abs() < 1e-7);
        // Russell: m = (1.21 - 1)/1.1.
        let m: f64 = 0.21 / 1.1;
        assert!((russell(&c, &t).RM - (1.0 + m).log10()).abs() < 1e-12);
    }

    #[test]
    fn a_shifted_sine_has_the_phase_error_of_its_shift() {
        // Whole periods of sin and sin(x - phi): I_ct / sqrt(I_cc I_tt) = cos(phi).
        let n = 10_000;
        for phi in [0.3, 1.0, PI / 2.0] {
            let t: Vec<f64> = (0..n)
                .map(|i| (2.0 * PI * 5.0 * i as f64 / n as f64).sin())
                .collect();
            let c: Vec<f64> = (0..n)
                .map(|i| (2.0 * PI * 5.0 * i as f64 / n as f64 - phi).sin())
                .collect();
            let p = sprague_geers(&c, &t).P;
            assert!((p - phi / PI).abs() < 1e-6, "{phi}: {p}");
        }
    }

    #[test]
    fn corridor_score_on_a_hand_computed_case() {
        // max|T| = 10: inner 0.5, outer 5. Errors 0.1 (1), 2.75 ((5 - 2.75)/4.5)^2 = 0.25,
        // 6 (0): mean 1.25 / 3.
        let t = [10.0, 0.0, 0.0];
        let c = [10.1, 2.75, 6.0];
        assert!((corridor(&c, &t) - 1.25 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn phase_score_recovers_a_known_shift() {
        let t = curve(1000);
        let c: Vec<f64> = (0..1000).map(|i| t[(i + 1000 - 25) % 1000]).collect(); // C late by 25
        let iso = iso18571(&c, &t, 0.001);
        assert_eq!(iso.shift_samples, 25);
        assert!((iso.E_P - (200.0 - 25.0) / 200.0).abs() < 1e-12);
        // After the shift the curves agree except where the wrap-around entered.
        assert!(iso.E_M > 0.9, "{}", iso.E_M);
    }

    #[test]
    fn shifted_correlations_match_the_direct_sum() {
        let t = curve(300);
        let c: Vec<f64> = curve(300)
            .iter()
            .enumerate()
            .map(|(i, v)| v + 0.1 * (i as f64 * 0.37).cos())
            .collect();
        for (k, r) in shifted_correlations(&c, &t, 40) {
            let (a, b): (Vec<f64>, Vec<f64>) = if k >= 0 {
                (c[k as usize..].to_vec(), t[..300 - k as usize].to_vec())
            } else {
                (
                    c[..300 - (-k) as usize].to_vec(),
                    t[(-k) as usize..].to_vec(),
                )
            };
            assert!((r - pearson(&a, &b)).abs() < 1e-9, "{k}");
        }
    }

    #[test]
    fn magnitude_and_slope_scores_on_small_cases() {
        // DTW of identical shapes offset in time inside the band: zero warped error.
        let a = [0.0, 0.0, 1.0, 2.0, 1.0, 0.0, 0.0, 0.0];
        let b = [0.0, 1.0, 2.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        let (diff, norm) = dtw_l1(&a, &b, 2);
        assert_eq!(diff, 0.0);
        assert!(norm >= 4.0);
        // Without warping room (band 0, equal lengths) it is the plain L1 distance.
        let (diff, norm) = dtw_l1(&a, &b, 0);
        let l1: f64 = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum();
        assert_eq!((diff, norm), (l1, 4.0));
        // By hand: costs (a_i - b_j)^2 for a = [0, 1, 2], b = [0, 2, 2] give the path
        // (0,0), (1,1), (2,2) (ties go diagonal): sum |a - b| = 1, sum |b| = 4.
        assert_eq!(dtw_l1(&[0.0, 1.0, 2.0], &[0.0, 2.0, 2.0], 2), (1.0, 4.0));
        // A doubled curve: slope error ||2T' - T'|| / ||T'|| = 1 -> E_S = 0.5.
        let t = curve(200);
        let c: Vec<f64> = t.iter().map(|v| 2.0 * v).collect();
        let iso = iso18571(&c, &t, 0.01);
        assert!((iso.E_S - 0.5).abs() < 1e-9, "{}", iso.E_S);
        // And a curve at 1.6 T cannot be warped within 0.5 of T: E_M = 0.
        let c: Vec<f64> = t.iter().map(|v| 1.6 * v + 3.0).collect();
        assert_eq!(iso18571(&c, &t, 0.01).E_M, 0.0);
        // Smoothed derivative of a line is its slope, also at the ends.
        let line: Vec<f64> = (0..20).map(|i| 3.0 * i as f64 * 0.1).collect();
        assert!(smoothed_derivative(&line, 0.1)
            .iter()
            .all(|d| (d - 3.0).abs() < 1e-9));
    }
}
