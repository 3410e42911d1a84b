//! A study's own numerical error bar: a deterministic sample of its members
//! run again at dt/2 on the same device and precision (`[ensemble]
//! check_members`, default [`DEFAULT_CHECK_MEMBERS`], 0 turns it off), and
//! what that says about the study's numbers (the `check` section of
//! summary.csv and summary.json).
//!
//! - The sample: n = min(check_members, members) members evenly spaced over
//!   the whole study, member floor((2k + 1) M / (2n)) for k = 0..n; a pure
//!   function of the study, so each shard checks the sampled members in its
//!   range and a merge of the shards' `check.csv` equals an unsharded run's.
//! - `check.csv`: members.csv's columns, the rows of the sampled members, the
//!   metrics at dt/2 (same duration and window).
//! - Per metric: the median and the largest relative change
//!   |x(dt/2) - x(dt)| / max(|x(dt/2)|, |x(dt)|) over the sampled members ok
//!   at both steps, and the share whose impact counts changed.
//! - The study's mean of each metric (and its rattle probability) recomputed
//!   at dt/2: the study's value plus the sample's mean paired change, with
//!   that change's standard error. A warning when the change exceeds the
//!   study's own 95 % interval (mean +- 1.96 sd/sqrt(n); Wilson for the
//!   rattle probability), is itself significant (|change| > 2.87 of its
//!   standard error: 5 % for the 12 outputs together, Bonferroni) and material (above 1e-4 of the mean; 1e-4 for the
//!   rattle probability): then dt, not the sample size, limits the answer. Members
//!   in a sensitive (chaotic) regime change a lot one by one at dt/2 while the
//!   statistics do not; the paired standard error tells the two apart.

use super::members::{self, MemberRow, MembersCsvError, MembersReader};
use super::plan::Study;
use super::run::remove_if_exists;
use super::runner::{ChunkContext, MemberRunner, RunnerError, StopFlag};
use super::summary::Summary;
use super::StudyError;
use crate::integrate::SimSettings;
use crate::metrics::{Metrics, Status};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::Path;

/// The file of the sampled members' metrics at dt/2.
pub const CHECK_CSV: &str = "check.csv";
/// Members checked at dt/2 unless `[ensemble] check_members` says otherwise.
pub const DEFAULT_CHECK_MEMBERS: u64 = 64;
/// z of a two-sided 5 % test of each of the 12 checked outputs (11 metrics
/// and the rattle probability) such that the chance of any false warning
/// is at most 5 % (Bonferroni: 0.05 / 12 per output).
const Z_SIGNIFICANT: f64 = 2.865_260_238_532_133;

/// The checked members of a study of `total` members, `n` of them (at most
/// `total`), in ascending order.
pub fn sample(total: u64, n: u64) -> Vec<u64> {
    let n = n.min(total);
    (0..n)
        .map(|k| ((2 * k + 1) as u128 * total as u128 / (2 * n) as u128) as u64)
        .collect()
}

/// `sim` at half its step: the same duration, window and output times.
pub fn half_step(sim: &SimSettings) -> SimSettings {
    SimSettings {
        dt_s: sim.dt_s / 2.0,
        steps: 2 * sim.steps,
        record_from_step: 2 * sim.record_from_step,
        output_every_steps: 2 * sim.output_every_steps,
    }
}

/// Why the check at dt/2 failed (the run, not the input).
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    /// Its runner failed.
    #[error("the check at dt/2 failed: {source}")]
    Failed {
        /// The runner's error.
        #[source]
        source: RunnerError,
    },
    /// Its runner answered with the wrong number of results.
    #[error("the check at dt/2: the runner returned {got} results for {want} members")]
    ResultCount {
        /// Results returned.
        got: usize,
        /// Members given.
        want: usize,
    },
}

