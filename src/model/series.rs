//! A riser in series with the suspension lines (MODEL.md section 3 and 4 as extended by
//! docs/members.md, "Riser"): one elastic member between the forebody and the lines'
//! confluence, joined to them by a massless joint. The riser's mass moves with the
//! forebody (as the paper's deployed lines do in phase I), so the joint carries no
//! inertia and its position is where the riser's tension equals the lines' pull along
//! the axis: a scalar root, found here at every evaluation to rounding.
//!
//! Rate-dependent member forces (hysteresis, damping) would give the joint a state of its
//! own (how a strain rate divides between two members in series relaxes with the time
//! constant damping / stiffness). That relaxation is taken as instant: the column's rate
//! divides between the riser and the lines as their tangent compliances divide it (exact
//! for elastic members), and the balance is then solved with each member's full force at
//! its share of the rate, so that one tension acts on both sides of the joint and the
//! momentum balance holds exactly. Written by hand: no crate solves a two-member
//! series column with this geometry.

use crate::params::{Member, Riser};

/// The balance at the joint.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Joint {
    /// Riser strain and its rate (1/s).
    pub riser_strain: f64,
    pub riser_strain_rate: f64,
    /// Riser tension, N: the lines' pull on the joint along the axis.
    pub riser_tension_n: f64,
    /// Stretched length of the riser's deployed part, m.
    pub riser_length_m: f64,
    /// Whether the riser is past its load-strain table.
    pub riser_over: bool,
    /// Suspension lines: strain, its rate (1/s), total force (all lines, along them),
    /// whether past their table.
    pub line_strain: f64,
    pub line_strain_rate: f64,
    pub line_force_n: f64,
    pub line_over: bool,
}

/// The root of an increasing `g` in `[lo, hi]` (`g(lo) <= 0 <= g(hi)`) to `|g| <= tol`,
/// from `x0`: a
/// first Newton step with the slope `g` returns (the elastic tangent), then secant steps
/// (the slope of a rate-dependent force is below the elastic one: Newton on the elastic
/// slope would converge only linearly), a bisection whenever a step leaves the bracket.
/// The members' curves are piecewise linear, so the iteration ends exactly once in the
/// root's segment; the bracket bounds the rest.
/// `floor`: the scale below which a step in `x` counts as absolute rather than relative
/// (a strain's 1e-3; a stretch that may be any small length passes the smallest normal).
fn root(
    mut lo: f64,
    mut hi: f64,
    x0: f64,
    tol: f64,
    floor: f64,
    g: impl Fn(f64) -> (f64, f64),
) -> f64 {
    let mut x = x0.clamp(lo, hi);
    let mut prev: Option<(f64, f64)> = None;
    for _ in 0..100 {
        let (v, tangent) = g(x);
        // Balanced to `tol` (a force): below it the residual is rounding, whose secant
        // slopes are noise.
        if v.abs() <= tol {
            return x;
        }
        if v < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let slope = match prev {
            Some((xp, vp)) if xp != x && vp != v => (v - vp) / (x - xp),
            _ => tangent,
        };
        prev = Some((x, v));
        let step = x - v / slope;
        let next = if step > lo && step < hi && step.is_finite() {
            step
        } else {
            0.5 * (lo + hi)
        };
        if (next - x).abs() <= 4.0 * f64::EPSILON * x.abs().max(floor)
            || hi - lo <= f64::EPSILON * hi.abs()
        {
            return next;
        }
        x = next;
    }
    x
}

/// The joint's balance, as a fraction of the riser's rated strength: 1e-12 of it (a
/// micronewton on a 180-kN riser, a nanonewton on a rocket's shock cord).
const BALANCE: f64 = 1e-12;

/// Whether a member's force depends on its strain rate (hysteresis or damping).
fn rate_dependent(m: &Member) -> bool {
    m.damping_n_s != 0.0 || m.unloading != crate::params::Unloading::Elastic
}

