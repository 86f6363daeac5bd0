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

/// The unit arc E(phi) of one eccentricity tabulated for the right-hand side: cubic
/// Hermite interpolation on 512 intervals of [0, pi/2], with the exact slope
/// E'(phi) = sqrt(sin^2 + e^2 cos^2) at the nodes (error ~1e-13 against the quadrature,
/// checked in the tests), a fraction of the cost of 20 sines and cosines per evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct CrownTable {
    e: f64,
    h: f64,
    value: Vec<f64>,
    slope: Vec<f64>,
    /// `cap_area / (pi R_c^2)` with a closed vent.
    cap_factor: f64,
}

impl CrownTable {
    const N: usize = 512;

    /// Tabulates E(phi) for eccentricity `e`.
    pub fn new(e: f64) -> CrownTable {
        let h = std::f64::consts::FRAC_PI_2 / Self::N as f64;
        let mut value = Vec::with_capacity(Self::N + 1);
        let mut slope = Vec::with_capacity(Self::N + 1);
        for i in 0..=Self::N {
            let phi = h * i as f64;
            value.push(unit_arc(e, phi));
            let (sn, cs) = phi.sin_cos();
            slope.push((sn * sn + e * e * cs * cs).sqrt());
        }
        CrownTable {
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
            let t = CrownTable::new(e);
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
    fn inverse_arc_round_trips() {
        let r = radius_for_arc(0.6, 0.2, 2.0);
        assert!((arc(0.6, 0.2, r).length_m - 2.0).abs() < 1e-10);
    }
}
