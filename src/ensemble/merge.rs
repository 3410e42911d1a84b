//! `gearsim merge`: joins the shard directories of one study.
//!
//! Each shard's members.csv is checked against the SHA-256 its own manifest
//! and study.toml recorded when it finished, and every row's parameter
//! columns against those its (seed, member) gives: a shard whose file was
//! edited, or replaced by another seed's run, is refused, naming the shard
//! and the member.

use super::analysis::ANALYSIS_FILES;
use super::check::CHECK_CSV;
use super::durable::{DurableFile, FileRecord, Hasher, Manifest, CHUNKS_DIR, MANIFEST_JSON};
use super::lock::{DirLock, LOCK_FILE};
use super::plan::{study_hash, Study};
use super::run::{
    split_study_toml, study_toml, write_file, write_summaries, MEMBERS_CSV, STUDY_TOML,
    SUMMARY_CSV, SUMMARY_JSON,
};
use super::study::{DeviceShare, Provenance, StudyConfig};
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

fn input(msg: impl Into<String>) -> StudyError {
    StudyError::Input(msg.into())
}

fn read_shard(dir: &Path) -> Result<ShardDir, StudyError> {
    let manifest = Manifest::read(dir)?;
    if let Some(m) = &manifest {
        if m.complete.is_none() {
            let done: u64 = m.chunks.iter().map(|c| c.end - c.first).sum();
            let [a, b] = m.member_range;
            return Err(input(format!(
                "{} holds an unfinished study (shard {}, {done} of its {} members done); finish it with \
                 `gearsim ensemble CONFIG --out {} --resume` (and the shard's other flags) and merge again",
                dir.display(),
                m.shard,
                b - a,
                dir.display()
            )));
        }
    }
    let path = dir.join(STUDY_TOML);
    let text = fs::read_to_string(&path).map_err(|e| {
        input(format!(
            "{}: {e}; is {} the output directory of `gearsim ensemble`?",
            path.display(),
            dir.display()
        ))
    })?;
    let (resolved, rest) = split_study_toml(&text).ok_or_else(|| {
        input(format!(
            "{}: no [ensemble.provenance] table; was it written by `gearsim ensemble`?",
            path.display()
        ))
    })?;
    let table: toml::Table = rest
        .parse()
        .map_err(|e| input(format!("{}: {e}", path.display())))?;
    let provenance: Provenance = table
        .get("ensemble")
        .and_then(|e| e.get("provenance"))
        .cloned()
        .ok_or_else(|| {
            input(format!(
                "{}: no [ensemble.provenance] table",
                path.display()
            ))
        })?
        .try_into()
        .map_err(|e| input(format!("{}: [ensemble.provenance]: {e}", path.display())))?;
    if study_hash(resolved, &provenance.precision) != provenance.study_hash {
        return Err(input(format!(
            "{}: the study hash does not match the file (was it edited?); rerun that shard",
            path.display()
        )));
    }
    let study = Study::load(&path, None, None)?;
    let members_sha256 = recorded_hash(dir, manifest.as_ref(), &provenance)?;
    if let Some(m) = &manifest {
        verify_check(dir, m)?;
    }
    Ok(ShardDir {
        dir: dir.to_owned(),
        resolved: resolved.to_owned(),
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
    Err(input(format!(
        "{}: {} the shard's manifest records; rerun that shard with --resume (it runs the check again)",
        path.display(),
        if now.is_some() { "differs from what" } else { "is missing, unlike what" }
    )))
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
        (Some(a), Some(b)) if a != b => Err(input(format!(
            "{}: the SHA-256 of members.csv in {MANIFEST_JSON} ({}...) and in {STUDY_TOML} ({}...) differ (one was \
             edited); rerun that shard",
            dir.display(),
            &a[..a.len().min(12)],
            &b[..b.len().min(12)]
        ))),
        (Some(h), _) | (None, Some(h)) => Ok(h),
        (None, None) => Err(input(format!(
            "{}: neither {MANIFEST_JSON} nor {STUDY_TOML} records the SHA-256 of its members.csv (written by an older \
             gearsim?), so its content cannot be checked; rerun that shard",
            dir.display()
        ))),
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
/// Refused ([`StudyError::Input`]): shards of different studies (config,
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
        return Err(input("merge needs at least one shard directory"));
    }
    let mut shards = dirs
        .iter()
        .map(|d| read_shard(d))
        .collect::<Result<Vec<_>, _>>()?;
    let first = &shards[0];
    for s in &shards[1..] {
        if s.provenance.study_hash != first.provenance.study_hash {
            return Err(input(format!(
                "{} and {} are shards of different studies (study hashes {} and {}: their config, members, seed \
                 or precision differ); merge only the shards of one study",
                first.dir.display(),
                s.dir.display(),
                &first.provenance.study_hash[..12],
                &s.provenance.study_hash[..12]
            )));
        }
    }
    let members = StudyConfig::from_toml_str(&first.resolved)
        .map_err(input)?
        .ok_or_else(|| {
            input(format!(
                "{}: no [ensemble] table",
                first.dir.join(STUDY_TOML).display()
            ))
        })?
        .members;
    shards.sort_by_key(|s| s.provenance.member_range);
    let mut next = 0u64;
    let mut prev: Option<&ShardDir> = None;
    for s in &shards {
        let [a, b] = s.provenance.member_range;
        if a < next {
            let p = prev.expect("a shard before");
            return Err(input(format!(
                "shards overlap: {} holds members {a}..{b} and {} holds {}..{}; give each shard once",
                s.dir.display(),
                p.dir.display(),
                p.provenance.member_range[0],
                p.provenance.member_range[1]
            )));
        }
        if a > next {
            return Err(input(format!(
                "members {next}..{a} of the {members} are missing: no shard directory holds them (run the missing \
                 shard and merge again)"
            )));
        }
        next = b;
        prev = Some(s);
    }
    if next != members {
        return Err(input(format!(
            "members {next}..{members} of the {members} are missing: no shard directory holds them (run the missing \
             shard and merge again)"
        )));
    }
    if let Some(s) = shards.iter().find(|s| same_dir(&s.dir, out_dir)) {
        return Err(input(format!(
            "--out {} is one of the shard directories; merge into a new directory",
            s.dir.display()
        )));
    }

    if out_dir.exists() && !out_dir.is_dir() {
        return Err(input(format!(
            "--out {}: exists and is not a directory",
            out_dir.display()
        )));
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
        for name in [
            MEMBERS_CSV,
            CHECK_CSV,
            SUMMARY_CSV,
            SUMMARY_JSON,
            STUDY_TOML,
        ]
        .into_iter()
        .chain(ANALYSIS_FILES)
        {
            let _ = fs::remove_file(out_dir.join(name));
        }
    }
    written
}

/// An `out_dir` that holds files (other than the lock) is refused unless `force`.
fn refuse_unless_forced(out_dir: &Path, force: bool) -> Result<(), StudyError> {
    let mut names: Vec<String> = fs::read_dir(out_dir)
        .map_err(|e| StudyError::Run(format!("cannot read {}: {e}", out_dir.display())))?
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n != LOCK_FILE)
        .collect();
    if names.is_empty() || force {
        return Ok(());
    }
    names.sort();
    let more = if names.len() > 5 { ", ..." } else { "" };
    names.truncate(5);
    Err(input(format!(
        "--out {} already holds files ({}{more}); merge into a new or empty directory, or pass --force to replace \
         the study files there (manifest.json, chunks/, members.csv, summaries, study.toml; other files are left)",
        out_dir.display(),
        names.join(", ")
    )))
}

