//! The inflated crown: half an oblate spheroid of equatorial radius `R_c` and polar
//! semi-axis `e_c R_c`, open at the vent radius `R_v` (MODEL.md section 4, Fig. 13).

/// 20-point Gauss-Legendre nodes and weights on [-1, 1] (positive half; symmetric).
const GL_X: [f64; 10] = [
    0.076_526_521_133_497_33,
    0.227_785_851_141_645_08,
    0.373_706_088_715_419_56,
    0.510_867_001_950_827_1,
    0.636_053_680_726_515,
    0.746_331_906_460_150_8,
    0.839_116_971_822_218_8,
    0.912_234_428_251_326,
    0.963_971_927_277_913_8,
    0.993_128_599_185_094_9,
];
const GL_W: [f64; 10] = [
    0.152_753_387_130_725_85,
    0.149_172_986_472_603_75,
    0.142_096_109_318_382_05,
    0.131_688_638_449_176_63,
    0.118_194_531_961_518_42,
    0.101_930_119_817_240_44,
    0.083_276_741_576_704_75,
    0.062_672_048_334_109_06,
    0.040_601_429_800_386_94,
    0.017_614_007_139_152_12,
];

/// Meridian arc of the crown and its derivatives with respect to `R_c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrownArc {
    /// L_i: arc length from the equator (maximum radius) to the vent, m.
    pub length_m: f64,
    /// dL_i/dR_c.
    pub d_length: f64,
    /// d^2 L_i / dR_c^2.
    pub d2_length: f64,
}

/// Unit arc integral E(phi_v) = int_0^phi_v sqrt(sin^2 + e^2 cos^2) and the integrand at
/// phi_v. The integrand is smooth and bounded away from 0 for e > 0, so 20-point Gauss
/// quadrature is exact to rounding.
fn unit_arc(e: f64, phi_v: f64) -> f64 {
    let half = 0.5 * phi_v;
    let mut s = 0.0;
    for i in 0..10 {
        for sign in [-1.0, 1.0] {
            let phi = half * (1.0 + sign * GL_X[i]);
            let (sn, cs) = phi.sin_cos();
            s += GL_W[i] * (sn * sn + e * e * cs * cs).sqrt();
        }
    }
    s * half
}

/// L_i(R_c) and its first two derivatives. `r_c > r_v` is the caller's invariant.
pub fn arc(e: f64, r_v: f64, r_c: f64) -> CrownArc {
    arc_with(e, r_v, r_c, |phi| unit_arc(e, phi))
}

/// The unit arc E(phi) of one eccentricity tabulated: cubic Hermite interpolation on 512
/// intervals of [0, pi/2], with the exact slope E'(phi) = sqrt(sin^2 + e^2 cos^2) at the
/// nodes (error ~1e-13 against the quadrature, checked in the tests), a fraction of the
/// cost of 20 sines and cosines per evaluation. `CrownTable` is built from it, and uses
/// it near the vent.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitArcTable {
    e: f64,
    h: f64,
    value: Vec<f64>,
    slope: Vec<f64>,
    /// `cap_area / (pi R_c^2)` with a closed vent.
    cap_factor: f64,
}

impl UnitArcTable {
    const N: usize = 512;

    /// Tabulates E(phi) for eccentricity `e`.
    pub fn new(e: f64) -> UnitArcTable {
        let h = std::f64::consts::FRAC_PI_2 / Self::N as f64;
        let mut value = Vec::with_capacity(Self::N + 1);
        let mut slope = Vec::with_capacity(Self::N + 1);
        for i in 0..=Self::N {
            let phi = h * i as f64;
            value.push(unit_arc(e, phi));
            let (sn, cs) = phi.sin_cos();
            slope.push((sn * sn + e * e * cs * cs).sqrt());
        }
        UnitArcTable {
            e,
            h,
            value,
            slope,
            cap_factor: cap_area(e, 0.0, 1.0) / std::f64::consts::PI,
        }
    }