/// check.csv of the sampled members in `range` (a shard's members), run on
/// `runner` at dt/2; `None` when the study checks none of them. A set
/// `stop` abandons it ([`StudyError::Interrupted`], all `range` done: only
/// the check is left, and a resume runs it).
pub fn run_check(
    study: &Study,
    range: &Range<u64>,
    runner: &mut dyn MemberRunner,
    stop: &StopFlag,
) -> Result<Option<String>, StudyError> {
    let picked: Vec<u64> = sample(study.members(), study.check_members())
        .into_iter()
        .filter(|i| range.contains(i))
        .collect();
    if picked.is_empty() {
        return Ok(None);
    }
    let sampled = picked
        .iter()
        .map(|&i| study.member(i))
        .collect::<Result<Vec<_>, _>>()?;
    let to_run: Vec<_> = sampled.iter().filter_map(|m| m.params).collect();
    let sim = half_step(study.sim_settings());
    let results = if to_run.is_empty() {
        Vec::new()
    } else {
        // the check's "chunk": past every chunk number of the study (so no
        // injected fault of a chunk strikes it), with the study's stop flag
        let ctx = ChunkContext {
            index: u64::MAX,
            members: range.clone(),
            stop: stop.clone(),
            progress: None,
        };
        let done = range.end - range.start;
        runner.run_chunk(&ctx, &to_run, &sim).map_err(|e| {
            if stop.is_set() {
                StudyError::Interrupted { done, total: done }
            } else {
                CheckError::Failed { source: e }.into()
            }
        })?
    };
    if results.len() != to_run.len() {
        return Err(CheckError::ResultCount {
            got: results.len(),
            want: to_run.len(),
        }
        .into());
    }
    let mut rows = String::new();
    super::run::chunk_rows(&mut rows, &sampled, results);
    let text = members::header_line(study.columns()) + &rows;
    Ok(Some(text))
}

/// One metric at dt/2 against dt.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckedMetric {
    /// The metric's members.csv column.
    pub metric: String,
    /// Median over the sample of the relative change at dt/2.
    pub median_relative_change: f64,
    /// Largest relative change at dt/2.
    pub max_relative_change: f64,
    /// The study's mean over its ok members.
    pub study_mean: Option<f64>,
    /// Its 95 % interval, mean -+ 1.96 sd / sqrt(n).
    pub study_ci95: Option<[f64; 2]>,
    /// The sample's mean change at dt/2 (dt/2 minus dt).
    pub change: f64,
    /// Its standard error (sd of the paired changes / sqrt(sample)).
    pub change_se: Option<f64>,
    /// The study's mean recomputed at dt/2: study_mean + change.
    pub mean_at_half_dt: Option<f64>,
    /// Whether the change exceeds the interval and is significant.
    pub exceeds_interval: bool,
}

/// The rattle probability at dt/2 against dt.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckedRattle {
    /// The study's rattle probability.
    pub study_share: Option<f64>,
    /// Its 95 % Wilson interval.
    pub study_ci95: Option<[f64; 2]>,
    /// The sample's change of the share rattling at dt/2.
    pub change: f64,
    /// Its standard error.
    pub change_se: Option<f64>,
    /// The study's rattle probability recomputed at dt/2.
    pub share_at_half_dt: Option<f64>,
    /// Whether the change exceeds the interval and is significant.
    pub exceeds_interval: bool,
}

/// The `check` section of the summaries.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckSummary {
    /// Sampled members ok at dt and at dt/2 (those compared).
    pub members: u64,
    /// Share of them whose impact counts (drive or back) changed.
    pub impact_counts_changed: f64,
    /// Per metric.
    pub metrics: Vec<CheckedMetric>,
    /// The rattle probability.
    pub rattle: CheckedRattle,
    /// One line per change that exceeds its interval.
    pub warnings: Vec<String>,
}

/// (mean, standard error of the mean) of `x`; the error needs two values,
/// and no values have a mean of 0.
fn mean_and_se(x: &[f64]) -> (f64, Option<f64>) {
    if x.is_empty() {
        return (0.0, None);
    }
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, None);
    }
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, Some((var / n).sqrt()))
}

fn relative_change(half: f64, full: f64) -> f64 {
    let scale = half.abs().max(full.abs());
    if scale == 0.0 {
        0.0
    } else {
        (half - full).abs() / scale
    }
}

/// The median of `x` (sorted in place), numpy's linear rule; 0 of none.
fn median(x: &mut [f64]) -> f64 {
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    }
}

