//! The run-wide switches of the `advance` kernel (WGSL `override`s in
//! shaders/gearsim.wgsl), fixed per run when its pipeline is built.
//!
//! Software adapters (llvmpipe, lavapipe) execute every instruction of a
//! kernel for every SIMD group whatever its branches and loops: lanes are
//! masked, blocks are never skipped (measured: 40 sin calls under an `if`
//! that no lane takes, or under a uniform false, or in a loop of zero
//! iterations, slowed a bare RK4 kernel 20-fold). A switch the host fixes
//! before compiling lets the compiler drop the branch a run never takes:
//! the general pow (exp and log) when the restitution exponent is 1/4, the
//! damping when it is off, the pair-zone lookup for constant mesh stiffness,
//! and the sin of a torque whose amplitude is 0 in every member. Dropping
//! pow and T2's sin made the kernel 1.4x faster on lavapipe on the bench
//! study. The numbers do not change: each switch removes only code the run
//! would have skipped (tests/it/gpu_paper_cases.rs, bit for bit).
//!
//! `PHASE_TABLE` lets the kernel's plain steps read the torques of a step's
//! first trial from the host's phase table, with no sin/cos code left
//! beside it there (the general path keeps both). `TRACING` drops the
//! trajectory store from a dispatch without traced members: its masked
//! scatter cost the steps of the bench study 1.6x on lavapipe (3.6e7 ->
//! 5.7e7 member-steps/s, the kernel stripped of events and metrics).

use crate::model::{DampingMode, MeshStiffnessMode, PairParams, Real};

/// One combination of the kernel's switches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Specialization {
    /// `ALTERNATING_MESH`: mesh stiffness "alternating".
    pub alternating_mesh: bool,
    /// `RESTITUTION_DAMPING`: damping "restitution".
    pub restitution_damping: bool,
    /// `QUARTER_POWER_LAW`: the restitution exponent is 1/4 (in the working
    /// precision `R`).
    pub quarter_power_law: bool,
    /// `TORQUE1_VARIES`: some member has a T1 amplitude.
    pub torque1_varies: bool,
    /// `TORQUE2_VARIES`: some member has a T2 amplitude.
    pub torque2_varies: bool,
    /// `PHASE_TABLE`: whole-step trials read sin/cos(w t) from the phase
    /// table (set by the engine from [`crate::gpu::GpuOptions::phase_table`]
    /// and the adapter, not by the members: [`Self::of`] leaves it off).
    pub phase_table: bool,
    /// `TRACING`: some member of the dispatch writes trajectory rows (set
    /// by the engine per chunk; [`Self::of`] leaves it on).
    pub tracing: bool,
}

impl Specialization {
    /// Every switch on: the kernel as written, right for any run.
    pub const GENERAL: Specialization = Specialization {
        alternating_mesh: true,
        restitution_damping: true,
        quarter_power_law: false,
        torque1_varies: true,
        torque2_varies: true,
        phase_table: false,
        tracing: true,
    };

    /// The switches for a run of `members` (which share the geometry, mesh
    /// stiffness and damping of `members[0]`, as the engine checks) in
    /// precision `R`.
    pub fn of<R: Real>(members: &[&PairParams]) -> Specialization {
        let Some(first) = members.first() else {
            return Specialization::GENERAL;
        };
        let exponent = R::c(first.restitution.exponent);
        Specialization {
            alternating_mesh: first.mesh_stiffness == MeshStiffnessMode::Alternating,
            restitution_damping: first.restitution.mode == DampingMode::Restitution,
            quarter_power_law: exponent == R::c(0.25),
            torque1_varies: members.iter().any(|p| p.torque[0].amplitude != 0.0),
            torque2_varies: members.iter().any(|p| p.torque[1].amplitude != 0.0),
            phase_table: false,
            tracing: true,
        }
    }

    /// The pipeline constants that set these switches (and the workgroup size).
    pub fn constants(&self, workgroup_size: u32) -> Vec<(&'static str, f64)> {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        vec![
            ("WORKGROUP_SIZE", workgroup_size as f64),
            ("ALTERNATING_MESH", flag(self.alternating_mesh)),
            ("RESTITUTION_DAMPING", flag(self.restitution_damping)),
            ("QUARTER_POWER_LAW", flag(self.quarter_power_law)),
            ("TORQUE1_VARIES", flag(self.torque1_varies)),
            ("TORQUE2_VARIES", flag(self.torque2_varies)),
            ("PHASE_TABLE", flag(self.phase_table)),
            ("TRACING", flag(self.tracing)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's pair with T2 constant: T2's sin is dropped, T1's kept;
    /// a T2 amplitude in any one member keeps it.
    #[test]
    fn torque_switches_follow_the_members() {
        let mut a = PairParams::paper_pair();
        a.torque[0].amplitude = 0.6;
        let b = PairParams::paper_pair();
        let s = Specialization::of::<f32>(&[&a, &b]);
        assert!(s.torque1_varies && !s.torque2_varies);
        assert_eq!(
            s.quarter_power_law,
            a.restitution.exponent == 0.25,
            "the paper's law has p = 1/4"
        );
        let mut c = b;
        c.torque[1].amplitude = 0.1;
        assert!(Specialization::of::<f32>(&[&a, &b, &c]).torque2_varies);
        assert_eq!(Specialization::of::<f64>(&[]), Specialization::GENERAL);
    }

    /// Every override of the shader is set, by its name in the shader.
    #[test]
    fn constants_name_the_shader_overrides() {
        let source = super::super::shader::SOURCE;
        for (name, _) in Specialization::GENERAL.constants(64) {
            assert!(
                source.contains(&format!("override {name}:")),
                "shaders/gearsim.wgsl has no `override {name}`"
            );
        }
        let overrides = source.matches("\noverride ").count();
        assert_eq!(overrides, Specialization::GENERAL.constants(64).len());
    }
}
