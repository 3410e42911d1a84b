//! Event-aware fixed-step RK4 in the relative formulation (MODEL.md §7),
//! generic over `f32` and `f64`. This is the algorithm the GPU kernel
//! (shaders/gearsim.wgsl) runs, step for step.
//!
//! Each step of dt first takes a trial RK4 step in the current [`Mode`]
//! (whose right-hand side is smooth: the mode's formula is used on the whole
//! step, across any boundary). If the trial step ends in another mode, the
//! first event is located inside the step: the step length h to the event is
//! found by a bracketed Newton iteration on the RK4 step itself (the event
//! functions are linear in the state, their rate along the flow is sigma*dS/dt
//! or Rb1*omega1, both in the state), the state is advanced by exactly h and
//! snapped onto the boundary, the mode is switched, and the rest of the step
//! is taken from there. So every smooth piece is integrated with RK4's own
//! accuracy, and V_i is taken at the located onset.
//!
//! Events: contact onset (|S| crosses B from the gap), separation (delta
//! crosses 0 from above), pair switch (the mesh phase crosses a one/two-pair
//! boundary while in contact, mesh "alternating" only). At most
//! [`MAX_EVENTS_PER_STEP`] events are located in one step; further ones wait
//! for the next step (never seen in practice; it bounds the work).
//!
//! Time is the step index times dt (t = n dt in `T`), never a running sum.

use super::step_metrics::StepMetrics;
use super::{SimSettings, TrajectoryPoint};
use crate::metrics::{Metrics, Status};
use crate::model::{MemberConsts, Mode, PairParams, Real, Side, State};

/// Most events located inside one step.
pub const MAX_EVENTS_PER_STEP: u32 = 4;
/// Most Newton iterations when locating one event.
pub const MAX_LOCATE_ITERATIONS: u32 = 8;

/// Which event a trial step ran into.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Event<T> {
    /// From the gap onto a flank.
    Onset(Side),
    /// Off the flank in contact.
    Separation,
    /// Past a one/two-pair boundary at mesh phase `q_b` [m].
    PairSwitch(T),
}

/// One RK4 step of length `h` [s] from time `t` [s] in a frozen `mode`:
/// the increment of the state and the energy dissipated on the way [J].
#[inline(always)]
pub fn rk4_increment<T: Real>(
    c: &MemberConsts<T>,
    mode: &Mode<T>,
    y: &State<T>,
    t: T,
    h: T,
) -> (State<T>, T) {
    let half = h * T::c(0.5);
    let t_mid = t + half;
    let t_end = t + h;
    let (a1, b1) = (c.torque[0].at(t), c.torque[1].at(t));
    let (a2, b2) = (c.torque[0].at(t_mid), c.torque[1].at(t_mid));
    let (a4, b4) = (c.torque[0].at(t_end), c.torque[1].at(t_end));
    let at = |k: &crate::model::Derivative<T>, s: T| State {
        s: y.s + s * k.ds,
        v: y.v + s * k.dv,
        q: y.q + s * k.dq,
        omega1: y.omega1 + s * k.domega1,
    };
    let k1 = c.derivative(mode, y, a1, b1);
    let k2 = c.derivative(mode, &at(&k1, half), a2, b2);
    let k3 = c.derivative(mode, &at(&k2, half), a2, b2);
    let k4 = c.derivative(mode, &at(&k3, h), a4, b4);
    let sixth = h / T::c(6.0);
    let two = T::c(2.0);
    let comb = |f: fn(&crate::model::Derivative<T>) -> T| f(&k1) + two * (f(&k2) + f(&k3)) + f(&k4);
    let increment = State {
        s: sixth * comb(|k| k.ds),
        v: sixth * comb(|k| k.dv),
        q: sixth * comb(|k| k.dq),
        omega1: sixth * comb(|k| k.domega1),
    };
    (increment, sixth * comb(|k| k.dissipation))
}

/// The state one RK4 step of length `h` [s] on, and the energy dissipated [J].
#[inline(always)]
pub fn rk4_step<T: Real>(
    c: &MemberConsts<T>,
    mode: &Mode<T>,
    y: &State<T>,
    t: T,
    h: T,
) -> (State<T>, T) {
    let (d, energy) = rk4_increment(c, mode, y, t, h);
    (y.plus(&d), energy)
}

