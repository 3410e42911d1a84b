//! The adaptive, error-controlled `f64` reference integrator of one member
//! (MODEL.md §3-7, §10): the "truth" the fixed-step RK4 path and the GPU
//! kernel are checked against.
//!
//! # Method
//! - Dormand-Prince 5(4) with local extrapolation (the 5th-order solution is
//!   propagated), FSAL, Hairer's 4th-order continuous extension (dense
//!   output), a max-norm error estimate over the four state components
//!   (`atol_i + rtol max(|y0_i|, |y1_i|)` per component) and the standard
//!   step-size controller `h *= clamp(0.9 err^(-1/5), 0.2, 5)` (no growth
//!   right after a rejection).
//! - Each step integrates the FROZEN [`Mode`] (its formula extended across
//!   the boundary), so the right-hand side seen by a step is smooth.
//! - After an accepted step the mode's event functions are checked at the
//!   step end. All of them are linear in the state (g = a_s S + a_q q + c0),
//!   with rates along the flow a_s dS/dt + a_q Rb1 omega1:
//!   onset on flank sigma (in the gap) g = sigma S - B; separation (in
//!   contact) g = B - sigma S; pair switch (in contact, mesh "alternating")
//!   g = +-(q - q_b) with q_b = `zones.nearest_boundary(q_end, sigma)`.
//!   An event is pending when g > 0 at the step end, or (a graze) when g has
//!   an interior maximum inside the step (its rate changes sign from + to -)
//!   at which g > 0: the maximum is found on the dense output and confirmed
//!   by an explicit step to it. For the pair switch, a sign change of omega1
//!   inside the step plays that role.
//! - The earliest pending event is located on the dense output (Illinois
//!   regula falsi), then refined by a bracketed Newton iteration on the
//!   length of an explicit DP step from the step start (so the state at the
//!   event is as accurate as a step) until the step length stops changing
//!   (relative 4 eps). The event coordinate is then snapped onto the
//!   boundary (S = sigma B, or q = q_b), the mode switched, and the
//!   integration restarted there with a fresh derivative (no FSAL) and a
//!   step no longer than the first trial step.
//! - Zero-length loops: an event located at the step start (its function is
//!   already >= 0 there) counts as zero-length. After
//!   [`MAX_ZERO_LENGTH_EVENTS`] in a row, the next accepted step is taken
//!   without locating and the mode is set from the state at its end
//!   ([`AdaptiveStats::forced_mode_changes`]; never seen in the tests).
//! - The window start t_record and the end are forced step boundaries.
//!
//! # Metrics (MODEL.md §10), exact in time
//! - Quadratures over each step (or piece of a step up to an event) use the
//!   5th-order weights on the stage values: ∫(S - S0) dt, ∫(S - S0)^2 dt
//!   (S0: S at the piece's start) and ∫ dissipation dt. They do not enter
//!   the error control. Pieces are merged with Chan's pairwise update of
//!   mean and sum of squared deviations (weights = durations, compensated
//!   sums), so dte_rms_m does not suffer the cancellation of
//!   ∫S^2 - (∫S)^2 when the mean is far from zero (a loaded flank).
//! - Side fractions: exact durations of the pieces in each side, divided by
//!   their sum (the window length up to round-off), so they sum to 1.
//! - max_force_n, max_penetration_m: maxima over every piece's start and
//!   end (step ends and event points) and, inside a contact piece, at the
//!   interior maximum of delta (where sigma dS/dt changes sign from + to -)
//!   and of P (where dP/dt = k [delta_dot (1 + lambda delta_dot) +
//!   lambda delta delta_ddot] does), each located on the dense output and
//!   evaluated by an explicit DP step from the piece start.
//! - An onset is counted (and its V_i = |dS/dt| enters
//!   max_impact_velocity_m_s) when its time is >= t_record.
//!
//! # Trajectory
//! Samples at t = k output_interval (k = 0, 1, ... while k output_every_steps
//! <= steps, so t = duration is included when it is a whole number of
//! intervals) from the dense output of the piece that contains them, with
//! the mode in force then; a sample that falls exactly on an event gets the
//! state and mode after it. `output_every_steps = 0` gives the t = 0 sample
//! only. A diverged run stops sampling at the divergence.
//!
//! # Status
//! Diverged { time_s } at the first step end or event point with a
//! non-finite value or delta > ha m; also when the step size collapses
//! below 16 eps max(t, h0) or the step budget `max_steps` runs out (the
//! reference cannot vouch for the rest; [`AdaptiveStats`] says which).
//! The metrics then cover the window up to that time.

use super::{SimSettings, TrajectoryPoint};
use crate::metrics::{Metrics, Status};
use crate::model::{MemberConsts, MeshStiffnessMode, Mode, PairParams, Side, State};
use std::cell::OnceCell;
use std::f64::consts::PI;

/// Zero-length events in a row after which one step is taken without locating.
pub const MAX_ZERO_LENGTH_EVENTS: u32 = 8;
/// Most Newton iterations when refining one event.
const MAX_LOCATE_ITERATIONS: u32 = 12;
/// Most iterations of the dense-output root finder.
const MAX_ROOT_ITERATIONS: u32 = 200;

/// Tolerances and limits of [`run_adaptive`].
///
/// The defaults are chosen for near-round-off accuracy on the paper's pair
/// (B = 50 um, penetrations 1e-9..1e-5 m, |dS/dt| up to ~10 m/s, omega1 up to
/// ~500 rad/s). With local extrapolation the global error grows by about
/// rtol per contact (|dS/dt| loses ~1.2 rtol relative per elastic impact),
/// so rtol = 5e-14 keeps the energy of case 1 without damping to ~2e-11
/// over 20 ms (160 impacts). Below ~3e-14 the metrics stop converging
/// (round-off: rtol |dS/dt| is then ~100 ulp), so tighter buys nothing.
/// atol: 1e-18 m for S (in contact S ~ B, so rtol already bounds S to
/// ~2.5e-18 m; the atol matters only near S = 0 in the gap), 1e-14 m/s for
/// dS/dt (~50 ulp of 1 m/s: slow phases), 1e-15 m for the mesh phase (q is
/// wrapped to [0, pb), so rtol alone would vanish at q = 0; q feeds only the
/// pair-switch times), 1e-12 rad/s for omega1 (a run from rest).
/// The paper's three cases over 20 ms take 2-50 ms each in the test profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveOptions {
    /// Relative tolerance [-], all components.
    pub rtol: f64,
    /// Absolute tolerance on S \[m\].
    pub atol_s_m: f64,
    /// Absolute tolerance on dS/dt [m/s].
    pub atol_v_m_s: f64,
    /// Absolute tolerance on the mesh phase q \[m\].
    pub atol_q_m: f64,
    /// Absolute tolerance on omega1 [rad/s].
    pub atol_omega_rad_s: f64,
    /// Most step attempts (accepted + rejected) before giving up (reported
    /// as diverged, with [`AdaptiveStats::step_limit_reached`]).
    pub max_steps: u64,
    /// Largest step \[s\]; 0 = automatic: the contact half period
    /// pi / omega_c(k_max) (about 12 us for the paper's pair), which keeps
    /// free-flight steps (exact for polynomial motion, so the controller
    /// would grow them without bound) short enough that a step holds at most
    /// one extremum of S, which the graze check relies on.
    pub max_step_s: f64,
}

impl Default for AdaptiveOptions {
    fn default() -> Self {
        AdaptiveOptions {
            rtol: 5e-14,
            atol_s_m: 1e-18,
            atol_v_m_s: 1e-14,
            atol_q_m: 1e-15,
            atol_omega_rad_s: 1e-12,
            max_steps: 100_000_000,
            max_step_s: 0.0,
        }
    }
}

