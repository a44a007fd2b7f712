//! The bad-input matrix: each case runs the real `roadmap` binary and asserts its exit code
//! (docs/reliability.md: 0 ok, 1 bad input or usage, 2 not reachable), the message's key
//! words, and that no file in the working folder or the image set changed.

#![cfg(unix)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_roadmap");

/// A working folder with the bundled arm3 roadmap and a link to its set (the roadmap's
/// relative `image_set` resolves), plus two existing files outputs must not clobber.
fn workdir() -> tempfile::TempDir {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        root.join("assets/robots/arm3.roadmap.ron"),
        dir.path().join("arm3.roadmap.ron"),
    )
    .unwrap();
    std::os::unix::fs::symlink(
        std::fs::canonicalize(root.join("assets/robots/arm3")).unwrap(),
        dir.path().join("arm3"),
    )
    .unwrap();
    std::fs::write(dir.path().join("e1.csv"), "old e1\n").unwrap();
    std::fs::write(dir.path().join("existing.png"), "old png\n").unwrap();
    dir
}

/// Every file's bytes: the working folder's and the set's top-level files.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    for d in [dir.to_path_buf(), dir.join("arm3")] {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                out.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// Runs `roadmap args` in `dir`; asserts the exit code, that stderr holds every key word,
/// and that no file changed. Returns stderr.
fn case(dir: &Path, args: &[&str], code: i32, words: &[&str]) -> String {
    let before = snapshot(dir);
    let out = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    for w in words {
        assert!(err.contains(w), "{args:?}: {w:?} not in: {err}");
    }
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert_eq!(snapshot(dir), before, "{args:?} changed a file");
    err
}

const PLAN: &[&str] = &[
    "plan",
    "arm3.roadmap.ron",
    "--obstacles",
    "arm3/scenes/narrow",
];

fn plan(extra: &[&str]) -> Vec<&'static str> {
    let mut v: Vec<&'static str> = PLAN.to_vec();
    v.extend(extra.iter().map(|s| &*s.to_string().leak()));
    v
}

#[test]
fn usage_errors_exit_1_and_help_exits_0() {
    let dir = workdir();
    case(dir.path(), &["--bogus"], 1, &["unexpected argument"]);
    case(dir.path(), &["bake"], 1, &["required"]);
    case(
        dir.path(),
        &["plan", "arm3.roadmap.ron", "--from", "1"],
        1,
        &["--obstacles"],
    );
    let out = Command::new(BIN).arg("--help").output().unwrap();
    assert_eq!(out.status.code(), Some(0));
}

#[test]
fn option_values_out_of_range_exit_1_with_the_range() {
    let dir = workdir();
    let d = dir.path();
    case(
        d,
        &[
            "bake",
            "arm3",
            "-o",
            "x.roadmap.ron",
            "--metric",
            "1e300*pixels",
        ],
        1,
        &["weight", "at most 1e6"],
    );
    case(
        d,
        &[
            "bake",
            "arm3",
            "-o",
            "x.roadmap.ron",
            "--metric",
            "projection:100000000",
        ],
        1,
        &["projection dimensions", "1..=65536"],
    );
    case(
        d,
        &[
            "bake",
            "arm3",
            "-o",
            "x.roadmap.ron",
            "--fast",
            "--projection-dims",
            "100000000",
        ],
        1,
        &["--projection-dims", "1..=65536"],
    );
    case(
        d,
        &["bake", "arm3", "-o", "x.roadmap.ron", "-k", "0"],
        1,
        &["-k 0", "1..=1024"],
    );
    case(
        d,
        &["bake", "arm3", "-o", "x.roadmap.ron", "--max-memory", "1M"],
        1,
        &["memory", "GiB", "--max-memory"],
    );
    case(
        d,
        &plan(&[
            "--from",
            "1",
            "--to",
            "2",
            "--render",
            "r.png",
            "--render-scale",
            "100000",
        ]),
        1,
        &["--render-scale", "1..=64"],
    );
    case(
        d,
        &plan(&[
            "--from",
            "1",
            "--to",
            "2",
            "--render",
            "r.png",
            "--render-scale",
            "0",
        ]),
        1,
        &["--render-scale 0"],
    );
    for avatars in ["0", "4294967295000"] {
        case(
            d,
            &["evaluate", "idle", "arm3.roadmap.ron", "--avatars", avatars],
            1,
            &["--avatars", "1..=100000"],
        );
    }
    for minutes in ["0", "-1", "nan", "inf", "1e12"] {
        let flag = format!("--minutes={minutes}");
        case(
            d,
            &["evaluate", "idle", "arm3.roadmap.ron", &flag],
            1,
            &["--minutes", "at most 600"],
        );
    }
    case(
        d,
        &["contact-sheet", "arm3", "-o", "s.png", "--tiles", "0"],
        1,
        &["--tiles 0", "1..=10000"],
    );
    case(
        d,
        &["generate", "office", "-o", "o", "--exemplars", "0"],
        1,
        &["--exemplars 0"],
    );
    case(
        d,
        &["--max-memory", "lots", "inspect", "arm3.roadmap.ron"],
        1,
        &["not a memory size"],
    );
}

