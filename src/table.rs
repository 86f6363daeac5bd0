//! Tables and lines the model reads: load-strain curves of the elastic members, and
//! one-dimensional interpolation tables (bag response time against dynamic pressure).

/// A static load-strain curve `P(eps)` of one member (force per member, N), validated at
/// construction: starts at (0, 0), strictly increasing strain, non-decreasing load.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadStrain {
    strain: Vec<f64>,
    load_n: Vec<f64>,
    /// Slope of each segment (`slope[i - 1]` from point i - 1 to i), N: the lookup
    /// multiplies where it would divide.
    slope: Vec<f64>,
}

impl LoadStrain {
    /// Builds a curve from points that the configuration layer has already validated.
    /// Returns the reason when the points do not form a valid curve.
    pub fn new(points: Vec<(f64, f64)>) -> Result<LoadStrain, String> {
        if points.len() < 2 {
            return Err("needs at least two points, the first (0, 0)".into());
        }
        if points[0] != (0.0, 0.0) {
            return Err(format!(
                "must start at strain 0, load 0 (first point is {:?})",
                points[0]
            ));
        }
        for (i, w) in points.windows(2).enumerate() {
            if w[1].0 <= w[0].0 {
                return Err(format!(
                    "strain must increase: point {} ({}) is not above point {} ({})",
                    i + 2,
                    w[1].0,
                    i + 1,
                    w[0].0
                ));
            }
            if w[1].1 < w[0].1 {
                return Err(format!(
                    "load must not decrease: point {} ({} N) is below point {} ({} N)",
                    i + 2,
                    w[1].1,
                    i + 1,
                    w[0].1
                ));
            }
        }
        let slope = points
            .windows(2)
            .map(|w| (w[1].1 - w[0].1) / (w[1].0 - w[0].0))
            .collect();
        let (strain, load_n) = points.into_iter().unzip();
        Ok(LoadStrain {
            strain,
            load_n,
            slope,
        })
    }

    /// Load per member at strain `eps` (0 when slack), and whether `eps` lies past the
    /// last point (extrapolated with the last slope).
    #[inline]
    pub fn load(&self, eps: f64) -> (f64, bool) {
        if eps <= 0.0 {
            return (0.0, false);
        }
        let n = self.strain.len();
        // Few points: a linear scan beats a binary search and has no branches to mispredict
        // for the common case of a strain inside the first segments.
        let mut i = 1;
        while i < n - 1 && eps > self.strain[i] {
            i += 1;
        }
        let p = self.load_n[i - 1] + self.slope[i - 1] * (eps - self.strain[i - 1]);
        (p, eps > self.strain[n - 1])
    }

    /// The first segment's slope, N per unit strain.
    pub fn slope_at_zero(&self) -> f64 {
        self.slope[0]
    }

    /// `load` continued below zero strain with the first segment's slope (a negative
    /// load): what a mode whose guard is the slack kink takes past it, so that its
    /// trial stages and Jacobian differences see one smooth piece (the guard ends the
    /// mode where the strain reaches 0; no continued value is ever the member's).
    #[inline]
    pub fn load_continued(&self, eps: f64) -> (f64, bool) {
        if eps <= 0.0 {
            (self.slope[0] * eps, false)
        } else {
            self.load(eps)
        }
    }

    /// Load per member at strain `eps`, and the slope of the curve there (N per unit
    /// strain; below zero strain the first segment's, which a Newton iteration on a
    /// slack member needs to come back).
    #[inline]
    pub fn load_and_slope(&self, eps: f64) -> (f64, f64) {
        if eps <= 0.0 {
            return (0.0, self.slope[0]);
        }
        let n = self.strain.len();
        let mut i = 1;
        while i < n - 1 && eps > self.strain[i] {
            i += 1;
        }
        let k = self.slope[i - 1];
        (self.load_n[i - 1] + k * (eps - self.strain[i - 1]), k)
    }

    /// The strains of the table's points.
    pub fn strains(&self) -> &[f64] {
        &self.strain
    }

    /// Strain of the last point (the breaking strain when the table ends at the break).
    pub fn last_strain(&self) -> f64 {
        *self.strain.last().unwrap_or(&0.0)
    }

