//! The anti-alias filters: the families' normalised denominators, their companion-form
//! state space, and its exact step for an input linear between grid points.

use super::{AntiAlias, FilterKind};
use nalgebra::{DMatrix, DVector};

/// The monic denominator of the family's normalised low-pass (cutoff 1 rad/s at -3 dB),
/// lowest power first: `s^n + c[n-1] s^(n-1) + ... + c[0]`, numerator `c[0]` (unit DC
/// gain).
pub fn denominator(kind: FilterKind, n: usize) -> Vec<f64> {
    match kind {
        FilterKind::Butterworth => {
            // Products of s^2 + 2 sin((2k-1) pi / 2n) s + 1, and s + 1 for odd n.
            let mut p = vec![1.0];
            for k in 1..=n / 2 {
                let b = 2.0 * ((2 * k - 1) as f64 * std::f64::consts::PI / (2 * n) as f64).sin();
                p = poly_mul(&p, &[1.0, b, 1.0]);
            }
            if n % 2 == 1 {
                p = poly_mul(&p, &[1.0, 1.0]);
            }
            p.truncate(n);
            p
        }
        FilterKind::Bessel => {
            // The reverse Bessel polynomial, a_k = (2n - k)! / (2^(n-k) k! (n-k)!)
            // (unit group delay at DC), its frequency scaled so that |H(j)| = 1/sqrt 2.
            let fact = |m: usize| (1..=m).map(|i| i as f64).product::<f64>();
            let a: Vec<f64> = (0..=n)
                .map(|k| fact(2 * n - k) / (2f64.powi((n - k) as i32) * fact(k) * fact(n - k)))
                .collect();
            let gain2 = |w: f64, a: &[f64]| {
                let (re, im) = at_jw(a, w);
                a[0] * a[0] / (re * re + im * im)
            };
            // |H| falls monotonically: bisect for the -3 dB frequency.
            let (mut lo, mut hi) = (1e-3f64, 1e3f64);
            for _ in 0..200 {
                let mid = (lo * hi).sqrt();
                if gain2(mid, &a) > 0.5 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let w3 = (lo * hi).sqrt();
            // H(s w3): coefficients a_k w3^k, made monic.
            let lead = a[n] * w3.powi(n as i32);
            (0..n).map(|k| a[k] * w3.powi(k as i32) / lead).collect()
        }
    }
}

/// A polynomial (coefficients lowest power first) at `j w`: (real, imaginary part).
fn at_jw(c: &[f64], w: f64) -> (f64, f64) {
    let (mut re, mut im) = (0.0, 0.0);
    for (k, c) in c.iter().enumerate() {
        let m = c * w.powi(k as i32);
        match k % 4 {
            0 => re += m,
            1 => im += m,
            2 => re -= m,
            _ => im -= m,
        }
    }
    (re, im)
}

/// The product of two polynomials, coefficients lowest power first.
fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// An anti-alias filter ready to step a signal sampled on a uniform grid.
#[derive(Debug, Clone)]
pub struct AnalogFilter {
    pub spec: AntiAlias,
    /// Companion-form system in normalised time (cutoff 1 rad/s).
    a: DMatrix<f64>,
    /// Output row: `c0 x_1`.
    c0: f64,
}

/// One grid step of the discretised filter: `x' = phi x + g0 u_k + g1 (u_k+1 - u_k)`.
#[derive(Debug, Clone)]
pub struct Stepper {
    phi: DMatrix<f64>,
    g0: DVector<f64>,
    g1: DVector<f64>,
    c0: f64,
}

impl AnalogFilter {
    pub fn new(spec: AntiAlias) -> AnalogFilter {
        let n = spec.order;
        let d = denominator(spec.kind, n);
        let mut a = DMatrix::zeros(n, n);
        for i in 0..n - 1 {
            a[(i, i + 1)] = 1.0;
        }
        for k in 0..n {
            a[(n - 1, k)] = -d[k];
        }
        AnalogFilter { spec, a, c0: d[0] }
    }

    /// The frequency response at `f_hz`: (magnitude, phase in radians).
    pub fn response(&self, f_hz: f64) -> (f64, f64) {
        let w = f_hz / self.spec.cutoff_hz;
        let mut d = denominator(self.spec.kind, self.spec.order);
        d.push(1.0);
        let (re, im) = at_jw(&d, w);
        let mag = d[0] / (re * re + im * im).sqrt();
        (mag, -im.atan2(re))
    }

    /// The exact step of the filter over `h` seconds for an input linear across it.
    pub fn stepper(&self, h: f64) -> Stepper {
        let n = self.spec.order;
        let hn = h * 2.0 * std::f64::consts::PI * self.spec.cutoff_hz;
        // Augmented state [x; u; du/dtau]: d/dtau = [[A, B, 0], [0, 0, 1], [0, 0, 0]].
        let mut m = DMatrix::zeros(n + 2, n + 2);
        m.view_mut((0, 0), (n, n)).copy_from(&self.a);
        m[(n - 1, n)] = 1.0;
        m[(n, n + 1)] = 1.0;
        let e = (m * hn).exp();
        Stepper {
            phi: e.view((0, 0), (n, n)).into_owned(),
            g0: e.view((0, n), (n, 1)).column(0).into_owned(),
            // The slope in normalised time is (u_k+1 - u_k) / hn.
            g1: e.view((0, n + 1), (n, 1)).column(0).into_owned() / hn,
            c0: self.c0,
        }
    }
}

impl Stepper {
    /// The filter's output at every point of `u` (a signal on a uniform grid of the
    /// stepper's step), started at rest at `u[0]` (the steady state of a constant input).
    pub fn run(&self, u: &[f64]) -> Vec<f64> {
        let n = self.phi.nrows();
        if u.is_empty() {
            return vec![];
        }
        // Steady state for a constant u0: A x = -B u0, i.e. x = (u0 / c0, 0, ..., 0).
        let mut x = DVector::zeros(n);
        x[0] = u[0] / self.c0;
        let mut y = Vec::with_capacity(u.len());
        y.push(self.c0 * x[0]);
        let mut next = DVector::zeros(n);
        for k in 1..u.len() {
            next.gemv(1.0, &self.phi, &x, 0.0);
            next.axpy(u[k - 1], &self.g0, 1.0);
            next.axpy(u[k] - u[k - 1], &self.g1, 1.0);
            std::mem::swap(&mut x, &mut next);
            y.push(self.c0 * x[0]);
        }
        y
    }
}

/// The grid step a filtered signal is computed on: fine against the filter's time
/// constant and the log's sample period, so that the input's linear pieces and the
/// output's interpolation between grid points stay far below a log's resolution.
pub fn grid_step(filter: &AntiAlias, sample_period_s: f64) -> f64 {
    (1.0 / (40.0 * filter.cutoff_hz)).min(sample_period_s / 8.0)
}

#[cfg(test)]
mod tests {
    use super::super::MAX_ORDER;
    use super::*;

    fn spec(kind: FilterKind, order: usize) -> AntiAlias {
        AntiAlias {
            kind,
            order,
            cutoff_hz: 100.0,
        }
    }

    #[test]
    fn every_filter_is_3_db_down_at_its_cutoff_with_unit_dc_gain() {
        for kind in [FilterKind::Butterworth, FilterKind::Bessel] {
            for n in 1..=MAX_ORDER {
                let f = AnalogFilter::new(spec(kind, n));
                let (g, _) = f.response(100.0);
                assert!((g - 0.5f64.sqrt()).abs() < 1e-9, "{kind} {n}: {g}");
                assert!((f.response(1e-6).0 - 1.0).abs() < 1e-9);
                // A roll-off of n x 20 dB per decade far above the cutoff.
                let slope = f.response(100_000.0).0.log10() - f.response(10_000.0).0.log10();
                assert!((slope + n as f64).abs() < 0.01, "{kind} {n}: {slope}");
            }
        }
    }

    #[test]
    fn butterworth_is_maximally_flat_and_its_phase_is_known() {
        // |H|^2 = 1 / (1 + w^2n); phase of the 2-pole at the cutoff is -90 degrees.
        for n in 1..=MAX_ORDER {
            let f = AnalogFilter::new(spec(FilterKind::Butterworth, n));
            for w in [0.3, 0.7, 1.5, 3.0] {
                let (g, _) = f.response(100.0 * w);
                let want = 1.0 / (1.0 + w.powi(2 * n as i32)).sqrt();
                assert!((g - want).abs() < 1e-12, "{n} {w}");
            }
        }
        let (_, ph) = AnalogFilter::new(spec(FilterKind::Butterworth, 2)).response(100.0);
        assert!((ph + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn the_2_pole_bessel_is_the_analytic_one() {
        // 3 / (s^2 + 3 s + 3) is -3 dB at w^2 = (-3 + sqrt 45) / 2; scaled there its
        // denominator is s^2 + (3 / w) s + 3 / w^2.
        let w2 = (-3.0 + 45f64.sqrt()) / 2.0;
        let d = denominator(FilterKind::Bessel, 2);
        assert!(
            (d[0] - 3.0 / w2).abs() < 1e-9 && (d[1] - 3.0 / w2.sqrt()).abs() < 1e-9,
            "{d:?}"
        );
    }

    #[test]
    fn bessel_delays_every_low_frequency_alike() {
        // The group delay is flat well into the passband (the family's defining
        // property): phase / frequency at 0.05 and 0.3 of the cutoff agree to 1 %.
        for n in 2..=MAX_ORDER {
            let f = AnalogFilter::new(spec(FilterKind::Bessel, n));
            let d = |x: f64| -f.response(100.0 * x).1 / x;
            assert!((d(0.3) / d(0.05) - 1.0).abs() < 0.01, "{n}");
        }
    }

    #[test]
    fn the_stepped_filter_follows_its_analytic_step_response() {
        // First order: y = 1 - exp(-w t) for a unit step at t = 0 (exact for an input
        // linear between grid points: the step is taken as the ramp over one step).
        let f = AnalogFilter::new(spec(FilterKind::Butterworth, 1));
        let h = 1e-5;
        let s = f.stepper(h);
        let mut u = vec![0.0; 2];
        u.extend(std::iter::repeat_n(1.0, 2000));
        let y = s.run(&u);
        let w = 2.0 * std::f64::consts::PI * 100.0;
        for (k, yk) in y.iter().enumerate().skip(2) {
            // The ramp from sample 1 to 2: its response, exactly.
            let t = (k - 1) as f64 * h;
            let ramp = |t: f64| t - (1.0 - (-w * t).exp()) / w;
            let want = (ramp(t) - ramp(t - h)) / h;
            assert!((yk - want).abs() < 1e-9, "{k}: {yk} {want}");
        }
        // A sine through a 2-pole Butterworth: the amplitude and phase of its response.
        let f = AnalogFilter::new(spec(FilterKind::Butterworth, 2));
        let h = 2e-5;
        let s = f.stepper(h);
        let fr = 80.0;
        let u: Vec<f64> = (0..20_000)
            .map(|k| (2.0 * std::f64::consts::PI * fr * k as f64 * h).sin())
            .collect();
        let y = s.run(&u);
        let (g, ph) = f.response(fr);
        for (k, yk) in y.iter().enumerate().skip(15_000) {
            let t = k as f64 * h;
            let want = g * (2.0 * std::f64::consts::PI * fr * t + ph).sin();
            assert!((yk - want).abs() < 2e-3, "{k}");
        }
    }
}
