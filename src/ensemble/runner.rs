//! Who simulates the members of a study: the [`MemberRunner`] trait and its
//! CPU implementation.
//!
//! A study hands a runner chunks of members that need simulating (jammed
//! members, B <= 0, are never handed over) and writes what comes back in
//! member order. A runner must return one [`Metrics`] per member, in the
//! order given, and its results must not depend on how the members are
//! chunked. Adding a device is one `impl MemberRunner`.

use crate::integrate::rk4::run_rk4;
use crate::integrate::SimSettings;
use crate::metrics::Metrics;
use crate::model::PairParams;
use crate::simulate::Precision;
use rayon::prelude::*;

/// What a runner computes on, for study.toml and the progress line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunnerInfo {
    /// `cpu` or `gpu`.
    pub device: String,
    /// The adapter: for the CPU its thread count, for a GPU the adapter's name.
    pub adapter: String,
    /// The working precision.
    pub precision: Precision,
}

/// Simulates chunks of members.
pub trait MemberRunner {
    /// Simulates `members` over `sim`; one result per member, in order.
    fn run(&mut self, members: &[PairParams], sim: &SimSettings) -> Result<Vec<Metrics>, String>;

    /// The device, adapter and precision.
    fn describe(&self) -> RunnerInfo;

    /// A good number of members per chunk (enough to keep the device busy;
    /// the study's results do not depend on it).
    fn preferred_chunk(&self) -> usize {
        1024
    }
}

/// The CPU: the event-aware fixed-step RK4 ([`run_rk4`]) on rayon's threads,
/// in f64 unless asked for f32.
pub struct CpuRunner {
    precision: Precision,
    pool: Option<rayon::ThreadPool>,
}

impl CpuRunner {
    /// On rayon's global pool (all cores unless `RAYON_NUM_THREADS` says otherwise).
    pub fn new(precision: Precision) -> Self {
        CpuRunner {
            precision,
            pool: None,
        }
    }

    /// On a pool of its own with `threads` threads.
    pub fn with_threads(precision: Precision, threads: usize) -> Result<Self, String> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| format!("cannot start {threads} threads: {e}"))?;
        Ok(CpuRunner {
            precision,
            pool: Some(pool),
        })
    }

    fn threads(&self) -> usize {
        self.pool
            .as_ref()
            .map_or_else(rayon::current_num_threads, |p| p.current_num_threads())
    }
}

impl MemberRunner for CpuRunner {
    fn run(&mut self, members: &[PairParams], sim: &SimSettings) -> Result<Vec<Metrics>, String> {
        let precision = self.precision;
        let work = || -> Vec<Metrics> {
            members
                .par_iter()
                .with_max_len(1)
                .map(|p| match precision {
                    Precision::F64 => run_rk4::<f64>(p, sim, &mut |_| {}),
                    Precision::F32 => run_rk4::<f32>(p, sim, &mut |_| {}),
                })
                .collect()
        };
        Ok(match &self.pool {
            Some(pool) => pool.install(work),
            None => work(),
        })
    }

    fn describe(&self) -> RunnerInfo {
        RunnerInfo {
            device: "cpu".to_owned(),
            adapter: format!("{} threads", self.threads()),
            precision: self.precision,
        }
    }

    fn preferred_chunk(&self) -> usize {
        (64 * self.threads()).max(256)
    }
}