/// Work done by one run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct AdaptiveStats {
    /// Accepted DP steps (a step cut short by an event counts once).
    pub accepted: u64,
    /// Rejected DP steps.
    pub rejected: u64,
    /// Located events (onsets, separations, pair switches).
    pub events: u64,
    /// Of these, located at the start of their step.
    pub zero_length_events: u64,
    /// Mode changes taken without locating (zero-length loop guard).
    pub forced_mode_changes: u64,
    /// Extra explicit DP steps for event refinement, graze checks and peaks.
    pub sub_steps: u64,
    /// The run stopped because `max_steps` ran out.
    pub step_limit_reached: bool,
    /// The run stopped because the step size collapsed.
    pub step_size_underflow: bool,
}

/// What happened at an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// Contact onset on this flank (from the gap).
    Onset(Side),
    /// Separation from this flank (into the gap).
    Separation(Side),
    /// The number of pairs in contact changed, to `pairs`.
    PairSwitch {
        /// Pairs after the switch.
        pairs: u32,
    },
}

/// One located event, after the snap onto the boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EventRecord {
    /// Time \[s\].
    pub t_s: f64,
    /// Which event.
    pub kind: EventKind,
    /// V_i = |dS/dt| at an onset (before the V_min floor) [m/s]; 0 otherwise.
    pub impact_velocity_m_s: f64,
    /// The state at the event (snapped, mesh phase wrapped to [0, pb)).
    pub state: State<f64>,
    /// Whole base pitches of gear 1 at the event.
    pub mesh_cycles: i64,
    /// The mode before the event.
    pub mode_before: Mode<f64>,
    /// The mode after it.
    pub mode_after: Mode<f64>,
    /// Whether the event lies in the metrics window (t >= t_record).
    pub in_window: bool,
}

/// Everything one adaptive run produces besides the trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveRun {
    /// The section-10 metrics and the status.
    pub metrics: Metrics,
    /// Work counters.
    pub stats: AdaptiveStats,
    /// Time reached \[s\] (the duration unless diverged).
    pub time_s: f64,
    /// State there (mesh phase wrapped to [0, pb)).
    pub state: State<f64>,
    /// Mode in force there.
    pub mode: Mode<f64>,
    /// Whole base pitches of gear 1 there.
    pub mesh_cycles: i64,
}

/// Simulates one member with the adaptive reference integrator and returns
/// its metrics; trajectory samples go to `sink`. B <= 0 is jammed (no
/// trajectory).
pub fn run_adaptive(
    params: &PairParams,
    sim: &SimSettings,
    opts: &AdaptiveOptions,
    sink: &mut dyn FnMut(&TrajectoryPoint),
) -> Metrics {
    run_adaptive_detailed(params, sim, opts, sink, &mut |_| {}).metrics
}

/// [`run_adaptive`] with the work counters, the final state and every
/// located event (handed to `on_event` as it happens).
pub fn run_adaptive_detailed(
    params: &PairParams,
    sim: &SimSettings,
    opts: &AdaptiveOptions,
    sink: &mut dyn FnMut(&TrajectoryPoint),
    on_event: &mut dyn FnMut(&EventRecord),
) -> AdaptiveRun {
    let simulable = params.backlash_m > 0.0; // false for NaN too
    if !simulable {
        return AdaptiveRun {
            metrics: Metrics::jammed(),
            stats: AdaptiveStats::default(),
            time_s: 0.0,
            state: State::default(),
            mode: Mode::gap(),
            mesh_cycles: 0,
        };
    }
    let mut run = Integrator::new(params, sim, opts, sink, on_event);
    run.run();
    run.finish()
}

// ---------------------------------------------------------------------------
// Dormand-Prince 5(4)

type Vec4 = [f64; 4];

const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// 5th-order weights (= the last row of A; stage 7 is the FSAL stage).
const B5: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];
/// 5th- minus 4th-order weights (error estimate).
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];
/// Hairer's dense-output coefficients (DOPRI5 `contd5`).
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

fn to_state(y: &Vec4) -> State<f64> {
    State {
        s: y[0],
        v: y[1],
        q: y[2],
        omega1: y[3],
    }
}

/// Right-hand side and dissipation power at one point.
#[derive(Clone, Copy, Debug)]
struct Eval {
    k: Vec4,
    diss: f64,
}

fn eval(c: &MemberConsts<f64>, mode: &Mode<f64>, t: f64, y: &Vec4) -> Eval {
    let d = c.derivative(mode, &to_state(y), c.torque[0].at(t), c.torque[1].at(t));
    Eval {
        k: [d.ds, d.dv, d.dq, d.domega1],
        diss: d.dissipation,
    }
}

/// Per-component tolerances.
#[derive(Clone, Copy, Debug)]
struct Tol {
    atol: Vec4,
    rtol: f64,
}

/// One DP step (or the piece of one up to an event).
#[derive(Clone, Copy, Debug)]
struct DpStep {
    t0: f64,
    h: f64,
    y0: Vec4,
    y1: Vec4,
    k: [Vec4; 7],
    diss0: f64,
    diss1: f64,
    /// Scaled max-norm error estimate.
    err: f64,
    /// ∫(S - S0) dt, ∫(S - S0)^2 dt, ∫ dissipation dt over the step.
    quad: [f64; 3],
}

impl DpStep {
    fn start(&self) -> Eval {
        Eval {
            k: self.k[0],
            diss: self.diss0,
        }
    }

    fn end(&self) -> Eval {
        Eval {
            k: self.k[6],
            diss: self.diss1,
        }
    }

    /// The step of length zero.
    fn empty(t0: f64, y0: &Vec4, f0: &Eval) -> Self {
        DpStep {
            t0,
            h: 0.0,
            y0: *y0,
            y1: *y0,
            k: [f0.k; 7],
            diss0: f0.diss,
            diss1: f0.diss,
            err: 0.0,
            quad: [0.0; 3],
        }
    }
}

#[allow(clippy::needless_range_loop)]
fn dp_step(
    c: &MemberConsts<f64>,
    mode: &Mode<f64>,
    t0: f64,
    y0: &Vec4,
    f0: &Eval,
    h: f64,
    tol: &Tol,
) -> DpStep {
    let mut k = [[0.0; 4]; 7];
    let mut diss = [0.0; 7];
    let mut s_stage = [0.0; 7];
    k[0] = f0.k;
    diss[0] = f0.diss;
    s_stage[0] = y0[0];
    let mut y1 = *y0;
    for i in 1..7 {
        let mut yi = *y0;
        for m in 0..4 {
            let mut sum = 0.0;
            for j in 0..i {
                sum += A[i][j] * k[j][m];
            }
            yi[m] += h * sum;
        }
        let e = eval(c, mode, t0 + C[i] * h, &yi);
        k[i] = e.k;
        diss[i] = e.diss;
        s_stage[i] = yi[0];
        if i == 6 {
            y1 = yi;
        }
    }
    let mut err: f64 = 0.0;
    for m in 0..4 {
        let mut sum = 0.0;
        for i in 0..7 {
            sum += E[i] * k[i][m];
        }
        let scale = tol.atol[m] + tol.rtol * y0[m].abs().max(y1[m].abs());
        let ratio = (h * sum).abs() / scale;
        // NaN propagates into the estimate (and rejects the step)
        err = if ratio.is_nan() {
            f64::NAN
        } else {
            err.max(ratio)
        };
        if err.is_nan() {
            break;
        }
    }
    let mut quad = [0.0; 3];
    for i in 0..6 {
        let ds = s_stage[i] - y0[0];
        quad[0] += B5[i] * ds;
        quad[1] += B5[i] * ds * ds;
        quad[2] += B5[i] * diss[i];
    }
    DpStep {
        t0,
        h,
        y0: *y0,
        y1,
        k,
        diss0: diss[0],
        diss1: diss[6],
        err,
        quad: quad.map(|x| x * h),
    }
}

/// Hairer's 4th-order continuous extension of one step, built on first use.
struct Dense<'a> {
    st: &'a DpStep,
    r: OnceCell<[Vec4; 5]>,
}

impl<'a> Dense<'a> {
    fn new(st: &'a DpStep) -> Self {
        Dense {
            st,
            r: OnceCell::new(),
        }
    }

