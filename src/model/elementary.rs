//! Sine and cosine on the right-hand side's hot path (the flight path angle, once per
//! evaluation), inlined. The library's `sin_cos` is a call that reduces every argument
//! (the `libm` crate's too, whose entry points do not inline across crates); the path
//! angle lies within a quarter turn of level or of vertical, where the kernels alone
//! serve: those of musl and FreeBSD's msun (`__sin`, `__cos`, the coefficients as
//! published, |error| < 1 ulp on [-pi/4, pi/4]), with one subtraction of pi/2 (in two
//! parts) up to 3 pi/4. Beyond that the library's function. Tested against it. Also
//! phase II's quadrant-one `atan2` and its NaN-failing bound check.

#[cfg(test)]
use std::f64::consts::FRAC_PI_2;
use std::f64::consts::FRAC_PI_4;

#[allow(clippy::excessive_precision)]
const S: [f64; 6] = [
    -1.66666666666666324348e-01,
    8.33333333332248946124e-03,
    -1.98412698298579493134e-04,
    2.75573137070700676789e-06,
    -2.50507602534068634195e-08,
    1.58969099521155010221e-10,
];
#[allow(clippy::excessive_precision)]
const C: [f64; 6] = [
    4.16666666666666019037e-02,
    -1.38888888888741095749e-03,
    2.48015872894767294178e-05,
    -2.75573143513906633035e-07,
    2.08757232129817482790e-09,
    -1.13596475577881948265e-11,
];
/// pi/2 in two parts: the first 33 bits (so `k * PIO2_1` is exact for small k) and the
/// rest (msun's `pio2_1`, `pio2_1t`).
#[allow(clippy::excessive_precision)]
const PIO2_1: f64 = 1.57079632673412561417e+00;
#[allow(clippy::excessive_precision)]
const PIO2_1T: f64 = 6.07710050650619224932e-11;

/// sin(x) for |x| <= pi/4 (msun's `__sin` with no tail).
#[inline(always)]
fn kernel_sin(x: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S[1] + z * (S[2] + z * S[3]) + z * w * (S[4] + z * S[5]);
    let v = z * x;
    x + v * (S[0] + z * r)
}

/// cos(x) for |x| <= pi/4 (msun's `__cos` with no tail).
#[inline(always)]
fn kernel_cos(x: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C[0] + z * (C[1] + z * C[2])) + w * w * (C[3] + z * (C[4] + z * C[5]));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + z * r)
}

/// `(sin x, cos x)`.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let a = x.abs();
    if a <= FRAC_PI_4 {
        (kernel_sin(x), kernel_cos(x))
    } else if a <= 3.0 * FRAC_PI_4 {
        // x = +-pi/2 + r: sin x = +-cos r, cos x = -+sin r.
        let k = if x > 0.0 { 1.0 } else { -1.0 };
        let r = (x - k * PIO2_1) - k * PIO2_1T;
        (k * kernel_cos(r), -k * kernel_sin(r))
    } else {
        x.sin_cos()
    }
}

/// `atan2(y, x)`: by `atan(y / x)` when `x > 0` (the usual quadrant here), which costs
/// half as much.
#[inline]
pub fn angle(y: f64, x: f64) -> f64 {
    if x > 0.0 {
        (y / x).atan()
    } else {
        y.atan2(x)
    }
}

/// True when `x` is not above `limit`, NaN included (a NaN state must fail the check).
#[inline]
pub fn not_above(x: f64, limit: f64) -> bool {
    x.partial_cmp(&limit) != Some(std::cmp::Ordering::Greater)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place of `b`.
    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let ulp = f64::from_bits(b.abs().to_bits() + 1) - b.abs();
        (a - b).abs() / ulp
    }

    #[test]
    fn sine_and_cosine_are_the_librarys_to_an_ulp() {
        // Densely over both branches and past them (the library's there), through the
        // switch points, and tiny arguments (relative accuracy of the sine).
        let mut worst = (0.0f64, 0.0f64);
        for i in -200_000..=200_000 {
            let x = i as f64 * 1.3e-5 * std::f64::consts::PI;
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            worst = (worst.0.max(ulps(s, ls)), worst.1.max(ulps(c, lc)));
            // Near a zero of either, the absolute error is what a weight needs.
            assert!((s - ls).abs() <= 2.0 * f64::EPSILON, "sin {x}");
            assert!((c - lc).abs() <= 2.0 * f64::EPSILON, "cos {x}");
        }
        assert!(worst.0 <= 1.0 && worst.1 <= 1.0, "{worst:?} ulp");
        for x in [1e-300, 1e-20, 1e-8, FRAC_PI_4, 3.0 * FRAC_PI_4] {
            for x in [x, -x, x * (1.0 + 1e-15), x * (1.0 - 1e-15)] {
                let (s, c) = sin_cos(x);
                assert!(ulps(s, x.sin()) <= 1.0 && ulps(c, x.cos()) <= 1.0, "{x}");
            }
        }
        // At pi/2 the cosine is the remainder of the reduction (6e-17), which two parts
        // of pi/2 give to ~1e-21 absolute: not to an ulp of itself, far below one of 1.
        let (s, c) = sin_cos(FRAC_PI_2);
        assert!(s == 1.0 && (c - FRAC_PI_2.cos()).abs() < 1e-20, "{c}");
        // The quadrant identities, which involve no library function.
        for i in 1..1000 {
            let x = i as f64 * 1e-3;
            let (s, c) = sin_cos(x);
            let (s2, c2) = sin_cos(x + FRAC_PI_2);
            assert!((s2 - c).abs() <= 4.0 * f64::EPSILON && (c2 + s).abs() <= 4.0 * f64::EPSILON);
            assert!((s * s + c * c - 1.0).abs() <= 4.0 * f64::EPSILON);
        }
    }
}
