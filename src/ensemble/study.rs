//! The `[ensemble]` table of a config: how many members, the seed, the
//! distributions of the varied parameters and the tolerance stack.
//!
//! ```toml
//! [ensemble]
//! members = 100000
//! seed = 1
//! [ensemble.vary]
//! "contact.backlash_mm" = { normal = { mean = 0.05, sd = 0.008 }, min = 0.02, max = 0.08 }
//! "load.torque1_nm.amplitude" = { uniform = [1.0, 2.0] }
//! [ensemble.tolerances]            # MODEL.md §9, around contact.backlash_mm as B0
//! centre_distance_deviation_mm = { normal = { mean = 0.0, sd = 0.01 } }
//! thickness_reduction_mm = [{ normal = { mean = 0.01, sd = 0.003 } }, 0.01]
//! ```
//!
//! The distributions are those of [`super::sampling`]; the keys allowed in
//! `vary` are listed in [`super::keys`]. `[ensemble.provenance]` is written
//! by a study into its `study.toml` (what ran it, which members, the study
//! hash); it is read back by `gearsim merge` and ignored when the file is run
//! again.

use super::sampling::Distribution;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The `[ensemble]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyConfig {
    /// Members of the whole study (all shards), numbered from 0.
    pub members: u64,
    /// Seed of the per-member random streams (default 0).
    #[serde(default)]
    pub seed: u64,
    /// Distributions of per-member parameters, by config key.
    #[serde(default)]
    pub vary: BTreeMap<String, Distribution>,
    /// Backlash from a tolerance stack (MODEL.md §9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerances: Option<Tolerances>,
    /// Members run again at dt/2 to measure the study's numerical error
    /// (absent: [`super::check::DEFAULT_CHECK_MEMBERS`]; 0: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub check_members: Option<u64>,
    /// Written by a study into its study.toml; ignored when running one.
    #[serde(default, skip_serializing)]
    pub provenance: Option<Provenance>,
}

/// `[ensemble.tolerances]`: B = B0 + 2 da sin a0 + (s1 + s2) cos a0, with B0
/// the member's `contact.backlash_mm` (MODEL.md §9). Entries left out are 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerances {
    /// da: centre-distance deviation \[mm\], positive wider.
    #[serde(default = "zero")]
    pub centre_distance_deviation_mm: Distribution,
    /// s1, s2: tooth-thickness reductions on the pitch circle \[mm\], positive thinner.
    #[serde(default = "zeros")]
    pub thickness_reduction_mm: [Distribution; 2],
}

fn zero() -> Distribution {
    Distribution::fixed(0.0)
}

fn zeros() -> [Distribution; 2] {
    [zero(), zero()]
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            centre_distance_deviation_mm: zero(),
            thickness_reduction_mm: zeros(),
        }
    }
}

/// `[ensemble.provenance]` of a study.toml: what ran which members of which study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `CARGO_PKG_VERSION` of the gearsim that ran it.
    pub gearsim_version: String,
    /// `cpu` or `gpu` (several, comma-separated, for a merge of mixed shards).
    pub device: String,
    /// The adapter (CPU: the thread count; GPU: the adapter name).
    pub adapter: String,
    /// `f32` or `f64`.
    pub precision: String,
    /// `I/N` (zero-based; `0/1` for a whole study).
    pub shard: String,
    /// The members in this directory: [first, end).
    pub member_range: [u64; 2],
    /// SHA-256 of the resolved study text (everything above this table) and
    /// the precision: equal for every shard of one study.
    pub study_hash: String,
    /// Wall time of the run \[s\] (a merge: the sum over its shards; a
    /// resumed study: the sum over its runs, of the work kept).
    pub wall_time_s: f64,
    /// How many times the study was resumed (absent: never).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub resumed: u32,
    /// The study moved to the CPU after a device failed twice (`--fallback-cpu`).
    #[serde(default, skip_serializing_if = "is_false")]
    pub fallback_cpu: bool,
    /// The chunk [first, end) that failed twice before the fallback.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback_from_chunk: Option<[u64; 2]>,
    /// The device's last error before the fallback.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback_error: Option<String>,
    /// SHA-256 of the directory's members.csv: `gearsim merge` checks it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub members_sha256: Option<String>,
    /// Who computed which members: one entry per device, adapter and
    /// precision, in order of first use (`[[ensemble.provenance.devices]]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub devices: Vec<DeviceShare>,
}

/// The chunks and members of a study computed on one device, adapter and
/// precision.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DeviceShare {
    /// `cpu` or `gpu`.
    pub device: String,
    /// The adapter.
    pub adapter: String,
    /// `f32` or `f64`.
    pub precision: String,
    /// Chunks it computed.
    pub chunks: u64,
    /// Members it computed.
    pub members: u64,
}

