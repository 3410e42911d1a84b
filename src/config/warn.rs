//! [`ConfigWarning`]: what a valid config runs, but probably not as meant.
//!
//! A step that RK4 keeps stable can still be far too coarse for contact:
//! paper case 1 at dt = 1e-5 s (stable up to 1.07e-5 s) reports 10/9
//! impacts instead of 16/15 and half the dissipated energy, with status ok.
//! The library only returns the warnings; the commands print them.

use super::validate::three_digits_down;
use super::{emit::float, Config};
use crate::model::{MeshStiffnessMode, PairParams};
use std::fmt;
use std::path::{Path, PathBuf};

/// Fewest steps per contact half-period pi/omega_c at the largest mesh
/// stiffness before a warning. At 20 the paper cases' impact counts and
/// metrics agree with the adaptive reference; at a few steps per contact
/// the onsets and the peaks are missed (MODEL.md §7).
pub const MIN_STEPS_PER_CONTACT: f64 = 20.0;

/// Something a config runs, but that is likely wrong; [`fmt::Display`] gives
/// one line naming the file (where known), the key, the value, why and the fix.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigWarning {
    key: String,
    message: String,
    file: Option<PathBuf>,
}

impl ConfigWarning {
    /// The dotted key the warning is about (`simulation.dt_s`).
    pub fn key(&self) -> &str {
        &self.key
    }

    /// The explanation, without the file.
    pub fn message(&self) -> &str {
        &self.message
    }

    /// The same warning, reported for the file `path`.
    pub fn in_file(mut self, path: &Path) -> Self {
        self.file = Some(path.to_owned());
        self
    }

    /// The same warning with `note` appended (e.g. which member it holds for).
    pub fn with_note(mut self, note: &str) -> Self {
        self.message = format!("{} ({note})", self.message);
        self
    }
}

impl fmt::Display for ConfigWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(file) = &self.file {
            write!(f, "{}: ", file.display())?;
        }
        f.write_str(&self.message)
    }
}

/// Steps of `dt_s` per contact half-period pi/omega_c at the largest mesh
/// stiffness of `pair` (2K alternating, K constant), and that half-period \[s\].
pub fn steps_per_contact(pair: &PairParams, dt_s: f64) -> (f64, f64) {
    let omega_c = pair.contact_angular_frequency(pair.max_mesh_stiffness_n_m());
    let half_period_s = std::f64::consts::PI / omega_c;
    (half_period_s / dt_s, half_period_s)
}

/// The warnings of a config that [`Config::validate`] accepts; none for one
/// it refuses (the refusal says more).
pub fn warnings(config: &Config) -> Vec<ConfigWarning> {
    let Ok(pair) = super::validate::validate(config) else {
        return Vec::new();
    };
    coarse_step(&pair, config.simulation.dt_s)
        .into_iter()
        .collect()
}

/// The warning for a step of `dt_s` with fewer than
/// [`MIN_STEPS_PER_CONTACT`] steps per contact of `pair`.
pub fn coarse_step(pair: &PairParams, dt_s: f64) -> Option<ConfigWarning> {
    let (steps, half_period_s) = steps_per_contact(pair, dt_s);
    if steps >= MIN_STEPS_PER_CONTACT {
        return None;
    }
    let stiffness = match pair.mesh_stiffness {
        MeshStiffnessMode::Alternating => "2K, two pairs in contact",
        MeshStiffnessMode::Constant => "K",
    };
    let fine = three_digits_down(half_period_s / MIN_STEPS_PER_CONTACT);
    let message = format!(
        "simulation.dt_s = {} gives {steps:.1} steps per contact (half-period pi/omega_c = {:.3e} s at the \
         largest mesh stiffness, {stiffness}); the run is stable but too coarse for contact: impact counts, \
         forces and the dissipated energy can be far off with status ok; choose dt_s <= {fine} for \
         {MIN_STEPS_PER_CONTACT} steps per contact",
        float(dt_s),
        half_period_s
    );
    Some(ConfigWarning {
        key: "simulation.dt_s".to_owned(),
        message,
        file: None,
    })
}
