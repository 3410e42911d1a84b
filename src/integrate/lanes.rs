//! The CPU path's free-flight steps, [`LANES`] members at a time.
//!
//! Most steps of a rattling pair are free flight in the backlash (98 % of
//! the bench study's). While every member of a group is in the gap and no
//! trial step meets an event, the group is stepped as one: the state, its
//! Kahan compensation and the running metrics are held in [`Pack`]s, and
//! the RK4 step ([`rk4_with`] with [`crate::model::FreeFlight`]'s
//! right-hand side), the compensated update, the dissipation sum and
//! Welford's DTE update are the scalar path's own generic functions on
//! packs, so each lane rounds exactly as [`Rk4Member::step`] does for that
//! member (the tests compare the bits). Any other step (contact, an event, a
//! member that diverged or is elsewhere) is left to each member's own
//! [`Rk4Member::step`].

use super::compensated::{kahan_add, Moments};
use super::rk4::{add_compensated, rk4_with, Rk4Member};
use super::step_metrics::side_index;
use super::torques::{PhaseTable, PhaseTables, StepTorques};
use super::SimSettings;
use crate::metrics::Status;
use crate::model::{
    flank_distance_after, Arith, Forcing, FreeFlight, Pack, Real, Side, State, LANES,
};

type P<T> = Pack<T, LANES>;

/// Advances `group` to step `end` (at most `sim.steps`) or divergence,
/// reading torques from `phases` where they hold a step: the numbers of
/// [`Rk4Member::run_until`] for each member, bit for bit.
pub fn run_lanes<T: Real>(
    group: &mut [Rk4Member<T>; LANES],
    sim: &SimSettings,
    end: u64,
    phases: &PhaseTables<T>,
) {
    let end = end.min(sim.steps);
    let dt = T::c(sim.dt_s);
    loop {
        let n = group[0].step;
        if !group.iter().all(|m| m.step == n && m.status == Status::Ok) {
            // out of lockstep: each on its own
            for m in group.iter_mut() {
                m.run_until(sim, end, phases, &mut |_| {});
            }
            return;
        }
        if n >= end {
            return;
        }
        // (free flight checks the penetration, 0 in the gap, against the
        // tooth's depth only as it ends: right while the depth is >= 0)
        if group
            .iter()
            .all(|m| m.mode.side == Side::Gap && m.consts.max_penetration >= T::zero())
        {
            free_flight_here(group, sim, end, phases);
        }
        // the step free flight stopped at (contact, an event, the end) on its own
        if group[0].step < end && group.iter().all(|m| m.status == Status::Ok) {
            let in_window = group[0].step >= sim.record_from_step;
            for m in group.iter_mut() {
                m.step(dt, in_window, phases);
            }
        }
    }
}

/// [`free_flight`] compiled for AVX2 where the CPU has it (4 f64 or 8 f32
/// lanes per instruction; without, SSE2's 2 f64 lanes). Both round the
/// same: no FMA is enabled, and Rust never fuses a*b + c on its own.
fn free_flight_here<T: Real>(
    group: &mut [Rk4Member<T>; LANES],
    sim: &SimSettings,
    end: u64,
    phases: &PhaseTables<T>,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        unsafe { free_flight_avx2(group, sim, end, phases) };
        return;
    }
    free_flight(group, sim, end, phases);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn free_flight_avx2<T: Real>(
    group: &mut [Rk4Member<T>; LANES],
    sim: &SimSettings,
    end: u64,
    phases: &PhaseTables<T>,
) {
    free_flight(group, sim, end, phases);
}

