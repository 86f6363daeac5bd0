//! The canopy's stretched-out linear mass density, piecewise linear along the gore.

use super::*;

/// One segment of the stretched-out linear mass density, linear in `sigma`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Segment {
    pub from_m: f64,
    pub to_m: f64,
    pub rho_from_kg_m: f64,
    pub rho_to_kg_m: f64,
}

impl Segment {
    /// Mass of the part of the segment from its start to `sigma`.
    #[inline]
    pub fn mass_to(&self, sigma: f64) -> f64 {
        let x = (sigma - self.from_m).clamp(0.0, self.to_m - self.from_m);
        let slope = (self.rho_to_kg_m - self.rho_from_kg_m) / (self.to_m - self.from_m);
        self.rho_from_kg_m * x + 0.5 * slope * x * x
    }

    /// Density at `sigma` (inside the segment).
    #[inline]
    pub fn rho_at(&self, sigma: f64) -> f64 {
        let slope = (self.rho_to_kg_m - self.rho_from_kg_m) / (self.to_m - self.from_m);
        self.rho_from_kg_m + slope * (sigma - self.from_m)
    }
}

/// A piecewise-linear mass per unit length with its running integral.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MassLine {
    pub segments: Vec<Segment>,
    /// Mass before each segment.
    pub cumulative_kg: Vec<f64>,
    /// `mass_to(end)`, kept: phase II asks for it at every evaluation.
    #[serde(skip)]
    total_kg: f64,
}

impl MassLine {
    /// Builds the running integral; segments must be contiguous and ordered.
    pub fn new(segments: Vec<Segment>) -> MassLine {
        let mut cumulative_kg = Vec::with_capacity(segments.len());
        let mut m = 0.0;
        for s in &segments {
            cumulative_kg.push(m);
            m += s.mass_to(s.to_m);
        }
        let mut line = MassLine {
            segments,
            cumulative_kg,
            total_kg: 0.0,
        };
        line.total_kg = line.mass_to(line.end());
        line
    }

    #[inline]
    fn index(&self, sigma: f64) -> usize {
        // Few segments: linear scan.
        let mut i = 0;
        while i + 1 < self.segments.len() && sigma >= self.segments[i].to_m {
            i += 1;
        }
        i
    }

    /// Density at `sigma`; on a boundary, the density of the segment that starts there.
    #[inline]
    pub fn rho(&self, sigma: f64) -> f64 {
        let i = self.index(sigma);
        self.segments[i].rho_at(sigma.clamp(self.segments[i].from_m, self.segments[i].to_m))
    }

    /// Mass from the start up to `sigma`.
    #[inline]
    pub fn mass_to(&self, sigma: f64) -> f64 {
        let i = self.index(sigma);
        self.cumulative_kg[i] + self.segments[i].mass_to(sigma)
    }

    /// The segment `sigma` is in (on a boundary, the one that starts there).
    pub fn segment_of(&self, sigma: f64) -> usize {
        self.index(sigma)
    }

    /// Density at `sigma` and mass up to it on segment `i`'s linear piece, continued
    /// past the segment's ends. Within one discrete mode the right-hand side then stays
    /// smooth through a breakpoint (where the density may jump) that a trial step
    /// overshoots; the breakpoint is an event, and the next mode takes the next piece.
    #[inline]
    pub fn on_segment(&self, i: usize, sigma: f64) -> (f64, f64) {
        let s = &self.segments[i];
        let x = sigma - s.from_m;
        let slope = (s.rho_to_kg_m - s.rho_from_kg_m) / (s.to_m - s.from_m);
        (
            s.rho_from_kg_m + slope * x,
            self.cumulative_kg[i] + s.rho_from_kg_m * x + 0.5 * slope * x * x,
        )
    }

    /// Total mass.
    #[inline]
    pub fn total(&self) -> f64 {
        self.total_kg
    }

    /// End of the last segment.
    pub fn end(&self) -> f64 {
        self.segments.last().map(|s| s.to_m).unwrap_or(0.0)
    }

    /// Interior breakpoints (where the density may jump or kink).
    pub fn breakpoints(&self) -> Vec<f64> {
        self.segments.iter().skip(1).map(|s| s.from_m).collect()
    }

    /// The interval between interior breakpoints that `sigma` moves in (unbounded past
    /// the first and last): on a breakpoint, the one on the side it is moving to.
    pub fn span(&self, sigma: f64, decreasing: bool) -> (f64, f64) {
        let mut lo = f64::NEG_INFINITY;
        for b in self.breakpoints() {
            if sigma > b || (sigma == b && !decreasing) {
                lo = b;
            } else {
                return (lo, b);
            }
        }
        (lo, f64::INFINITY)
    }
}