#[test]
fn malformed_pose_endpoints_exit_1_not_2() {
    let dir = workdir();
    for pose in ["pose:1,2", "pose:1,2,3,4"] {
        case(
            dir.path(),
            &plan(&["--from", pose, "--to", "5"]),
            1,
            &["pose has", "q1_deg"],
        );
    }
    case(
        dir.path(),
        &plan(&["--from", "pose:nan,0,0", "--to", "5"]),
        1,
        &["not a finite number"],
    );
    case(
        dir.path(),
        &plan(&["--from", "pose:a,0,0", "--to", "5"]),
        1,
        &["not a number"],
    );
}

#[test]
fn no_path_exits_2_and_render_keeps_an_existing_file() {
    let dir = workdir();
    // A goal the narrow scene blocks: the first node `export --free` calls not free.
    let out = Command::new(BIN)
        .args([
            "export",
            "arm3.roadmap.ron",
            "--obstacles",
            "arm3/scenes/narrow",
            "--free",
            "free.csv",
        ])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let free = std::fs::read_to_string(dir.path().join("free.csv")).unwrap();
    let blocked = free
        .lines()
        .skip(1)
        .find(|l| l.ends_with(",false") || l.ends_with(",0"))
        .and_then(|l| l.split(',').next())
        .expect("the narrow scene blocks some node")
        .to_string();
    let free_node = free
        .lines()
        .skip(1)
        .find(|l| l.ends_with(",true") || l.ends_with(",1"))
        .and_then(|l| l.split(',').next())
        .unwrap()
        .to_string();
    let err = case(
        dir.path(),
        &plan(&[
            "--from",
            &free_node,
            "--to",
            &blocked,
            "--render",
            "existing.png",
        ]),
        2,
        &["no path", "goal is in collision"],
    );
    assert!(err.contains(&blocked), "{err}");
}

#[test]
fn outputs_never_clobber_inputs_or_each_other() {
    let dir = workdir();
    let d = dir.path();
    case(
        d,
        &[
            "export",
            "arm3.roadmap.ron",
            "--edges",
            "e1.csv",
            "--obstacles",
            "/nonexistent",
            "--free",
            "e2.csv",
        ],
        1,
        &["/nonexistent"],
    );
    assert!(!d.join("e2.csv").exists());
    case(
        d,
        &["export", "arm3.roadmap.ron", "--edges", "arm3.roadmap.ron"],
        1,
        &["--edges", "is the roadmap"],
    );
    case(
        d,
        &[
            "export",
            "arm3.roadmap.ron",
            "--edges",
            "X",
            "--labels",
            "./X",
        ],
        1,
        &["--edges and --labels", "same file"],
    );
    case(
        d,
        &["bake", "arm3", "-o", "arm3/poses.csv"],
        1,
        &["inside the image set"],
    );
    case(
        d,
        &["bake", "arm3", "-o", "arm3/images/top/00003.png"],
        1,
        &["inside the image set"],
    );
    case(
        d,
        &plan(&["--from", "1", "--to", "2", "--render", "arm3.roadmap.ron"]),
        1,
        &["--render", "is the roadmap"],
    );
    case(
        d,
        &["contact-sheet", "arm3", "-o", "arm3/sheet.png"],
        1,
        &["inside the image set"],
    );
}

#[test]
fn a_damaged_roadmap_exits_1_naming_the_checksum() {
    let dir = workdir();
    let p = dir.path().join("arm3.roadmap.ron");
    let mut bytes = std::fs::read(&p).unwrap();
    let i = bytes.len() / 2;
    bytes[i] ^= 0x04;
    std::fs::write(dir.path().join("bad.roadmap.ron"), &bytes).unwrap();
    for args in [
        vec!["inspect", "bad.roadmap.ron"],
        vec!["export", "bad.roadmap.ron", "--edges", "out.csv"],
        plan(&["--from", "1", "--to", "2"])
            .into_iter()
            .map(|s| {
                if s == "arm3.roadmap.ron" {
                    "bad.roadmap.ron"
                } else {
                    s
                }
            })
            .collect(),
    ] {
        case(
            dir.path(),
            &args,
            1,
            &["bad.roadmap.ron", "checksum", "re-bake"],
        );
    }
    // Hand edits (`maskz:` for `masks:`) fail the checksum too, before they can mislead.
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("\n  masks: ", "\n  maskz: ");
    std::fs::write(dir.path().join("edit.roadmap.ron"), text).unwrap();
    case(
        dir.path(),
        &["inspect", "edit.roadmap.ron"],
        1,
        &["edited by hand"],
    );
}
