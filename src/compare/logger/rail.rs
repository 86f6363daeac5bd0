//! A sensor's rail: the samples of a log at its range, given or found.

/// The samples of a log on its sensor's rail: +1 at the upper rail, -1 at the lower, 0
/// free; with what was found, for the notes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rail {
    pub clip: Vec<i8>,
    pub upper: Option<f64>,
    pub lower: Option<f64>,
    pub count: usize,
    /// How the rail was known: given (`--range`) or found (runs at the extremes).
    pub given: bool,
}

/// Fewest consecutive samples at the log's extreme value taken as its rail.
pub const RAIL_RUN: usize = 3;

impl Rail {
    /// The rail of the values `v` (in g): `range_g` (both signs) when given, else each
    /// extreme that `RAIL_RUN` consecutive samples sit on. `Err` when every sample is at
    /// or beyond the given range.
    pub fn find(v: &[f64], range_g: Option<f64>) -> Result<Rail, String> {
        let mut r = Rail {
            clip: vec![0; v.len()],
            ..Rail::default()
        };
        match range_g {
            Some(range) => {
                // At the rail within the last digit a logger writes.
                let at = range * (1.0 - 1e-6);
                r.given = true;
                for (c, x) in r.clip.iter_mut().zip(v) {
                    if *x >= at {
                        *c = 1;
                    } else if *x <= -at {
                        *c = -1;
                    }
                }
                r.upper = Some(range);
                r.lower = Some(-range);
            }
            None => {
                let run_at = |level: f64| {
                    let mut run = 0usize;
                    v.iter().any(|&x| {
                        run = if x == level { run + 1 } else { 0 };
                        run >= RAIL_RUN
                    })
                };
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                if hi > lo {
                    if run_at(hi) {
                        r.upper = Some(hi);
                    }
                    if run_at(lo) {
                        r.lower = Some(lo);
                    }
                }
                for (c, x) in r.clip.iter_mut().zip(v) {
                    if Some(*x) == r.upper {
                        *c = 1;
                    } else if Some(*x) == r.lower {
                        *c = -1;
                    }
                }
            }
        }
        r.count = r.clip.iter().filter(|c| **c != 0).count();
        if r.given && r.count == v.len() {
            return Err(format!(
                "every one of the {} samples is at or beyond the range",
                v.len()
            ));
        }
        Ok(r)
    }

    /// What the notes say of it.
    pub fn note(&self) -> Option<String> {
        if self.count == 0 {
            return None;
        }
        let levels: Vec<String> = [self.upper, self.lower]
            .iter()
            .flatten()
            .map(|l| format!("{l:+.4} g"))
            .collect();
        Some(if self.given {
            format!(
                "{} sample(s) at the sensor's range ({}): censored (at or beyond it), not compared as values",
                self.count,
                levels.join(" / ")
            )
        } else {
            format!(
                "the log is clipped: {} sample(s) sit at its extreme value ({}), runs of {RAIL_RUN} or more taken as the sensor's rail; censored, not compared as values (give --range to state it)",
                self.count,
                levels.join(" / ")
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rail_is_found_from_runs_at_the_extremes_or_given() {
        let mut v: Vec<f64> = (0..100).map(|i| (i as f64 * 0.1).sin() * 5.0).collect();
        for x in v.iter_mut() {
            *x = x.min(4.0);
        }
        let r = Rail::find(&v, None).unwrap();
        assert_eq!(r.upper, Some(4.0));
        assert_eq!(r.lower, None);
        assert_eq!(r.count, v.iter().filter(|x| **x == 4.0).count());
        assert!(r.note().unwrap().contains("clipped"));
        // No run of three at the extreme: no rail.
        let v2: Vec<f64> = (0..100).map(|i| (i as f64 * 0.1).sin()).collect();
        assert_eq!(Rail::find(&v2, None).unwrap().count, 0);
        // Given: both signs.
        let r = Rail::find(&v, Some(3.0)).unwrap();
        assert!(r.clip.contains(&-1) && r.clip.contains(&1));
        // A range that every sample exceeds says so.
        assert!(Rail::find(&[5.0; 20], Some(1.0))
            .unwrap_err()
            .contains("every one"));
    }
}
