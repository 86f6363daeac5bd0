//! The maximum of the parachute load over a window of steps (the snatch, each stage),
//! refined between steps on the dense output.

use crate::ode::{golden_max, Dense};
use nalgebra::SVector;

/// Tracks the maximum of the parachute load over a window of steps and refines it on
/// the dense output of the two steps around the best step end (golden section).
pub(super) struct PeakTracker<const N: usize, M: Copy> {
    best: Option<PeakAt<N, M>>,
    pending: bool,
}

/// A candidate peak: where it is and the step it lies in.
#[derive(Clone, Copy)]
pub(super) struct PeakAt<const N: usize, M: Copy> {
    pub t: f64,
    pub value: f64,
    pub y: SVector<f64, N>,
    pub mode: M,
    dense: Dense<N>,
    t_end: f64,
}

impl<const N: usize, M: Copy> PeakTracker<N, M> {
    pub fn new() -> Self {
        PeakTracker {
            best: None,
            pending: false,
        }
    }

    fn refine_in(
        c: &mut PeakAt<N, M>,
        d: &Dense<N>,
        t_end: f64,
        mode: M,
        load: &mut impl FnMut(f64, &SVector<f64, N>, &M) -> f64,
        tol: f64,
    ) {
        let (t, v) = golden_max(|t| load(t, &d.at(t), &mode), d.t0, t_end, tol);
        if v > c.value {
            c.t = t;
            c.value = v;
            c.y = d.at(t);
            c.mode = mode;
        }
    }

    /// `value` is the load at the end `t_end` of the step `dense`, run with `mode`.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        dense: &Dense<N>,
        t_end: f64,
        y_end: &SVector<f64, N>,
        value: f64,
        mode: M,
        load: &mut impl FnMut(f64, &SVector<f64, N>, &M) -> f64,
        tol: f64,
    ) {
        if self.best.is_none_or(|b| value > b.value) {
            self.best = Some(PeakAt {
                t: t_end,
                value,
                y: *y_end,
                mode,
                dense: *dense,
                t_end,
            });
            self.pending = true;
        } else if self.pending {
            if let Some(mut c) = self.best {
                let (d0, te0, m0) = (c.dense, c.t_end, c.mode);
                Self::refine_in(&mut c, &d0, te0, m0, load, tol);
                Self::refine_in(&mut c, dense, t_end, mode, load, tol);
                self.best = Some(c);
            }
            self.pending = false;
        }
    }

    /// Closes the window and returns its refined peak.
    pub fn close(
        &mut self,
        load: &mut impl FnMut(f64, &SVector<f64, N>, &M) -> f64,
        tol: f64,
    ) -> Option<PeakAt<N, M>> {
        if self.pending {
            if let Some(mut c) = self.best {
                let (d0, te0, m0) = (c.dense, c.t_end, c.mode);
                Self::refine_in(&mut c, &d0, te0, m0, load, tol);
                self.best = Some(c);
            }
        }
        let out = self.best;
        *self = PeakTracker::new();
        out
    }
}
