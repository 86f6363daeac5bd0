//! CFC channel filters (SAE J211-1 / ISO 6487): a second-order Butterworth section run
//! forward and then backward, 4 poles, zero phase. Coefficients as in METRICS.md.
//!
//! Hand-written: the recurrence is four lines, and the standard fixes its exact
//! coefficients (the 2.0775 pre-warp), which a generic filter-design crate would not.

/// A CFC class refused for the data's sample rate, or unknown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct CfcError(pub String);

/// Filters `x` (uniform samples, period `ts` s) with channel frequency class `cfc`.
/// The ends are extended by odd reflection (a linear continuation through the end
/// sample) over a length of several time constants to limit start-up transients.
pub fn cfc_filter(x: &[f64], ts: f64, cfc: u32) -> Result<Vec<f64>, CfcError> {
    if ![60, 180, 600, 1000].contains(&cfc) {
        return Err(CfcError(format!(
            "unknown CFC class {cfc} (expected 60, 180, 600 or 1000)"
        )));
    }
    let f3db = 1.667 * cfc as f64;
    let nyquist = 0.5 / ts;
    if f3db > 0.5 * nyquist {
        return Err(CfcError(format!(
            "CFC {cfc} (-3 dB at {f3db:.0} Hz) is not well below the Nyquist frequency of the data ({nyquist:.0} Hz); use a lower class or a higher --rate"
        )));
    }
    if x.len() < 3 {
        return Ok(x.to_vec());
    }
    let wd = 2.0 * std::f64::consts::PI * cfc as f64 * 2.0775;
    let wa = (wd * ts / 2.0).sin() / (wd * ts / 2.0).cos();
    let d = 1.0 + std::f64::consts::SQRT_2 * wa + wa * wa;
    let a0 = wa * wa / d;
    let (a1, a2) = (2.0 * a0, a0);
    let b1 = -2.0 * (wa * wa - 1.0) / d;
    let b2 = (-1.0 + std::f64::consts::SQRT_2 * wa - wa * wa) / d;
    // Pad: about 10 time constants of the -3 dB frequency, at most the signal length.
    let pad = ((10.0 / (f3db * ts)).ceil() as usize).clamp(1, x.len() - 1);
    let n = x.len();
    let mut ext = Vec::with_capacity(n + 2 * pad);
    for i in (1..=pad).rev() {
        ext.push(2.0 * x[0] - x[i]);
    }
    ext.extend_from_slice(x);
    for i in 1..=pad {
        ext.push(2.0 * x[n - 1] - x[n - 1 - i]);
    }
    let pass = |v: &mut Vec<f64>| {
        let (mut x1, mut x2, mut y1, mut y2) = (v[0], v[0], v[0], v[0]);
        for s in v.iter_mut() {
            let x0 = *s;
            let y0 = a0 * x0 + a1 * x1 + a2 * x2 + b1 * y1 + b2 * y2;
            x2 = x1;
            x1 = x0;
            y2 = y1;
            y1 = y0;
            *s = y0;
        }
    };
    pass(&mut ext);
    ext.reverse();
    pass(&mut ext);
    ext.reverse();
    Ok(ext[pad..pad + n].to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(f: f64, ts: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| (2.0 * std::f64::consts::PI * f * i as f64 * ts).sin())
            .collect()
    }

    fn amplitude(y: &[f64]) -> f64 {
        let mid = &y[y.len() / 4..3 * y.len() / 4];
        mid.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    }

    #[test]
    fn gain_is_minus_3_db_at_1_667_cfc_and_flat_in_the_passband() {
        let ts = 1.0 / 20_000.0;
        for cfc in [60, 180, 600] {
            let f3 = 1.667 * cfc as f64;
            let g = amplitude(&cfc_filter(&sine(f3, ts, 40_000), ts, cfc).unwrap());
            // Forward-backward squares the section's response: -3 dB overall.
            assert!(
                (20.0 * g.log10() + 3.0).abs() < 0.5,
                "CFC {cfc}: {} dB",
                20.0 * g.log10()
            );
            let low = amplitude(&cfc_filter(&sine(0.1 * cfc as f64, ts, 40_000), ts, cfc).unwrap());
            assert!((low - 1.0).abs() < 0.01, "CFC {cfc} passband {low}");
            let high = amplitude(&cfc_filter(&sine(10.0 * f3, ts, 40_000), ts, cfc).unwrap());
            assert!(high < 0.02, "CFC {cfc} stopband {high}");
        }
    }

    #[test]
    fn the_filter_has_zero_phase() {
        let ts = 1.0 / 10_000.0;
        let x = sine(50.0, ts, 20_000);
        let y = cfc_filter(&x, ts, 180).unwrap();
        // Zero phase: the filtered sine is a scaled copy, so its correlation with the
        // input peaks at lag 0 and the zero crossings coincide.
        let dot = |k: isize| -> f64 {
            (5000..15000)
                .map(|i| x[i] * y[(i as isize + k) as usize])
                .sum()
        };
        assert!(dot(0) > dot(1) && dot(0) > dot(-1));
        let i0 = (10000..10200)
            .find(|&i| x[i] <= 0.0 && x[i + 1] > 0.0)
            .unwrap();
        assert!(y[i0] <= 1e-3 && y[i0 + 1] > -1e-3);
    }

    #[test]
    fn classes_too_close_to_nyquist_are_refused() {
        let e = cfc_filter(&[0.0; 100], 1.0 / 1000.0, 600).unwrap_err();
        assert!(e.0.contains("Nyquist"));
        assert!(cfc_filter(&[0.0; 100], 1.0 / 1000.0, 123).is_err());
    }
}
