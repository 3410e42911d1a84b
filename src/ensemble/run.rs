//! Running a study (or one shard of it) into a directory.

use super::members;
use super::plan::Study;
use super::runner::{MemberRunner, RunnerInfo};
use super::shard::Shard;
use super::study::Provenance;
use super::summary::{summarize, Summary};
use super::StudyError;
use crate::metrics::Metrics;
use rayon::prelude::*;
use std::fs;
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The files a study writes into its directory.
pub const MEMBERS_CSV: &str = "members.csv";
/// See [`MEMBERS_CSV`].
pub const SUMMARY_CSV: &str = "summary.csv";
/// See [`MEMBERS_CSV`].
pub const SUMMARY_JSON: &str = "summary.json";
/// See [`MEMBERS_CSV`].
pub const STUDY_TOML: &str = "study.toml";

/// How to run a study.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyOptions {
    /// Where members.csv, summary.csv, summary.json and study.toml go
    /// (created if missing; those four files are replaced).
    pub out_dir: PathBuf,
    /// Which members to run.
    pub shard: Shard,
    /// Members per chunk handed to the runner (`None`: the runner's choice).
    /// Results do not depend on it; memory grows with it.
    pub chunk_size: Option<usize>,
}

impl StudyOptions {
    /// The whole study into `out_dir`, chunks of the runner's choice.
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        StudyOptions {
            out_dir: out_dir.into(),
            shard: Shard::WHOLE,
            chunk_size: None,
        }
    }
}

/// What [`run_study`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyReport {
    /// The directory written.
    pub out_dir: PathBuf,
    /// The members run: [start, end).
    pub members: Range<u64>,
    /// The summary of those members (as in summary.csv / summary.json).
    pub summary: Summary,
    /// Where it ran.
    pub runner: RunnerInfo,
    /// The study hash of study.toml.
    pub study_hash: String,
    /// Wall time [s], sampling, simulation and writing included.
    pub wall_time_s: f64,
}

fn io_error(what: &str, path: &Path, e: impl std::fmt::Display) -> StudyError {
    StudyError::Run(format!("cannot {what} {}: {e}", path.display()))
}

/// Writes `text` to `path` (via a temporary file, so a reader never sees half of it).
pub(crate) fn write_file(path: &Path, text: &str) -> Result<(), StudyError> {
    let tmp = path.with_extension("partial");
    fs::write(&tmp, text).map_err(|e| io_error("write", &tmp, e))?;
    fs::rename(&tmp, path).map_err(|e| io_error("write", path, e))
}

/// Writes summary.csv and summary.json for the members.csv in `dir`.
pub(crate) fn write_summaries(dir: &Path) -> Result<Summary, StudyError> {
    let summary = summarize(&dir.join(MEMBERS_CSV)).map_err(StudyError::Run)?;
    write_file(&dir.join(SUMMARY_CSV), &summary.to_csv())?;
    write_file(&dir.join(SUMMARY_JSON), &summary.to_json())?;
    Ok(summary)
}

