//! Contact stiffness (MODEL.md §2, paper eq. 9-15) and the one/two-pair mesh
//! stiffness (MODEL.md §4, paper eq. 20-28).

use super::Real;
use std::f64::consts::PI;

/// Linearised Hertz stiffness of the line contact of two involute flanks [N/m]:
/// K = pi L / (2 [ (1 - v1^2)/E1 + (1 - v2^2)/E2 ]); for equal materials this is
/// eq. 15, K = pi E L / (4 (1 - v^2)).
///
/// `face_width_m` is L \[m\], `youngs_modulus_pa` E_i \[Pa\], `poisson_ratio` v_i [-].
pub fn hertz_line_stiffness(
    face_width_m: f64,
    youngs_modulus_pa: [f64; 2],
    poisson_ratio: [f64; 2],
) -> f64 {
    let compliance: f64 = (0..2)
        .map(|i| (1.0 - poisson_ratio[i] * poisson_ratio[i]) / youngs_modulus_pa[i])
        .sum();
    PI * face_width_m / (2.0 * compliance)
}

/// How the mesh stiffness varies along the mesh cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshStiffnessMode {
    /// K with one pair in contact, 2K with two (eq. 26).
    Alternating,
    /// K everywhere (tests; comparison with rectilinear impact-pair models).
    Constant,
}

/// Where along the mesh cycle one or two pairs carry the load (MODEL.md §4).
///
/// The contacting flank sits at x = x0 + sigma Rb1 theta1 from the start of
/// contact; two pairs are in contact iff frac(x / pb) < eps - 1. The
/// integrators carry `q = Rb1 theta1 - n pb` (the mesh phase, an arc length
/// along the line of action \[m\]) instead of theta1, so x / pb = x0/pb + sigma q/pb
/// up to a whole number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshZones<T> {
    /// x0 / pb [-].
    pub x0_over_pb: T,
    /// 1 / pb [1/m].
    pub inv_base_pitch: T,
    /// pb \[m\].
    pub base_pitch: T,
    /// eps - 1: the share of a mesh cycle in double contact [-].
    pub two_pair_share: T,
    /// Whether the pair count alternates at all.
    pub mode: MeshStiffnessMode,
}

impl<T: Real> MeshZones<T> {
    /// Position of the contacting flank in mesh cycles, unwrapped: x / pb - n.
    #[inline(always)]
    pub fn cycle_position(&self, q: T, sigma: T) -> T {
        self.x0_over_pb + sigma * q * self.inv_base_pitch
    }

    /// Number of pairs in contact (1 or 2) for the flank `sigma` (+1 drive, -1 back)
    /// at mesh phase `q` \[m\].
    #[inline(always)]
    pub fn pairs(&self, q: T, sigma: T) -> u32 {
        if self.mode == MeshStiffnessMode::Constant {
            return 1;
        }
        let w = self.cycle_position(q, sigma);
        if w - w.floor_fast() < self.two_pair_share {
            2
        } else {
            1
        }
    }

    /// The zone boundary nearest to mesh phase `q` \[m\], as a mesh phase \[m\].
    ///
    /// Boundaries lie where frac(x / pb) is 0 (one pair becomes two) or eps - 1
    /// (two become one). A step moves the flank far less than a zone is wide,
    /// so the boundary a step has just crossed is the one nearest its end.
    #[inline(always)]
    pub fn nearest_boundary(&self, q: T, sigma: T) -> T {
        let w = self.cycle_position(q, sigma);
        let to_whole = w.round();
        let to_share = (w - self.two_pair_share).round() + self.two_pair_share;
        let b = if (w - to_whole).abs() <= (w - to_share).abs() {
            to_whole
        } else {
            to_share
        };
        // invert w = x0/pb + sigma q / pb (sigma = +-1 is its own inverse)
        sigma * (b - self.x0_over_pb) * self.base_pitch
    }

