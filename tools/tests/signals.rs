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
    std::fs::write(dir.path().join("r.roadmap.ron"), "old").unwrap();
    let child = Command::new(BIN)
        .args(["bake", "set", "-o", "r.roadmap.ron"])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Bake reads the set first; interrupt it while it works.
    std::thread::sleep(Duration::from_millis(300));
    signal(&child, "-INT");
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert_eq!(names(dir.path()), ["r.roadmap.ron", "set"], "{err}");
    assert_eq!(
        std::fs::read(dir.path().join("r.roadmap.ron")).unwrap(),
        b"old"
    );
}