/// A change of a mean below this share of it is not reported however narrow
/// the interval (members that barely differ have an interval of ~0).
const MATERIAL_CHANGE: f64 = 1e-4;

/// Whether `change` (standard error `se`) leaves the interval `ci` around
/// `centre`, is significant, and is material (above [`MATERIAL_CHANGE`] of
/// the centre, or of 1 for the rattle probability: `scale`).
fn exceeds(
    change: f64,
    se: Option<f64>,
    centre: Option<f64>,
    ci: Option<[f64; 2]>,
    scale: Option<f64>,
) -> bool {
    let (Some(c), Some([lo, hi]), Some(se)) = (centre, ci, se) else {
        return false;
    };
    let half_width = if change >= 0.0 { hi - c } else { c - lo };
    let material = MATERIAL_CHANGE * scale.unwrap_or(c).abs();
    change.abs() > half_width && change.abs() > Z_SIGNIFICANT * se && change.abs() > material
}

/// A member's metrics at dt and at dt/2.
type MetricPair = ([f64; 11], [f64; 11]);

/// The pairs (dt, dt/2) of the sampled members ok at both steps.
fn pairs(members_csv: &Path, check_csv: &Path) -> Result<Vec<MetricPair>, MembersCsvError> {
    let mut half: BTreeMap<u64, [f64; 11]> = BTreeMap::new();
    let mut reader = MembersReader::open(check_csv)?;
    let mut row = MemberRow::default();
    while reader.next_row(&mut row)? {
        if row.status == Status::Ok {
            half.insert(row.member, row.metrics);
        }
    }
    let mut out = Vec::with_capacity(half.len());
    let mut reader = MembersReader::open(members_csv)?;
    while reader.next_row(&mut row)? {
        if let (Status::Ok, Some(h)) = (row.status, half.get(&row.member)) {
            out.push((row.metrics, *h));
        }
    }
    Ok(out)
}

/// The check section for the study in `members_csv` summarised by
/// `summary`, from its `check_csv`.
pub fn check_summary(
    members_csv: &Path,
    check_csv: &Path,
    summary: &Summary,
) -> Result<CheckSummary, MembersCsvError> {
    let pairs = pairs(members_csv, check_csv)?;
    let n = pairs.len();
    let changed = pairs
        .iter()
        .filter(|(d, h)| d[0] != h[0] || d[1] != h[1])
        .count();
    let mut warnings = Vec::new();
    let mut metrics = Vec::new();
    for (k, name) in Metrics::NAMES.iter().enumerate() {
        let mut rel: Vec<f64> = pairs
            .iter()
            .map(|(d, h)| relative_change(h[k], d[k]))
            .collect();
        let diffs: Vec<f64> = pairs.iter().map(|(d, h)| h[k] - d[k]).collect();
        let (change, change_se) = mean_and_se(&diffs);
        let stats = &summary.metrics[k];
        let study_ci95 = match (stats.mean, stats.sd) {
            (Some(m), Some(sd)) if stats.count > 0 => {
                let half = crate::stats::WILSON_Z95 * sd / (stats.count as f64).sqrt();
                Some([m - half, m + half])
            }
            _ => None,
        };
        let exceeds_interval = exceeds(change, change_se, stats.mean, study_ci95, None);
        if exceeds_interval {
            warnings.push(format!(
                "{name}: the study's mean moves by {change:.4e} at dt/2 (standard error {:.2e}), outside its \
                 95 % interval [{:.4e}, {:.4e}]: the step limits this mean more than the member count; \
                 halve simulation.dt_s",
                change_se.unwrap_or(0.0),
                study_ci95.map_or(0.0, |c| c[0]),
                study_ci95.map_or(0.0, |c| c[1]),
            ));
        }
        metrics.push(CheckedMetric {
            metric: (*name).to_owned(),
            median_relative_change: median(&mut rel),
            max_relative_change: rel.iter().copied().fold(0.0, f64::max),
            study_mean: stats.mean,
            study_ci95,
            change,
            change_se,
            mean_at_half_dt: stats.mean.map(|m| m + change),
            exceeds_interval,
        });
    }
    let rattles = |m: &[f64; 11]| (m[1] > 0.0) as u8 as f64;
    let diffs: Vec<f64> = pairs.iter().map(|(d, h)| rattles(h) - rattles(d)).collect();
    let (change, change_se) = mean_and_se(&diffs);
    let r = &summary.rattle;
    let study_ci95 = r.ci95_low.zip(r.ci95_high).map(|(lo, hi)| [lo, hi]);
    let exceeds_interval = exceeds(change, change_se, r.share, study_ci95, Some(1.0));
    if exceeds_interval {
        warnings.push(format!(
            "rattle probability: moves by {change:.4} at dt/2 (standard error {:.2e}), outside its 95 % interval; \
             halve simulation.dt_s",
            change_se.unwrap_or(0.0)
        ));
    }
    Ok(CheckSummary {
        members: n as u64,
        impact_counts_changed: if n > 0 {
            changed as f64 / n as f64
        } else {
            0.0
        },
        metrics,
        rattle: CheckedRattle {
            study_share: r.share,
            study_ci95,
            change,
            change_se,
            share_at_half_dt: r.share.map(|p| p + change),
            exceeds_interval,
        },
        warnings,
    })
}

