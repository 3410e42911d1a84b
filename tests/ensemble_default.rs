//! The default study, configs/backlash_mc.toml.

use gearsim::ensemble::{run_study, CpuRunner, Study, StudyOptions};
use gearsim::simulate::Precision;
use std::path::Path;

fn config_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/backlash_mc.toml")
}

/// Manual: `GEARSIM_EXPLORE=path.toml GEARSIM_MEMBERS=n cargo test --release --test ensemble_default -- --ignored explore --nocapture`
#[test]
#[ignore]
fn explore() {
    let path = std::env::var("GEARSIM_EXPLORE")
        .map(Into::into)
        .unwrap_or_else(|_| config_path());
    let members = std::env::var("GEARSIM_MEMBERS")
        .ok()
        .map(|m| m.parse().unwrap());
    let study = Study::load(&path, members, None).unwrap_or_else(|e| panic!("{e}"));
    let dir = tempfile::tempdir().unwrap();
    let t = std::time::Instant::now();
    let report = run_study(
        &study,
        &StudyOptions::new(dir.path()),
        &mut CpuRunner::new(Precision::F64),
        &mut |_, _| {},
    )
    .unwrap_or_else(|e| panic!("{e}"));
    println!("{}", report.summary.table());
    println!("wall {:.2} s", t.elapsed().as_secs_f64());
    for s in &report.summary.sensitivity {
        println!("{}:", s.parameter);
        for b in &s.bins {
            println!(
                "  {:>3} [{:.4e}, {:.4e}] back impacts {:.2}  drive {:.2} max_force {:.1}",
                b.bin,
                b.parameter_min.unwrap_or(f64::NAN),
                b.parameter_max.unwrap_or(f64::NAN),
                b.metric_means.0[1].unwrap_or(f64::NAN),
                b.metric_means.0[0].unwrap_or(f64::NAN),
                b.metric_means.0[3].unwrap_or(f64::NAN)
            );
        }
    }
    if let Ok(keep) = std::env::var("GEARSIM_KEEP") {
        std::fs::copy(dir.path().join("members.csv"), keep).unwrap();
    }
}