    #[allow(clippy::needless_range_loop)]
    fn coefficients(st: &DpStep) -> [Vec4; 5] {
        let mut r = [[0.0; 4]; 5];
        for m in 0..4 {
            let ydiff = st.y1[m] - st.y0[m];
            let bspl = st.h * st.k[0][m] - ydiff;
            let mut d = 0.0;
            for i in 0..7 {
                d += D[i] * st.k[i][m];
            }
            r[0][m] = st.y0[m];
            r[1][m] = ydiff;
            r[2][m] = bspl;
            r[3][m] = ydiff - st.h * st.k[6][m] - bspl;
            r[4][m] = st.h * d;
        }
        r
    }

    /// The state at t0 + theta h, theta in [0, 1].
    fn at(&self, theta: f64) -> Vec4 {
        let t1 = 1.0 - theta;
        let r = self.r.get_or_init(|| Self::coefficients(self.st));
        std::array::from_fn(|m| {
            r[0][m] + theta * (r[1][m] + t1 * (r[2][m] + theta * (r[3][m] + t1 * r[4][m])))
        })
    }
}

/// A root of `f` in [a, b] where f(a), f(b) have opposite signs (neither
/// zero): Illinois regula falsi, to round-off in the argument.
fn illinois(
    mut f: impl FnMut(f64) -> f64,
    mut a: f64,
    mut fa: f64,
    mut b: f64,
    mut fb: f64,
) -> f64 {
    let mut side = 0;
    for _ in 0..MAX_ROOT_ITERATIONS {
        let mut x = (a * fb - b * fa) / (fb - fa);
        if !(x > a && x < b) {
            x = 0.5 * (a + b);
            if !(x > a && x < b) {
                break;
            }
        }
        let fx = f(x);
        if fx == 0.0 {
            return x;
        }
        if (fx > 0.0) == (fb > 0.0) {
            b = x;
            fb = fx;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        } else {
            a = x;
            fa = fx;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        }
        if b - a <= 4.0 * f64::EPSILON * b.abs().max(a.abs()) {
            break;
        }
    }
    if fa.abs() < fb.abs() {
        a
    } else {
        b
    }
}

// ---------------------------------------------------------------------------
// Events

/// A linear event function g = a_s S + a_q q + c0 (event when it turns > 0).
#[derive(Clone, Copy, Debug)]
struct Lin {
    a_s: f64,
    a_q: f64,
    c0: f64,
}

impl Lin {
    fn g(&self, y: &Vec4) -> f64 {
        if self.a_q == 0.0 {
            self.a_s * y[0] + self.c0
        } else {
            self.a_q * y[2] + self.c0
        }
    }

    /// dg/dt along the flow.
    fn rate(&self, rb1: f64, y: &Vec4) -> f64 {
        self.a_s * y[1] + self.a_q * rb1 * y[3]
    }
}

#[derive(Clone, Copy, Debug)]
enum Pending {
    Onset(Side),
    Separation,
    PairSwitch { q_b: f64 },
}

#[derive(Clone, Copy, Debug)]
struct Candidate {
    pending: Pending,
    lin: Lin,
    /// Estimated root (dense output), as a fraction of the step.
    theta_root: f64,
    /// Fraction of the step where g > 0 is confirmed by an explicit step.
    theta_hi: f64,
}

fn earliest(best: &mut Option<Candidate>, cand: Candidate) {
    if best.is_none_or(|b| cand.theta_root < b.theta_root) {
        *best = Some(cand);
    }
}

// ---------------------------------------------------------------------------
// Metrics

/// Neumaier-compensated sum.
#[derive(Clone, Copy, Debug, Default)]
struct Sum {
    sum: f64,
    carry: f64,
}

impl Sum {
    fn add(&mut self, x: f64) {
        let t = self.sum + x;
        if self.sum.abs() >= x.abs() {
            self.carry += (self.sum - t) + x;
        } else {
            self.carry += (x - t) + self.sum;
        }
        self.sum = t;
    }

    fn value(&self) -> f64 {
        self.sum + self.carry
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct Acc {
    impacts: [u64; 2],
    max_impact_velocity: f64,
    max_force: f64,
    max_penetration: f64,
    /// Time in [back, gap, drive] [s].
    side_time: [Sum; 3],
    /// Reference S (at the window start) [m].
    s_ref: f64,
    /// Window time merged so far [s].
    weight: Sum,
    /// ∫(S - s_ref) dt [m s].
    first: Sum,
    /// ∫(S - mean)^2 dt [m^2 s] (Chan's merge).
    m2: Sum,
    dissipated: Sum,
}

impl Acc {
    fn peak(&mut self, force: f64, penetration: f64) {
        self.max_force = self.max_force.max(force);
        self.max_penetration = self.max_penetration.max(penetration);
    }

    /// Merges a piece of duration `h` on `side` starting at S = `s0`.
    fn piece(&mut self, side: Side, st: &DpStep) {
        let h = st.h;
        self.side_time[(side.sigma() + 1) as usize].add(h);
        self.dissipated.add(st.quad[2]);
        if h <= 0.0 {
            return;
        }
        let w_a = self.weight.value();
        let offset = st.y0[0] - self.s_ref;
        let mean_b = offset + st.quad[0] / h;
        let m2_b = st.quad[1] - st.quad[0] * st.quad[0] / h;
        if w_a > 0.0 {
            let mean_a = self.first.value() / w_a;
            let d = mean_b - mean_a;
            self.m2.add(m2_b + d * d * (w_a * h / (w_a + h)));
        } else {
            self.m2.add(m2_b);
        }
        self.first.add(offset * h);
        self.first.add(st.quad[0]);
        self.weight.add(h);
    }

    fn finish(&self, status: Status) -> Metrics {
        let time = self.side_time.map(|s| s.value());
        let total = time[0] + time[1] + time[2];
        let share = |i: usize| if total > 0.0 { time[i] / total } else { 0.0 };
        let w = self.weight.value();
        let (mean, rms) = if w > 0.0 {
            (
                self.s_ref + self.first.value() / w,
                (self.m2.value() / w).max(0.0).sqrt(),
            )
        } else {
            (0.0, 0.0)
        };
        Metrics {
            impacts_drive: self.impacts[0],
            impacts_back: self.impacts[1],
            max_impact_velocity_m_s: self.max_impact_velocity,
            max_force_n: self.max_force,
            max_penetration_m: self.max_penetration,
            drive_contact_fraction: share(2),
            back_contact_fraction: share(0),
            separated_fraction: share(1),
            dte_mean_m: mean,
            dte_rms_m: rms,
            dissipated_energy_j: self.dissipated.value(),
            status,
            diverged_at_s: status.diverged_at_s(),
        }
    }
}

// ---------------------------------------------------------------------------
// The integrator

struct Integrator<'a> {
    c: MemberConsts<f64>,
    tol: Tol,
    max_steps: u64,
    h_first: f64,
    h_max: f64,
    t_end: f64,
    t_rec: f64,
    sink: &'a mut dyn FnMut(&TrajectoryPoint),
    on_event: &'a mut dyn FnMut(&EventRecord),
    // output
    sample: u64,
    every: u64,
    steps: u64,
    dt: f64,
    // state
    t: f64,
    y: Vec4,
    f: Eval,
    mode: Mode<f64>,
    cycles: i64,
    in_window: bool,
    zero_streak: u32,
    acc: Acc,
    stats: AdaptiveStats,
    status: Status,
}

impl<'a> Integrator<'a> {
    fn new(
        params: &PairParams,
        sim: &SimSettings,
        opts: &AdaptiveOptions,
        sink: &'a mut dyn FnMut(&TrajectoryPoint),
        on_event: &'a mut dyn FnMut(&EventRecord),
    ) -> Self {
        let c = params.consts::<f64>();
        let half_period = PI / params.contact_angular_frequency(params.max_mesh_stiffness_n_m());
        let mut h_first = 0.05 * half_period;
        if sim.dt_s > 0.0 && sim.dt_s < h_first {
            h_first = sim.dt_s;
        }
        let h_max = if opts.max_step_s > 0.0 {
            opts.max_step_s
        } else {
            half_period
        };
        let [w1, w2] = params.initial_omega_rad_s;
        let rb = params.mesh.base_radius_m;
        let y = [0.0, rb[0] * w1 - rb[1] * w2, 0.0, w1];
        let mode = Mode::gap();
        let t_end = sim.duration_s();
        let t_rec = sim.record_from_s().clamp(0.0, t_end.max(0.0));
        let f = eval(&c, &mode, 0.0, &y);
        Integrator {
            c,
            tol: Tol {
                atol: [
                    opts.atol_s_m,
                    opts.atol_v_m_s,
                    opts.atol_q_m,
                    opts.atol_omega_rad_s,
                ],
                rtol: opts.rtol,
            },
            max_steps: opts.max_steps,
            h_first,
            h_max,
            t_end,
            t_rec,
            sink,
            on_event,
            sample: 0,
            every: sim.output_every_steps,
            steps: sim.steps,
            dt: sim.dt_s,
            t: 0.0,
            y,
            f,
            mode,
            cycles: 0,
            in_window: t_rec <= 0.0,
            zero_streak: 0,
            acc: Acc::default(),
            stats: AdaptiveStats::default(),
            status: Status::Ok,
        }
    }