    /// E(phi) for phi in [0, pi/2].
    #[inline]
    pub fn unit(&self, phi: f64) -> f64 {
        let x = (phi / self.h).clamp(0.0, Self::N as f64);
        let i = (x as usize).min(Self::N - 1);
        let t = x - i as f64;
        let (y0, y1) = (self.value[i], self.value[i + 1]);
        let (m0, m1) = (self.slope[i] * self.h, self.slope[i + 1] * self.h);
        let t2 = t * t;
        let t3 = t2 * t;
        (2.0 * t3 - 3.0 * t2 + 1.0) * y0
            + (t3 - 2.0 * t2 + t) * m0
            + (-2.0 * t3 + 3.0 * t2) * y1
            + (t3 - t2) * m1
    }

    /// The crown cap's area, as `cap_area`.
    #[inline]
    pub fn cap_area(&self, r_v: f64, r_c: f64) -> f64 {
        std::f64::consts::PI * (self.cap_factor * r_c * r_c - r_v * r_v)
    }

    /// L_i(R_c) and its derivatives, as `arc`.
    #[inline]
    pub fn arc(&self, r_v: f64, r_c: f64) -> CrownArc {
        arc_with(self.e, r_v, r_c, |phi| self.unit(phi))
    }
}

/// The crown arc of one canopy (eccentricity and vent radius) tabulated against R_c for
/// the right-hand side: L_i, dL_i/dR_c and d2L_i/dR_c2 from one quintic per interval
/// (Hermite: the value and both derivatives of `UnitArcTable`'s arc at every node), so
/// that an evaluation is a subtraction, a multiplication and a polynomial. Through
/// `UnitArcTable` the arc costs a division, a square root, a second division and an
/// arctangent, one after the other on the right-hand side's longest chain of
/// dependent operations (from R_c to the radial force): measured, a third of a phase II
/// evaluation. The interpolant is C2 and its derivatives are its own, so the rates
/// stay consistent with the length.
///
/// L_i has a square-root singularity at the vent (R_c -> R_v), so the table starts 20
/// intervals above it and `UnitArcTable` serves below it and above its top (twice R_0).
/// Relative error of the length against the quadrature below 2e-11 for vents of 2-10 %
/// of D_0 (most of it `UnitArcTable`'s own, near the vent), of dL_i/dR_c below 1e-9,
/// of the second derivative (used only by the crown limit's stabilisation) below 5e-7
/// (checked in the tests).
#[derive(Debug, Clone, PartialEq)]
pub struct CrownTable {
    unit: UnitArcTable,
    r_v: f64,
    lo: f64,
    inv_h: f64,
    /// Polynomial coefficients of L_i in the interval's local coordinate t in [0, 1].
    poly: Vec<[f64; 6]>,
}

impl CrownTable {
    /// Intervals of the table.
    const N: usize = 2048;
    /// Intervals between the vent radius and the table's first node.
    const VENT_GAP: usize = 20;

    /// The arc of a crown of eccentricity `e` with vent radius `r_v`, tabulated up to
    /// `r_max` (at least 4 `r_v`).
    pub fn new(e: f64, r_v: f64, r_max: f64) -> CrownTable {
        let unit = UnitArcTable::new(e);
        let hi = r_max.max(4.0 * r_v);
        let h = (hi - r_v) / (Self::N + Self::VENT_GAP) as f64;
        let lo = r_v + Self::VENT_GAP as f64 * h;
        let node = |i: usize| {
            let a = unit.arc(r_v, lo + i as f64 * h);
            (a.length_m, a.d_length * h, a.d2_length * h * h)
        };
        let mut poly = Vec::with_capacity(Self::N);
        let mut n0 = node(0);
        for i in 0..Self::N {
            let n1 = node(i + 1);
            poly.push(quintic_hermite(n0, n1));
            n0 = n1;
        }
        CrownTable {
            unit,
            r_v,
            lo,
            inv_h: 1.0 / h,
            poly,
        }
    }

    /// The crown cap's area at `r_c`, as `cap_area`.
    #[inline]
    pub fn cap_area(&self, r_c: f64) -> f64 {
        self.unit.cap_area(self.r_v, r_c)
    }

