//! The default study, configs/backlash_mc.toml (the README's main job).

use gearsim::ensemble::{run_study, CpuRunner, Study, StudyOptions, StudyReport};
use gearsim::simulate::Precision;
use std::path::{Path, PathBuf};

fn config_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/backlash_mc.toml")
}

fn default_study() -> Study {
    Study::load(&config_path(), None, None).unwrap_or_else(|e| panic!("{e}"))
}

/// The default study with `members` members of `duration_s`, at `dt_s`.
fn variant(members: u64, duration_s: f64, dt_s: f64) -> Study {
    let study = default_study();
    let mut config = study.config().clone();
    config.simulation.duration_s = duration_s;
    config.simulation.dt_s = dt_s;
    let mut ensemble = study.ensemble().clone();
    ensemble.members = members;
    Study::new(config, ensemble).unwrap_or_else(|e| panic!("{e}"))
}

fn run(study: &Study, dir: &Path) -> StudyReport {
    run_study(
        study,
        &StudyOptions::new(dir),
        &mut CpuRunner::new(Precision::F64),
        &mut |_, _| {},
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn default_study_parses_validates_and_samples_a_realistic_backlash() {
    let study = default_study();
    assert_eq!(study.members(), 10_000);
    let sim = study.sim_settings();
    assert_eq!(sim.steps, 50_000, "20 ms at 4e-7 s");
    assert_eq!(
        study.columns(),
        [
            "load.torque1_nm.phase_rad",
            "tolerances.centre_distance_deviation_mm",
            "tolerances.thickness_reduction_mm.0",
            "tolerances.thickness_reduction_mm.1"
        ]
    );
    // Torque reversals: amplitude above the mean.
    let t1 = study.config().load.torque1_nm;
    assert!(t1.amplitude > t1.mean && t1.mean > 0.0);
    // Every member samples and validates; B around 50 um, never <= 0.
    let b: Vec<f64> = (0..study.members())
        .map(|i| {
            let m = study.member(i).unwrap_or_else(|e| panic!("{e}"));
            assert!(m.params.is_some(), "member {i} jams");
            m.backlash_m
        })
        .collect();
    let mean = b.iter().sum::<f64>() / b.len() as f64;
    let sd = (b.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (b.len() - 1) as f64).sqrt();
    assert!((45e-6..55e-6).contains(&mean), "mean backlash {mean:e}");
    assert!((5e-6..12e-6).contains(&sd), "sd {sd:e}");
    assert!(b.iter().all(|&x| x > 5e-6 && x < 0.1e-3));
}

#[test]
fn short_default_study_rattles_in_at_least_30_percent_of_members() {
    let study = variant(200, 0.005, 4e-7);
    let dir = tempfile::tempdir().unwrap();
    let report = run(&study, dir.path());
    let s = &report.summary;
    assert_eq!(s.members.ok, 200);
    let share = s.rattle.share.unwrap();
    assert!(share >= 0.30, "rattle share {share}");
    assert!(s.rattle.ci95_low.unwrap() > 0.2);
}

/// By hand: `cargo test --release --test ensemble_default -- --ignored full_default_study --nocapture`.
#[test]
#[ignore]
fn full_default_study() {
    let dir = tempfile::tempdir().unwrap();
    let t = std::time::Instant::now();
    let report = run(&default_study(), dir.path());
    println!("{}", report.summary.table());
    println!(
        "wall time {:.1} s on {}",
        t.elapsed().as_secs_f64(),
        report.runner.adapter
    );
}

/// By hand: the default study's statistics at dt and dt/2 (200 members, 20 ms).
#[test]
#[ignore]
fn dt_halved() {
    let a = variant(400, 0.02, 4e-7);
    let b = variant(400, 0.02, 2e-7);
    let (da, db) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (ra, rb) = (run(&a, da.path()), run(&b, db.path()));
    for (x, y) in ra.summary.metrics.iter().zip(&rb.summary.metrics) {
        println!(
            "{:<26} mean {:>12.5e} vs {:>12.5e} (sd {:>10.3e}); p50 {:>12.5e} vs {:>12.5e}",
            x.metric,
            x.mean.unwrap(),
            y.mean.unwrap(),
            x.sd.unwrap(),
            x.p50.unwrap(),
            y.p50.unwrap()
        );
    }
    println!(
        "rattle {:?} vs {:?}",
        ra.summary.rattle.share, rb.summary.rattle.share
    );
    // Short window, member by member: the first impacts agree closely.
    let (sa, sb) = (variant(50, 0.002, 4e-7), variant(50, 0.002, 2e-7));
    let (ea, eb) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (qa, qb) = (run(&sa, ea.path()), run(&sb, eb.path()));
    let read = |d: &Path| std::fs::read_to_string(d.join("members.csv")).unwrap();
    let (ta, tb) = (read(ea.path()), read(eb.path()));
    let mut worst = 0.0f64;
    let mut same_counts = 0;
    for (la, lb) in ta.lines().skip(1).zip(tb.lines().skip(1)) {
        let ca: Vec<&str> = la.split(',').collect();
        let cb: Vec<&str> = lb.split(',').collect();
        // max_force_n is column 5 + 3 (member, 4 varied columns, backlash_m, then the metrics)
        let (fa, fb): (f64, f64) = (ca[9].parse().unwrap(), cb[9].parse().unwrap());
        worst = worst.max((fa - fb).abs() / fb);
        same_counts += usize::from(ca[6] == cb[6] && ca[7] == cb[7]);
    }
    println!(
        "2 ms, 50 members: max_force_n worst relative difference {worst:.2e}; impact counts equal in {same_counts}/50; rattle {:?} vs {:?}",
        qa.summary.rattle.share, qb.summary.rattle.share
    );
}

/// By hand: peak memory of 20 000 and 200 000 short members (run each alone:
/// `GEARSIM_MEMBERS=200000 cargo test --release --test ensemble_default -- --ignored peak_memory --nocapture`).
#[test]
#[ignore]
fn peak_memory() {
    let members = std::env::var("GEARSIM_MEMBERS").map_or(20_000, |m| m.parse().unwrap());
    let study = variant(members, 0.0002, 4e-7);
    let dir = tempfile::tempdir().unwrap();
    let t = std::time::Instant::now();
    let report = run(&study, dir.path());
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let hwm = status
        .lines()
        .find(|l| l.starts_with("VmHWM"))
        .unwrap()
        .to_owned();
    println!(
        "{members} members in {:.1} s, {hwm}, rattle {:?}",
        t.elapsed().as_secs_f64(),
        report.summary.rattle.share
    );
}

/// By hand: cost of sampling members and of summarising.
#[test]
#[ignore]
fn overhead() {
    let study = variant(100_000, 0.0002, 4e-7);
    let t = std::time::Instant::now();
    for i in 0..100_000 {
        std::hint::black_box(study.member(i).unwrap());
    }
    println!("member(): {:.2} us each", t.elapsed().as_secs_f64() * 10.0);
    let dir = tempfile::tempdir().unwrap();
    run(&study, dir.path());
    let t = std::time::Instant::now();
    gearsim::ensemble::summarize(&dir.path().join("members.csv")).unwrap();
    println!(
        "summarize: {:.2} us per member",
        t.elapsed().as_secs_f64() * 10.0
    );
}
