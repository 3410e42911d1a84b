//! `gearsim bench` from the command line: the JSON rows on the CPU, and the
//! refusal of bad flags (exit 2, naming the flag).

use std::process::Command;

fn gearsim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gearsim"))
        .args(args)
        .output()
        .expect("the gearsim binary runs")
}

const FIELDS: [&str; 10] = [
    "adapter",
    "device",
    "member_steps_per_s",
    "members",
    "precision",
    "ratio_to_cpu",
    "startup_s",
    "steps",
    "threads",
    "wall_s",
];

#[test]
fn cpu_rows_as_json() {
    let out = gearsim(&[
        "bench",
        "--device",
        "cpu",
        "--members",
        "256",
        "--steps",
        "200",
        "--json",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("bench: cpu f64"), "{stderr}");
    let rows: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("stdout is one JSON value");
    let rows = rows.as_array().expect("a JSON array");
    let all = rows
        .iter()
        .map(|r| r["threads"].as_u64().unwrap())
        .max()
        .unwrap();
    // 1 thread and all threads, f64 and f32 (one thread count on a 1-CPU machine).
    let want = if all == 1 { 2 } else { 4 };
    assert_eq!(rows.len(), want, "{rows:?}");
    let mut reference = 0;
    for row in rows {
        let obj = row.as_object().expect("each row is an object");
        let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(keys, FIELDS, "{row}");
        assert_eq!(row["device"], "cpu");
        assert!(!row["adapter"].as_str().unwrap().is_empty());
        let precision = row["precision"].as_str().unwrap();
        assert!(precision == "f32" || precision == "f64", "{row}");
        let threads = row["threads"].as_u64().unwrap();
        assert!(threads == 1 || threads == all, "{row}");
        assert_eq!(row["members"], 256);
        assert_eq!(row["steps"], 200);
        let wall = row["wall_s"].as_f64().unwrap();
        let rate = row["member_steps_per_s"].as_f64().unwrap();
        assert!(wall > 0.0 && wall < 60.0, "{row}");
        assert!(rate.is_finite() && rate > 0.0, "{row}");
        assert!(
            (rate * wall / (256.0 * 200.0) - 1.0).abs() < 1e-6,
            "rate x wall = member-steps: {row}"
        );
        assert!(row["startup_s"].is_null(), "{row}");
        let ratio = row["ratio_to_cpu"].as_f64().expect("a ratio on every row");
        assert!(ratio > 0.0, "{row}");
        if precision == "f64" && threads == all {
            assert_eq!(ratio, 1.0, "the reference row: {row}");
            reference += 1;
        }
    }
    assert_eq!(reference, 1);
}

fn refused(args: &[&str], flag: &str) {
    let out = gearsim(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(
        stderr.contains(flag),
        "{args:?} should name {flag}: {stderr}"
    );
    assert!(out.stdout.is_empty(), "{args:?}: nothing on stdout");
}

/// Without XDG_RUNTIME_DIR (a headless machine) Mesa's drivers print an
/// error on every adapter enumeration; gearsim gives them a private one.
#[test]
fn no_runtime_dir_error_on_a_headless_machine() {
    let out = Command::new(env!("CARGO_BIN_EXE_gearsim"))
        .args(["info"])
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .expect("the gearsim binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("XDG_RUNTIME_DIR"), "{stderr}");
}

/// A reader that closes stdout early (`gearsim info | head -0`) ends gearsim
/// by SIGPIPE, as it ends other Unix tools, never by a panic.
#[cfg(unix)]
#[test]
fn a_closed_stdout_is_no_panic() {
    use std::os::fd::FromRawFd;
    use std::os::unix::process::ExitStatusExt;
    let mut fds = [0i32; 2];
    // SAFETY: fds has room for the two descriptors pipe(2) writes.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    // SAFETY: fds[0] is the pipe's read end, open and owned by nobody else.
    unsafe { libc::close(fds[0]) };
    // SAFETY: fds[1] is the pipe's write end, handed over to the child's stdout.
    let stdout = unsafe { std::process::Stdio::from_raw_fd(fds[1]) };
    let out = Command::new(env!("CARGO_BIN_EXE_gearsim"))
        .args(["info"])
        .stdout(stdout)
        .stderr(std::process::Stdio::piped())
        .output()
        .expect("the gearsim binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "{stderr}");
}

#[test]
fn bad_flags_exit_2_naming_the_flag() {
    refused(&["bench", "--device", "cpu", "--members", "0"], "--members");
    refused(
        &["bench", "--device", "cpu", "--precision", "f16"],
        "--precision",
    );
    refused(&["bench", "--device", "cpu", "--steps", "0"], "--steps");
    refused(&["bench", "--device", "cpu", "--repeat", "0"], "--repeat");
    refused(
        &["bench", "--device", "cpu", "--members", "-3"],
        "--members",
    );
    refused(
        &["bench", "--device", "cpu", "--adapter", "gl"],
        "--adapter",
    );
}