    /// L_i(R_c) and its derivatives, as `arc` (`r_c > r_v`).
    #[inline]
    pub fn arc(&self, r_c: f64) -> CrownArc {
        let x = (r_c - self.lo) * self.inv_h;
        if !(x >= 0.0 && x < Self::N as f64) {
            return self.outside(r_c);
        }
        let i = x as usize;
        let t = x - i as f64;
        let c = &self.poly[i];
        // Estrin's scheme (pairs, then powers of t^2): half the depth of Horner's rule,
        // on the chain from R_c to the radial force.
        let t2 = t * t;
        let length_m = (c[0] + c[1] * t) + t2 * ((c[2] + c[3] * t) + t2 * (c[4] + c[5] * t));
        let d = (c[1] + 2.0 * c[2] * t) + t2 * ((3.0 * c[3] + 4.0 * c[4] * t) + t2 * 5.0 * c[5]);
        let d2 = (2.0 * c[2] + 6.0 * c[3] * t) + t2 * (12.0 * c[4] + 20.0 * c[5] * t);
        CrownArc {
            length_m,
            d_length: d * self.inv_h,
            d2_length: d2 * self.inv_h * self.inv_h,
        }
    }

    #[cold]
    #[inline(never)]
    fn outside(&self, r_c: f64) -> CrownArc {
        self.unit.arc(self.r_v, r_c)
    }
}

/// Coefficients (in t, lowest first) of the quintic on [0, 1] with value, slope and
/// second derivative `a` at 0 and `b` at 1 (slopes scaled by the interval, second
/// derivatives by its square).
fn quintic_hermite(a: (f64, f64, f64), b: (f64, f64, f64)) -> [f64; 6] {
    let (f0, d0, s0) = a;
    let (f1, d1, s1) = b;
    let df = f1 - f0;
    [
        f0,
        d0,
        0.5 * s0,
        10.0 * df - 6.0 * d0 - 4.0 * d1 - 1.5 * s0 + 0.5 * s1,
        -15.0 * df + 8.0 * d0 + 7.0 * d1 + 1.5 * s0 - s1,
        6.0 * df - 3.0 * (d0 + d1) - 0.5 * s0 + 0.5 * s1,
    ]
}

#[inline]
fn arc_with(e: f64, r_v: f64, r_c: f64, unit_of: impl Fn(f64) -> f64) -> CrownArc {
    let c = (r_v / r_c).clamp(0.0, 1.0); // cos(phi_v)
    let sn = (1.0 - c * c).sqrt();
    // phi_v = atan2(sn, c) with c in [0, 1]: pi/2 - atan(c / sn), its complement's
    // arctangent (an argument that is small for the small vents of real canopies, where
    // the library's `atan` is cheapest; `atan2` costs twice as much on this hot path).
    let phi_v = if sn > 0.0 {
        std::f64::consts::FRAC_PI_2 - (c / sn).atan()
    } else {
        0.0
    };
    let unit = unit_of(phi_v);
    let f_v = (sn * sn + e * e * c * c).sqrt();
    // d(phi_v)/dR_c = R_v / (R_c^2 sin phi_v)
    let dphi = if sn > 0.0 {
        r_v / (r_c * r_c * sn)
    } else {
        0.0
    };
    let length_m = r_c * unit;
    let d_length = unit + r_c * f_v * dphi;
    // Second derivative: differentiate d_length = unit(phi_v) + R_c f(phi_v) phi_v'.
    // unit' = f phi_v'; (R_c f phi_v')' = f phi_v' + R_c f_phi phi_v'^2 + R_c f phi_v''.
    let d2_length = if sn > 0.0 {
        let f_phi = (1.0 - e * e) * sn * c / f_v; // df/dphi
                                                  // phi_v' = R_v R_c^-2 / sin; phi_v'' = -2 phi_v'/R_c - phi_v'^2 cos/sin
        let d2phi = -2.0 * dphi / r_c - dphi * dphi * c / sn;
        2.0 * f_v * dphi + r_c * f_phi * dphi * dphi + r_c * f_v * d2phi
    } else {
        0.0
    };
    CrownArc {
        length_m,
        d_length,
        d2_length,
    }
}

