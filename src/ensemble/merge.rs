//! `gearsim merge`: joins the shard directories of one study.
//!
//! Each shard's members.csv is checked against the SHA-256 its own manifest
//! and study.toml recorded when it finished, and every row's parameter
//! columns against those its (seed, member) gives: a shard whose file was
//! edited, or replaced by another seed's run, is refused, naming the shard
//! and the member.

use super::analysis::ANALYSIS_FILES;
use super::check::CHECK_CSV;
use super::durable::{
    io_err, short_hash, DurableFile, FileRecord, Hasher, Manifest, CHUNKS_DIR, MANIFEST_JSON,
};
use super::lock::{DirLock, LOCK_FILE};
use super::member::{read_study_toml, ProvenanceError, StudyTomlProblem};
use super::plan::{ParamColumnsError, Study};
use super::run::{
    remove_if_exists, study_toml, write_file, write_summaries, MEMBERS_CSV, STUDY_TOML,
    SUMMARY_CSV, SUMMARY_JSON,
};
use super::study::{DeviceShare, Provenance};
use super::summary::Summary;
use super::StudyError;
use std::fs;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

/// One shard directory, read.
#[derive(Clone, Debug)]
struct ShardDir {
    dir: PathBuf,
    resolved: String,
    provenance: Provenance,
    /// The study, from its study.toml: re-derives the parameter columns.
    study: Study,
    /// The SHA-256 of members.csv its manifest and study.toml recorded.
    members_sha256: String,
}

/// What [`merge_studies`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeReport {
    /// The directory written.
    pub out_dir: PathBuf,
    /// Members of the study.
    pub members: u64,
    /// Shards merged.
    pub shards: usize,
    /// The summary of the whole study.
    pub summary: Summary,
    /// The study hash.
    pub study_hash: String,
}