    /// Load of the last point.
    pub fn last_load_n(&self) -> f64 {
        *self.load_n.last().unwrap_or(&0.0)
    }

    /// Slope of the first segment, N per unit strain (the small-strain stiffness).
    pub fn initial_stiffness_n(&self) -> f64 {
        self.load_n[1] / self.strain[1]
    }
}

/// A piecewise-linear function `y(x)` held constant outside its points.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1 {
    x: Vec<f64>,
    y: Vec<f64>,
}

impl Table1 {
    /// Builds a table from points with strictly increasing `x`.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Table1, String> {
        if points.is_empty() {
            return Err("needs at least one point".into());
        }
        for (i, w) in points.windows(2).enumerate() {
            if w[1].0 <= w[0].0 {
                return Err(format!(
                    "the abscissa must increase: point {} is not above point {}",
                    i + 2,
                    i + 1
                ));
            }
        }
        let (x, y) = points.into_iter().unzip();
        Ok(Table1 { x, y })
    }

    /// A one-point table (a constant).
    pub fn constant(y: f64) -> Table1 {
        Table1 {
            x: vec![0.0],
            y: vec![y],
        }
    }

    /// Linear interpolation, clamped at both ends.
    pub fn eval(&self, x: f64) -> f64 {
        let n = self.x.len();
        if n == 1 || x <= self.x[0] {
            return self.y[0];
        }
        if x >= self.x[n - 1] {
            return self.y[n - 1];
        }
        let i = self.x.partition_point(|&xi| xi < x).max(1);
        let t = (x - self.x[i - 1]) / (self.x[i] - self.x[i - 1]);
        self.y[i - 1] + t * (self.y[i] - self.y[i - 1])
    }
}

/// A straight line `y = a + b x` given by two points (the paper's porosity lines, Figs
/// 14, 15, 17: a coefficient against porosity as a fraction).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Line {
    pub intercept: f64,
    pub slope: f64,
}

impl Line {
    /// The line through `(x0, y0)` and `(x1, y1)`.
    pub fn through(x0: f64, y0: f64, x1: f64, y1: f64) -> Line {
        let slope = (y1 - y0) / (x1 - x0);
        Line {
            intercept: y0 - slope * x0,
            slope,
        }
    }

    /// Value at `x`.
    #[inline]
    pub fn at(&self, x: f64) -> f64 {
        self.intercept + self.slope * x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn load_strain_interpolates_and_extrapolates_with_last_slope() {
        let t = LoadStrain::new(vec![(0.0, 0.0), (0.1, 100.0), (0.2, 300.0)]).unwrap();
        assert_eq!(t.load(-0.1), (0.0, false));
        assert_eq!(t.load(0.0), (0.0, false));
        assert!((t.load(0.05).0 - 50.0).abs() < 1e-12);
        assert!((t.load(0.15).0 - 200.0).abs() < 1e-12);
        let (p, over) = t.load(0.3);
        assert!((p - 500.0).abs() < 1e-9 && over);
    }

    #[test]
    fn invalid_tables_are_refused_with_reasons() {
        assert!(LoadStrain::new(vec![(0.01, 0.0), (0.1, 1.0)])
            .unwrap_err()
            .contains("start at strain 0"));
        assert!(LoadStrain::new(vec![(0.0, 0.0), (0.1, 5.0), (0.05, 6.0)])
            .unwrap_err()
            .contains("strain must increase"));
        assert!(LoadStrain::new(vec![(0.0, 0.0), (0.1, 5.0), (0.2, 4.0)])
            .unwrap_err()
            .contains("must not decrease"));
    }

    #[test]
    fn table1_clamps_and_interpolates() {
        let t = Table1::new(vec![(1.0, 10.0), (3.0, 30.0)]).unwrap();
        assert_eq!(t.eval(0.0), 10.0);
        assert_eq!(t.eval(2.0), 20.0);
        assert_eq!(t.eval(9.0), 30.0);
        assert_eq!(Table1::constant(4.0).eval(100.0), 4.0);
    }

    #[test]
    fn line_through_two_points() {
        let l = Line::through(0.1, 1.0, 0.3, 0.6);
        assert!((l.at(0.2) - 0.8).abs() < 1e-12);
    }
}
