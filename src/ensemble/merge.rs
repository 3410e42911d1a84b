//! `gearsim merge`: joins the shard directories of one study.

use super::plan::study_hash;
use super::run::{
    split_study_toml, study_toml, write_file, write_summaries, MEMBERS_CSV, STUDY_TOML,
};
use super::study::{Provenance, StudyConfig};
use super::summary::Summary;
use super::StudyError;
use std::fs;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

/// One shard directory, read.
#[derive(Clone, Debug)]
struct ShardDir {
    dir: PathBuf,
    resolved: String,
    provenance: Provenance,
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
    if let Some(m) = super::durable::Manifest::read(dir)? {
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
    Ok(ShardDir {
        dir: dir.to_owned(),
        resolved: resolved.to_owned(),
        provenance,
    })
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
/// and an `out_dir` that is one of the shard directories.
pub fn merge_studies(dirs: &[PathBuf], out_dir: &Path) -> Result<MergeReport, StudyError> {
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

    fs::create_dir_all(out_dir)
        .map_err(|e| StudyError::Run(format!("cannot create {}: {e}", out_dir.display())))?;
    let out_path = out_dir.join(MEMBERS_CSV);
    let partial = out_path.with_extension("csv.partial");
    concatenate(&shards, &partial)?;
    fs::rename(&partial, &out_path)
        .map_err(|e| StudyError::Run(format!("cannot write {}: {e}", out_path.display())))?;
    super::durable::sync_dir(out_dir)
        .map_err(|e| StudyError::Run(format!("cannot sync {}: {e}", out_dir.display())))?;
    let shard_dirs: Vec<&Path> = shards.iter().map(|s| s.dir.as_path()).collect();
    super::check::merge_checks(&shard_dirs, out_dir)?;
    let summary = write_summaries(out_dir)?;

    let join_unique = |f: &dyn Fn(&Provenance) -> &str| {
        let mut v: Vec<&str> = Vec::new();
        for s in &shards {
            let x = f(&s.provenance);
            if !v.contains(&x) {
                v.push(x);
            }
        }
        v.join(", ")
    };
    let p0 = &shards[0].provenance;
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

/// Joins the shards' members.csv into `path`: one header, the rows copied as
/// they are, each checked to be the member expected next.
fn concatenate(shards: &[ShardDir], path: &Path) -> Result<(), StudyError> {
    let run = |e: std::io::Error, p: &Path| StudyError::Run(format!("{}: {e}", p.display()));
    let file = fs::File::create(path).map_err(|e| run(e, path))?;
    let mut out = BufWriter::with_capacity(1 << 20, file);
    let mut header: Option<Vec<u8>> = None;
    let mut line = Vec::new();
    for s in shards {
        let src = s.dir.join(MEMBERS_CSV);
        let f = fs::File::open(&src).map_err(|e| input(format!("{}: {e}", src.display())))?;
        let mut r = BufReader::with_capacity(1 << 20, f);
        line.clear();
        r.read_until(b'\n', &mut line).map_err(|e| run(e, &src))?;
        match &header {
            None => {
                out.write_all(&line).map_err(|e| run(e, path))?;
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
        let mut expected = a;
        loop {
            line.clear();
            if r.read_until(b'\n', &mut line).map_err(|e| run(e, &src))? == 0 {
                break;
            }
            let id = line
                .split(|&c| c == b',')
                .next()
                .and_then(|f| std::str::from_utf8(f).ok()?.parse::<u64>().ok());
            if id != Some(expected) || expected >= b || line.last() != Some(&b'\n') {
                return Err(input(format!(
                    "{}: line {} should be member {expected} of the shard's members {a}..{b}; the file is damaged or \
                     incomplete, rerun that shard",
                    src.display(),
                    expected - a + 2
                )));
            }
            out.write_all(&line).map_err(|e| run(e, path))?;
            expected += 1;
        }
        if expected != b {
            return Err(input(format!(
                "{}: holds members {a}..{expected}, its study.toml says {a}..{b}; the file is incomplete, rerun that shard",
                src.display()
            )));
        }
    }
    out.flush().map_err(|e| run(e, path))?;
    out.get_ref().sync_all().map_err(|e| run(e, path))
}
