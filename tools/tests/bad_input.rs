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

/// A fresh 6-image arm2 set at `dir/set` (16 x 16 images), made by the binary.
fn tiny_set(dir: &Path) -> PathBuf {
    let out = Command::new(BIN)
        .args([
            "generate", "robot", "--kind", "arm2", "-n", "6", "--size", "16",
        ])
        .args(["-o", "set"])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir.join("set")
}

/// Runs `roadmap args` in `dir`; asserts the exit code, the key words and no panic, and
/// that no file of `dir` (recursively) changed. Returns stderr.
fn case_tree(dir: &Path, args: &[&str], code: i32, words: &[&str]) -> String {
    fn tree(d: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let e = e.unwrap();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                tree(&e.path(), out);
            } else if t.is_file() {
                out.insert(e.path(), std::fs::read(e.path()).unwrap());
            } else {
                out.insert(e.path(), Vec::new());
            }
        }
    }
    let mut before = BTreeMap::new();
    tree(dir, &mut before);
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
    let mut after = BTreeMap::new();
    tree(dir, &mut after);
    assert_eq!(after, before, "{args:?} changed a file");
    err
}

const BAKE: &[&str] = &["bake", "set", "-k", "3", "-o", "r.roadmap.ron"];

#[test]
fn image_messages_say_what_is_wrong_with_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let set = tiny_set(d);
    let img = set.join("images/top/00003.png");
    let good = std::fs::read(&img).unwrap();
    // Zero bytes, cut in the header, cut in the pixel data (decoded by a pixel-metric bake):
    // "truncated or empty".
    let pixels: Vec<&str> = BAKE.iter().copied().chain(["--metric", "pixels"]).collect();
    for cut in [0, 40, good.len() / 2] {
        std::fs::write(&img, &good[..cut]).unwrap();
        case_tree(d, &pixels, 1, &["00003.png", "truncated or empty"]);
    }
    // JPEG bytes in a .png: named, with a command that converts it in place.
    let mut jpeg = vec![0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x10];
    jpeg.extend_from_slice(b"JFIF\0\x01\x01\0\0\x01\0\x01\0\0");
    std::fs::write(&img, &jpeg).unwrap();
    let e = case_tree(
        d,
        BAKE,
        1,
        &["00003.png", "JPEG data", "convert it", "PNG:"],
    );
    assert!(!e.contains("mogrify -format png *.png"), "{e}");
    std::fs::write(&img, &good).unwrap();
}

#[cfg(target_os = "linux")]
#[test]
fn special_files_and_non_utf8_names_in_a_set() {
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let set = tiny_set(d);
    // A FIFO named like an image: refused at once, never opened (opening would block).
    let img = set.join("images/top/00003.png");
    std::fs::remove_file(&img).unwrap();
    let ok = Command::new("mkfifo").arg(&img).status().unwrap();
    assert!(ok.success());
    case_tree(d, BAKE, 1, &["00003.png", "FIFO", "not a regular file"]);
    std::fs::remove_file(&img).unwrap();
    // The same set regenerated, with a hidden file whose name is not UTF-8: skipped.
    std::fs::remove_dir_all(&set).unwrap();
    let set = tiny_set(d);
    let hidden = set
        .join("images/top")
        .join(std::ffi::OsStr::from_bytes(b".\xff\xfe-notes"));
    std::fs::write(&hidden, "x").unwrap();
    let out = Command::new(BIN)
        .args(BAKE)
        .current_dir(d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_file(d.join("r.roadmap.ron")).unwrap();
    // A set folder whose name is not UTF-8: refused before any work, nothing written.
    let odd = d.join(std::ffi::OsStr::from_bytes(b"set-\xff"));
    std::fs::rename(&set, &odd).unwrap();
    let out = Command::new(BIN)
        .arg("bake")
        .arg(&odd)
        .args(["-k", "3", "-o", "r.roadmap.ron"])
        .current_dir(d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot be stored in the roadmap file"),
        "{err}"
    );
    assert!(!d.join("r.roadmap.ron").exists());
}

#[test]
fn long_fields_are_shortened_in_messages() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let set = tiny_set(d);
    let poses = set.join("poses.csv");
    let text = std::fs::read_to_string(&poses).unwrap();
    let huge = "7".repeat(200_000) + "x";
    let bad = text.replacen(
        &text
            .lines()
            .nth(2)
            .unwrap()
            .split(',')
            .nth(1)
            .unwrap()
            .to_string(),
        &huge,
        1,
    );
    std::fs::write(&poses, bad).unwrap();
    let e = case_tree(
        d,
        BAKE,
        1,
        &["poses.csv", "line 3", "…", "200001 bytes in all"],
    );
    assert!(e.len() < 2_000, "{} bytes of message", e.len());
}

#[test]
fn generate_outputs_that_cannot_be_written_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("f"), "mine").unwrap();
    // --overwrite replaces folders only: the file stays, no `f.old-<pid>` is left.
    let generate_args = |out: &str| -> Vec<&'static str> {
        let mut v = vec![
            "generate", "robot", "--kind", "arm2", "-n", "4", "--size", "16",
        ];
        v.extend(["-o", out.to_string().leak(), "--overwrite"]);
        v
    };
    case_tree(d, &generate_args("f"), 1, &["is a file, not a folder"]);
    #[cfg(target_os = "linux")]
    case_tree(d, &generate_args("/dev/full/x"), 1, &["/dev/full"]);
}

#[test]
fn huge_k_says_the_range() {
    let dir = workdir();
    let d = dir.path();
    case(
        d,
        &[
            "bake",
            "arm3",
            "-o",
            "x.roadmap.ron",
            "-k",
            "18446744073709551615",
        ],
        1,
        &["-k 18446744073709551615", "1..=1024"],
    );
    case(
        d,
        &[
            "bake",
            "arm3",
            "-o",
            "x.roadmap.ron",
            "-k",
            "99999999999999999999999",
        ],
        1,
        &["99999999999999999999999", "too large"],
    );
}

/// A set regenerated at another size after the bake: planning with a scene made for the
/// roadmap's size names the set's background and asks for a re-bake (the sizes alone would
/// not say which file is off).
#[test]
fn a_set_changed_since_the_bake_names_the_background() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    tiny_set(d);
    let bake = Command::new(BIN)
        .args(BAKE)
        .current_dir(d)
        .output()
        .unwrap();
    assert!(
        bake.status.success(),
        "{}",
        String::from_utf8_lossy(&bake.stderr)
    );
    // A scene of the roadmap's 16 x 16: the set's own obstacle scene, kept aside.
    let scene = d.join("scene16/obstacle_scene");
    std::fs::create_dir_all(&scene).unwrap();
    for e in std::fs::read_dir(d.join("set/obstacle_scene")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, scene.join(p.file_name().unwrap())).unwrap();
    }
    let regen = Command::new(BIN)
        .args([
            "generate", "robot", "--kind", "arm2", "-n", "6", "--size", "24",
        ])
        .args(["-o", "set", "--overwrite"])
        .current_dir(d)
        .output()
        .unwrap();
    assert!(
        regen.status.success(),
        "{}",
        String::from_utf8_lossy(&regen.stderr)
    );
    case_tree(
        d,
        &[
            "plan",
            "r.roadmap.ron",
            "--obstacles",
            "scene16",
            "--from",
            "0",
            "--to",
            "1",
        ],
        1,
        &["changed since", "background", "24x24", "16x16", "re-bake"],
    );
}
