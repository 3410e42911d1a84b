//! One gear pair's physical parameters, SI, as the model needs them.

use super::{
    GearGeometry, MemberConsts, MeshGeometry, MeshStiffnessMode, Real, Restitution, Torque,
};
use crate::model::stiffness::MeshZones;
use std::f64::consts::PI;

/// RK4's stability bound on omega_c dt used for the largest stiffness
/// (MODEL.md §7; the exact bound on the imaginary axis is 2 sqrt 2).
pub const RK4_STABILITY_LIMIT: f64 = 2.8;

/// Everything that defines one member of a study, in SI and `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairParams {
    /// The gear geometry inputs.
    pub geometry: GearGeometry,
    /// Its derived values.
    pub mesh: MeshGeometry,
    /// Hertz stiffness K of one pair [N/m] (MODEL.md §2).
    pub hertz_stiffness_n_m: f64,
    /// Inertias J1, J2 [kg m^2].
    pub inertia_kg_m2: [f64; 2],
    /// Normal backlash B, measured along the line of action \[m\]. The gap is |S| <= B.
    pub backlash_m: f64,
    /// One/two-pair or constant mesh stiffness.
    pub mesh_stiffness: MeshStiffnessMode,
    /// The restitution law that sets the damping.
    pub restitution: Restitution<f64>,
    /// Applied torques T1, T2 [N m].
    pub torque: [Torque<f64>; 2],
    /// Initial speeds omega1(0), omega2(0) [rad/s]; S(0) = 0, theta(0) = 0.
    pub initial_omega_rad_s: [f64; 2],
}

/// Inertia of a solid disc of radius `radius_m` \[m\], width `width_m` \[m\] and
/// density `density_kg_m3` [kg/m^3]: J = (1/2) rho pi L r^4 [kg m^2] (MODEL.md §6).
pub fn disc_inertia(density_kg_m3: f64, width_m: f64, radius_m: f64) -> f64 {
    0.5 * density_kg_m3 * PI * width_m * radius_m.powi(4)
}

impl PairParams {
    /// Effective mass along the line of action m_eff = 1/(Rb1^2/J1 + Rb2^2/J2) \[kg\].
    pub fn effective_mass_kg(&self) -> f64 {
        let rb = self.mesh.base_radius_m;
        let j = self.inertia_kg_m2;
        1.0 / (rb[0] * rb[0] / j[0] + rb[1] * rb[1] / j[1])
    }

    /// Largest mesh stiffness the pair can have [N/m]: 2K alternating, K constant.
    pub fn max_mesh_stiffness_n_m(&self) -> f64 {
        match self.mesh_stiffness {
            MeshStiffnessMode::Alternating => 2.0 * self.hertz_stiffness_n_m,
            MeshStiffnessMode::Constant => self.hertz_stiffness_n_m,
        }
    }

    /// Contact angular frequency omega_c = sqrt(k / m_eff) [rad/s] at stiffness `k_n_m`.
    pub fn contact_angular_frequency(&self, k_n_m: f64) -> f64 {
        (k_n_m / self.effective_mass_kg()).sqrt()
    }

    /// Largest time step \[s\] for which fixed-step RK4 stays stable:
    /// omega_c(k_max) dt < 2.8 (MODEL.md §7).
    pub fn max_stable_dt_s(&self) -> f64 {
        RK4_STABILITY_LIMIT / self.contact_angular_frequency(self.max_mesh_stiffness_n_m())
    }

    /// The constants the integrators use, converted once to precision `T`.
    pub fn consts<T: Real>(&self) -> MemberConsts<T> {
        let rb = self.mesh.base_radius_m;
        let j = self.inertia_kg_m2;
        let pb = self.mesh.base_pitch_m;
        MemberConsts {
            rb1: T::c(rb[0]),
            rb2: T::c(rb[1]),
            rb1_over_j1: T::c(rb[0] / j[0]),
            rb2_over_j2: T::c(rb[1] / j[1]),
            inv_j1: T::c(1.0 / j[0]),
            inv_effective_mass: T::c(1.0 / self.effective_mass_kg()),
            hertz_stiffness: T::c(self.hertz_stiffness_n_m),
            backlash: T::c(self.backlash_m),
            zones: MeshZones {
                x0_over_pb: T::c(self.mesh.x0_m / pb),
                inv_base_pitch: T::c(1.0 / pb),
                base_pitch: T::c(pb),
                two_pair_share: T::c(self.mesh.contact_ratio - 1.0),
                mode: self.mesh_stiffness,
            },
            restitution: Restitution {
                coefficient: T::c(self.restitution.coefficient),
                exponent: T::c(self.restitution.exponent),
                min_impact_velocity_m_s: T::c(self.restitution.min_impact_velocity_m_s),
                mode: self.restitution.mode,
            },
            torque: [self.torque[0].forcing(), self.torque[1].forcing()],
            max_penetration: T::c(self.mesh.max_penetration_m),
        }
    }

    /// The paper's pair of MODEL.md §8 (steel discs, B = 0.05 mm), alternating
    /// mesh, restitution damping, no torque and at rest: the base of the tests
    /// and of the paper-case configs.
    pub fn paper_pair() -> PairParams {
        let geometry = GearGeometry {
            teeth: [20, 80],
            module_m: 2e-3,
            pressure_angle_rad: 20f64.to_radians(),
            addendum_coefficient: 1.0,
        };
        let mesh = geometry.derive().expect("the paper's pair is valid");
        let width = 10e-3;
        PairParams {
            geometry,
            mesh,
            hertz_stiffness_n_m: super::hertz_line_stiffness(width, [2.068e11; 2], [0.3; 2]),
            inertia_kg_m2: mesh.pitch_radius_m.map(|r| disc_inertia(7850.0, width, r)),
            backlash_m: 0.05e-3,
            mesh_stiffness: MeshStiffnessMode::Alternating,
            restitution: Restitution {
                coefficient: 0.022,
                exponent: 0.25,
                min_impact_velocity_m_s: 1e-3,
                mode: super::DampingMode::Restitution,
            },
            torque: [Torque::default(); 2],
            initial_omega_rad_s: [0.0, 0.0],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    /// MODEL.md §8 table: J1, J2 (steel discs), m_eff.
    #[test]
    fn paper_inertias_and_effective_mass() {
        let p = PairParams::paper_pair();
        assert!(rel(p.inertia_kg_m2[0], 1.972920e-5) < 1e-6);
        assert!(rel(p.inertia_kg_m2[1], 5.050676e-3) < 1e-6);
        assert!(rel(p.effective_mass_kg(), 5.257133e-2) < 1e-6);
    }

    /// MODEL.md §7: the half contact period pi/omega_c at 2K is about 12 us.
    #[test]
    fn contact_half_period_at_2k() {
        let p = PairParams::paper_pair();
        let half = PI / p.contact_angular_frequency(2.0 * p.hertz_stiffness_n_m);
        assert!((half - 12e-6).abs() < 0.5e-6, "{half}");
        assert!(
            rel(
                p.max_stable_dt_s() * p.contact_angular_frequency(2.0 * p.hertz_stiffness_n_m),
                2.8
            ) < 1e-12
        );
    }
}
