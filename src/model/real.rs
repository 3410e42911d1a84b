//! The working precision of the integrators: `f64` for the reference, `f32`
//! for the path that the GPU kernel mirrors.

use num_traits::Float;

/// A floating-point type the integrators run in.
pub trait Real:
    Float + Send + Sync + std::fmt::Debug + std::fmt::Display + Default + 'static
{
    /// Name as used on the command line (`f32`, `f64`).
    const NAME: &'static str;
    /// Converts an `f64` constant (rounding to nearest).
    fn c(x: f64) -> Self;
    /// Widens to `f64` for output.
    fn to_f64(self) -> f64;
}

impl Real for f64 {
    const NAME: &'static str = "f64";
    #[inline(always)]
    fn c(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
}

impl Real for f32 {
    const NAME: &'static str = "f32";
    #[inline(always)]
    fn c(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
}