    /// Time of the next trajectory sample, if any is left.
    fn next_sample_time(&self) -> Option<f64> {
        if self.every == 0 {
            return (self.sample == 0).then_some(0.0);
        }
        let step = self.sample.checked_mul(self.every)?;
        (step <= self.steps).then_some(step as f64 * self.dt)
    }

    fn emit(&mut self, mode: &Mode<f64>, y: &Vec4, t: f64) {
        let point = TrajectoryPoint::observe(&self.c, mode, &to_state(y), self.cycles, t);
        (self.sink)(&point);
        self.sample += 1;
    }

    fn sub_step(&mut self, mode: &Mode<f64>, st: &DpStep, h: f64) -> DpStep {
        self.stats.sub_steps += 1;
        dp_step(&self.c, mode, st.t0, &st.y0, &st.start(), h, &self.tol)
    }

    fn diverged_at(&self, mode: &Mode<f64>, y: &Vec4) -> bool {
        !y.iter().all(|x| x.is_finite())
            || self.c.contact(mode, &to_state(y)).penetration > self.c.max_penetration
    }

    fn wrap(&mut self) {
        let pb = self.c.zones.base_pitch;
        if !self.y[2].is_finite() {
            return;
        }
        while self.y[2] >= pb {
            self.y[2] -= pb;
            self.cycles += 1;
        }
        while self.y[2] < 0.0 {
            self.y[2] += pb;
            self.cycles -= 1;
        }
    }

    fn run(&mut self) {
        if !self.f.k.iter().all(|x| x.is_finite()) {
            self.status = Status::Diverged { time_s: 0.0 };
            return;
        }
        let mut h = self.h_first;
        let mut after_reject = false;
        let mut attempts: u64 = 0;
        while self.status == Status::Ok {
            // land exactly on the forced boundaries
            let close = |a: f64, b: f64| (b - a) <= 4.0 * f64::EPSILON * b.abs();
            if !self.in_window && close(self.t, self.t_rec) {
                self.t = self.t_rec;
                self.in_window = true;
            }
            if self.in_window && self.acc.weight.value() == 0.0 {
                self.acc.s_ref = self.y[0];
            }
            if self.t >= self.t_end || close(self.t, self.t_end) {
                self.t = self.t.max(self.t_end);
                break;
            }
            if attempts >= self.max_steps {
                self.stats.step_limit_reached = true;
                self.status = Status::Diverged { time_s: self.t };
                break;
            }
            let boundary = if self.in_window {
                self.t_end
            } else {
                self.t_rec
            };
            // the nominal step, not one cut short by a boundary, must stay resolvable
            let resolvable = h >= 16.0 * f64::EPSILON * self.t.abs().max(self.h_first);
            let mut h_try = h.min(self.h_max);
            let to_boundary = self.t + 1.01 * h_try >= boundary;
            if to_boundary {
                h_try = boundary - self.t;
            }
            if !resolvable {
                self.stats.step_size_underflow = true;
                self.status = Status::Diverged { time_s: self.t };
                break;
            }
            let mode = self.mode;
            let st = dp_step(&self.c, &mode, self.t, &self.y, &self.f, h_try, &self.tol);
            attempts += 1;
            let acceptable = st.err <= 1.0; // false for NaN
            if !acceptable {
                self.stats.rejected += 1;
                let fac = if st.err.is_finite() {
                    (0.9 * st.err.powf(-0.2)).clamp(0.2, 0.9)
                } else {
                    0.2
                };
                h = h_try * fac;
                after_reject = true;
                continue;
            }
            self.stats.accepted += 1;
            let mut fac = if st.err == 0.0 {
                5.0
            } else {
                (0.9 * st.err.powf(-0.2)).clamp(0.2, 5.0)
            };
            if after_reject {
                fac = fac.min(1.0);
            }
            after_reject = false;
            let h_next = if to_boundary {
                h.max(h_try * fac)
            } else {
                h_try * fac
            };

            let forced = self.zero_streak >= MAX_ZERO_LENGTH_EVENTS;
            let cand = if forced {
                None
            } else {
                self.detect(&mode, &st)
            };
            if let Some(cand) = cand {
                let piece = self.locate(&mode, &st, &cand);
                let t_e = self.t + piece.h;
                self.commit(&mode, &piece, t_e);
                if self.status != Status::Ok {
                    break;
                }
                self.apply(&mode, &cand, &piece, t_e);
                h = h_next.min(self.h_first);
            } else {
                let t1 = if to_boundary {
                    boundary
                } else {
                    self.t + h_try
                };
                self.commit(&mode, &st, t1);
                if self.status != Status::Ok {
                    break;
                }
                self.t = t1;
                self.y = st.y1;
                self.f = st.end();
                self.wrap();
                if forced {
                    self.force_mode();
                }
                if !self.in_window && self.t >= self.t_rec {
                    self.in_window = true;
                }
                h = h_next;
            }
        }
        if self.status == Status::Ok {
            // only the sample at t = duration can be left
            let (mode, y) = (self.mode, self.y);
            while let Some(ts) = self.next_sample_time() {
                self.emit(&mode, &y, ts);
            }
        }
    }

    /// The earliest event that separates `mode` from where `st` ended.
    fn detect(&mut self, mode: &Mode<f64>, st: &DpStep) -> Option<Candidate> {
        let c = self.c;
        let dense = Dense::new(st);
        let mut best = None;
        match mode.side {
            Side::Gap => {
                for side in [Side::Drive, Side::Back] {
                    let lin = Lin {
                        a_s: side.sigma() as f64,
                        a_q: 0.0,
                        c0: -c.backlash,
                    };
                    if let Some((root, hi)) = self.crossing(mode, st, &dense, &lin) {
                        earliest(
                            &mut best,
                            Candidate {
                                pending: Pending::Onset(side),
                                lin,
                                theta_root: root,
                                theta_hi: hi,
                            },
                        );
                    }
                }
            }
            _ => {
                let sigma = mode.sigma();
                let lin = Lin {
                    a_s: -sigma,
                    a_q: 0.0,
                    c0: c.backlash,
                };
                if let Some((root, hi)) = self.crossing(mode, st, &dense, &lin) {
                    earliest(
                        &mut best,
                        Candidate {
                            pending: Pending::Separation,
                            lin,
                            theta_root: root,
                            theta_hi: hi,
                        },
                    );
                }
                if c.zones.mode == MeshStiffnessMode::Alternating {
                    if let Some(cand) = self.pair_switch(mode, st, &dense) {
                        earliest(&mut best, cand);
                    }
                }
            }
        }
        best
    }