/// A group's free flight in packs, from the members' common step until a
/// step that a member must take on its own (a trial that meets an event)
/// or `end`; the members are brought up to date when it stops.
#[inline(always)]
fn free_flight<T: Real>(
    group: &mut [Rk4Member<T>; LANES],
    sim: &SimSettings,
    end: u64,
    phases: &PhaseTables<T>,
) {
    let lane = |f: &dyn Fn(&Rk4Member<T>) -> T| P::<T>::from_fn(|l| f(&group[l]));
    let ff = FreeFlight {
        rb1_over_j1: lane(&|m| m.consts.rb1_over_j1),
        rb2_over_j2: lane(&|m| m.consts.rb2_over_j2),
        rb1: lane(&|m| m.consts.rb1),
        inv_j1: lane(&|m| m.consts.inv_j1),
    };
    let backlash: [T; LANES] = std::array::from_fn(|l| group[l].consts.backlash);
    let pitch: [T; LANES] = std::array::from_fn(|l| group[l].consts.zones.base_pitch);
    let mut packs = Packs::load(group);
    let dt = T::c(sim.dt_s);
    let h = P::<T>::c(sim.dt_s);
    let plans = [0, 1].map(|i| TorquePlan::of(group, i, phases));
    let mut n = group[0].step;
    let mut window_steps = 0u32;
    while n < end {
        let tq = StepTorques {
            t1: plans[0].at(0, n, group, phases, dt),
            t2: plans[1].at(1, n, group, phases, dt),
        };
        let (increment, energy) = rk4_with(&packs.y, &tq, h, |state, t1, t2| {
            ff.derivative(state, t1, t2)
        });
        if onset_in_any_lane(&packs.y, &packs.carry, &increment, &backlash) {
            break;
        }
        let start_s = packs.y.s;
        add_compensated(&mut packs.y, &mut packs.carry, &increment);
        let in_window = n >= sim.record_from_step;
        if in_window {
            kahan_add(&mut packs.dissipated, &mut packs.dissipated_carry, energy);
        }
        wrap_mesh_phase(&mut packs.y, &mut packs.cycles, &pitch);
        n += 1;
        if in_window {
            window_steps += 1;
            packs.dte_count += 1;
            let count = P::c(packs.dte_count as f64);
            packs.dte.add(count, P::c(0.5) * (start_s + packs.y.s));
        }
        if !all_finite(&packs.y) {
            break;
        }
    }
    packs.store(group, n, window_steps, dt);
}

/// What a group's free flight carries from step to step, one lane per member.
struct Packs<T> {
    y: State<P<T>>,
    carry: State<P<T>>,
    dte: Moments<P<T>>,
    dte_count: u32,
    dissipated: P<T>,
    dissipated_carry: P<T>,
    cycles: [i64; LANES],
}

impl<T: Real> Packs<T> {
    /// The group's members in lanes (they are at the same step).
    #[inline(always)]
    fn load(group: &[Rk4Member<T>; LANES]) -> Self {
        let lane = |f: &dyn Fn(&Rk4Member<T>) -> T| P::<T>::from_fn(|l| f(&group[l]));
        let state = |f: &dyn Fn(&Rk4Member<T>) -> &State<T>| State {
            s: lane(&|m| f(m).s),
            v: lane(&|m| f(m).v),
            q: lane(&|m| f(m).q),
            omega1: lane(&|m| f(m).omega1),
        };
        Packs {
            y: state(&|m| &m.state),
            carry: state(&|m| &m.carry),
            dte: Moments {
                mean: lane(&|m| m.metrics.dte_mean),
                mean_carry: lane(&|m| m.metrics.dte_mean_carry),
                m2: lane(&|m| m.metrics.dte_m2),
                m2_carry: lane(&|m| m.metrics.dte_m2_carry),
            },
            dte_count: group[0].metrics.dte_count,
            dissipated: lane(&|m| m.metrics.dissipated),
            dissipated_carry: lane(&|m| m.metrics.dissipated_carry),
            cycles: std::array::from_fn(|l| group[l].mesh_cycles),
        }
    }

    /// Back into the members, at step `n`, with `window_steps` whole steps
    /// in the gap inside the metrics window.
    #[inline(always)]
    fn store(&self, group: &mut [Rk4Member<T>; LANES], n: u64, window_steps: u32, dt: T) {
        let unpack = |p: &State<P<T>>, l: usize| State {
            s: p.s.0[l],
            v: p.v.0[l],
            q: p.q.0[l],
            omega1: p.omega1.0[l],
        };
        for (l, m) in group.iter_mut().enumerate() {
            m.state = unpack(&self.y, l);
            m.carry = unpack(&self.carry, l);
            m.mesh_cycles = self.cycles[l];
            m.step = n;
            m.metrics.dte_count = self.dte_count;
            m.metrics.set_dte_moments(&Moments {
                mean: self.dte.mean.0[l],
                mean_carry: self.dte.mean_carry.0[l],
                m2: self.dte.m2.0[l],
                m2_carry: self.dte.m2_carry.0[l],
            });
            m.metrics.dissipated = self.dissipated.0[l];
            m.metrics.dissipated_carry = self.dissipated_carry.0[l];
            if window_steps > 0 {
                m.metrics.whole_steps[side_index(Side::Gap)] += window_steps;
                // the step ends' contact in the gap: max(x, 0) once is max(x, 0) every time
                m.metrics.peak(T::zero(), T::zero());
            }
            // the gap's penetration, 0, is never past the tooth's depth
            m.check_divergence(T::zero(), dt);
        }
    }
}

/// Rk4Member's detect in the gap: whether the trial `increment` from `y`
/// (compensation `carry`) reaches either flank in some lane.
#[inline(always)]
fn onset_in_any_lane<T: Real>(
    y: &State<P<T>>,
    carry: &State<P<T>>,
    increment: &State<P<T>>,
    backlash: &[T; LANES],
) -> bool {
    let mut event = false;
    for (l, &b) in backlash.iter().enumerate() {
        let flank = |sigma: f64| {
            flank_distance_after(T::c(sigma), y.s.0[l], carry.s.0[l], increment.s.0[l], b)
        };
        event |= flank(1.0) > T::zero() || flank(-1.0) > T::zero();
    }
    event
}