/// Adds `increment` to `y` with Kahan compensation held in `carry`.
///
/// Over a run S gains 1e5 increments that are each 1e-4 of its size, and dS/dt
/// likewise: in f32 the plain sums lose about 1e-9 m of S per millisecond of
/// free flight, which impacts then amplify. The compensation keeps the f32
/// path within 1e-4 B of f64 over the paper cases.
#[inline(always)]
pub fn add_compensated<T: Real>(y: &mut State<T>, carry: &mut State<T>, increment: &State<T>) {
    #[inline(always)]
    fn add<T: Real>(sum: &mut T, carry: &mut T, x: T) {
        let y = x - *carry;
        let t = *sum + y;
        *carry = (t - *sum) - y;
        *sum = t;
    }
    add(&mut y.s, &mut carry.s, increment.s);
    add(&mut y.v, &mut carry.v, increment.v);
    add(&mut y.q, &mut carry.q, increment.q);
    add(&mut y.omega1, &mut carry.omega1, increment.omega1);
}

/// The event (if any) that separates `mode` from where the trial step ended.
#[inline(always)]
fn detect<T: Real>(c: &MemberConsts<T>, mode: &Mode<T>, end: &State<T>) -> Option<Event<T>> {
    match mode.side {
        Side::Gap => {
            if end.s > c.backlash {
                Some(Event::Onset(Side::Drive))
            } else if end.s < -c.backlash {
                Some(Event::Onset(Side::Back))
            } else {
                None
            }
        }
        _ => {
            let sigma = mode.sigma();
            if sigma * end.s < c.backlash {
                Some(Event::Separation)
            } else if c.zones.pairs(end.q, sigma) != mode.pairs {
                Some(Event::PairSwitch(c.zones.nearest_boundary(end.q, sigma)))
            } else {
                None
            }
        }
    }
}

/// The event function g (zero on the boundary) and its rate along the flow.
#[inline(always)]
fn event_function<T: Real>(
    c: &MemberConsts<T>,
    mode: &Mode<T>,
    event: &Event<T>,
    y: &State<T>,
) -> (T, T) {
    match *event {
        Event::Onset(side) => {
            let sigma = T::c(side.sigma() as f64);
            (sigma * y.s - c.backlash, sigma * y.v)
        }
        Event::Separation => {
            let sigma = mode.sigma();
            (sigma * y.s - c.backlash, sigma * y.v)
        }
        Event::PairSwitch(q_b) => (y.q - q_b, c.rb1 * y.omega1),
    }
}

/// Puts the located state exactly on the boundary (dropping that component's
/// compensation), so that round-off cannot make the next trial step see the
/// event again.
#[inline(always)]
fn snap<T: Real>(
    c: &MemberConsts<T>,
    mode: &Mode<T>,
    event: &Event<T>,
    y: &mut State<T>,
    carry: &mut State<T>,
) {
    match *event {
        Event::Onset(side) => {
            y.s = T::c(side.sigma() as f64) * c.backlash;
            carry.s = T::zero();
        }
        Event::Separation => {
            y.s = mode.sigma() * c.backlash;
            carry.s = T::zero();
        }
        Event::PairSwitch(q_b) => {
            y.q = q_b;
            carry.q = T::zero();
        }
    }
}

/// Step length h in [0, `left`] to the event, and the RK4 step to it: a
/// Newton iteration on h, kept inside the bracket [lo, hi] where g changes
/// sign (bisection when Newton leaves it), started from the secant.
#[inline(always)]
fn locate<T: Real>(
    c: &MemberConsts<T>,
    mode: &Mode<T>,
    event: &Event<T>,
    y: &State<T>,
    t: T,
    left: T,
    trial_end: &State<T>,
) -> (T, (State<T>, T)) {
    let (g0, _) = event_function(c, mode, event, y);
    let (g1, _) = event_function(c, mode, event, trial_end);
    // No sign change (the start is on the boundary already): switch at once.
    if g0 == T::zero() || (g0 > T::zero()) == (g1 > T::zero()) {
        return (T::zero(), (State::default(), T::zero()));
    }
    let tol = T::epsilon() * T::c(64.0) * left;
    let (mut lo, mut hi) = (T::zero(), left);
    let mut h = left * g0 / (g0 - g1);
    let mut sub = (State::default(), T::zero());
    for iteration in 0..MAX_LOCATE_ITERATIONS {
        sub = rk4_increment(c, mode, y, t, h);
        let end = y.plus(&sub.0);
        let (g, rate) = event_function(c, mode, event, &end);
        if g == T::zero() || iteration + 1 == MAX_LOCATE_ITERATIONS {
            break;
        }
        if (g > T::zero()) == (g0 > T::zero()) {
            lo = h;
        } else {
            hi = h;
        }
        let mut next = h - g / rate;
        if !(next >= lo && next <= hi) {
            next = (lo + hi) * T::c(0.5);
        }
        if (next - h).abs() <= tol {
            break;
        }
        h = next;
    }
    (h, sub)
}

