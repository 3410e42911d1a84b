//! Time integration of one member: the event-aware fixed-step RK4 that the
//! GPU kernel mirrors ([`rk4`]) and the adaptive f64 reference ([`adaptive`]).

pub mod adaptive;
pub mod compensated;
pub mod group;
pub mod lanes;
pub mod rk4;
pub mod step_metrics;
pub mod torques;

use crate::model::{MemberConsts, Mode, PairParams, Real, State};

/// How a run is stepped and observed, in whole steps of `dt_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimSettings {
    /// Time step dt \[s\] (RK4; the adaptive integrator uses it only as its first trial step).
    pub dt_s: f64,
    /// Number of steps: the run covers [0, steps dt].
    pub steps: u64,
    /// First step of the metrics window: the window is [record_from_step dt, steps dt].
    pub record_from_step: u64,
    /// Trajectory sampling interval in steps (output_interval_s / dt).
    pub output_every_steps: u64,
}

impl SimSettings {
    /// End time steps dt \[s\].
    pub fn duration_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }
    /// Start of the metrics window \[s\].
    pub fn record_from_s(&self) -> f64 {
        self.record_from_step as f64 * self.dt_s
    }
    /// Trajectory sampling interval \[s\].
    pub fn output_interval_s(&self) -> f64 {
        self.output_every_steps as f64 * self.dt_s
    }
}

/// One row of the trajectory CSV (columns
/// `t_s,s_m,ds_m_s,theta1_rad,omega1_rad_s,theta2_rad,omega2_rad_s,force_n,side,pairs`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrajectoryPoint {
    /// Time \[s\].
    pub t_s: f64,
    /// S \[m\].
    pub s_m: f64,
    /// dS/dt [m/s].
    pub ds_m_s: f64,
    /// theta1 \[rad\], unwrapped.
    pub theta1_rad: f64,
    /// omega1 [rad/s].
    pub omega1_rad_s: f64,
    /// theta2 \[rad\], unwrapped.
    pub theta2_rad: f64,
    /// omega2 [rad/s].
    pub omega2_rad_s: f64,
    /// Contact force P \[N\].
    pub force_n: f64,
    /// sigma: -1 back flank, 0 gap, 1 drive flank.
    pub side: i32,
    /// Pairs in contact: 0 out of contact, else 1 or 2.
    pub pairs: u32,
}

impl TrajectoryPoint {
    /// The observable row for `state` in `mode` at time `t_s`, with gear 1 at
    /// `mesh_cycles` whole base pitches plus the mesh phase `state.q`.
    pub fn observe<T: Real>(
        consts: &MemberConsts<T>,
        mode: &Mode<T>,
        state: &State<T>,
        mesh_cycles: i64,
        t_s: f64,
    ) -> Self {
        let rb1 = consts.rb1.to_f64();
        let rb2 = consts.rb2.to_f64();
        let arc1 = mesh_cycles as f64 * consts.zones.base_pitch.to_f64() + state.q.to_f64();
        let s = state.s.to_f64();
        TrajectoryPoint {
            t_s,
            s_m: s,
            ds_m_s: state.v.to_f64(),
            theta1_rad: arc1 / rb1,
            omega1_rad_s: state.omega1.to_f64(),
            theta2_rad: (arc1 - s) / rb2,
            omega2_rad_s: consts.omega2(state).to_f64(),
            force_n: consts.contact(mode, state).force.to_f64(),
            side: mode.side.sigma(),
            pairs: mode.reported_pairs(),
        }
    }
}

/// The state every member starts from at t = 0 in precision `T`: S = 0,
/// q = 0, dS/dt and omega1 from the initial speeds (docs/MODEL.md §3).
pub fn initial_state<T: Real>(params: &PairParams) -> State<T> {
    let [w1, w2] = params.initial_omega_rad_s;
    let rb = params.mesh.base_radius_m;
    State {
        s: T::zero(),
        v: T::c(rb[0] * w1 - rb[1] * w2),
        q: T::zero(),
        omega1: T::c(w1),
    }
}

/// The trajectory row at t = 0 in precision `T`: [`initial_state`] in the
/// gap. The GPU's t = 0 rows; equal to the CPU's first row,
/// `Rk4Member::new(params).observe(dt)`.
pub fn initial_point<T: Real>(params: &PairParams) -> TrajectoryPoint {
    let consts = params.consts::<T>();
    TrajectoryPoint::observe(&consts, &Mode::gap(), &initial_state(params), 0, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::rk4::Rk4Member;

    /// The GPU's t = 0 row is the CPU's first row, bit for bit.
    #[test]
    fn initial_point_is_the_first_rk4_row() {
        let mut p = PairParams::paper_pair();
        p.initial_omega_rad_s = [104.7, 26.1];
        let dt = 1e-6;
        assert_eq!(
            initial_point::<f64>(&p),
            Rk4Member::<f64>::new(&p).observe(dt)
        );
        assert_eq!(
            initial_point::<f32>(&p),
            Rk4Member::<f32>::new(&p).observe(dt)
        );
    }
}