/// Runs the members of `options.shard` of `study` on `runner` and writes
/// members.csv (row by row as chunks complete, so memory is bounded by the
/// chunk size), summary.csv, summary.json and study.toml into
/// `options.out_dir`. `progress(done, total)` is called after each chunk
/// (members of this shard).
///
/// Every member of the shard is sampled and checked before any is
/// simulated: an invalid member is an [`StudyError::Input`] and nothing is
/// run. Jammed members (B <= 0) are written, not simulated; diverged members
/// are written with their time. Device and I/O failures are
/// [`StudyError::Run`].
pub fn run_study(
    study: &Study,
    options: &StudyOptions,
    runner: &mut dyn MemberRunner,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<StudyReport, StudyError> {
    let started = Instant::now();
    let range = options.shard.range(study.members());
    let total = range.end - range.start;
    let info = runner.describe();
    let precision = info.precision.name();
    let chunk = options
        .chunk_size
        .unwrap_or_else(|| runner.preferred_chunk())
        .max(1) as u64;

    // Check every member first: a bad distribution tail fails now, not hours in.
    range
        .clone()
        .into_par_iter()
        .try_for_each(|i| study.member(i).map(drop))?;

    let dir = &options.out_dir;
    fs::create_dir_all(dir).map_err(|e| io_error("create the directory", dir, e))?;
    // Old results go first, so that a failed run leaves no stale summary
    // beside a missing members.csv (study.toml is replaced at the end: it may
    // be the config being run).
    for name in [MEMBERS_CSV, SUMMARY_CSV, SUMMARY_JSON] {
        let p = dir.join(name);
        if p.exists() {
            fs::remove_file(&p).map_err(|e| io_error("replace", &p, e))?;
        }
    }
    let members_path = dir.join(MEMBERS_CSV);
    let partial = members_path.with_extension("csv.partial");
    let file = fs::File::create(&partial).map_err(|e| io_error("create", &partial, e))?;
    let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
    out.write_all(members::header_line(study.columns()).as_bytes())
        .map_err(|e| io_error("write", &partial, e))?;

    let sim = *study.sim_settings();
    progress(0, total);
    let mut text = String::new();
    let mut start = range.start;
    while start < range.end {
        let end = (start + chunk).min(range.end);
        let sampled: Vec<_> = (start..end)
            .into_par_iter()
            .map(|i| study.member(i))
            .collect::<Result<_, _>>()?;
        let to_run: Vec<_> = sampled.iter().filter_map(|m| m.params).collect();
        let results = if to_run.is_empty() {
            Vec::new()
        } else {
            runner.run(&to_run, &sim).map_err(StudyError::Run)?
        };
        if results.len() != to_run.len() {
            return Err(StudyError::Run(format!(
                "the {} runner returned {} results for {} members",
                info.device,
                results.len(),
                to_run.len()
            )));
        }
        let mut results = results.into_iter();
        text.clear();
        for m in &sampled {
            let metrics = match m.params {
                Some(_) => results.next().expect("one result per member"),
                None => Metrics::jammed(),
            };
            members::push_row(&mut text, m.index, &m.values, m.backlash_m, &metrics);
        }
        out.write_all(text.as_bytes())
            .map_err(|e| io_error("write", &partial, e))?;
        start = end;
        progress(end - range.start, total);
    }
    out.flush().map_err(|e| io_error("write", &partial, e))?;
    drop(out);
    fs::rename(&partial, &members_path).map_err(|e| io_error("write", &members_path, e))?;

    let summary = write_summaries(dir)?;
    let study_hash = study.hash(precision);
    let wall_time_s = started.elapsed().as_secs_f64();
    let provenance = Provenance {
        gearsim_version: env!("CARGO_PKG_VERSION").to_owned(),
        device: info.device.clone(),
        adapter: info.adapter.clone(),
        precision: precision.to_owned(),
        shard: options.shard.to_string(),
        member_range: [range.start, range.end],
        study_hash: study_hash.clone(),
        wall_time_s,
    };
    write_file(
        &dir.join(STUDY_TOML),
        &study_toml(&study.resolved_toml(), &provenance),
    )?;
    Ok(StudyReport {
        out_dir: dir.clone(),
        members: range,
        summary,
        runner: info,
        study_hash,
        wall_time_s,
    })
}

/// The separator between the resolved study and its provenance in study.toml.
pub(crate) const PROVENANCE_HEADER: &str = "\n[ensemble.provenance]\n";

/// study.toml: the resolved study (ending in one newline), a blank line,
/// then `[ensemble.provenance]`.
pub(crate) fn study_toml(resolved: &str, provenance: &Provenance) -> String {
    format!("{resolved}\n{}", provenance.to_toml_string())
}

/// Splits a study.toml into the resolved study and its provenance.
pub(crate) fn split_study_toml(text: &str) -> Option<(&str, &str)> {
    let at = text.find(PROVENANCE_HEADER)?;
    Some((&text[..at], &text[at + 1..]))
}
