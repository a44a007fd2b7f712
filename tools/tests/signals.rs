//! Interrupted runs leave nothing behind: `roadmap generate` and `roadmap bake` stopped by
//! SIGINT / SIGTERM exit 130 and remove their temporaries; a later run removes the stale
//! temporaries of a process that was killed outright.

#![cfg(target_os = "linux")]

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_roadmap");

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// Waits until `pred` holds (polling), at most 120 s.
fn wait_for(what: &str, mut pred: impl FnMut() -> bool) {
    let t = Instant::now();
    while !pred() {
        assert!(t.elapsed() < Duration::from_secs(120), "timed out: {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn spawn_generate(dir: &Path) -> Child {
    Command::new(BIN)
        .args([
            "generate", "robot", "--kind", "arm3", "-n", "200000", "--size", "48",
        ])
        .args(["-o", "set"])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn interrupted_generate_removes_its_partial_set(sig: &str) {
    let dir = tempfile::tempdir().unwrap();
    let child = spawn_generate(dir.path());
    let partial = dir.path().join(format!("set.partial-{}", child.id()));
    // Started writing: at least one image in the partial folder.
    wait_for("the first image", || {
        std::fs::read_dir(partial.join("images/top"))
            .map(|mut d| d.next().is_some())
            .unwrap_or(false)
    });
    signal(&child, sig);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{sig}: {err}");
    assert!(err.contains("interrupted"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(names(dir.path()), Vec::<String>::new(), "{sig} left files");
}

#[test]
fn sigint_during_generate_exits_130_and_leaves_nothing() {
    interrupted_generate_removes_its_partial_set("-INT");
}

#[test]
fn sigterm_during_generate_exits_130_and_leaves_nothing() {
    interrupted_generate_removes_its_partial_set("-TERM");
}

#[test]
fn a_later_run_removes_the_partial_set_of_a_killed_one() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = spawn_generate(dir.path());
    let partial = dir.path().join(format!("set.partial-{}", child.id()));
    wait_for("the first image", || partial.join("images/top").is_dir());
    signal(&child, "-KILL");
    child.wait().unwrap();
    assert!(
        partial.is_dir(),
        "SIGKILL cannot be handled: the partial set stays"
    );
    let out = Command::new(BIN)
        .args([
            "generate", "robot", "--kind", "arm2", "-n", "4", "--size", "32",
        ])
        .args(["-o", "set"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(names(dir.path()), ["set"]);
}

#[test]
fn sigint_during_bake_exits_130_and_keeps_the_old_roadmap() {
    let dir = tempfile::tempdir().unwrap();
    let made = Command::new(BIN)
        .args([
            "generate", "robot", "--kind", "arm3", "-n", "3000", "--size", "64",
        ])
        .args(["-o", "set"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    // Where the signal lands depends on the machine's speed, so interrupt after several
    // delays: each outcome has its own check, and at least one must land while it works.
    let mut interrupted = 0;
    for delay_ms in [20u64, 60, 150, 300, 600] {
        std::fs::write(dir.path().join("r.roadmap.ron"), "old").unwrap();
        let child = Command::new(BIN)
            .args(["bake", "set", "-o", "r.roadmap.ron"])
            .current_dir(dir.path())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        signal(&child, "-INT");
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        // Never a temporary left behind, whatever the outcome.
        assert_eq!(names(dir.path()), ["r.roadmap.ron", "set"], "{err}");
        let now = std::fs::read(dir.path().join("r.roadmap.ron")).unwrap();
        match out.status.code() {
            // Interrupted while working: the old roadmap is kept.
            Some(130) => {
                interrupted += 1;
                assert_eq!(now, b"old", "{err}");
            }
            // Finished before the signal: the new roadmap is whole.
            Some(0) => assert!(now.starts_with(b"// visual_roadmap crc32:"), "{err}"),
            // Killed before its handler was installed: nothing was written yet.
            None => assert_eq!(now, b"old", "{err}"),
            other => panic!("bake after SIGINT at {delay_ms} ms exited {other:?}: {err}"),
        }
    }
    assert!(interrupted > 0, "no SIGINT landed while the bake worked");
}
