//! `roadmap experiment local-planners --sizes` smaller than the set: only the subset's
//! tracked points are kept (the points files list the whole set), and the sweep runs.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_roadmap");

#[test]
fn sizes_smaller_than_the_set_use_a_prefix_of_its_tracked_points() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let made = Command::new(BIN)
        .args([
            "generate", "robot", "--kind", "arm3", "-n", "60", "--size", "32",
        ])
        .args(["-o", "set"])
        .current_dir(d)
        .output()
        .unwrap();
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    assert!(d.join("set/points").is_dir(), "the set has tracked points");
    let out = Command::new(BIN)
        .args([
            "experiment",
            "local-planners",
            "--set",
            "set",
            "--sizes",
            "20,40",
        ])
        .args(["-k", "5", "--metrics", "theta,itp"])
        .current_dir(d)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("is not in the image set"), "{stderr}");
    for rows in ["| 20 |", "| 40 |"] {
        assert!(stdout.contains(rows), "{rows} not in:\n{stdout}");
    }
    assert!(stdout.contains("ITP L2"), "{stdout}");
}