/// The largest penetration inside a step whose penetration rate turns from
/// `rate0` > 0 to `rate1` <= 0: the maximum of the cubic Hermite interpolant
/// of (delta0, rate0) and (delta1, rate1) over the step `h` [s], found by two
/// Newton steps on its derivative from the linear zero of the rate. It is
/// O(h^4) accurate, where the largest step-end sample is only O(h^2). At the
/// peak delta_dot = 0, so the force there is k delta.
#[inline(always)]
pub fn hermite_peak<T: Real>(delta0: T, rate0: T, delta1: T, rate1: T, h: T) -> T {
    // p(u) = delta0 + a u + b u^2 + c u^3 on u in [0, 1]
    let a = h * rate0;
    let c = h * rate1 + a - T::c(2.0) * (delta1 - delta0);
    let b = (delta1 - delta0 - a) - c;
    let mut u = rate0 / (rate0 - rate1);
    for _ in 0..2 {
        let slope = a + u * (T::c(2.0) * b + T::c(3.0) * c * u);
        let curvature = T::c(2.0) * b + T::c(6.0) * c * u;
        if curvature < T::zero() {
            u = (u - slope / curvature).max(T::zero()).min(T::one());
        }
    }
    let inside = delta0 + u * (a + u * (b + u * c));
    inside.max(delta1)
}

/// One member advanced by the fixed-step RK4: state, mode, metrics, status.
#[derive(Clone, Copy, Debug)]
pub struct Rk4Member<T> {
    /// Constants in precision `T`.
    pub consts: MemberConsts<T>,
    /// The state after the last step.
    pub state: State<T>,
    /// Kahan compensation of each state component (see [`add_compensated`]).
    pub carry: State<T>,
    /// The mode in force.
    pub mode: Mode<T>,
    /// Whole base pitches gear 1 has turned (theta1 = (n pb + q)/Rb1).
    pub mesh_cycles: i64,
    /// Metrics so far.
    pub metrics: StepMetrics<T>,
    /// Ok, or diverged at a time.
    pub status: Status,
    /// Steps taken so far.
    pub step: u64,
}

impl<T: Real> Rk4Member<T> {
    /// A member at t = 0: S = 0, theta = 0, omegas from `params`, in the gap.
    pub fn new(params: &PairParams) -> Self {
        let consts = params.consts::<T>();
        let [w1, w2] = params.initial_omega_rad_s;
        let rb = params.mesh.base_radius_m;
        let state = State {
            s: T::zero(),
            v: T::c(rb[0] * w1 - rb[1] * w2),
            q: T::zero(),
            omega1: T::c(w1),
        };
        Rk4Member {
            consts,
            state,
            carry: State::default(),
            mode: Mode::gap(),
            mesh_cycles: 0,
            metrics: StepMetrics::default(),
            status: Status::Ok,
            step: 0,
        }
    }

    /// The observable row at the current state.
    pub fn observe(&self, dt_s: f64) -> TrajectoryPoint {
        TrajectoryPoint::observe(
            &self.consts,
            &self.mode,
            &self.state,
            self.mesh_cycles,
            self.step as f64 * dt_s,
        )
    }

