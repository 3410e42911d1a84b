//! Applied torques T_i(t) = mean_i + amp_i sin(freq_i t + phase_i) (MODEL.md §6).
//!
//! [`Torque`] is the torque as the user gives it (f64, the phase in rad).
//! [`Forcing`] is the form the integrators evaluate, in the working
//! precision: the phase goes into two amplitudes,
//!
//!   T(t) = mean + a sin(w t) + b cos(w t),  a = amp cos(phase), b = amp sin(phase),
//!
//! the same function (sin(x + p) = sin x cos p + cos x sin p), with a and b
//! rounded once from f64. Why: sin(w t) and cos(w t) no longer depend on the
//! member, so all members of a run with the same frequency share them, and
//! the CPU path reads them from a table built once per block of steps
//! ([`crate::integrate::torques::PhaseTable`]) instead of computing a sin in
//! every RK4 stage (sin was 58 % of the CPU path's time: measured by
//! replacing it with a linear function, 2.95e7 -> 7.0e7 member-steps/s).
//! Rounding: a and b carry one rounding each and the sum two, so T is
//! within a few ulp of the amplitude of the direct formula, as before.
//!
//! sin and cos are [`super::elementary::sin_cos`] (fdlibm's kernels, within
//! an ulp of libm's), the function the GPU kernel computes, so that both
//! paths give the same bits.

use super::Real;

/// One gear's applied torque, as configured. T1 > 0 drives gear 1; T2 < 0 loads gear 2.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Torque<T> {
    /// Mean [N m].
    pub mean: T,
    /// Amplitude [N m].
    pub amplitude: T,
    /// Angular frequency [rad/s].
    pub frequency: T,
    /// Phase \[rad\].
    pub phase: T,
}

impl Torque<f64> {
    /// The form the integrators evaluate, in precision `T`.
    pub fn forcing<T: Real>(&self) -> Forcing<T> {
        Forcing {
            mean: T::c(self.mean),
            frequency: T::c(self.frequency),
            sin_amplitude: T::c(self.amplitude * self.phase.cos()),
            cos_amplitude: T::c(self.amplitude * self.phase.sin()),
        }
    }
}

/// T(t) = mean + sin_amplitude sin(frequency t) + cos_amplitude cos(frequency t) [N m].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Forcing<T> {
    /// Mean [N m].
    pub mean: T,
    /// Angular frequency w [rad/s].
    pub frequency: T,
    /// amplitude cos(phase) [N m].
    pub sin_amplitude: T,
    /// amplitude sin(phase) [N m].
    pub cos_amplitude: T,
}

impl<T: Real> Forcing<T> {
    /// The forcing whose frequency a phase table of a group takes: the first
    /// that is not constant (members at another frequency compute theirs).
    pub fn first_varying(forcings: impl IntoIterator<Item = Forcing<T>>) -> Option<Forcing<T>> {
        forcings.into_iter().find(|f| !f.is_constant())
    }

    /// Whether T is the mean alone (no amplitude).
    #[inline(always)]
    pub fn is_constant(&self) -> bool {
        self.sin_amplitude == T::zero() && self.cos_amplitude == T::zero()
    }

    /// (sin(w t), cos(w t)) at time `t` \[s\]: what [`Self::at_phase`] takes,
    /// and what a [`crate::integrate::torques::PhaseTable`] holds.
    #[inline(always)]
    pub fn phase(&self, t: T) -> (T, T) {
        super::elementary::sin_cos(self.frequency * t)
    }

    /// T [N m] from (sin(w t), cos(w t)) of a forcing that is not
    /// constant (a constant one is its mean: [`Self::at`]).
    #[inline(always)]
    pub fn at_phase(&self, (sin_wt, cos_wt): (T, T)) -> T {
        self.mean + self.sin_amplitude * sin_wt + self.cos_amplitude * cos_wt
    }

    /// T(t) [N m] at time `t` \[s\].
    #[inline(always)]
    pub fn at(&self, t: T) -> T {
        if self.is_constant() {
            self.mean
        } else {
            self.at_phase(self.phase(t))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two-amplitude form is the configured sinusoid, to a few ulp of
    /// the amplitude, in both precisions, over several periods and phases.
    #[test]
    fn forcing_is_the_configured_sinusoid() {
        for &phase in &[0.0, 0.3, 1.0, 2.5, 4.0, 6.2] {
            let torque = Torque {
                mean: 0.5,
                amplitude: 0.6,
                frequency: 5000.0,
                phase,
            };
            let f64_form = torque.forcing::<f64>();
            let f32_form = torque.forcing::<f32>();
            for i in 0..2000 {
                let t = i as f64 * 1.3e-5;
                let exact = 0.5 + 0.6 * (5000.0 * t + phase).sin();
                let d64 = (f64_form.at(t) - exact).abs();
                assert!(d64 < 1e-13, "f64: phase {phase}, t {t}: off by {d64}");
                // against the sinusoid at the argument w t as f32 rounds it
                let wt = (5000.0f32 * t as f32) as f64;
                let exact32 = 0.5 + 0.6 * (wt + phase).sin();
                let d32 = (f32_form.at(t as f32) as f64 - exact32).abs();
                assert!(d32 < 5e-7, "f32: phase {phase}, t {t}: off by {d32}");
            }
        }
    }

    #[test]
    fn no_amplitude_is_the_mean_to_the_bit() {
        let torque = Torque {
            mean: -2.0,
            amplitude: 0.0,
            frequency: 700.0,
            phase: 1.0,
        };
        let f = torque.forcing::<f32>();
        assert!(f.is_constant());
        assert_eq!(f.at(0.37).to_bits(), (-2.0f32).to_bits());
    }
}