/// Keeps each lane's mesh phase in [0, pb): whole pitches go to its counter.
#[inline(always)]
fn wrap_mesh_phase<T: Real>(y: &mut State<P<T>>, cycles: &mut [i64; LANES], pitch: &[T; LANES]) {
    for ((q, cycle), &pb) in y.q.0.iter_mut().zip(cycles.iter_mut()).zip(pitch) {
        if *q >= pb {
            *q = *q - pb;
            *cycle += 1;
        } else if *q < T::zero() {
            *q = *q + pb;
            *cycle -= 1;
        }
    }
}

/// Whether every lane's state is finite (x * 0 is 0 unless x is infinite or NaN).
#[inline(always)]
fn all_finite<T: Real>(y: &State<P<T>>) -> bool {
    let zero = P::c(0.0);
    let finite = y.s * zero + y.v * zero + y.q * zero + y.omega1 * zero;
    let mut all_finite = true;
    for z in finite.0 {
        all_finite &= z == T::zero();
    }
    all_finite
}

/// How a free-flight group gets one torque at a step's three instants: the
/// same values as [`PhaseTables::whole_step`] lane by lane, in packs where
/// the lanes allow.
enum TorquePlan<'a, T> {
    /// Every lane's torque is constant: its mean.
    Mean(P<T>),
    /// Every lane varies at the table's frequency: mean + a sin + b cos
    /// (`Forcing::at_phase`) from the table's row, shared by the lanes.
    Table {
        table: &'a PhaseTable<T>,
        mean: P<T>,
        sin_amplitude: P<T>,
        cos_amplitude: P<T>,
    },
    /// Anything else: lane by lane.
    Lanes,
}

impl<'a, T: Real> TorquePlan<'a, T> {
    fn of(group: &[Rk4Member<T>; LANES], i: usize, phases: &PhaseTables<'a, T>) -> Self {
        let forcing = |l: usize| group[l].consts.torque[i];
        let pack = |f: &dyn Fn(&Forcing<T>) -> T| P::from_fn(|l| f(&forcing(l)));
        if (0..LANES).all(|l| forcing(l).is_constant()) {
            return TorquePlan::Mean(pack(&|f| f.mean));
        }
        match phases.tables[i] {
            Some(table)
                if (0..LANES).all(|l| {
                    !forcing(l).is_constant() && forcing(l).frequency == table.frequency()
                }) =>
            {
                TorquePlan::Table {
                    table,
                    mean: pack(&|f| f.mean),
                    sin_amplitude: pack(&|f| f.sin_amplitude),
                    cos_amplitude: pack(&|f| f.cos_amplitude),
                }
            }
            _ => TorquePlan::Lanes,
        }
    }

    /// Torque `i` of every lane at whole step `n`'s instants.
    #[inline(always)]
    fn at(
        &self,
        i: usize,
        n: u64,
        group: &[Rk4Member<T>; LANES],
        phases: &PhaseTables<T>,
        dt: T,
    ) -> [P<T>; 3] {
        match self {
            TorquePlan::Mean(mean) => return [*mean; 3],
            TorquePlan::Table {
                table,
                mean,
                sin_amplitude,
                cos_amplitude,
            } => {
                if let Some(row) = table.row(n) {
                    // a loop, not array::map: LLVM may leave map's closure as
                    // a call out of the AVX2 code (measured: about 1.4x slower)
                    let mut values = [*mean; 3];
                    for (value, &(sin_wt, cos_wt)) in values.iter_mut().zip(row) {
                        *value = *mean
                            + *sin_amplitude * P::splat(sin_wt)
                            + *cos_amplitude * P::splat(cos_wt);
                    }
                    return values;
                }
            }
            TorquePlan::Lanes => {}
        }
        lane_by_lane(i, n, group, phases, dt)
    }
}

/// Torque `i` of every lane at whole step `n`'s instants, lane by lane as
/// Rk4Member::step takes them (kept out of the packed loop's code).
#[inline(never)]
fn lane_by_lane<T: Real>(
    i: usize,
    n: u64,
    group: &[Rk4Member<T>; LANES],
    phases: &PhaseTables<T>,
    dt: T,
) -> [P<T>; 3] {
    let mut values = [P::c(0.0); 3];
    for (l, member) in group.iter().enumerate() {
        let both = phases.whole_step(&member.consts, n, dt);
        for (value, torque) in values.iter_mut().zip([both.t1, both.t2][i]) {
            value.0[l] = torque;
        }
    }
    values
}
