//! The per-member metrics of MODEL.md §10 and the member status.

use serde::{Deserialize, Serialize};

/// Outcome of one member.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Status {
    /// Simulated to the end.
    #[default]
    Ok,
    /// B <= 0: the pair jams; not simulated (MODEL.md §9).
    Jammed,
    /// A non-finite value, or a penetration beyond the addendum ha m, at `time_s` \[s\].
    Diverged {
        /// When it was detected \[s\].
        time_s: f64,
    },
}

impl Status {
    /// `ok`, `jammed` or `diverged`, as in members.csv and the metrics JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Jammed => "jammed",
            Status::Diverged { .. } => "diverged",
        }
    }
    /// When the member diverged \[s\], if it did.
    pub fn diverged_at_s(&self) -> Option<f64> {
        match self {
            Status::Diverged { time_s } => Some(*time_s),
            _ => None,
        }
    }
}

/// The metrics of one member over the recorded window [t_record, t_end]
/// (MODEL.md §10). Serialises with exactly the section-10 names, plus
/// `diverged_at_s` (null unless the status is diverged).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Metrics {
    /// Contact onsets on the drive flank (sigma = +1).
    pub impacts_drive: u64,
    /// Contact onsets on the back flank (sigma = -1): rattle.
    pub impacts_back: u64,
    /// Largest impact speed V_i, before the V_min floor [m/s].
    pub max_impact_velocity_m_s: f64,
    /// Largest contact force P \[N\].
    pub max_force_n: f64,
    /// Largest penetration delta \[m\].
    pub max_penetration_m: f64,
    /// Share of the window with sigma = +1.
    pub drive_contact_fraction: f64,
    /// Share of the window with sigma = -1.
    pub back_contact_fraction: f64,
    /// Share of the window with sigma = 0.
    pub separated_fraction: f64,
    /// Time mean of S \[m\].
    pub dte_mean_m: f64,
    /// RMS of S about its mean \[m\].
    pub dte_rms_m: f64,
    /// Energy removed by the impact damping \[J\], >= 0.
    pub dissipated_energy_j: f64,
    /// ok, jammed or diverged.
    #[serde(with = "status_name")]
    pub status: Status,
    /// Time of divergence \[s\]; absent (null) otherwise.
    pub diverged_at_s: Option<f64>,
}

impl Metrics {
    /// The metrics of a member that was not simulated because B <= 0.
    pub fn jammed() -> Self {
        Metrics {
            status: Status::Jammed,
            ..Default::default()
        }
    }

    /// The names of the metric columns, in order, as in members.csv.
    pub const NAMES: [&'static str; 11] = [
        "impacts_drive",
        "impacts_back",
        "max_impact_velocity_m_s",
        "max_force_n",
        "max_penetration_m",
        "drive_contact_fraction",
        "back_contact_fraction",
        "separated_fraction",
        "dte_mean_m",
        "dte_rms_m",
        "dissipated_energy_j",
    ];

    /// The metric values in the order of [`Metrics::NAMES`].
    pub fn values(&self) -> [f64; 11] {
        [
            self.impacts_drive as f64,
            self.impacts_back as f64,
            self.max_impact_velocity_m_s,
            self.max_force_n,
            self.max_penetration_m,
            self.drive_contact_fraction,
            self.back_contact_fraction,
            self.separated_fraction,
            self.dte_mean_m,
            self.dte_rms_m,
            self.dissipated_energy_j,
        ]
    }
}

mod status_name {
    use super::Status;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(status: &Status, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(status.name())
    }

    /// The time of a diverged member lives in `diverged_at_s`; it is restored
    /// by the caller that needs it (the status alone is a name).
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Status, D::Error> {
        let name = String::deserialize(d)?;
        match name.as_str() {
            "ok" => Ok(Status::Ok),
            "jammed" => Ok(Status::Jammed),
            "diverged" => Ok(Status::Diverged { time_s: f64::NAN }),
            other => Err(serde::de::Error::custom(format!(
                "unknown status {other:?}"
            ))),
        }
    }
}