    /// Whether g = `lin` turns > 0 within `st`: (estimated root, confirmed
    /// upper bracket) as fractions of the step.
    fn crossing(
        &mut self,
        mode: &Mode<f64>,
        st: &DpStep,
        dense: &Dense,
        lin: &Lin,
    ) -> Option<(f64, f64)> {
        let g0 = lin.g(&st.y0);
        let g1 = lin.g(&st.y1);
        if g1 > 0.0 {
            if g0 >= 0.0 {
                return Some((0.0, 1.0));
            }
            let root = illinois(|th| lin.g(&dense.at(th)), 0.0, g0, 1.0, g1);
            return Some((root, 1.0));
        }
        // a graze: g has a maximum inside the step
        let rb1 = self.c.rb1;
        let (r0, r1) = (lin.rate(rb1, &st.y0), lin.rate(rb1, &st.y1));
        if !(g0 < 0.0 && r0 > 0.0 && r1 < 0.0) {
            return None;
        }
        let th_max = illinois(|th| lin.rate(rb1, &dense.at(th)), 0.0, r0, 1.0, r1);
        let g_max = lin.g(&dense.at(th_max));
        if g_max.is_nan() || g_max <= 0.0 {
            return None;
        }
        let sub = self.sub_step(mode, st, th_max * st.h);
        let confirmed = lin.g(&sub.y1) > 0.0;
        if !confirmed {
            return None;
        }
        let root = illinois(|th| lin.g(&dense.at(th)), 0.0, g0, th_max, g_max);
        Some((root, th_max))
    }

    /// A pair switch within `st` (contact, mesh "alternating").
    fn pair_switch(&mut self, mode: &Mode<f64>, st: &DpStep, dense: &Dense) -> Option<Candidate> {
        let zones = self.c.zones;
        let sigma = mode.sigma();
        let (probe, theta_hi) = if zones.pairs(st.y1[2], sigma) != mode.pairs {
            (st.y1, 1.0)
        } else if st.y0[3] * st.y1[3] < 0.0 {
            // omega1 reverses inside the step: q has an extremum there
            let th = illinois(|th| dense.at(th)[3], 0.0, st.y0[3], 1.0, st.y1[3]);
            let y = dense.at(th);
            if zones.pairs(y[2], sigma) == mode.pairs {
                return None;
            }
            let sub = self.sub_step(mode, st, th * st.h);
            if zones.pairs(sub.y1[2], sigma) == mode.pairs {
                return None;
            }
            (sub.y1, th)
        } else {
            return None;
        };
        let q_b = zones.nearest_boundary(probe[2], sigma);
        let sb = if probe[2] > q_b {
            1.0
        } else if probe[2] < q_b {
            -1.0
        } else if probe[2] >= st.y0[2] {
            1.0
        } else {
            -1.0
        };
        let lin = Lin {
            a_s: 0.0,
            a_q: sb,
            c0: -sb * q_b,
        };
        let g0 = lin.g(&st.y0);
        let g_hi = lin.g(&dense.at(theta_hi));
        let theta_root = if g0 >= 0.0 {
            0.0
        } else if g_hi > 0.0 {
            illinois(|th| lin.g(&dense.at(th)), 0.0, g0, theta_hi, g_hi)
        } else {
            theta_hi
        };
        Some(Candidate {
            pending: Pending::PairSwitch { q_b },
            lin,
            theta_root,
            theta_hi,
        })
    }

    /// The explicit DP piece from the step start to the event: a bracketed
    /// Newton iteration on its length, started from the dense-output root.
    fn locate(&mut self, mode: &Mode<f64>, st: &DpStep, cand: &Candidate) -> DpStep {
        let lin = cand.lin;
        let rb1 = self.c.rb1;
        if lin.g(&st.y0) >= 0.0 || cand.theta_root <= 0.0 {
            return DpStep::empty(st.t0, &st.y0, &st.start());
        }
        let (mut lo, mut hi) = (0.0, cand.theta_hi * st.h);
        let mut h = cand.theta_root * st.h;
        if !(h > lo && h < hi) {
            h = 0.5 * (lo + hi);
        }
        let mut piece = None;
        for _ in 0..MAX_LOCATE_ITERATIONS {
            let sub = if h == st.h {
                *st
            } else {
                self.sub_step(mode, st, h)
            };
            let g = lin.g(&sub.y1);
            let rate = lin.rate(rb1, &sub.y1);
            if g > 0.0 {
                hi = h;
            } else {
                lo = h;
            }
            let mut next = h - g / rate;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let done = g == 0.0 || (next - h).abs() <= 4.0 * f64::EPSILON * h;
            piece = Some(sub);
            if done {
                break;
            }
            h = next;
        }
        piece.expect("at least one iteration")
    }

    /// Books the piece `st` of the current mode, ending at time `t1`:
    /// trajectory samples in [t0, t1), metrics, divergence check at its end.
    fn commit(&mut self, mode: &Mode<f64>, st: &DpStep, t1: f64) {
        let dense = Dense::new(st);
        if st.h > 0.0 {
            while let Some(ts) = self.next_sample_time() {
                if ts >= t1 {
                    break;
                }
                let y = if ts <= st.t0 {
                    st.y0
                } else {
                    dense.at(((ts - st.t0) / st.h).min(1.0))
                };
                self.emit(mode, &y, ts);
            }
        }
        if self.in_window {
            self.acc.piece(mode.side, st);
            for y in [&st.y0, &st.y1] {
                let ct = self.c.contact(mode, &to_state(y));
                self.acc.peak(ct.force, ct.penetration);
            }
            if mode.side != Side::Gap && st.h > 0.0 {
                self.interior_peaks(mode, st, &dense);
            }
        }
        if self.diverged_at(mode, &st.y1) {
            self.status = Status::Diverged { time_s: t1 };
        }
    }

    /// Maxima of delta and P inside a contact piece.
    fn interior_peaks(&mut self, mode: &Mode<f64>, st: &DpStep, dense: &Dense) {
        let c = self.c;
        let sigma = mode.sigma();
        let lambda = mode.lambda;
        let peak_at = |this: &mut Self, th: f64| {
            let sub = this.sub_step(mode, st, th * st.h);
            let ct = c.contact(mode, &to_state(&sub.y1));
            this.acc.peak(ct.force, ct.penetration);
        };
        // delta: its rate sigma dS/dt turns from + to -
        let (r0, r1) = (sigma * st.y0[1], sigma * st.y1[1]);
        if r0 > 0.0 && r1 < 0.0 {
            let th = illinois(|th| sigma * dense.at(th)[1], 0.0, r0, 1.0, r1);
            peak_at(self, th);
        }
        // P = k delta (1 + lambda delta_dot): dP/dt / k
        if lambda != 0.0 {
            let p_rate = |y: &Vec4, acc: f64| {
                let delta = sigma * y[0] - c.backlash;
                let rate = sigma * y[1];
                rate * (1.0 + lambda * rate) + lambda * delta * sigma * acc
            };
            let (p0, p1) = (p_rate(&st.y0, st.k[0][1]), p_rate(&st.y1, st.k[6][1]));
            if p0 > 0.0 && p1 < 0.0 {
                let th = illinois(
                    |th| {
                        let y = dense.at(th);
                        let e = eval(&c, mode, st.t0 + th * st.h, &y);
                        p_rate(&y, e.k[1])
                    },
                    0.0,
                    p0,
                    1.0,
                    p1,
                );
                peak_at(self, th);
            }
        }
    }