/// Phase II: the riser from the forebody (axial position `sf`, velocity `vf`) to the
/// joint on the axis, the lines from the joint to the skirt (`ss`, `vs`, radius `rs`,
/// radial velocity `us`). Returns the balance and the joint's axial position and rate.
// Never inlined: the right-hand side without a riser stays small enough for the
// compiler to inline its own helpers (measured: inlined, the 23-ft run took 7 % more
// instructions with no riser at all).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
pub fn phase2(
    r: &Riser,
    lines: &Member,
    line_length_m: f64,
    sf: f64,
    vf: f64,
    ss: f64,
    vs: f64,
    rs: f64,
    us: f64,
) -> (Joint, f64, f64) {
    let (lr, ll, n) = (r.length_m, line_length_m, lines.count);
    let geom = |e: f64| {
        let x = sf - lr * (1.0 + e);
        let d = x - ss;
        let ell = (d * d + rs * rs).sqrt();
        (x, d, ell)
    };
    let (_, d0, ell0) = geom(0.0);
    let taut = d0 > 0.0 && ell0 > ll;
    if !taut {
        // Slack: no force anywhere; the joint where both strains are equal (at the
        // taut limit both are 0, where the taut balance starts). ell/L - 1 - e falls from
        // ell(-1)/L > 0 at e = -1 to ell0/L - 1 <= 0 at e = 0: bisection.
        let h = |e: f64| geom(e).2 / ll - 1.0 - e;
        let (mut lo, mut hi) = (-1.0, 0.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if h(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let e = 0.5 * (lo + hi);
        let (x, d, ell) = geom(e);
        // The joint moves with the column's strain (equal in both members).
        let total = lr + ll;
        let col_dot = ((sf - ss) * (vf - vs) + rs * us) / (sf - ss).hypot(rs).max(1e-12);
        let e_dot = col_dot / total;
        let x_dot = vf - lr * e_dot;
        let ell_dot = (d * (x_dot - vs) + rs * us) / ell;
        return (
            Joint {
                riser_strain: e,
                riser_strain_rate: e_dot,
                riser_length_m: lr * (1.0 + e),
                line_strain: ell / ll - 1.0,
                line_strain_rate: ell_dot / ll,
                ..Joint::default()
            },
            x,
            x_dot,
        );
    }
    // The lines' elastic pull along the axis and its partial derivatives in the joint's
    // distance d from the skirt and in the skirt radius.
    let pull_el = |d: f64, ell: f64| {
        let (p, k) = lines.curve.load_and_slope(ell / ll - 1.0);
        let a = n * p * d / ell;
        let a_d = n * (k * d * d / (ll * ell * ell) + p * rs * rs / (ell * ell * ell));
        let a_r = n * (k * rs * d / (ll * ell * ell) - p * d * rs / (ell * ell * ell));
        (a, a_d, a_r)
    };
    let hi = (sf - ss) / lr - 1.0;
    let tol = BALANCE * r.member.rated_strength_n;
    let g_el = |e: f64| {
        let (_, d, ell) = geom(e);
        let (fr, kr) = r.member.curve.load_and_slope(e);
        let (a, a_d, _) = pull_el(d, ell);
        (fr - a, kr + lr * a_d)
    };
    let e0 = root(0.0, hi, 0.0, tol, 1e-3, g_el);
    // The rate's division (tangent compliances at the elastic balance).
    let (_, d, ell) = geom(e0);
    let (_, a_d, a_r) = pull_el(d, ell);
    let (_, kr) = r.member.curve.load_and_slope(e0);
    let e_dot = (a_d * (vf - vs) + a_r * us) / (kr + lr * a_d);
    let x_dot = vf - lr * e_dot;
    let full = |e: f64| {
        let (_, d, ell) = geom(e);
        let ell_dot = (d * (x_dot - vs) + rs * us) / ell;
        let (fl, over_l) = lines.force(ell / ll - 1.0, ell_dot / ll);
        let (fr, over_r) = r.member.force(e, e_dot);
        (fr, over_r, fl, over_l, d, ell, ell_dot)
    };
    let e = if rate_dependent(&r.member) || rate_dependent(lines) {
        root(0.0, hi, e0, tol, 1e-3, |e| {
            let (fr, _, fl, _, d, ell, _) = full(e);
            let (_, kr) = r.member.curve.load_and_slope(e);
            let (_, a_d, _) = pull_el(d, ell);
            (fr - fl * d / ell, kr + lr * a_d)
        })
    } else {
        e0
    };
    let (fr, over_r, fl, over_l, _, ell, ell_dot) = full(e);
    let (x, _, _) = geom(e);
    (
        Joint {
            riser_strain: e,
            riser_strain_rate: e_dot,
            riser_tension_n: fr,
            riser_length_m: lr * (1.0 + e),
            riser_over: over_r,
            line_strain: ell / ll - 1.0,
            line_strain_rate: ell_dot / ll,
            line_force_n: fl,
            line_over: over_l,
        },
        x,
        x_dot,
    )
}

/// Phase I's column with a riser: deployed length `l` along sigma (the riser first,
/// then lines and canopy on the lines' curve, as without a riser), forebody-to-bag
/// distance `sep` and its rate `dv`. `loading`: the members on their loading curves
/// (the strip feeding the column under tension), else on their hysteresis laws.
///
/// Returns the balance at no strip (`l_dot = 0`) and `b`, the tension's fall per unit
/// strip rate (`T = a - b l_dot`, the damping's share: exact for undamped members, and
/// for damped ones each damper counted at its share of the rate).
///
/// Past the riser's end the column's stretch `sep - l` divides between the riser (length
/// `L_r`) and the lines' deployed part (`l - L_r`, from nothing at the riser's end). The
/// unknown of the balance is the stretch of the shorter of the two, in metres: the
/// other's is the rest. So a member of any length keeps its strain to rounding - as the
/// strip carries the column through the riser's end the lines' part is micrometres long,
/// and its strain, taken from the riser's strain as `(sep - L_r (1 + e_r)) / (l - L_r) -
/// 1`, would be the rounding of a difference divided by micrometres (it read slack, the
/// strip stalled and the riser strained on at no tension).
pub fn phase1(r: &Riser, lines: &Member, l: f64, sep: f64, dv: f64, loading: bool) -> (Joint, f64) {
    let lr = r.length_m;
    let force = |m: &Member, e: f64, e_dot: f64| -> (f64, bool) {
        if loading {
            // Continued through the slack kink (`LoadStrain::load_continued`).
            let (p, over) = m.curve.load_continued(e);
            let f = m.count * (p + m.damping_n_s * e_dot);
            (if e > 0.0 { f.max(0.0) } else { f }, over)
        } else if e <= 0.0 {
            (0.0, false)
        } else {
            m.force(e, e_dot)
        }
    };
    if l <= lr {
        // The riser alone is out of the bag.
        let e = sep / l - 1.0;
        let e_dot = dv / l;
        let (t, over) = force(&r.member, e, e_dot);
        let b = if e > 0.0 || loading {
            r.member.count * r.member.damping_n_s * (1.0 + e) / l
        } else {
            0.0
        };
        return (
            Joint {
                riser_strain: e,
                riser_strain_rate: e_dot,
                riser_tension_n: t,
                riser_length_m: sep,
                riser_over: over,
                line_strain: e,
                line_strain_rate: e_dot,
                line_force_n: t,
                line_over: false,
            },
            b,
        );
    }
    let lp = l - lr;
    let n = lines.count;
    let stretch = sep - l;
    if stretch <= 0.0 {
        // Slack: equal strains, the column's; while loading, the two first segments in
        // series continued through the kink (no damping: `b` 0).
        let e = sep / l - 1.0;
        let t = if loading {
            let (kr, kl) = (r.member.curve.slope_at_zero(), lines.curve.slope_at_zero());
            stretch / (lr / (r.member.count * kr) + lp / (n * kl))
        } else {
            0.0
        };
        return (
            Joint {
                riser_strain: e,
                riser_strain_rate: dv / l,
                riser_tension_n: t,
                riser_length_m: lr * (1.0 + e),
                line_strain: e,
                line_strain_rate: dv / l,
                line_force_n: t,
                ..Joint::default()
            },
            0.0,
        );
    }
    // (riser strain, line strain) at stretch `x` of the shorter member.
    let lines_short = lp <= lr;
    let strains = |x: f64| {
        if lines_short {
            ((stretch - x) / lr, x / lp)
        } else {
            (x / lr, (stretch - x) / lp)
        }
    };
    // The balance's residual, increasing in `x`, from the two forces; its slope from the
    // two tangents.
    let residual = |fr: f64, fl: f64| if lines_short { fl - fr } else { fr - fl };
    let tol = BALANCE * r.member.rated_strength_n;
    let slopes = |x: f64| {
        let (er, el) = strains(x);
        let (_, kr) = r.member.curve.load_and_slope(er);
        let (_, kl) = lines.curve.load_and_slope(el);
        (kr, kl)
    };
    let slope = |kr: f64, kl: f64| kr / lr + n * kl / lp;
    let x0 = root(0.0, stretch, 0.0, tol, f64::MIN_POSITIVE, |x| {
        let (er, el) = strains(x);
        let (fr, kr) = r.member.curve.load_and_slope(er);
        let (pl, kl) = lines.curve.load_and_slope(el);
        (residual(fr, n * pl), slope(kr, kl))
    });
    // The rate's division (tangent compliances at the elastic balance): the riser's
    // strain rate `N k_l dv / den`, the lines' `k_r dv / den` (the two stretch rates add
    // up to `dv`), equal strain rates where neither member has a tangent.
    let (kr, kl) = slopes(x0);
    let den = kr * lp + n * kl * lr;
    let (e_dot, el_dot) = if den > 0.0 {
        (n * kl * dv / den, kr * dv / den)
    } else {
        (dv / l, dv / l)
    };
    let x = if rate_dependent(&r.member) || rate_dependent(lines) {
        root(0.0, stretch, x0, tol, f64::MIN_POSITIVE, |x| {
            let (er, el) = strains(x);
            let (fr, _) = force(&r.member, er, e_dot);
            let (fl, _) = force(lines, el, el_dot);
            let (kr, kl) = slopes(x);
            (residual(fr, fl), slope(kr, kl))
        })
    } else {
        x0
    };
    let (e, e_l) = strains(x);
    let (fr, over_r) = force(&r.member, e, e_dot);
    // The lines' tension is the riser's (the balance); only their range is read here.
    let (_, over_l) = force(lines, e_l, el_dot);
    let b = if den > 0.0 {
        (1.0 + e_l) * n * (r.member.damping_n_s * r.member.count * kl + lines.damping_n_s * kr)
            / den
    } else {
        0.0
    };
    (
        Joint {
            riser_strain: e,
            riser_strain_rate: e_dot,
            riser_tension_n: fr,
            riser_length_m: lr * (1.0 + e),
            riser_over: over_r,
            line_strain: e_l,
            line_strain_rate: el_dot,
            line_force_n: fr,
            line_over: over_l,
        },
        b,
    )
}
