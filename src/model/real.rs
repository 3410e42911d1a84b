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
    /// floor(x), exactly, without the libm call that `floor` costs on
    /// x86-64 without SSE4.1 (Rust's baseline): the integer conversion
    /// truncates toward zero, one is taken off below zero. -0.0 gives +0.0,
    /// which no caller can tell apart (they add or subtract it).
    #[inline(always)]
    fn floor_fast(self) -> Self {
        // from 2^52 (f64) / 2^23 (f32) on, and for NaN/inf, x is its floor
        if self.is_nan() || self.abs() >= Self::c(Self::INTEGRAL_FROM) {
            return self;
        }
        let t = Self::c(self.to_f64() as i64 as f64);
        if t > self {
            t - Self::one()
        } else {
            t
        }
    }
    /// The magnitude from which every value is an integer.
    const INTEGRAL_FROM: f64;
}

impl Real for f64 {
    const NAME: &'static str = "f64";
    const INTEGRAL_FROM: f64 = 4_503_599_627_370_496.0;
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
    const INTEGRAL_FROM: f64 = 8_388_608.0;
    #[inline(always)]
    fn c(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
}

#[cfg(test)]
mod tests {
    use super::Real;

    /// floor_fast equals floor on integers, halves, tiny and huge values,
    /// both signs, in both precisions.
    #[test]
    fn floor_fast_is_floor() {
        let mut xs = vec![
            0.0, -0.5, 0.5, 1.0, -1.0, 2.5, -2.5, 1e-300, -1e-300, 4.5e15, -4.5e15,
        ];
        xs.extend([
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            8388607.5,
            -8388607.5,
        ]);
        for i in 0..10_000 {
            let x = (i as f64 - 5000.0) * 0.37;
            xs.push(x);
            xs.push(x + 1e-9);
            xs.push(x - 1e-9);
        }
        for &x in &xs {
            assert_eq!(x.floor_fast(), x.floor(), "f64 {x}");
            let y = x as f32;
            assert_eq!(y.floor_fast(), y.floor(), "f32 {y}");
        }
        assert!(f64::NAN.floor_fast().is_nan());
        assert!(f32::NAN.floor_fast().is_nan());
    }
}
