//! Damping from the coefficient of restitution (MODEL.md §5, paper eq. 29-36).
//!
//! The damping force is G = D delta delta_dot with D = lambda k (Hunt-Crossley,
//! exponent 1). lambda [s/m] follows from the impact velocity through the
//! restitution fit of eq. 36 and Herbert and McWhannell's eq. 35; it is held
//! for the whole contact event.

use super::Real;

/// Whether contact dissipates energy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DampingMode {
    /// lambda from the coefficient of restitution at each onset.
    Restitution,
    /// lambda = 0: elastic impacts.
    None,
}

/// The restitution law e(V) = 1 - c (V / 1 mm/s)^p of eq. 36, with its floor V_min.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Restitution<T> {
    /// c [-] (0.022 for Goldsmith's steel data).
    pub coefficient: T,
    /// p [-] (1/4).
    pub exponent: T,
    /// V_min [m/s]: impact speeds below it are raised to it, since lambda
    /// grows without bound as V -> 0.
    pub min_impact_velocity_m_s: T,
    /// Off: lambda = 0.
    pub mode: DampingMode,
}

impl<T: Real> Restitution<T> {
    /// Coefficient of restitution e(V) for impact speed `v_m_s` [m/s], clamped to [0, 1].
    #[inline(always)]
    pub fn coefficient_of_restitution(&self, v_m_s: T) -> T {
        let v_mm_s = v_m_s * T::c(1e3);
        let e = T::one() - self.coefficient * super::elementary::pow(v_mm_s, self.exponent);
        e.max(T::zero()).min(T::one())
    }

    /// lambda [s/m] for a contact that starts at speed `impact_velocity_m_s` [m/s]
    /// (before the V_min floor, which is applied here): eq. 35,
    /// lambda = 6 (1 - e) / ( ((2e - 1)^2 + 3) V ).
    #[inline(always)]
    pub fn lambda(&self, impact_velocity_m_s: T) -> T {
        if self.mode == DampingMode::None {
            return T::zero();
        }
        let v = impact_velocity_m_s.max(self.min_impact_velocity_m_s);
        let e = self.coefficient_of_restitution(v);
        let two_e_minus_one = e + e - T::one();
        T::c(6.0) * (T::one() - e) / ((two_e_minus_one * two_e_minus_one + T::c(3.0)) * v)
    }
}

/// The exact restitution |Vf| / V0 of one impact under G = lambda k delta delta_dot
/// with constant k and no torque (MODEL.md §5, eq. 32-34): Vf < 0 solves
/// Vf - V0 = (1/lambda) ln((1 + lambda Vf) / (1 + lambda V0)).
///
/// `lambda` [s/m], `v0` [m/s] > 0. With x = lambda V the equation reads
/// g(xf) = g(x0) for g(x) = x - ln(1 + x), which is evaluated without
/// cancellation ([`x_minus_ln_1p`]) and solved by bisection on xf in (-min(x0, 1), 0)
/// to round-off. Returns 1 for lambda = 0.
pub fn exact_restitution(lambda: f64, v0: f64) -> f64 {
    if lambda == 0.0 {
        return 1.0;
    }
    let x0 = lambda * v0;
    let target = x_minus_ln_1p(x0);
    // g decreases on (-1, 0) from +inf to 0; the root has |xf| <= x0.
    let (mut lo, mut hi) = (-(x0.min(1.0)), 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if x_minus_ln_1p(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    -0.5 * (lo + hi) / x0
}

/// x - ln(1 + x) for x > -1, to full relative precision also near 0
/// (its series x^2/2 - x^3/3 + ... there).
pub fn x_minus_ln_1p(x: f64) -> f64 {
    if x.abs() < 0.5 {
        let mut term = x * x; // (-1)^n x^n, n = 2
        let mut sum = 0.0;
        for n in 2..80 {
            sum += term / n as f64;
            term *= -x;
        }
        sum
    } else {
        x - x.ln_1p()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> Restitution<f64> {
        Restitution {
            coefficient: 0.022,
            exponent: 0.25,
            min_impact_velocity_m_s: 1e-3,
            mode: DampingMode::Restitution,
        }
    }

    /// eq. 36 at 1 mm/s and 10 m/s (1e4 mm/s: 0.022 * 10 = 0.22).
    #[test]
    fn restitution_fit_values() {
        let r = law();
        assert!((r.coefficient_of_restitution(1e-3) - 0.978).abs() < 1e-15);
        assert!((r.coefficient_of_restitution(10.0) - 0.78).abs() < 1e-14);
        assert_eq!(r.coefficient_of_restitution(1e9), 0.0);
    }

    /// The floor V_min applies below 1 mm/s; "none" gives 0.
    #[test]
    fn lambda_floor_and_off() {
        let r = law();
        assert_eq!(r.lambda(1e-6), r.lambda(1e-3));
        assert!(r.lambda(2e-3) < r.lambda(1e-3));
        let off = Restitution {
            mode: DampingMode::None,
            ..r
        };
        assert_eq!(off.lambda(1.0), 0.0);
    }

    /// MODEL.md §5: the exact restitution lies slightly above e(V0): by 0.1 %
    /// at 0.43 m/s, 0.2 % at 1 m/s, 1.2 % at 10 m/s.
    #[test]
    fn exact_restitution_slightly_above_fit() {
        let r = law();
        for (v0, excess) in [(0.43, 0.001), (1.0, 0.002), (10.0, 0.012)] {
            let e = r.coefficient_of_restitution(v0);
            let exact = exact_restitution(r.lambda(v0), v0);
            let rel = exact / e - 1.0;
            assert!(
                rel > 0.0 && (rel - excess).abs() < 0.25 * excess,
                "v0 {v0}: {rel}"
            );
        }
    }

    /// The root solves eq. 32-34 to round-off.
    #[test]
    fn exact_restitution_solves_eq34() {
        let r = law();
        for v0 in [1e-3, 0.1, 1.0, 10.0] {
            let lam = r.lambda(v0);
            let xf = -exact_restitution(lam, v0) * lam * v0;
            let x0 = lam * v0;
            let resid = x_minus_ln_1p(xf) / x_minus_ln_1p(x0) - 1.0;
            assert!(resid.abs() < 1e-12, "{v0}: {resid}");
            // and the plain form of eq. 34, to the precision its cancellation allows
            let vf = xf / lam;
            let plain = vf - v0 - ((1.0 + lam * vf) / (1.0 + lam * v0)).ln() / lam;
            assert!(plain.abs() < 1e-12, "{v0}: {plain}");
        }
    }
}
