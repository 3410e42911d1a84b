//! Rust twins of the kernel's elementary functions (`sin_cos_real`, `pow_real`
//! in shaders/gearsim.wgsl), operation for operation, generic over the
//! precision.
//!
//! The kernel cannot call libm, and SPIR-V has no 64-bit sin or pow, so it
//! computes them from +, -, *, /, sqrt, floor and trunc. The CPU path calls
//! these same functions (`Forcing::at`, `Restitution::coefficient_of_restitution`)
//! instead of libm, whose results differ in the last bit now and then, so
//! that the two paths compute the same numbers on adapters that round like
//! the CPU (llvmpipe, lavapipe); tests/it/gpu_elementary.rs checks that the
//! kernel and these agree to the bit, and that they are accurate.

// The constants are fdlibm's. tests/it/gpu_layout.rs checks that each one
// ([`SHADER_CONSTANTS`]) rounds to the same binary value as the shader's
// constant of that name, in f32 and in f64.
#![allow(clippy::excessive_precision, clippy::approx_constant)]

use crate::model::Real;

// pi/2 split in three (12 + 12 + rest significant bits).
const TWO_OVER_PI: f64 = 0.636_619_772_367_581_343_08;
const PIO2_A: f64 = 1.570_800_781_25;
const PIO2_B: f64 = -4.453_584_551_811_218e-6;
const PIO2_C: f64 = -8.705_515_695_504_166e-10;
const S: [f64; 6] = [
    -1.666_666_666_666_663_243_48e-1,
    8.333_333_333_322_489_461_24e-3,
    -1.984_126_982_985_794_931_34e-4,
    2.755_731_370_707_006_767_89e-6,
    -2.505_076_025_340_686_341_95e-8,
    1.589_690_995_211_550_102_21e-10,
];
const C: [f64; 6] = [
    4.166_666_666_666_660_190_37e-2,
    -1.388_888_888_887_410_957_49e-3,
    2.480_158_728_947_672_941_78e-5,
    -2.755_731_435_139_066_330_35e-7,
    2.087_572_321_298_174_827_90e-9,
    -1.135_964_755_778_819_482_65e-11,
];

/// sin(x) and cos(x) as the kernel's `sin_cos_real` computes them: one
/// Cody-Waite reduction by pi/2 to r in [-pi/4, pi/4] and quadrant k, both
/// fdlibm kernels on r, then the quadrant's signs and order.
pub fn sin_cos<T: Real>(x: T) -> (T, T) {
    let c = T::c;
    let k = (x * c(TWO_OVER_PI) + c(0.5)).floor_fast();
    let r = ((x - k * c(PIO2_A)) - k * c(PIO2_B)) - k * c(PIO2_C);
    let z = r * r;
    let quadrant = (k.to_f64() as i32) & 3;
    let sine = r + r
        * z
        * (c(S[0]) + z * (c(S[1]) + z * (c(S[2]) + z * (c(S[3]) + z * (c(S[4]) + z * c(S[5]))))));
    let cosine = T::one() - c(0.5) * z
        + z * z
            * (c(C[0])
                + z * (c(C[1]) + z * (c(C[2]) + z * (c(C[3]) + z * (c(C[4]) + z * c(C[5]))))));
    match quadrant {
        0 => (sine, cosine),
        1 => (cosine, -sine),
        2 => (-sine, -cosine),
        _ => (-cosine, sine),
    }
}

const LN2: f64 = std::f64::consts::LN_2;
const LOG2E: f64 = std::f64::consts::LOG2_E;
const LN2_HI: f64 = 0.693_145_751_953_125;
const LN2_LO: f64 = 1.428_606_820_309_417_3e-6;
const SQRT_HALF: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Every constant of these functions with its name in shaders/gearsim.wgsl.
pub const SHADER_CONSTANTS: [(&str, f64); 21] = [
    ("TWO_OVER_PI", TWO_OVER_PI),
    ("PIO2_A", PIO2_A),
    ("PIO2_B", PIO2_B),
    ("PIO2_C", PIO2_C),
    ("S1", S[0]),
    ("S2", S[1]),
    ("S3", S[2]),
    ("S4", S[3]),
    ("S5", S[4]),
    ("S6", S[5]),
    ("C1", C[0]),
    ("C2", C[1]),
    ("C3", C[2]),
    ("C4", C[3]),
    ("C5", C[4]),
    ("C6", C[5]),
    ("LN2", LN2),
    ("LOG2E", LOG2E),
    ("LN2_HI", LN2_HI),
    ("LN2_LO", LN2_LO),
    ("SQRT_HALF", SQRT_HALF),
];

/// ln(x) as the kernel's `log_real` computes it (2^-127 <= x < 2^128).
pub fn ln<T: Real>(x: T) -> T {
    let c = T::c;
    let mut m = x;
    let mut e = 0i32;
    for k in [64, 32, 16, 8, 4, 2, 1] {
        let p = 2f64.powi(k);
        if m >= c(p) {
            m = m * c(1.0 / p);
            e += k;
        }
    }
    for k in [64, 32, 16, 8, 4, 2, 1] {
        let p = 2f64.powi(k);
        if m < c(1.0 / p) {
            m = m * c(p);
            e -= k;
        }
    }
    if m < T::one() {
        m = m * c(2.0);
        e -= 1;
    }
    if m >= c(2.0) * c(SQRT_HALF) {
        m = m * c(0.5);
        e += 1;
    }
    let f = (m - T::one()) / (m + T::one());
    let z = f * f;
    let inv = |n: f64| c(1.0 / n);
    let series = T::one()
        + z * (inv(3.0)
            + z * (inv(5.0)
                + z * (inv(7.0)
                    + z * (inv(9.0)
                        + z * (inv(11.0)
                            + z * (inv(13.0)
                                + z * (inv(15.0)
                                    + z * (inv(17.0) + z * (inv(19.0) + z * inv(21.0))))))))));
    T::c(e as f64) * c(LN2) + c(2.0) * f * series
}

/// exp(y) as the kernel's `exp_real` computes it.
pub fn exp<T: Real>(y: T) -> T {
    let c = T::c;
    let k = (y * c(LOG2E) + c(0.5)).floor_fast();
    let r = (y - k * c(LN2_HI)) - k * c(LN2_LO);
    let mut factorial = [1.0f64; 14];
    for n in 1..14 {
        factorial[n] = factorial[n - 1] * n as f64;
    }
    let mut p = c(1.0 / factorial[13]);
    for n in (0..13).rev() {
        p = c(1.0 / factorial[n]) + r * p;
    }
    // ldexp: exact scaling by 2^k
    p * T::c(2f64.powi(k.to_f64() as i32))
}

/// x^p (x > 0) as the kernel's `pow_real` computes it.
pub fn pow<T: Real>(x: T, p: T) -> T {
    if p == T::c(0.25) {
        x.sqrt().sqrt()
    } else if p == T::c(0.5) {
        x.sqrt()
    } else if p == T::one() {
        x
    } else {
        exp(p * ln(x))
    }
}