impl DeviceShare {
    /// The distinct devices and adapters of `shares`, each joined by ", " in
    /// order of first use.
    pub fn joined(shares: &[DeviceShare]) -> (String, String) {
        let unique = |f: &dyn Fn(&DeviceShare) -> &str| {
            let mut v: Vec<&str> = Vec::new();
            for s in shares {
                if !v.contains(&f(s)) {
                    v.push(f(s));
                }
            }
            v.join(", ")
        };
        (unique(&|s| &s.device), unique(&|s| &s.adapter))
    }

    /// `shares` with `more` added (counts summed where device, adapter and
    /// precision agree).
    pub fn add_all(shares: &mut Vec<DeviceShare>, more: &[DeviceShare]) {
        for m in more {
            let same = |s: &&mut DeviceShare| {
                (&s.device, &s.adapter, &s.precision) == (&m.device, &m.adapter, &m.precision)
            };
            match shares.iter_mut().find(same) {
                Some(s) => {
                    s.chunks += m.chunks;
                    s.members += m.members;
                }
                None => shares.push(m.clone()),
            }
        }
    }
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// A TOML key, quoted when needed.
fn toml_key(key: &str) -> String {
    let bare = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare {
        key.to_owned()
    } else {
        toml::Value::String(key.to_owned()).to_string()
    }
}

impl StudyConfig {
    /// The `[ensemble]` table of a whole config file's text, if it has one
    /// (the rest of the file is not looked at).
    pub fn from_toml_str(text: &str) -> Result<Option<StudyConfig>, String> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| e.to_string())?;
        match table.get("ensemble") {
            None => Ok(None),
            Some(v) => v
                .clone()
                .try_into::<StudyConfig>()
                .map(Some)
                .map_err(|e| format!("[ensemble]: {e}")),
        }
    }

    /// The `[ensemble]` tables as TOML text (without provenance), the
    /// distributions in the forms of [`Distribution`]'s `Display`.
    pub fn to_toml_string(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "[ensemble]\nmembers = {}\nseed = {}",
            self.members, self.seed
        );
        if let Some(n) = self.check_members {
            let _ = writeln!(out, "check_members = {n}");
        }
        out.push_str("\n[ensemble.vary]\n");
        for (k, d) in &self.vary {
            let _ = writeln!(out, "{} = {d}", toml_key(k));
        }
        if let Some(t) = &self.tolerances {
            let [s1, s2] = &t.thickness_reduction_mm;
            let _ = writeln!(
                out,
                "\n[ensemble.tolerances]\ncentre_distance_deviation_mm = {}\nthickness_reduction_mm = [{s1}, {s2}]",
                t.centre_distance_deviation_mm
            );
        }
        out
    }
}

impl Provenance {
    /// The `[ensemble.provenance]` table (and its `devices` array of
    /// tables) as TOML text.
    pub fn to_toml_string(&self) -> String {
        let mut out = String::from("[ensemble.provenance]\n");
        let mut plain = self.clone();
        let devices = std::mem::take(&mut plain.devices);
        out.push_str(&toml::to_string(&plain).expect("provenance serialises"));
        for d in &devices {
            out.push_str("\n[[ensemble.provenance.devices]]\n");
            out.push_str(&toml::to_string(d).expect("a device share serialises"));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_through_its_toml() {
        let text = r#"
[gears]
teeth = [20, 80]
[ensemble]
members = 12
seed = 7
[ensemble.vary]
"contact.backlash_mm" = { normal = { mean = 0.05, sd = 0.008 }, min = 0.02, max = 0.08 }
"load.torque1_nm.amplitude" = { uniform = [1.0, 2.0] }
"gears.face_width_mm" = 10
[ensemble.tolerances]
thickness_reduction_mm = [{ normal = { mean = 0.01, sd = 0.002 } }, 0.01]
"#;
        let s = StudyConfig::from_toml_str(text).unwrap().unwrap();
        assert_eq!(s.members, 12);
        assert_eq!(s.vary.len(), 3);
        let t = s.tolerances.as_ref().unwrap();
        assert_eq!(t.centre_distance_deviation_mm, Distribution::fixed(0.0));
        let again = StudyConfig::from_toml_str(&s.to_toml_string())
            .unwrap()
            .unwrap();
        assert_eq!(again, s);
    }

    #[test]
    fn refuses_unknown_fields() {
        let e = StudyConfig::from_toml_str("[ensemble]\nmembers = 3\nsed = 1\n").unwrap_err();
        assert!(e.contains("sed"), "{e}");
    }
}