/// Why shards do not merge (bad input: [`MergeError::is_bad_input`]), or
/// why reading one failed.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// No shard given.
    #[error("merge needs at least one shard directory")]
    NoShards,
    /// A shard still running or stopped.
    #[error(
        "{dir} holds an unfinished study (shard {shard}, {done} of its {members} members done); finish it with \
         `gearsim ensemble CONFIG --out {dir} --resume` (and the shard's other flags) and merge again",
        dir = dir.display()
    )]
    Unfinished {
        /// The shard directory.
        dir: PathBuf,
        /// Its shard.
        shard: String,
        /// Members done.
        done: u64,
        /// Its members.
        members: u64,
    },
    /// A directory without a readable study.toml.
    #[error(
        "{path}: {source}; is {dir} the output directory of `gearsim ensemble`?",
        path = path.display(),
        dir = dir.display()
    )]
    NoStudyToml {
        /// Its study.toml.
        path: PathBuf,
        /// The directory.
        dir: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A study.toml without provenance.
    #[error(
        "{path}: no [ensemble.provenance] table; was it written by `gearsim ensemble`?",
        path = path.display()
    )]
    NoProvenance {
        /// The study.toml.
        path: PathBuf,
    },
    /// A provenance that is not one.
    #[error(transparent)]
    Provenance(#[from] ProvenanceError),
    /// A study.toml whose hash is not its text's.
    #[error(
        "{path}: the study hash does not match the file (was it edited?); rerun that shard",
        path = path.display()
    )]
    StudyHash {
        /// The study.toml.
        path: PathBuf,
    },
    /// check.csv is not the one the manifest records.
    #[error(
        "{path}: {} the shard's manifest records; rerun that shard with --resume (it runs the check again)",
        if *missing { "is missing, unlike what" } else { "differs from what" },
        path = path.display()
    )]
    CheckCsv {
        /// The check.csv.
        path: PathBuf,
        /// Whether it is missing (else it differs).
        missing: bool,
    },
    /// Manifest and study.toml record different hashes of members.csv.
    #[error(
        "{dir}: the SHA-256 of members.csv in {MANIFEST_JSON} ({}...) and in {STUDY_TOML} ({}...) differ (one \
         was edited); rerun that shard",
        short_hash(in_manifest),
        short_hash(in_study_toml),
        dir = dir.display()
    )]
    HashesDiffer {
        /// The shard directory.
        dir: PathBuf,
        /// The manifest's hash.
        in_manifest: String,
        /// The study.toml's hash.
        in_study_toml: String,
    },
    /// Neither records a hash of members.csv.
    #[error(
        "{dir}: neither {MANIFEST_JSON} nor {STUDY_TOML} records the SHA-256 of its members.csv (written by an \
         older gearsim?), so its content cannot be checked; rerun that shard",
        dir = dir.display()
    )]
    NoHash {
        /// The shard directory.
        dir: PathBuf,
    },
    /// Shards of two studies.
    #[error(
        "{first} and {other} are shards of different studies (study hashes {} and {}: their config, members, \
         seed or precision differ); merge only the shards of one study",
        short_hash(first_hash),
        short_hash(other_hash),
        first = first.display(),
        other = other.display()
    )]
    DifferentStudies {
        /// The first shard.
        first: PathBuf,
        /// The other shard.
        other: PathBuf,
        /// The first's study hash.
        first_hash: String,
        /// The other's.
        other_hash: String,
    },
    /// Two shards hold the same members.
    #[error(
        "shards overlap: {dir} holds members {}..{} and {prev} holds {}..{}; give each shard once",
        range[0],
        range[1],
        prev_range[0],
        prev_range[1],
        dir = dir.display(),
        prev = prev.display()
    )]
    Overlap {
        /// The shard.
        dir: PathBuf,
        /// Its members.
        range: [u64; 2],
        /// The shard before it.
        prev: PathBuf,
        /// Its members.
        prev_range: [u64; 2],
    },
    /// Members no shard holds.
    #[error(
        "members {from}..{to} of the {members} are missing: no shard directory holds them (run the missing \
         shard and merge again)"
    )]
    Missing {
        /// The first missing member.
        from: u64,
        /// One past the last.
        to: u64,
        /// The study's members.
        members: u64,
    },
    /// `--out` is a shard.
    #[error("--out {dir} is one of the shard directories; merge into a new directory", dir = dir.display())]
    OutIsShard {
        /// The shard directory.
        dir: PathBuf,
    },
    /// `--out` names a file.
    #[error("--out {path}: exists and is not a directory", path = path.display())]
    OutNotADirectory {
        /// The path given.
        path: PathBuf,
    },
    /// `--out` holds files, and no `--force`.
    #[error(
        "--out {dir} already holds files ({shown}); merge into a new or empty directory, or pass --force to \
         replace the study files there (manifest.json, chunks/, members.csv, summaries, study.toml; other files \
         are left)",
        dir = dir.display()
    )]
    OutHoldsFiles {
        /// The directory.
        dir: PathBuf,
        /// Its first file names, comma-separated.
        shown: String,
    },
    /// A shard's members.csv cannot be opened.
    #[error("{path}: {source}", path = path.display())]
    OpenMembers {
        /// The members.csv.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A shard's members.csv could not be read (a failed run, not input).
    #[error("{path}: {source}", path = path.display())]
    ReadMembers {
        /// The members.csv.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Another header than the first shard's.
    #[error(
        "{path}: its columns differ from those of {first}; the shards are not of one study",
        path = path.display(),
        first = first.display()
    )]
    Columns {
        /// The members.csv.
        path: PathBuf,
        /// The first shard's.
        first: PathBuf,
    },
    /// A line that is not the member expected next.
    #[error(
        "{path} (shard {shard}): line {line} should be member {expected} of the shard's members {}..{}; the \
         file is damaged or incomplete, rerun that shard",
        range[0],
        range[1],
        path = path.display()
    )]
    Line {
        /// The members.csv.
        path: PathBuf,
        /// Its shard.
        shard: String,
        /// The 1-based line.
        line: u64,
        /// The member expected there.
        expected: u64,
        /// The shard's members.
        range: [u64; 2],
    },
    /// A row whose parameter columns its (seed, member) does not give.
    #[error(
        "{path} (shard {shard}): line {line}: {source}; this is not the shard's own result, rerun that shard",
        path = path.display()
    )]
    Row {
        /// The members.csv.
        path: PathBuf,
        /// Its shard.
        shard: String,
        /// The 1-based line.
        line: u64,
        /// What differs.
        #[source]
        source: Box<ParamColumnsError>,
    },
    /// Fewer members than the shard holds.
    #[error(
        "{path} (shard {shard}): holds members {}..{got_end}, its study.toml says {}..{}; the file is \
         incomplete, rerun that shard",
        range[0],
        range[0],
        range[1],
        path = path.display()
    )]
    Incomplete {
        /// The members.csv.
        path: PathBuf,
        /// Its shard.
        shard: String,
        /// One past the last member found.
        got_end: u64,
        /// The shard's members.
        range: [u64; 2],
    },
    /// members.csv changed since the shard finished.
    #[error(
        "{path} (shard {shard}): its SHA-256 is {}..., the shard recorded {}... when it finished (members.csv \
         was changed since); rerun that shard",
        short_hash(got),
        short_hash(recorded),
        path = path.display()
    )]
    Changed {
        /// The members.csv.
        path: PathBuf,
        /// Its shard.
        shard: String,
        /// Its SHA-256 now.
        got: String,
        /// The one recorded.
        recorded: String,
    },
}