/// Removes the files of a study that `out_dir` held (--force), but members.csv
/// (replaced by the merge's).
fn remove_old_study(out_dir: &Path) -> Result<(), StudyError> {
    for name in [
        MANIFEST_JSON,
        CHECK_CSV,
        SUMMARY_CSV,
        SUMMARY_JSON,
        STUDY_TOML,
    ]
    .into_iter()
    .chain(ANALYSIS_FILES)
    {
        let path = out_dir.join(name);
        match fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(StudyError::Run(format!(
                    "cannot remove {}: {e}",
                    path.display()
                )))
            }
            _ => {}
        }
    }
    let chunks = out_dir.join(CHUNKS_DIR);
    if chunks.is_dir() {
        fs::remove_dir_all(&chunks)
            .map_err(|e| StudyError::Run(format!("cannot remove {}: {e}", chunks.display())))?;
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
        let run = |e: std::io::Error| StudyError::Run(format!("{}: {e}", src.display()));
        let f = fs::File::open(&src).map_err(|e| input(format!("{}: {e}", src.display())))?;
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
                return Err(input(format!(
                    "{}: its columns differ from those of {}; the shards are not of one study",
                    src.display(),
                    shards[0].dir.join(MEMBERS_CSV).display()
                )))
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
                return Err(input(format!(
                    "{} (shard {shard}): line {} should be member {expected} of the shard's members {a}..{b}; the \
                     file is damaged or incomplete, rerun that shard",
                    src.display(),
                    expected - a + 2
                )));
            }
            s.study.check_row(expected, &line).map_err(|why| {
                input(format!(
                    "{} (shard {shard}): line {}: {why}; this is not the shard's own result, rerun that shard",
                    src.display(),
                    expected - a + 2
                ))
            })?;
            own.update(&line);
            out.write(&line)?;
            merged.update(&line);
            expected += 1;
        }
        if expected != b {
            return Err(input(format!(
                "{} (shard {shard}): holds members {a}..{expected}, its study.toml says {a}..{b}; the file is \
                 incomplete, rerun that shard",
                src.display()
            )));
        }
        let got = own.finish().sha256;
        if got != s.members_sha256 {
            return Err(input(format!(
                "{} (shard {shard}): its SHA-256 is {}..., the shard recorded {}... when it finished (members.csv \
                 was changed since); rerun that shard",
                src.display(),
                &got[..12],
                &s.members_sha256[..s.members_sha256.len().min(12)]
            )));
        }
    }
    Ok(merged.finish())
}
