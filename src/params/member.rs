//! A member kind's load-strain behaviour: loading curve, unloading (hysteresis),
//! damping, rated strength and margin of safety.

use super::*;

/// How a member unloads: on its loading curve (no loss, MODEL.md), or on an unloading
/// curve below it (hysteresis: a closed cycle returns the area under the unloading
/// curve, dissipates the area between the two).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Unloading {
    Elastic,
    /// Unloading force = this fraction of the loading force at the same strain.
    Fraction(f64),
    /// Unloading force per member from its own table.
    Table(#[serde(skip)] LoadStrain),
}

/// An elastic, tension-only member kind: `count` identical members with a loading curve,
/// an unloading curve at or below it, and an optional linear damping.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Member {
    pub count: f64,
    #[serde(skip)]
    pub curve: LoadStrain,
    pub unloading: Unloading,
    /// Strain rate (1/s) over which the force turns from the loading curve (strain not
    /// falling) to the unloading curve (strain falling faster than a few times this).
    pub hysteresis_rate_1_s: f64,
    /// `1 / hysteresis_rate_1_s`, s: the member force multiplies by it (a division on
    /// the right-hand side's hot path otherwise).
    #[serde(skip)]
    pub hysteresis_time_s: f64,
    /// Per member, N per unit strain rate (N s). Zero by default.
    pub damping_n_s: f64,
    /// Rated (breaking) strength of one member, N; by default the last load of its
    /// load-strain table.
    pub rated_strength_n: f64,
    /// Design factor the margin of safety is taken with (1 by default).
    pub design_factor: f64,
}

impl Member {
    /// Margin of safety of one member at the peak tension `peak_n` of one member:
    /// `MS = rated / (design factor x peak) - 1` (infinite for a member never loaded).
    pub fn margin_of_safety(&self, peak_n: f64) -> f64 {
        if peak_n > 0.0 {
            self.rated_strength_n / (self.design_factor * peak_n) - 1.0
        } else {
            f64::INFINITY
        }
    }

    /// Force of one member at strain `eps` (> 0) and strain rate `eps_dot` without the
    /// damping term: `P_L - (P_L - P_U) w(-eps_dot / hysteresis_rate)`, with the
    /// unloading weight `w` (`unloading_weight`) 0 while the strain rises faster than a
    /// hundredth of the rate scale (the loading curve), 1 once it falls faster than a few
    /// times it (the unloading curve), and smooth in between. Also whether the strain is
    /// past the loading curve's last point.
    #[inline]
    pub fn hysteretic_load(&self, eps: f64, eps_dot: f64) -> (f64, bool) {
        let (p, over) = self.curve.load(eps);
        let pu = match &self.unloading {
            Unloading::Elastic => return (p, over),
            Unloading::Fraction(r) => r * p,
            Unloading::Table(u) => u.load(eps).0.min(p),
        };
        let w = unloading_weight(-eps_dot * self.hysteresis_time_s);
        (p - (p - pu) * w, over)
    }

    /// Total force of all members at strain `eps` and strain rate `eps_dot`, and whether
    /// the strain is past the curve's last point. Tension only.
    #[inline]
    pub fn force(&self, eps: f64, eps_dot: f64) -> (f64, bool) {
        if eps <= 0.0 {
            return (0.0, false);
        }
        let (p, over) = self.hysteretic_load(eps, eps_dot);
        (
            (self.count * (p + self.damping_n_s * eps_dot)).max(0.0),
            over,
        )
    }
}

/// Where the unloading weight turns from loading to unloading, as a fraction of the
/// hysteresis rate scale: below `REST_RATE x hysteresis_rate` the law does not tell a
/// rising strain from a falling one (docs/members.md, "At rest").
pub const REST_RATE: f64 = 0.01;

/// The unloading weight at `x = -eps_dot / rate`: `tanh(x)` for a falling strain and 0
/// for a rising one, joined smoothly through `x = 0` by the smooth maximum
/// `(a + sqrt(a^2 + d^2)) / 2` of `a = tanh(x)` and 0 over `d = REST_RATE`, less its
/// value far on the loading side, so that `w(-inf) = 0` and `w(+inf) = 1` exactly (the
/// loading and unloading curves are those of the input) and `w(0) = d/2 - d^2/4` (at
/// rest the force lies that fraction of `P_L - P_U` below the loading curve: 0.2 % of
/// `P_L` at `energy_return = 0.6`). Its slope at rest is half the unloading side's, on
/// both sides: a member at rest is damped whichever way its strain moves, where the
/// one-sided `max(tanh x, 0)` left it undamped on the loading side and had a kink
/// there, which an integrator stepping through the small motions about a settled state
/// could only resolve in steps of a fraction of their period (docs/integrators.md).
#[inline]
pub fn unloading_weight(x: f64) -> f64 {
    const D2: f64 = REST_RATE * REST_RATE;
    let a = if x >= 0.0 {
        tanh_of_positive(x)
    } else {
        -tanh_of_positive(-x)
    };
    let s = (a * a + D2).sqrt();
    // The smooth maximum, without cancellation on the loading side (a < 0).
    let smax = if a >= 0.0 {
        0.5 * (a + s)
    } else {
        0.5 * D2 / (s - a)
    };
    let far = 0.5 * D2 / ((1.0 + D2).sqrt() + 1.0);
    smax - far
}

/// `tanh(x)` for `x > 0`. Written out because the library `tanh` goes through `expm1`
/// (an exponential and more) for every argument, on the members' hot path, where most
/// arguments are below 1 (a member unloading slowly: |eps_dot| < rate). Below 0.625 it is
/// the rational form of the Cephes library (S. L. Moshier, `tanh.c`: `x + x^3 P(x^2) /
/// Q(x^2)`, relative error ~2.5e-16), with no exponential; above, `(1 - e^-2x) / (1 +
/// e^-2x)` from one `exp` (absolute error a few ulp of 1, which is what a weight on a force
/// difference needs). Tested against the library's tanh and by the doubling identity.
#[inline]
pub(super) fn tanh_of_positive(x: f64) -> f64 {
    if x < 0.625 {
        // Cephes's coefficients as published (Go's `math.Tanh` uses the same).
        #[allow(clippy::excessive_precision)]
        const P: [f64; 3] = [
            -9.64399179425052238628e-1,
            -9.92877231001918586564e1,
            -1.61468768441708447952e3,
        ];
        #[allow(clippy::excessive_precision)]
        const Q: [f64; 3] = [
            1.12811678491632931402e2,
            2.23548839060100448583e3,
            4.84406305325125486048e3,
        ];
        let z = x * x;
        let p = (P[0] * z + P[1]) * z + P[2];
        let q = ((z + Q[0]) * z + Q[1]) * z + Q[2];
        x + x * z * (p / q)
    } else {
        let e = (-2.0 * x).exp();
        (1.0 - e) / (1.0 + e)
    }
}
