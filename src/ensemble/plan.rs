//! A checked study: the base config, the resolved `[ensemble]` table, and
//! each member's parameters as a function of (seed, member) alone.

use super::keys::{self, Param, TOLERANCE_INDEX_BASE, TOLERANCE_KEYS, VARY_KEYS};
use super::sampling::Distribution;
use super::study::StudyConfig;
use super::StudyError;
use crate::config::Config;
use crate::integrate::SimSettings;
use crate::model::PairParams;
use sha2::{Digest, Sha256};
use std::ops::Range;
use std::path::Path;

/// One varied `[ensemble.vary]` parameter.
#[derive(Clone, Debug)]
struct Varied {
    key: &'static str,
    param: Param,
    param_index: u32,
    dist: Distribution,
}

/// One member, sampled.
#[derive(Clone, Debug, PartialEq)]
pub struct Member {
    /// Its number in the study.
    pub index: u64,
    /// The varied columns of members.csv ([`Study::columns`]), config units.
    pub values: Vec<f64>,
    /// The effective backlash B \[m\] (after the tolerance stack).
    pub backlash_m: f64,
    /// What to simulate; `None` when B <= 0 (jammed, not simulated).
    pub params: Option<PairParams>,
}

/// A study checked and ready to run: keys known, distributions sampleable,
/// base config valid.
#[derive(Clone, Debug)]
pub struct Study {
    config: Config,
    ensemble: StudyConfig,
    vary: Vec<Varied>,
    tolerances: Option<[Distribution; 3]>,
    columns: Vec<String>,
    sim: SimSettings,
    sin_cos_a0: (f64, f64),
}

fn input(msg: impl Into<String>) -> StudyError {
    StudyError::Input(msg.into())
}

impl Study {
    /// Checks `ensemble` against `config` (the config without its
    /// `[ensemble]` table; `members`/`seed` overrides already applied).
    ///
    /// Refuses keys that are not per-member parameters (listing those that
    /// are), `gears.inertia_kg_m2.N` when the config gives no inertias,
    /// distributions that cannot be sampled, `members = 0` and an invalid
    /// base config.
    pub fn new(config: Config, ensemble: StudyConfig) -> Result<Study, StudyError> {
        if ensemble.members == 0 {
            return Err(input(
                "[ensemble] members = 0: a study needs at least one member",
            ));
        }
        config.validate().map_err(|e| input(e.to_string()))?;
        let mut vary = Vec::new();
        for (key, dist) in &ensemble.vary {
            let pos = keys::lookup(key).map_err(input)?;
            let param = Param::from_index(pos);
            if matches!(param, Param::Inertia(_)) && !keys::has_inertia(&config) {
                return Err(input(format!(
                    "[ensemble.vary] \"{key}\": the config gives no gears.inertia_kg_m2 (the inertias come from \
                     gears.density_kg_m3 and the gear discs); give gears.inertia_kg_m2 = [J1, J2] in the config \
                     to vary them, or vary gears.density_kg_m3 or gears.face_width_mm instead"
                )));
            }
            dist.validate(key).map_err(|e| input(e.to_string()))?;
            vary.push(Varied {
                key: VARY_KEYS[pos],
                param,
                param_index: pos as u32,
                dist: dist.clone(),
            });
        }
        vary.sort_by_key(|v| v.param_index);
        let tolerances = match &ensemble.tolerances {
            None => None,
            Some(t) => {
                let [s1, s2] = t.thickness_reduction_mm.clone();
                let d = [t.centre_distance_deviation_mm.clone(), s1, s2];
                for (dist, field) in d.iter().zip(TOLERANCE_FIELDS) {
                    dist.validate(field)
                        .map_err(|e| input(tolerance_message(e)))?;
                }
                Some(d)
            }
        };
        let mut columns: Vec<String> = vary.iter().map(|v| v.key.to_owned()).collect();
        if tolerances.is_some() {
            columns.extend(TOLERANCE_KEYS.iter().map(|k| k.to_string()));
        }
        let mut sim = config.sim_settings();
        // Studies record no trajectories: one sample at the end at most.
        sim.output_every_steps = sim.steps.max(1);
        let a0 = keys::pressure_angle_deg(&config).to_radians();
        let study = Study {
            config,
            ensemble,
            vary,
            tolerances,
            columns,
            sim,
            sin_cos_a0: a0.sin_cos(),
        };
        Ok(study)
    }

    /// Reads a study config file: the config and its `[ensemble]` table, with
    /// `members` and `seed` overridden where given.
    pub fn load(path: &Path, members: Option<u64>, seed: Option<u64>) -> Result<Study, StudyError> {
        let (text, config, ensemble) = keys::load_study_text(path)?;
        let mut ensemble = ensemble.ok_or_else(|| {
            input(format!(
                "{}: no [ensemble] table; a study config needs one, e.g.\n[ensemble]\nmembers = 1000\nseed = 1\n\
                 [ensemble.vary]\n\"contact.backlash_mm\" = {{ normal = {{ mean = 0.05, sd = 0.008 }}, min = 0.02, max = 0.08 }}",
                path.display()
            ))
        })?;
        if let Some(m) = members {
            ensemble.members = m;
        }
        if let Some(s) = seed {
            ensemble.seed = s;
        }
        ensemble.provenance = None;
        let located = ensemble.clone();
        Study::new(config, ensemble).map_err(|e| match e {
            StudyError::Input(m) => match keys::locate_study_refusal(&text, &located, &m) {
                Some(at) => StudyError::Input(at.in_file(path).to_string()),
                None => StudyError::Input(m),
            },
            e => e,
        })
    }