    /// Takes step number `self.step` (from t = n dt to (n + 1) dt).
    /// `in_window`: the step is inside the metrics window.
    pub fn step(&mut self, dt: T, in_window: bool) {
        let c = &self.consts;
        let start = self.state;
        let mut t = T::c(self.step as f64) * dt;
        let mut left = dt;
        let mut events = 0;
        loop {
            let (increment, energy) = rk4_increment(c, &self.mode, &self.state, t, left);
            let trial_end = self.state.plus(&increment);
            let event = if events < MAX_EVENTS_PER_STEP {
                detect(c, &self.mode, &trial_end)
            } else {
                None
            };
            let Some(event) = event else {
                add_compensated(&mut self.state, &mut self.carry, &increment);
                if in_window {
                    self.metrics.dissipate(energy);
                    if events == 0 {
                        self.metrics.whole_step(self.mode.side);
                    } else {
                        self.metrics.partial_step(self.mode.side, left / dt);
                    }
                }
                break;
            };
            events += 1;
            let (h, (increment, energy)) =
                locate(c, &self.mode, &event, &self.state, t, left, &trial_end);
            add_compensated(&mut self.state, &mut self.carry, &increment);
            snap(c, &self.mode, &event, &mut self.state, &mut self.carry);
            if in_window {
                self.metrics.dissipate(energy);
                self.metrics.partial_step(self.mode.side, h / dt);
            }
            self.mode = match event {
                Event::Onset(side) => {
                    if in_window {
                        self.metrics.impact(side, self.state.v.abs());
                    }
                    c.onset(side, &self.state)
                }
                Event::Separation => Mode::gap(),
                Event::PairSwitch(_) => Mode {
                    pairs: 3 - self.mode.pairs,
                    ..self.mode
                },
            };
            if in_window {
                let contact = c.contact(&self.mode, &self.state);
                self.metrics.peak(contact.force, contact.penetration);
            }
            t = t + h;
            left = left - h;
        }
        // keep the mesh phase in [0, pb): whole pitches go to the counter
        let pb = c.zones.base_pitch;
        if self.state.q >= pb {
            self.state.q = self.state.q - pb;
            self.mesh_cycles += 1;
        } else if self.state.q < T::zero() {
            self.state.q = self.state.q + pb;
            self.mesh_cycles -= 1;
        }
        self.step += 1;
        let contact = c.contact(&self.mode, &self.state);
        if in_window {
            self.metrics.peak(contact.force, contact.penetration);
            self.metrics
                .sample_dte(T::c(0.5) * (start.s + self.state.s));
            if events == 0 && self.mode.side != Side::Gap {
                let sigma = self.mode.sigma();
                let rate0 = sigma * start.v;
                if rate0 > T::zero() && contact.penetration_rate <= T::zero() {
                    let delta0 = sigma * start.s - c.backlash;
                    let peak = hermite_peak(
                        delta0,
                        rate0,
                        contact.penetration,
                        contact.penetration_rate,
                        dt,
                    );
                    self.metrics.peak(contact.stiffness * peak, peak);
                }
            }
        }
        let s = &self.state;
        let finite = s.s.is_finite() && s.v.is_finite() && s.q.is_finite() && s.omega1.is_finite();
        if !finite || contact.penetration > c.max_penetration {
            self.status = Status::Diverged {
                time_s: self.step as f64 * dt.to_f64(),
            };
        }
    }

    /// Steps until `sim.steps` or divergence, handing trajectory samples to `sink`.
    pub fn run(&mut self, sim: &SimSettings, sink: &mut dyn FnMut(&TrajectoryPoint)) {
        let dt = T::c(sim.dt_s);
        if self.step == 0 {
            sink(&self.observe(sim.dt_s));
        }
        while self.step < sim.steps && self.status == Status::Ok {
            let in_window = self.step >= sim.record_from_step;
            self.step(dt, in_window);
            if sim.output_every_steps > 0
                && self.step % sim.output_every_steps == 0
                && self.status == Status::Ok
            {
                sink(&self.observe(sim.dt_s));
            }
        }
    }

    /// The metrics with the status.
    pub fn finish(&self) -> Metrics {
        Metrics {
            status: self.status,
            diverged_at_s: self.status.diverged_at_s(),
            ..self.metrics.finish()
        }
    }
}

/// Simulates one member with the fixed-step RK4 in precision `T`; B <= 0 is jammed.
pub fn run_rk4<T: Real>(
    params: &PairParams,
    sim: &SimSettings,
    sink: &mut dyn FnMut(&TrajectoryPoint),
) -> Metrics {
    if params.backlash_m.is_nan() || params.backlash_m <= 0.0 {
        return Metrics::jammed();
    }
    let mut member = Rk4Member::<T>::new(params);
    member.run(sim, sink);
    member.finish()
}