    /// Snaps the located piece's end onto the boundary, switches the mode,
    /// books and reports the event, and restarts there.
    fn apply(&mut self, mode: &Mode<f64>, cand: &Candidate, piece: &DpStep, t_e: f64) {
        let c = self.c;
        let mut y = piece.y1;
        let (mode_after, kind, v_i) = match cand.pending {
            Pending::Onset(side) => {
                y[0] = side.sigma() as f64 * c.backlash;
                (
                    c.onset(side, &to_state(&y)),
                    EventKind::Onset(side),
                    y[1].abs(),
                )
            }
            Pending::Separation => {
                y[0] = mode.sigma() * c.backlash;
                (Mode::gap(), EventKind::Separation(mode.side), 0.0)
            }
            Pending::PairSwitch { q_b } => {
                y[2] = q_b;
                let pairs = 3 - mode.pairs;
                (
                    Mode { pairs, ..*mode },
                    EventKind::PairSwitch { pairs },
                    0.0,
                )
            }
        };
        self.stats.events += 1;
        if piece.h == 0.0 {
            self.stats.zero_length_events += 1;
            self.zero_streak += 1;
        } else {
            self.zero_streak = 0;
        }
        if let EventKind::Onset(side) = kind {
            if self.in_window {
                self.acc.impacts[if side == Side::Drive { 0 } else { 1 }] += 1;
                self.acc.max_impact_velocity = self.acc.max_impact_velocity.max(v_i);
            }
        }
        self.t = t_e;
        self.y = y;
        self.mode = mode_after;
        self.wrap();
        self.f = eval(&c, &self.mode, self.t, &self.y);
        let record = EventRecord {
            t_s: t_e,
            kind,
            impact_velocity_m_s: v_i,
            state: to_state(&self.y),
            mesh_cycles: self.cycles,
            mode_before: *mode,
            mode_after,
            in_window: self.in_window,
        };
        (self.on_event)(&record);
        if self.diverged_at(&self.mode, &self.y) || !self.f.k.iter().all(|x| x.is_finite()) {
            self.status = Status::Diverged { time_s: t_e };
        }
    }

    /// The zero-length loop guard: the mode from the state alone.
    fn force_mode(&mut self) {
        let c = self.c;
        let s = self.y[0];
        let side = if s > c.backlash {
            Side::Drive
        } else if s < -c.backlash {
            Side::Back
        } else {
            Side::Gap
        };
        let state = to_state(&self.y);
        let mode = if side == Side::Gap {
            Mode::gap()
        } else if side == self.mode.side {
            Mode {
                pairs: c.zones.pairs(state.q, self.mode.sigma()),
                ..self.mode
            }
        } else {
            if self.in_window {
                self.acc.impacts[if side == Side::Drive { 0 } else { 1 }] += 1;
                self.acc.max_impact_velocity = self.acc.max_impact_velocity.max(state.v.abs());
            }
            c.onset(side, &state)
        };
        if mode != self.mode {
            self.stats.forced_mode_changes += 1;
            self.mode = mode;
            self.f = eval(&c, &self.mode, self.t, &self.y);
        }
        self.zero_streak = 0;
    }