    /// The base config (without the `[ensemble]` table).
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The resolved `[ensemble]` table.
    pub fn ensemble(&self) -> &StudyConfig {
        &self.ensemble
    }

    /// Members of the whole study.
    pub fn members(&self) -> u64 {
        self.ensemble.members
    }

    /// Members checked at dt/2 (at most the study's members; see [`super::check`]).
    pub fn check_members(&self) -> u64 {
        self.ensemble
            .check_members
            .unwrap_or(super::check::DEFAULT_CHECK_MEMBERS)
            .min(self.ensemble.members)
    }

    /// The varied columns of members.csv, in order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// How every member is stepped (no trajectory output).
    pub fn sim_settings(&self) -> &SimSettings {
        &self.sim
    }

    /// The resolved study as TOML: the config, then the `[ensemble]` tables.
    /// Loading it gives the same study.
    pub fn resolved_toml(&self) -> String {
        format!(
            "# gearsim study: the resolved config of this run. Run it again with\n\
             #   gearsim ensemble study.toml --out DIR [--shard I/N]\n\
             # ([ensemble.provenance] below is written by the run and ignored when read.)\n\n{}\n{}",
            keys::config_toml(&self.config).trim_end(),
            self.ensemble.to_toml_string()
        )
    }

    /// SHA-256 (hex) of the resolved study and the precision: equal for all
    /// shards of one study, different for any other study.
    pub fn hash(&self, precision: &str) -> String {
        study_hash(&self.resolved_toml(), precision)
    }

    /// Member `i`: its varied values, effective backlash and parameters.
    ///
    /// Depends on (seed, i) only. B <= 0 (sampled, or from the tolerance
    /// stack) gives a jammed member. A member whose config is invalid is a
    /// study error naming the member, the key and the value.
    pub fn member(&self, i: u64) -> Result<Member, StudyError> {
        self.member_with_config(i).map(|(member, _)| member)
    }

    /// Member `i` and its single-run config: the base config with its varied
    /// values and its effective backlash applied (for a jammed member, the
    /// base backlash: B <= 0 is no valid config).
    pub fn member_with_config(&self, i: u64) -> Result<(Member, Config), StudyError> {
        let seed = self.ensemble.seed;
        let total = self.ensemble.members;
        let mut cfg = self.config.clone();
        let mut values = Vec::with_capacity(self.columns.len());
        for v in &self.vary {
            let x = v
                .dist
                .sample(seed, i, total, v.param_index)
                .map_err(|e| input(format!("member {i}: {}", e.with_key(v.key))))?;
            keys::apply(&mut cfg, v.param, x);
            values.push(x);
        }
        let mut b_mm = keys::backlash_mm(&cfg);
        if let Some(t) = &self.tolerances {
            let mut d = [0.0; 3];
            for (j, (dist, slot)) in t.iter().zip(d.iter_mut()).enumerate() {
                *slot = dist
                    .sample(seed, i, total, TOLERANCE_INDEX_BASE + j as u32)
                    .map_err(|e| {
                        input(format!(
                            "member {i}: {}",
                            tolerance_message(e.with_key(TOLERANCE_FIELDS[j]))
                        ))
                    })?;
            }
            values.extend_from_slice(&d);
            let (sin, cos) = self.sin_cos_a0;
            b_mm += 2.0 * d[0] * sin + (d[1] + d[2]) * cos;
        }
        let jammed = b_mm.is_nan() || b_mm <= 0.0;
        // A jammed member is validated with the base backlash (its other
        // parameters must still make sense), and not simulated.
        let check_b = if jammed {
            keys::backlash_mm(&self.config).abs().max(1e-3)
        } else {
            b_mm
        };
        keys::apply(&mut cfg, Param::Backlash, check_b);
        if let Err(e) = cfg.validate() {
            return Err(self.invalid_member(i, &values, &e.to_string()));
        }
        let params = (!jammed).then(|| cfg.pair_params());
        let member = Member {
            index: i,
            values,
            backlash_m: b_mm * 1e-3,
            params,
        };
        Ok((member, cfg))
    }