impl CheckSummary {
    /// The check's lines of the table printed after a study.
    pub fn table(&self) -> String {
        let mut out = format!(
            "\ncheck at dt/2 ({} members; relative change per member, change of the study's mean):\n  impact counts changed for {:.1} % of them\n",
            self.members,
            100.0 * self.impact_counts_changed
        );
        for m in &self.metrics {
            let _ = writeln!(
                out,
                "  {:<24} change median {:.2e}  max {:.2e}  mean {:+.3e}{}",
                m.metric,
                m.median_relative_change,
                m.max_relative_change,
                m.change,
                if m.exceeds_interval {
                    "  beyond its 95 % CI"
                } else {
                    ""
                }
            );
        }
        let r = &self.rattle;
        let _ = writeln!(
            out,
            "  rattle probability       change {:+.4}{}",
            r.change,
            if r.exceeds_interval {
                "  beyond its 95 % CI"
            } else {
                ""
            }
        );
        out
    }
}

/// Runs the check of the shard `range` of `study` and writes `dir/check.csv`
/// (durably), or removes a stale one when the shard checks no member.
pub(crate) fn write_check(
    study: &Study,
    range: &Range<u64>,
    runner: &mut dyn MemberRunner,
    dir: &Path,
    stop: &StopFlag,
) -> Result<(), StudyError> {
    let path = dir.join(CHECK_CSV);
    match run_check(study, range, runner, stop)? {
        Some(text) => super::durable::write_durable(&path, text.as_bytes()),
        None => remove_if_exists(&path),
    }
}

/// The summary of the study in `dir`: its members.csv, and the check
/// section where `dir/check.csv` exists.
pub(crate) fn summarize_dir(dir: &Path) -> Result<Summary, StudyError> {
    let members_csv = dir.join(super::run::MEMBERS_CSV);
    let mut summary = super::summary::summarize(&members_csv)?;
    let check_csv = dir.join(CHECK_CSV);
    if check_csv.exists() {
        summary.check = Some(check_summary(&members_csv, &check_csv, &summary)?);
    }
    Ok(summary)
}

/// `out/check.csv` from the shards' check.csv files `checks` (in member
/// order, each the bytes merge read and verified: not read again, so a
/// shard changed since cannot slip in), as an unsharded run writes it, or
/// none when no shard has one.
pub(crate) fn merge_checks<'a>(
    checks: impl IntoIterator<Item = &'a [u8]>,
    out: &Path,
) -> Result<(), StudyError> {
    let mut text = Vec::new();
    for data in checks {
        let (header, rows) = match data.iter().position(|&b| b == b'\n') {
            Some(at) => (&data[..at], &data[at + 1..]),
            None => (data, &[][..]),
        };
        if text.is_empty() {
            text.extend_from_slice(header);
            text.push(b'\n');
        }
        text.extend_from_slice(rows);
    }
    let path = out.join(CHECK_CSV);
    if text.is_empty() {
        return remove_if_exists(&path);
    }
    super::durable::write_durable(&path, &text)
}
