//! The progress bars as a terminal shows them:
//! `gearsim run` and `gearsim ensemble` under a pseudo-terminal (util-linux
//! `script`), every drawn line within 80 columns, the rate formatted
//! (`694/s`, not `694.094285727484/s`). Without `script` the test says
//! SKIPPED loudly (and fails under CI=true).

use std::path::Path;
use std::process::Command;

/// The text a terminal got from `command` run under `script`, split into the
/// lines it draws (on \r and \n), escape sequences removed.
fn on_a_terminal(command: &str) -> Option<Vec<String>> {
    if Command::new("script").arg("--version").output().is_err() {
        let m = "SKIPPED: no `script` (util-linux) to run gearsim under a pseudo-terminal";
        assert!(std::env::var("CI").as_deref() != Ok("true"), "{m}");
        println!("\n********** {m} **********\n");
        return None;
    }
    let o = Command::new("script")
        .args(["-qec", command, "/dev/null"])
        .env("COLUMNS", "80")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let mut lines = Vec::new();
    for raw in text.split(['\r', '\n']) {
        // drop CSI sequences: ESC [ ... final byte
        let mut line = String::new();
        let mut chars = raw.chars().peekable();
        while let Some(c) = chars.next() {
            if c == '\u{1b}' {
                if chars.peek() == Some(&'[') {
                    chars.next();
                    for d in chars.by_ref() {
                        if ('@'..='~').contains(&d) {
                            break;
                        }
                    }
                }
                continue;
            }
            line.push(c);
        }
        if !line.trim().is_empty() {
            lines.push(line);
        }
    }
    Some(lines)
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_gearsim")
}

/// The lines holding `marker` (the bars), at least one, each within 80
/// columns.
fn bars_within_80_columns<'a>(lines: &'a [String], marker: &str) -> Vec<&'a String> {
    let bars: Vec<&String> = lines.iter().filter(|l| l.contains(marker)).collect();
    assert!(!bars.is_empty(), "no bar: {lines:?}");
    for l in &bars {
        assert!(
            l.trim_end().chars().count() <= 80,
            "{} columns: {l}",
            l.chars().count()
        );
    }
    bars
}

#[test]
fn the_run_bar_shows_the_simulated_time_within_80_columns() {
    let t = tempfile::tempdir().unwrap();
    let config = t.path().join("long.toml");
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper_case1_free.toml");
    let text = std::fs::read_to_string(case)
        .unwrap()
        .replace("duration_s = 0.02", "duration_s = 0.5");
    std::fs::write(&config, text).unwrap();
    let metrics = t.path().join("m.json");
    let command = format!(
        "{} run {} --metrics {}",
        bin(),
        config.display(),
        metrics.display()
    );
    let Some(lines) = on_a_terminal(&command) else {
        return;
    };
    bars_within_80_columns(&lines, "% of the simulated time");
    assert!(metrics.is_file());
    // --quiet: no bar
    let quiet = on_a_terminal(&format!("{command} --quiet")).unwrap();
    assert!(
        !quiet.iter().any(|l| l.contains("simulated time")),
        "{quiet:?}"
    );
}

#[test]
fn the_ensemble_bar_fits_80_columns_with_a_formatted_rate() {
    let t = tempfile::tempdir().unwrap();
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/backlash_mc.toml");
    let command = format!(
        "{} ensemble {} --members 600 --chunk 50 --device cpu --threads 1 --out {}",
        bin(),
        config.display(),
        t.path().join("s").display()
    );
    let Some(lines) = on_a_terminal(&command) else {
        return;
    };
    for l in bars_within_80_columns(&lines, "/600 members ") {
        // the rate: digits with at most 2 decimals and a k/M/G/T prefix
        let rate = l
            .split_whitespace()
            .find(|w| w.ends_with("/s"))
            .unwrap_or_else(|| panic!("no rate: {l}"));
        let number = rate
            .trim_end_matches("/s")
            .trim_end_matches(['k', 'M', 'G', 'T']);
        let decimals = number.split('.').nth(1).map_or(0, str::len);
        assert!(
            number.parse::<f64>().is_ok() && decimals <= 2,
            "{rate} in {l}"
        );
    }
}