impl MergeError {
    /// Whether the shards or `--out` are at fault (the command line exits 2)
    /// rather than the reading of a file.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, MergeError::ReadMembers { .. })
    }
}

fn read_shard(dir: &Path) -> Result<ShardDir, StudyError> {
    let manifest = Manifest::read(dir)?;
    if let Some(m) = &manifest {
        if m.complete.is_none() {
            let done: u64 = m.chunks.iter().map(|c| c.end - c.first).sum();
            let [a, b] = m.member_range;
            return Err(MergeError::Unfinished {
                dir: dir.to_owned(),
                shard: m.shard.clone(),
                done,
                members: b - a,
            }
            .into());
        }
    }
    let path = dir.join(STUDY_TOML);
    let (resolved, provenance, study) = read_study_toml(dir).map_err(|problem| match problem {
        StudyTomlProblem::Read(source) => MergeError::NoStudyToml {
            path,
            dir: dir.to_owned(),
            source,
        }
        .into(),
        StudyTomlProblem::NoProvenance => MergeError::NoProvenance { path }.into(),
        StudyTomlProblem::Provenance(e) => MergeError::from(e).into(),
        StudyTomlProblem::Hash => MergeError::StudyHash { path }.into(),
        StudyTomlProblem::Study(e) => e,
    })?;
    let members_sha256 = recorded_hash(dir, manifest.as_ref(), &provenance)?;
    if let Some(m) = &manifest {
        verify_check(dir, m)?;
    }
    Ok(ShardDir {
        dir: dir.to_owned(),
        resolved,
        provenance,
        study,
        members_sha256,
    })
}

/// The shard's check.csv is the one its manifest recorded (or absent where
/// it recorded none): the merged summaries are computed from it.
fn verify_check(dir: &Path, manifest: &Manifest) -> Result<(), StudyError> {
    let path = dir.join(CHECK_CSV);
    let now = super::durable::hash_file(&path).ok();
    if now.as_ref() == manifest.outputs.get(CHECK_CSV) {
        return Ok(());
    }
    Err(MergeError::CheckCsv {
        path,
        missing: now.is_none(),
    }
    .into())
}