    /// Checks that `rows` (members.csv rows, each ending in a newline) are
    /// the members `members`, in order, with the parameter columns (member,
    /// varied values, `backlash_m`) that (seed, member) gives: rows of
    /// another seed or study are told from this one's by their parameters
    /// alone. Else the first row that differs, its column and both values.
    pub fn check_param_columns(&self, rows: &[u8], members: Range<u64>) -> Result<(), String> {
        let mut next = members.start;
        for line in rows.split_inclusive(|&c| c == b'\n') {
            if next >= members.end {
                return Err(format!(
                    "rows past member {} (it should end there)",
                    members.end - 1
                ));
            }
            self.check_row(next, line)?;
            next += 1;
        }
        if next != members.end {
            return Err(format!(
                "{} rows, members {}..{} need {}",
                next - members.start,
                members.start,
                members.end,
                members.end - members.start
            ));
        }
        Ok(())
    }

    /// One row of [`Study::check_param_columns`].
    pub fn check_row(&self, i: u64, line: &[u8]) -> Result<(), String> {
        let m = self.member(i).map_err(|e| e.to_string())?;
        let mut want = vec![i.to_string()];
        want.extend(m.values.iter().map(|&v| super::members::format_number(v)));
        want.push(super::members::format_number(m.backlash_m));
        let mut names = vec!["member"];
        names.extend(self.columns.iter().map(String::as_str));
        names.push(super::members::BACKLASH_COLUMN);
        let mut got = line.split(|&c| c == b',' || c == b'\n');
        for (name, want) in names.iter().zip(&want) {
            let field = got.next().unwrap_or_default();
            if field != want.as_bytes() {
                return Err(format!(
                    "member {i}: {name} is {:?}, seed {} gives {want} (rows of another seed or study, or edited)",
                    String::from_utf8_lossy(field),
                    self.ensemble.seed
                ));
            }
        }
        Ok(())
    }

    /// The warnings of the study's config ([`crate::config::warnings`]): at
    /// the nominal config, and for the coarse step also at up to
    /// [`WARNING_SAMPLE_MEMBERS`] members spread over the study (the one
    /// with the fewest steps per contact is named), since varied
    /// stiffnesses and inertias move the contact frequency. Members that
    /// fail to sample are left to the run, which reports them.
    pub fn warnings(&self) -> Vec<crate::config::ConfigWarning> {
        let nominal = crate::config::warnings(&self.config);
        if !nominal.is_empty() || self.vary.is_empty() {
            return nominal;
        }
        let total = self.members();
        let sample = total.min(WARNING_SAMPLE_MEMBERS);
        let dt = self.sim.dt_s;
        let coarsest = (0..sample)
            .map(|j| j * total / sample)
            .filter_map(|i| Some((i, self.member(i).ok()?.params?)))
            .map(|(i, p)| (i, crate::config::steps_per_contact(&p, dt).0, p))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((i, _, p)) = coarsest else {
            return nominal;
        };
        crate::config::coarse_step(&p, dt)
            .map(|w| {
                w.with_note(&format!(
                    "at member {i}, the coarsest of {sample} members sampled; at the nominal config the step is fine"
                ))
            })
            .into_iter()
            .collect()
    }

    /// The error for an invalid member: names the key whose value alone makes
    /// the base config invalid where there is one, else all varied values.
    fn invalid_member(&self, i: u64, values: &[f64], why: &str) -> StudyError {
        let culprit = self.vary.iter().zip(values).find(|(v, &x)| {
            let mut c = self.config.clone();
            keys::apply(&mut c, v.param, x);
            c.validate().is_err()
        });
        let what = match culprit {
            Some((v, x)) => format!("{} = {x} (drawn from {})", v.key, v.dist),
            None => self
                .columns
                .iter()
                .zip(values)
                .map(|(k, x)| format!("{k} = {x}"))
                .collect::<Vec<_>>()
                .join(", "),
        };
        input(format!(
            "member {i} of the study is invalid with {what}: {why}. Bound the distribution with min/max \
             (truncation, e.g. {{ normal = {{ mean = .., sd = .. }}, min = .., max = .. }}) so that every member is valid"
        ))
    }
}

/// Members [`Study::warnings`] looks at, spread over the study.
pub const WARNING_SAMPLE_MEMBERS: u64 = 256;

/// The entries of `[ensemble.tolerances]`, as error messages name them.
const TOLERANCE_FIELDS: [&str; 3] = [
    "centre_distance_deviation_mm",
    "thickness_reduction_mm[0]",
    "thickness_reduction_mm[1]",
];

/// A sampling error of a tolerance entry, naming its table.
fn tolerance_message(e: super::sampling::SamplingError) -> String {
    e.to_string()
        .replacen("[ensemble.vary] ", "[ensemble.tolerances] ", 1)
}

/// SHA-256 (hex) of a resolved study text and a precision.
pub fn study_hash(resolved_toml: &str, precision: &str) -> String {
    let mut h = Sha256::new();
    h.update(resolved_toml.as_bytes());
    h.update(b"\nprecision = ");
    h.update(precision.as_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

impl StudyConfig {
    /// Every check [`Study::new`] makes of this table against `config` (the
    /// config without its `[ensemble]` table): `members > 0`, keys that are
    /// per-member parameters, sampleable distributions. For
    /// [`Config::validate`] once the config carries the table.
    pub fn check(&self, config: &Config) -> Result<(), StudyError> {
        Study::new(config.clone(), self.clone()).map(drop)
    }
}
