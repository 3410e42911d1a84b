//! Applied torques T_i(t) = mean_i + amp_i sin(freq_i t + phase_i) (MODEL.md §6).
//!
//! sin is [`super::elementary::sin`] (fdlibm's kernels, within an ulp of
//! libm's), the function the GPU kernel computes, so that both paths give the
//! same bits; it is also 3x cheaper than libm's call here (measured with perf:
//! libm's sin took 45 % of the CPU path's time).

use super::Real;

/// One gear's applied torque. T1 > 0 drives gear 1; T2 < 0 loads gear 2.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Torque<T> {
    /// Mean [N m].
    pub mean: T,
    /// Amplitude [N m].
    pub amplitude: T,
    /// Angular frequency [rad/s].
    pub frequency: T,
    /// Phase [rad].
    pub phase: T,
}

impl<T: Real> Torque<T> {
    /// T(t) [N m] at time `t` [s].
    #[inline(always)]
    pub fn at(&self, t: T) -> T {
        if self.amplitude == T::zero() {
            self.mean
        } else {
            self.mean + self.amplitude * super::elementary::sin(self.frequency * t + self.phase)
        }
    }

    /// The same torque in another precision.
    pub fn cast<U: Real>(&self) -> Torque<U> {
        Torque {
            mean: U::c(self.mean.to_f64()),
            amplitude: U::c(self.amplitude.to_f64()),
            frequency: U::c(self.frequency.to_f64()),
            phase: U::c(self.phase.to_f64()),
        }
    }
}