/// The SHA-256 of members.csv that the shard recorded: its manifest's and
/// its study.toml's, which must agree; refused when neither has one.
fn recorded_hash(
    dir: &Path,
    manifest: Option<&Manifest>,
    provenance: &Provenance,
) -> Result<String, StudyError> {
    let in_manifest = manifest.and_then(|m| m.complete.as_ref().map(|c| c.sha256.clone()));
    match (in_manifest, provenance.members_sha256.clone()) {
        (Some(a), Some(b)) if a != b => Err(MergeError::HashesDiffer {
            dir: dir.to_owned(),
            in_manifest: a,
            in_study_toml: b,
        }
        .into()),
        (Some(h), _) | (None, Some(h)) => Ok(h),
        (None, None) => Err(MergeError::NoHash {
            dir: dir.to_owned(),
        }
        .into()),
    }
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (fs::canonicalize(a), fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Checks that `dirs` are the shards of one study covering each member
/// exactly once, then writes into `out_dir` the study's members.csv (byte for
/// byte what an unsharded run writes), summary.csv, summary.json and
/// study.toml (its provenance: shard `0/1`, all members, the devices of the
/// shards, the summed wall time).
///
/// Refused ([`MergeError`], bad input): shards of different studies (config,
/// members, seed or precision differ), overlapping or missing member ranges,
/// a shard whose members.csv differs from its recorded SHA-256 or holds
/// parameter columns that its (seed, member) does not give, an `out_dir`
/// that is one of the shard directories, and an `out_dir` that holds files
/// (see [`merge_studies_with`]). A failed merge leaves nothing in `out_dir`.
pub fn merge_studies(dirs: &[PathBuf], out_dir: &Path) -> Result<MergeReport, StudyError> {
    merge_studies_with(dirs, out_dir, false)
}

/// [`merge_studies`]; with `force`, an `out_dir` holding files is merged
/// into: gearsim's files there (manifest.json, chunks/, members.csv,
/// summary.csv, summary.json, study.toml) are replaced or removed once the
/// merge has succeeded, other files are left.
pub fn merge_studies_with(
    dirs: &[PathBuf],
    out_dir: &Path,
    force: bool,
) -> Result<MergeReport, StudyError> {
    if dirs.is_empty() {
        return Err(MergeError::NoShards.into());
    }
    let mut shards = dirs
        .iter()
        .map(|d| read_shard(d))
        .collect::<Result<Vec<_>, _>>()?;
    let first = &shards[0];
    for s in &shards[1..] {
        if s.provenance.study_hash != first.provenance.study_hash {
            return Err(MergeError::DifferentStudies {
                first: first.dir.clone(),
                other: s.dir.clone(),
                first_hash: first.provenance.study_hash.clone(),
                other_hash: s.provenance.study_hash.clone(),
            }
            .into());
        }
    }
    let members = first.study.members();
    shards.sort_by_key(|s| s.provenance.member_range);
    let mut next = 0u64;
    let mut prev: Option<&ShardDir> = None;
    for s in &shards {
        let [a, b] = s.provenance.member_range;
        if a < next {
            let p = prev.expect("a shard before");
            return Err(MergeError::Overlap {
                dir: s.dir.clone(),
                range: [a, b],
                prev: p.dir.clone(),
                prev_range: p.provenance.member_range,
            }
            .into());
        }
        if a > next {
            return Err(MergeError::Missing {
                from: next,
                to: a,
                members,
            }
            .into());
        }
        next = b;
        prev = Some(s);
    }
    if next != members {
        return Err(MergeError::Missing {
            from: next,
            to: members,
            members,
        }
        .into());
    }
    if let Some(s) = shards.iter().find(|s| same_dir(&s.dir, out_dir)) {
        return Err(MergeError::OutIsShard { dir: s.dir.clone() }.into());
    }

    if out_dir.exists() && !out_dir.is_dir() {
        return Err(MergeError::OutNotADirectory {
            path: out_dir.to_owned(),
        }
        .into());
    }
    let _lock = DirLock::acquire(out_dir)?;
    refuse_unless_forced(out_dir, force)?;
    let mut out = DurableFile::create(&out_dir.join(MEMBERS_CSV))?;
    let merged = concatenate(&shards, &mut out)?;
    if force {
        remove_old_study(out_dir)?;
    }
    out.commit()?;
    let written = finish(&shards, out_dir, members, merged);
    if written.is_err() {
        // Leave nothing half done: no members.csv without its summaries.
        for name in std::iter::once(MEMBERS_CSV).chain(written_from_members()) {
            let _ = fs::remove_file(out_dir.join(name));
        }
    }
    written
}

/// The files a merge writes after members.csv (from it and the shards).
fn written_from_members() -> impl Iterator<Item = &'static str> {
    [CHECK_CSV, SUMMARY_CSV, SUMMARY_JSON, STUDY_TOML]
        .into_iter()
        .chain(ANALYSIS_FILES)
}

/// An `out_dir` that holds files (other than the lock) is refused unless `force`.
fn refuse_unless_forced(out_dir: &Path, force: bool) -> Result<(), StudyError> {
    let mut names: Vec<String> = fs::read_dir(out_dir)
        .map_err(|e| io_err("read", out_dir, e))?
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n != LOCK_FILE)
        .collect();
    if names.is_empty() || force {
        return Ok(());
    }
    names.sort();
    let more = if names.len() > 5 { ", ..." } else { "" };
    names.truncate(5);
    Err(MergeError::OutHoldsFiles {
        dir: out_dir.to_owned(),
        shown: names.join(", ") + more,
    }
    .into())
}

/// Removes the files of a study that `out_dir` held (--force), but members.csv
/// (replaced by the merge's).
fn remove_old_study(out_dir: &Path) -> Result<(), StudyError> {
    for name in std::iter::once(MANIFEST_JSON).chain(written_from_members()) {
        remove_if_exists(&out_dir.join(name))?;
    }
    let chunks = out_dir.join(CHUNKS_DIR);
    if chunks.is_dir() {
        fs::remove_dir_all(&chunks).map_err(|e| io_err("remove", &chunks, e))?;
    }
    Ok(())
}

