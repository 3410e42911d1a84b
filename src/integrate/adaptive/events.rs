//! The event functions (all linear in the state) and the pending events of
//! a step.

use super::dopri::Vec4;
use crate::model::Side;

/// A linear event function g = a_s S + a_q q + c0 (event when it turns > 0).
#[derive(Clone, Copy, Debug)]
pub(super) struct Lin {
    pub(super) a_s: f64,
    pub(super) a_q: f64,
    pub(super) c0: f64,
}

impl Lin {
    pub(super) fn g(&self, y: &Vec4) -> f64 {
        if self.a_q == 0.0 {
            self.a_s * y[0] + self.c0
        } else {
            self.a_q * y[2] + self.c0
        }
    }

    /// dg/dt along the flow.
    pub(super) fn rate(&self, rb1: f64, y: &Vec4) -> f64 {
        self.a_s * y[1] + self.a_q * rb1 * y[3]
    }
}

#[derive(Clone, Copy, Debug)]
pub(super) enum Pending {
    Onset(Side),
    Separation,
    PairSwitch { q_b: f64 },
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Candidate {
    pub(super) pending: Pending,
    pub(super) lin: Lin,
    /// Estimated root (dense output), as a fraction of the step.
    pub(super) theta_root: f64,
    /// Fraction of the step where g > 0 is confirmed by an explicit step.
    pub(super) theta_hi: f64,
}

pub(super) fn earliest(best: &mut Option<Candidate>, cand: Candidate) {
    if best.is_none_or(|b| cand.theta_root < b.theta_root) {
        *best = Some(cand);
    }
}