    /// Mesh stiffness [N/m] for `pairs` pairs of Hertz stiffness `k_hertz` [N/m] (eq. 26).
    #[inline(always)]
    pub fn stiffness(k_hertz: T, pairs: u32) -> T {
        if pairs == 2 {
            k_hertz + k_hertz
        } else {
            k_hertz
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::geometry::GearGeometry;

    fn zones() -> (MeshZones<f64>, f64) {
        let g = GearGeometry {
            teeth: [20, 80],
            module_m: 2e-3,
            pressure_angle_rad: 20f64.to_radians(),
            addendum_coefficient: 1.0,
        }
        .derive()
        .unwrap();
        (
            MeshZones {
                x0_over_pb: g.x0_m / g.base_pitch_m,
                inv_base_pitch: 1.0 / g.base_pitch_m,
                base_pitch: g.base_pitch_m,
                two_pair_share: g.contact_ratio - 1.0,
                mode: MeshStiffnessMode::Alternating,
            },
            g.contact_ratio,
        )
    }

    /// MODEL.md §8: K = 1.784839e9 N/m for the paper's pair, and eq. 15 for equal materials.
    #[test]
    fn hertz_stiffness_matches_model_table_and_eq15() {
        let k = hertz_line_stiffness(10e-3, [2.068e11; 2], [0.3; 2]);
        assert!(((k - 1.784839e9) / 1.784839e9).abs() < 1e-6, "{k}");
        let eq15 = PI * 2.068e11 * 10e-3 / (4.0 * (1.0 - 0.09));
        assert!(((k - eq15) / eq15).abs() < 1e-14);
    }

    /// The share of one revolution of gear 1 with two pairs in contact is
    /// eps - 1 (MODEL.md §4), on both flanks: walk the zone boundaries over
    /// Z1 mesh cycles and add up the double-contact lengths.
    #[test]
    fn two_pair_share_of_a_revolution_is_eps_minus_one() {
        let (z, eps) = zones();
        let pb = z.base_pitch;
        for sigma in [1.0, -1.0] {
            let revolution = 20.0 * pb; // Rb1 * 2 pi = Z1 pb
            let mut q = 0.0;
            let mut two = 0.0;
            let mut boundaries = 0;
            while q < revolution {
                // next boundary ahead of q (in the direction of increasing q)
                let mut probe = q + 1e-9 * pb;
                let mut b = z.nearest_boundary(probe, sigma);
                while b <= q {
                    probe += 0.05 * pb;
                    b = z.nearest_boundary(probe, sigma);
                }
                let end = b.min(revolution);
                if z.pairs(0.5 * (q + end), sigma) == 2 {
                    two += end - q;
                }
                q = end;
                boundaries += 1;
            }
            assert_eq!(boundaries, 2 * 20 + 1, "sigma {sigma}");
            let share = two / revolution;
            assert!(
                (share - (eps - 1.0)).abs() < 1e-9,
                "sigma {sigma}: {share} vs {}",
                eps - 1.0
            );
        }
    }

    /// Sampling agrees with the walk: a dense sample of one mesh cycle.
    #[test]
    fn sampled_two_pair_share() {
        let (z, eps) = zones();
        let n = 1_000_000;
        let twos = (0..n)
            .filter(|i| z.pairs((*i as f64 + 0.5) / n as f64 * z.base_pitch, 1.0) == 2)
            .count();
        assert!((twos as f64 / n as f64 - (eps - 1.0)).abs() < 2e-6);
    }

    /// At the nominal position the drive flank is a quarter pitch past the pitch
    /// point: x0/pb = 1.162873 → frac 0.163 < eps - 1, two pairs.
    #[test]
    fn nominal_position_has_two_pairs() {
        let (z, _) = zones();
        assert_eq!(z.pairs(0.0, 1.0), 2);
        assert_eq!(z.pairs(0.0, -1.0), 2);
        let c = MeshZones {
            mode: MeshStiffnessMode::Constant,
            ..z
        };
        assert_eq!(c.pairs(0.0, 1.0), 1);
    }
}