/// The summaries and study.toml of a merged members.csv.
fn finish(
    shards: &[ShardDir],
    out_dir: &Path,
    members: u64,
    merged: FileRecord,
) -> Result<MergeReport, StudyError> {
    let shard_dirs: Vec<&Path> = shards.iter().map(|s| s.dir.as_path()).collect();
    super::check::merge_checks(&shard_dirs, out_dir)?;
    let summary = write_summaries(out_dir, &shards[0].study)?;

    let join_unique = |f: &dyn Fn(&Provenance) -> &str| {
        let mut v: Vec<&str> = Vec::new();
        for s in shards {
            let x = f(&s.provenance);
            if !v.contains(&x) {
                v.push(x);
            }
        }
        v.join(", ")
    };
    let p0 = &shards[0].provenance;
    let mut devices = Vec::new();
    for s in shards {
        DeviceShare::add_all(&mut devices, &s.provenance.devices);
    }
    let provenance = Provenance {
        gearsim_version: join_unique(&|p| &p.gearsim_version),
        device: join_unique(&|p| &p.device),
        adapter: join_unique(&|p| &p.adapter),
        precision: p0.precision.clone(),
        shard: "0/1".to_owned(),
        member_range: [0, members],
        study_hash: p0.study_hash.clone(),
        wall_time_s: shards.iter().map(|s| s.provenance.wall_time_s).sum(),
        resumed: shards.iter().map(|s| s.provenance.resumed).sum(),
        fallback_cpu: shards.iter().any(|s| s.provenance.fallback_cpu),
        fallback_from_chunk: shards.iter().find_map(|s| s.provenance.fallback_from_chunk),
        fallback_error: shards
            .iter()
            .find_map(|s| s.provenance.fallback_error.clone()),
        members_sha256: Some(merged.sha256),
        devices,
    };
    write_file(
        &out_dir.join(STUDY_TOML),
        &study_toml(&shards[0].resolved, &provenance),
    )?;
    Ok(MergeReport {
        out_dir: out_dir.to_owned(),
        members,
        shards: shards.len(),
        summary,
        study_hash: provenance.study_hash,
    })
}

/// Joins the shards' members.csv into `out`: one header, the rows copied as
/// they are, each checked to be the member expected next with the parameter
/// columns of its (seed, member), and each shard's file against its recorded
/// SHA-256. Returns the merged file's length and hash.
fn concatenate(shards: &[ShardDir], out: &mut DurableFile) -> Result<FileRecord, StudyError> {
    let mut merged = Hasher::default();
    let mut header: Option<Vec<u8>> = None;
    let mut line = Vec::new();
    for s in shards {
        let src = s.dir.join(MEMBERS_CSV);
        let run = |source| MergeError::ReadMembers {
            path: src.clone(),
            source,
        };
        let f = fs::File::open(&src).map_err(|source| MergeError::OpenMembers {
            path: src.clone(),
            source,
        })?;
        let mut r = BufReader::with_capacity(1 << 20, f);
        let mut own = Hasher::default();
        line.clear();
        r.read_until(b'\n', &mut line).map_err(run)?;
        own.update(&line);
        match &header {
            None => {
                out.write(&line)?;
                merged.update(&line);
                header = Some(line.clone());
            }
            Some(h) if *h == line => {}
            Some(_) => {
                return Err(MergeError::Columns {
                    path: src,
                    first: shards[0].dir.join(MEMBERS_CSV),
                }
                .into())
            }
        }
        let [a, b] = s.provenance.member_range;
        let shard = &s.provenance.shard;
        let mut expected = a;
        loop {
            line.clear();
            if r.read_until(b'\n', &mut line).map_err(run)? == 0 {
                break;
            }
            let id = line
                .split(|&c| c == b',')
                .next()
                .and_then(|f| std::str::from_utf8(f).ok()?.parse::<u64>().ok());
            if id != Some(expected) || expected >= b || line.last() != Some(&b'\n') {
                return Err(MergeError::Line {
                    path: src,
                    shard: shard.clone(),
                    line: expected - a + 2,
                    expected,
                    range: [a, b],
                }
                .into());
            }
            s.study
                .check_row(expected, &line)
                .map_err(|source| MergeError::Row {
                    path: src.clone(),
                    shard: shard.clone(),
                    line: expected - a + 2,
                    source: Box::new(source),
                })?;
            own.update(&line);
            out.write(&line)?;
            merged.update(&line);
            expected += 1;
        }
        if expected != b {
            return Err(MergeError::Incomplete {
                path: src,
                shard: shard.clone(),
                got_end: expected,
                range: [a, b],
            }
            .into());
        }
        let got = own.finish().sha256;
        if got != s.members_sha256 {
            return Err(MergeError::Changed {
                path: src,
                shard: shard.clone(),
                got,
                recorded: s.members_sha256.clone(),
            }
            .into());
        }
    }
    Ok(merged.finish())
}