    fn finish(&self) -> AdaptiveRun {
        AdaptiveRun {
            metrics: self.acc.finish(self.status),
            stats: self.stats,
            time_s: self.t,
            state: to_state(&self.y),
            mode: self.mode,
            mesh_cycles: self.cycles,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{DampingMode, Torque};

    /// `steps` steps of `dt`, window from 0, a sample every `every` steps.
    fn sim(duration_s: f64, steps: u64, every: u64) -> SimSettings {
        SimSettings {
            dt_s: duration_s / steps as f64,
            steps,
            record_from_step: 0,
            output_every_steps: every,
        }
    }

    /// A run with its trajectory and events.
    fn run_all(
        p: &PairParams,
        s: &SimSettings,
        o: &AdaptiveOptions,
    ) -> (AdaptiveRun, Vec<TrajectoryPoint>, Vec<EventRecord>) {
        let mut traj = Vec::new();
        let mut events = Vec::new();
        let run =
            run_adaptive_detailed(p, s, o, &mut |pt| traj.push(*pt), &mut |e| events.push(*e));
        (run, traj, events)
    }

    /// MODEL.md §8 case 1: free vibration from omega1 = 50 rad/s.
    fn case1() -> PairParams {
        PairParams {
            initial_omega_rad_s: [50.0, 0.0],
            ..PairParams::paper_pair()
        }
    }

    /// MODEL.md §8 case 2: T1 = +10 N m, T2 = -10 N m, omega1 = 50 rad/s.
    fn case2() -> PairParams {
        let t0 = Torque {
            mean: 10.0,
            ..Torque::default()
        };
        PairParams {
            torque: [t0, Torque { mean: -10.0, ..t0 }],
            ..case1()
        }
    }

    /// MODEL.md §8 case 3: T1 = 0.1 sin(1000 t) N m, T2 = 0, at rest.
    fn case3() -> PairParams {
        let t1 = Torque {
            mean: 0.0,
            amplitude: 0.1,
            frequency: 1000.0,
            phase: 0.0,
        };
        PairParams {
            torque: [t1, Torque::default()],
            ..PairParams::paper_pair()
        }
    }

    fn omega_c_k(p: &PairParams) -> f64 {
        p.contact_angular_frequency(p.hertz_stiffness_n_m)
    }

    /// One impact at approach speed `v0` along the line of action, mesh
    /// "constant", no torque: the run covers the onset, the contact and half
    /// the flight back (well before the next impact).
    fn single_impact(damping: DampingMode, v0: f64) -> (PairParams, AdaptiveRun, Vec<EventRecord>) {
        let mut p = PairParams::paper_pair();
        p.mesh_stiffness = MeshStiffnessMode::Constant;
        p.restitution.mode = damping;
        p.initial_omega_rad_s = [v0 / p.mesh.base_radius_m[0], 0.0];
        let b = p.backlash_m;
        let duration = 2.0 * b / v0 + 1.2 * PI / omega_c_k(&p);
        let (run, _, events) = run_all(&p, &sim(duration, 1000, 1000), &AdaptiveOptions::default());
        assert_eq!(run.metrics.status, Status::Ok);
        assert_eq!(run.metrics.impacts_drive, 1, "v0 {v0}");
        assert_eq!(run.metrics.impacts_back, 0, "v0 {v0}");
        assert_eq!(run.mode.side, Side::Gap, "v0 {v0}: separated at the end");
        assert_eq!(events.len(), 2, "v0 {v0}: {events:?}");
        assert_eq!(events[0].kind, EventKind::Onset(Side::Drive));
        assert_eq!(events[1].kind, EventKind::Separation(Side::Drive));
        (p, run, events)
    }

    /// MODEL.md §5 check (eq. 32-34): the exit speed ratio of one impact is
    /// the model's exact restitution.
    #[test]
    fn single_impact_exit_speed_is_exact_restitution() {
        for v0 in [1e-3, 1e-2, 0.1, 1.0, 10.0] {
            let (p, run, events) = single_impact(DampingMode::Restitution, v0);
            let onset = &events[0];
            assert!(
                (onset.impact_velocity_m_s / v0 - 1.0).abs() < 1e-13,
                "{onset:?}"
            );
            let lambda = onset.mode_after.lambda;
            assert!((lambda / p.restitution.lambda(v0) - 1.0).abs() < 1e-12);
            let ratio = -run.state.v / v0;
            let exact = crate::model::damping::exact_restitution(lambda, v0);
            assert!((ratio - exact).abs() < 1e-6, "v0 {v0}: {ratio} vs {exact}");
            assert_eq!(
                run.metrics.max_impact_velocity_m_s,
                onset.impact_velocity_m_s
            );
        }
    }

    /// Elastic impact (damping "none"): |Vf| = V0, contact duration
    /// pi / omega_c(K) and peak penetration V0 / omega_c(K) (MODEL.md §5, §6).
    #[test]
    fn elastic_impact_duration_and_peak_penetration() {
        for v0 in [1e-3, 1e-2, 0.1, 1.0, 10.0] {
            let (p, run, events) = single_impact(DampingMode::None, v0);
            let w = omega_c_k(&p);
            let vf = -run.state.v;
            assert!((vf / v0 - 1.0).abs() < 1e-9, "v0 {v0}: {vf}");
            let duration = events[1].t_s - events[0].t_s;
            assert!(
                (duration * w / PI - 1.0).abs() < 1e-6,
                "v0 {v0}: {duration}"
            );
            let peak = run.metrics.max_penetration_m;
            assert!((peak * w / v0 - 1.0).abs() < 1e-6, "v0 {v0}: {peak}");
            let force = run.metrics.max_force_n;
            assert!((force / (p.hertz_stiffness_n_m * v0 / w) - 1.0).abs() < 1e-6);
        }
    }

    /// MODEL.md §6: without torque J1 omega1/Rb1 + J2 omega2/Rb2 is conserved
    /// (case 1: restitution damping, alternating mesh, 20 ms).
    #[test]
    fn line_of_action_momentum_is_conserved() {
        let p = case1();
        let (run, traj, _) = run_all(&p, &sim(20e-3, 200_000, 100), &AdaptiveOptions::default());
        assert_eq!(run.metrics.status, Status::Ok);
        assert!(run.metrics.impacts_drive > 5 && run.metrics.impacts_back > 5);
        let [j1, j2] = p.inertia_kg_m2;
        let [rb1, rb2] = p.mesh.base_radius_m;
        let momentum = |w1: f64, w2: f64| j1 * w1 / rb1 + j2 * w2 / rb2;
        let p0 = momentum(50.0, 0.0);
        let c = p.consts::<f64>();
        let end = momentum(run.state.omega1, c.omega2(&run.state));
        assert!((end / p0 - 1.0).abs() < 1e-10, "{end} vs {p0}");
        for pt in &traj {
            let m = momentum(pt.omega1_rad_s, pt.omega2_rad_s);
            assert!((m / p0 - 1.0).abs() < 1e-10, "t {}: {m} vs {p0}", pt.t_s);
        }
    }

    /// Mechanical energy (1/2) J1 omega1^2 + (1/2) J2 omega2^2 + (1/2) k delta^2.
    fn energy(p: &PairParams, state: &State<f64>, mode: &Mode<f64>) -> f64 {
        let c = p.consts::<f64>();
        let [j1, j2] = p.inertia_kg_m2;
        let w2 = c.omega2(state);
        let kinetic = 0.5 * j1 * state.omega1 * state.omega1 + 0.5 * j2 * w2 * w2;
        let ct = c.contact(mode, state);
        kinetic + 0.5 * ct.stiffness * ct.penetration * ct.penetration
    }

    /// MODEL.md §6: with damping "none" and mesh "constant" the energy is
    /// conserved (case 1 otherwise, 20 ms).
    #[test]
    fn energy_is_conserved_without_damping() {
        let mut p = case1();
        p.mesh_stiffness = MeshStiffnessMode::Constant;
        p.restitution.mode = DampingMode::None;
        let (run, traj, events) =
            run_all(&p, &sim(20e-3, 200_000, 100), &AdaptiveOptions::default());
        assert_eq!(run.metrics.status, Status::Ok);
        assert!(events.len() > 100, "{}", events.len());
        let e0 = 0.5 * p.inertia_kg_m2[0] * 50.0 * 50.0;
        let mut worst: f64 = 0.0;
        for e in &events {
            worst = worst.max((energy(&p, &e.state, &e.mode_after) / e0 - 1.0).abs());
        }
        worst = worst.max((energy(&p, &run.state, &run.mode) / e0 - 1.0).abs());
        assert!(worst < 1e-10, "{worst}");
        assert_eq!(run.metrics.dissipated_energy_j, 0.0);
        // the dense-output samples too
        let c = p.consts::<f64>();
        let k = p.hertz_stiffness_n_m;
        for pt in &traj {
            let delta = if pt.side == 0 {
                0.0
            } else {
                pt.side as f64 * pt.s_m - c.backlash
            };
            let [j1, j2] = p.inertia_kg_m2;
            let e = 0.5 * j1 * pt.omega1_rad_s.powi(2)
                + 0.5 * j2 * pt.omega2_rad_s.powi(2)
                + 0.5 * k * delta * delta;
            assert!(
                (e / e0 - 1.0).abs() < 1e-10,
                "t {}: {}",
                pt.t_s,
                e / e0 - 1.0
            );
        }
    }

    /// Energy balance of case 1 (no torque): the dissipated energy equals the
    /// mechanical energy lost, counting the jumps of (1/2) k delta^2 when the
    /// pair count switches in contact (the model's only other energy source).
    #[test]
    fn dissipated_energy_balances_energy_loss() {
        // case 1, and a fast-rolling variant (2 m/s relative approach at
        // ~19 m/s rolling speed) with six pair switches in contact, each
        // changing (1/2) k delta^2 by up to ~5 % of the energy dissipated
        let mut rolling = case1();
        let [rb1, rb2] = rolling.mesh.base_radius_m;
        rolling.initial_omega_rad_s = [1000.0, (rb1 * 1000.0 - 2.0) / rb2];
        for (p, min_switches) in [(case1(), 0), (rolling, 4)] {
            let s = sim(20e-3, 200_000, 200_000);
            let (run, _, events) = run_all(&p, &s, &AdaptiveOptions::default());
            assert_eq!(run.metrics.status, Status::Ok);
            let c = p.consts::<f64>();
            let w = p.initial_omega_rad_s;
            let start = State {
                v: rb1 * w[0] - rb2 * w[1],
                omega1: w[0],
                ..State::default()
            };
            let e0 = energy(&p, &start, &Mode::gap());
            assert!((c.omega2(&start) - w[1]).abs() < 1e-12 * w[0]);
            let switches: Vec<f64> = events
                .iter()
                .filter(|e| matches!(e.kind, EventKind::PairSwitch { .. }))
                .map(|e| energy(&p, &e.state, &e.mode_after) - energy(&p, &e.state, &e.mode_before))
                .collect();
            assert!(switches.len() >= min_switches, "{}", switches.len());
            let lost = e0 - energy(&p, &run.state, &run.mode) + switches.iter().sum::<f64>();
            let d = run.metrics.dissipated_energy_j;
            let relative = 0.5 * p.effective_mass_kg() * start.v * start.v;
            assert!(d > 0.1 * relative, "{d} of {relative}");
            assert!((d / lost - 1.0).abs() < 1e-8, "{d} vs {lost}");
        }
    }

    /// MODEL.md §8 expectations for the paper's three cases over 0-20 ms,
    /// and the run time of each (printed; `--nocapture` shows it).
    #[test]
    fn paper_cases_behave_as_the_model_expects() {
        let s = sim(20e-3, 200_000, 100);
        let o = AdaptiveOptions::default();
        for (name, p) in [
            ("case 1", case1()),
            ("case 2", case2()),
            ("case 3", case3()),
        ] {
            let clock = std::time::Instant::now();
            let (run, traj, events) = run_all(&p, &s, &o);
            let elapsed = clock.elapsed();
            let m = run.metrics;
            println!("{name}: {elapsed:?}, {:?}\n  {m:?}", run.stats);
            assert_eq!(m.status, Status::Ok, "{name}");
            assert_eq!(traj.len(), 2001, "{name}");
            assert_eq!(
                run.stats.zero_length_events + run.stats.forced_mode_changes,
                0
            );
            let sum = m.drive_contact_fraction + m.back_contact_fraction + m.separated_fraction;
            assert!((sum - 1.0).abs() < 1e-14, "{name}: {sum}");
            let onsets: Vec<&EventRecord> = events
                .iter()
                .filter(|e| matches!(e.kind, EventKind::Onset(_)))
                .collect();
            assert_eq!(onsets.len() as u64, m.impacts_drive + m.impacts_back);
            match name {
                "case 1" => {
                    // alternating flanks, ever slower impacts, ever longer flights
                    for w in onsets.windows(3) {
                        assert_ne!(w[0].kind, w[1].kind);
                        assert!(w[1].impact_velocity_m_s < w[0].impact_velocity_m_s);
                        assert!(w[2].t_s - w[1].t_s > w[1].t_s - w[0].t_s);
                    }
                    assert!(m.impacts_drive >= 10 && m.impacts_back >= 10);
                }
                "case 2" => {
                    assert_eq!(m.impacts_back, 0);
                    assert!(m.impacts_drive >= 5);
                    assert_eq!(run.mode.side, Side::Drive, "drive flank loaded at the end");
                    assert!(events
                        .iter()
                        .any(|e| matches!(e.kind, EventKind::PairSwitch { .. })));
                    assert!(
                        (400.0..500.0).contains(&run.state.omega1),
                        "{}",
                        run.state.omega1
                    );
                }
                _ => assert!(m.impacts_drive >= 2 && m.impacts_back >= 2),
            }
            // the rate of the located onsets points into the flank
            for e in &onsets {
                let EventKind::Onset(side) = e.kind else {
                    unreachable!()
                };
                assert!(side.sigma() as f64 * e.state.v > 0.0);
                assert_eq!(e.state.s, side.sigma() as f64 * p.backlash_m);
            }
        }
    }

    /// Pair switches are located on the zone boundaries (MODEL.md §4): the
    /// mesh phase is snapped there and the new count holds just beyond it.
    #[test]
    fn pair_switches_land_on_zone_boundaries() {
        let p = case2();
        let c = p.consts::<f64>();
        let (run, _, events) = run_all(&p, &sim(20e-3, 2000, 2000), &AdaptiveOptions::default());
        assert_eq!(run.metrics.status, Status::Ok);
        let switches: Vec<&EventRecord> = events
            .iter()
            .filter(|e| matches!(e.kind, EventKind::PairSwitch { .. }))
            .collect();
        assert!(switches.len() >= 10, "{}", switches.len());
        for e in switches {
            let sigma = e.mode_after.sigma();
            let q = e.state.q;
            let b = c.zones.nearest_boundary(q, sigma);
            assert!((b - q).abs() < 1e-17, "{q} vs {b}");
            let ahead = q + e.state.omega1.signum() * 1e-9;
            assert_eq!(c.zones.pairs(ahead, sigma), e.mode_after.pairs, "{e:?}");
            assert_eq!(e.mode_after.lambda, e.mode_before.lambda);
            assert_eq!(e.mode_after.pairs + e.mode_before.pairs, 3);
        }
    }

    /// The window [t_record, t_end] is exact in time: counts, side times and
    /// the DTE statistics agree with the event log and with a fine
    /// trapezoidal sum over the trajectory.
    #[test]
    fn window_metrics_are_exact_in_time() {
        let p = case3();
        let steps = 2_000_000; // dt = 10 ns, a sample each step
        let mut s = sim(20e-3, steps, 1);
        s.record_from_step = steps / 4;
        let t_rec = s.record_from_s();
        let (mut n, mut sum, mut sum2, mut prev) = (0u64, 0.0, 0.0, None::<(f64, f64)>);
        let mut events = Vec::new();
        let run = run_adaptive_detailed(
            &p,
            &s,
            &AdaptiveOptions::default(),
            &mut |pt| {
                n += 1;
                if pt.t_s >= t_rec {
                    if let Some((t0, s0)) = prev {
                        let h = pt.t_s - t0;
                        sum += 0.5 * h * (s0 + pt.s_m);
                        sum2 += 0.5 * h * (s0 * s0 + pt.s_m * pt.s_m);
                    }
                    prev = Some((pt.t_s, pt.s_m));
                }
            },
            &mut |e| events.push(*e),
        );
        let m = run.metrics;
        assert_eq!(m.status, Status::Ok);
        assert_eq!(n, steps + 1);
        let window = s.duration_s() - t_rec;
        // counts: onsets at or after t_record
        let count = |side| {
            events
                .iter()
                .filter(|e| e.kind == EventKind::Onset(side) && e.t_s >= t_rec)
                .count() as u64
        };
        assert_eq!(m.impacts_drive, count(Side::Drive));
        assert_eq!(m.impacts_back, count(Side::Back));
        assert!(m.impacts_drive > 0 && m.impacts_back > 0);
        assert!(
            events.iter().any(|e| e.t_s < t_rec),
            "events before the window too"
        );
        // side times from the event log
        let mut time = [0.0; 3];
        let (mut t_prev, mut side_prev) = (t_rec, Side::Gap);
        for e in events.iter() {
            if e.t_s < t_rec {
                side_prev = e.mode_after.side;
                continue;
            }
            time[(side_prev.sigma() + 1) as usize] += e.t_s - t_prev;
            t_prev = e.t_s;
            side_prev = e.mode_after.side;
        }
        time[(side_prev.sigma() + 1) as usize] += s.duration_s() - t_prev;
        let fractions = [
            m.back_contact_fraction,
            m.separated_fraction,
            m.drive_contact_fraction,
        ];
        for i in 0..3 {
            assert!(
                (fractions[i] - time[i] / window).abs() < 1e-12,
                "{i}: {fractions:?} {time:?}"
            );
        }
        // DTE: the trapezoidal rule at 10 ns is good to ~1e-9 relative here
        let mean = sum / window;
        let rms = (sum2 / window - mean * mean).sqrt();
        assert!(
            (m.dte_mean_m - mean).abs() < 1e-7 * rms,
            "{} vs {mean}",
            m.dte_mean_m
        );
        assert!(
            (m.dte_rms_m / rms - 1.0).abs() < 1e-7,
            "{} vs {rms}",
            m.dte_rms_m
        );
    }

    /// Samples at k * output interval from t = 0, t = duration included when
    /// it is a whole number of intervals; the side of each sample matches S.
    #[test]
    fn trajectory_samples_at_output_times() {
        let p = case1();
        let o = AdaptiveOptions::default();
        for (every, count) in [(10, 101), (7, 143), (1000, 2), (0, 1)] {
            let s = sim(2e-3, 1000, every);
            let (run, traj, _) = run_all(&p, &s, &o);
            assert_eq!(run.metrics.status, Status::Ok);
            assert_eq!(traj.len(), count, "every {every}");
            for (k, pt) in traj.iter().enumerate() {
                assert_eq!(pt.t_s, (k as u64 * every) as f64 * s.dt_s);
                let b = p.backlash_m;
                match pt.side {
                    0 => assert!(pt.s_m.abs() <= b * (1.0 + 1e-12)),
                    sigma => assert!(sigma as f64 * pt.s_m >= b * (1.0 - 1e-12)),
                }
            }
            if every == 10 {
                assert_eq!(traj.last().unwrap().t_s, s.duration_s());
                assert_eq!(traj.last().unwrap().s_m, run.state.s);
            }
        }
    }

    /// MODEL.md §9: B <= 0 jams the pair; it is not simulated.
    #[test]
    fn jammed_member_is_not_simulated() {
        let mut p = case1();
        p.backlash_m = 0.0;
        let (run, traj, events) = run_all(&p, &sim(1e-3, 100, 1), &AdaptiveOptions::default());
        assert_eq!(run.metrics, Metrics::jammed());
        assert!(traj.is_empty() && events.is_empty());
    }

    /// MODEL.md §10: a penetration beyond ha m is a divergence, with its
    /// time; so is running out of the step budget.
    #[test]
    fn divergence_is_reported_with_its_time() {
        let mut p = case1();
        p.torque[0].mean = 1e6; // ~0.03 m static penetration: beyond ha m = 2 mm
        let (run, traj, _) = run_all(&p, &sim(2e-3, 1000, 1), &AdaptiveOptions::default());
        let t = run.metrics.diverged_at_s.expect("diverged");
        assert!(matches!(run.metrics.status, Status::Diverged { .. }));
        assert!(t > 0.0 && t < 2e-3, "{t}");
        assert!(traj.iter().all(|pt| pt.t_s <= t));
        let o = AdaptiveOptions {
            max_steps: 10,
            ..AdaptiveOptions::default()
        };
        let (run, _, _) = run_all(&case1(), &sim(2e-3, 1000, 1), &o);
        assert!(run.stats.step_limit_reached);
        assert!(matches!(run.metrics.status, Status::Diverged { .. }));
    }
}