/// Radius at which the crown arc equals `length` (inverse of `arc`), by bisection.
pub fn radius_for_arc(e: f64, r_v: f64, length: f64) -> f64 {
    let mut lo = r_v * (1.0 + 1e-12);
    let mut hi = (length + r_v).max(2.0 * lo) * 2.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if arc(e, r_v, mid).length_m < length {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Surface area of the crown cap (half the spheroid, less the vent's disc), m^2:
/// `pi R_c^2 (1 + e^2 atanh(k)/k)` with `k = sqrt(1 - e^2)` (the hemisphere's `2 pi R_c^2`
/// at e = 1). The vent is near the pole, where the cap is nearly flat.
pub fn cap_area(e: f64, r_v: f64, r_c: f64) -> f64 {
    let k = (1.0 - e * e).max(0.0).sqrt();
    // atanh(k) = ln((1 + k) / e), since 1 - k = e^2 / (1 + k): no cancellation as e -> 0.
    let ratio = if k < 1e-4 {
        1.0 + k * k / 3.0
    } else {
        ((1.0 + k) / e).ln() / k
    };
    std::f64::consts::PI * (r_c * r_c * (1.0 + e * e * ratio) - r_v * r_v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_ellipse_perimeter_is_1_27635_rc() {
        // Closed vent: the quarter perimeter of an ellipse with axes 1 and 0.6, the
        // paper's 1.27635 (complete elliptic integral E(k^2 = 0.64) = 1.27635...).
        let a = arc(0.6, 0.0, 1.0);
        assert!((a.length_m - 1.276_35).abs() < 5e-6, "{}", a.length_m);
        let b = arc(0.6, 0.0, 2.5);
        assert!((b.length_m - 2.5 * 1.276_35).abs() < 2e-5);
    }

    #[test]
    fn cap_area_is_the_half_spheroid_less_the_vent() {
        use std::f64::consts::PI;
        // Hemisphere 2 pi R^2; flat disc pi R^2 (e -> 0); between them Pappus on the
        // meridian, 2 pi int r ds, by the midpoint rule on the ellipse (R cos t, e R sin t).
        assert!((cap_area(1.0, 0.0, 2.0) - 8.0 * PI).abs() < 1e-9);
        assert!((cap_area(1e-9, 0.0, 2.0) - 4.0 * PI).abs() < 1e-6);
        assert!((cap_area(1.0 - 1e-9, 0.0, 1.0) - 2.0 * PI).abs() < 1e-6);
        let (e, n) = (0.6, 200_000);
        let h = PI / 2.0 / n as f64;
        let pappus: f64 = (0..n)
            .map(|i| {
                let t = (i as f64 + 0.5) * h;
                2.0 * PI * t.cos() * (t.sin().powi(2) + e * e * t.cos().powi(2)).sqrt() * h
            })
            .sum();
        assert!((cap_area(e, 0.0, 1.0) - pappus).abs() < 1e-8, "{pappus}");
        assert!((cap_area(e, 0.1, 1.0) - (pappus - PI * 0.01)).abs() < 1e-8);
    }

    #[test]
    fn a_sphere_gives_circle_arcs() {
        // e = 1: arc from equator to a vent at radius R_v is R acos(R_v/R).
        let a = arc(1.0, 0.3, 1.0);
        assert!((a.length_m - 0.3f64.acos()).abs() < 1e-12);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for (e, rv, rc) in [(0.6, 0.1, 1.0), (0.6, 0.35, 0.9), (0.8, 0.2, 3.0)] {
            let d = 1e-5;
            let a = arc(e, rv, rc);
            let fd1 = (arc(e, rv, rc + d).length_m - arc(e, rv, rc - d).length_m) / (2.0 * d);
            let fd2 = (arc(e, rv, rc + d).d_length - arc(e, rv, rc - d).d_length) / (2.0 * d);
            assert!((fd1 - a.d_length).abs() < 1e-8, "{fd1} {}", a.d_length);
            assert!((fd2 - a.d2_length).abs() < 1e-6, "{fd2} {}", a.d2_length);
        }
    }

    #[test]
    fn the_table_matches_the_quadrature() {
        for e in [0.6, 0.9] {
            let t = UnitArcTable::new(e);
            for i in 0..1000 {
                let rc = 0.21 + 5.0 * i as f64 / 1000.0;
                let (a, b) = (arc(e, 0.2, rc), t.arc(0.2, rc));
                assert!((a.length_m - b.length_m).abs() < 1e-12 * rc, "{rc}");
                assert!((a.d_length - b.d_length).abs() < 1e-12);
                assert!((a.d2_length - b.d2_length).abs() < 1e-10);
            }
        }
    }

    #[test]
    fn the_quintic_reproduces_a_quintic() {
        // Hermite data of p(t) = 1 - 2t + 0.5t^2 + 3t^3 - 1.25t^4 + 0.7t^5 at 0 and 1.
        let c = [1.0, -2.0, 0.5, 3.0, -1.25, 0.7];
        let p = |t: f64| (0..6).map(|k| c[k] * t.powi(k as i32)).sum::<f64>();
        let dp = |t: f64| {
            (1..6)
                .map(|k| k as f64 * c[k] * t.powi(k as i32 - 1))
                .sum::<f64>()
        };
        let d2p = |t: f64| {
            (2..6)
                .map(|k| (k * (k - 1)) as f64 * c[k] * t.powi(k as i32 - 2))
                .sum::<f64>()
        };
        let q = quintic_hermite((p(0.0), dp(0.0), d2p(0.0)), (p(1.0), dp(1.0), d2p(1.0)));
        for k in 0..6 {
            assert!((q[k] - c[k]).abs() < 1e-13, "{k}: {} {}", q[k], c[k]);
        }
    }

    #[test]
    fn the_radius_table_matches_the_quadrature() {
        // Vents of 10 % and 2 % of D_0 and a closed one; R_c from just above the vent to
        // past the table's top (2 R_0 = 20 R_v at 10 %), through nodes and between them.
        for (e, rv, r0) in [
            (0.6, 0.2, 2.0),
            (0.9, 0.2, 2.0),
            (0.3, 0.04, 2.0),
            (0.6, 0.0, 2.0),
        ] {
            let t = CrownTable::new(e, rv, 2.0 * r0);
            let mut worst: f64 = 0.0;
            for i in 0..20_000 {
                let rc = rv + 1e-3 + 4.2 * r0 * i as f64 / 20_000.0;
                let (a, b) = (arc(e, rv, rc), t.arc(rc));
                let rel = (b.length_m / a.length_m - 1.0).abs();
                worst = worst.max(rel);
                assert!(rel < 5e-11, "e {e} rv {rv} rc {rc}: {rel:e}");
                assert!((b.d_length / a.d_length - 1.0).abs() < 1e-9, "{rc}");
                assert!(
                    (b.d2_length - a.d2_length).abs() < 5e-7 * (1.0 + a.d2_length.abs()),
                    "{rc}: {} {}",
                    b.d2_length,
                    a.d2_length
                );
            }
            assert!(worst > 0.0);
        }
    }

    #[test]
    fn the_radius_table_is_smooth_and_its_rates_are_its_own() {
        // C2 through every node (its pieces share value and both derivatives), and the
        // first derivative is the finite difference of the length (no mixed sources).
        let t = CrownTable::new(0.6, 0.2, 4.0);
        let d = 1e-6;
        for i in 0..400 {
            let rc = 0.25 + 3.5 * i as f64 / 400.0;
            let fd = (t.arc(rc + d).length_m - t.arc(rc - d).length_m) / (2.0 * d);
            assert!((fd - t.arc(rc).d_length).abs() < 1e-7, "{rc}");
            let fd2 = (t.arc(rc + d).d_length - t.arc(rc - d).d_length) / (2.0 * d);
            assert!((fd2 - t.arc(rc).d2_length).abs() < 1e-5, "{rc}");
        }
        for i in 1..CrownTable::N {
            let node = t.lo + i as f64 / t.inv_h;
            let (a, b) = (t.arc(node * (1.0 - 1e-15)), t.arc(node * (1.0 + 1e-15)));
            assert!((a.length_m - b.length_m).abs() < 1e-13);
            assert!((a.d_length - b.d_length).abs() < 1e-11);
            assert!((a.d2_length - b.d2_length).abs() < 1e-7);
        }
    }

    #[test]
    fn inverse_arc_round_trips() {
        let r = radius_for_arc(0.6, 0.2, 2.0);
        assert!((arc(0.6, 0.2, r).length_m - 2.0).abs() < 1e-10);
    }
}
