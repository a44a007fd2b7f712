//! `roadmap body marks` and `roadmap experiment body-schema` run as the CLI, on small generated
//! body sets: the boundary poses against the generator's truth (`truth/self_contact.csv`, read
//! only by this test), the experiment's tables with the columns docs/body-schema.md names, and
//! bad input (a missing set, a set without the view) refused with a message and a non-zero exit.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use visual_roadmap_worlds::body::experiment::{GROWING_HEADER, SWATTING_HEADER};
use visual_roadmap_worlds::body::{BodyConfig, Palette, generate_body};

fn roadmap(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roadmap"))
        .args(args)
        .output()
        .unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn body_set(dir: &Path, count: usize, size: u32, seed: u64) -> PathBuf {
    let out = dir.join(format!("body-{count}-{seed}"));
    generate_body(&BodyConfig {
        count,
        age: 1,
        size,
        seed,
        palette: Palette::Standard,
        noise: 0.0,
        out: out.clone(),
        overwrite: false,
    })
    .unwrap();
    out
}

/// Image name -> the body mark its hand touches by the truth (free poses only).
fn truth_touching(set: &Path) -> BTreeMap<String, String> {
    let text = std::fs::read_to_string(set.join("truth/self_contact.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "touching").unwrap();
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| !f[col].is_empty())
        .map(|f| (f[0].to_string(), f[col].to_string()))
        .collect()
}

#[test]
fn body_marks_label_the_truths_boundary_poses_by_their_mark() {
    let dir = tempfile::tempdir().unwrap();
    let set = body_set(dir.path(), 800, 128, 2);
    let out_ron = dir.path().join("marks.ron");
    let out = roadmap(&[
        "body",
        "marks",
        s(&set),
        "--names",
        "nose,mouth",
        "-o",
        s(&out_ron),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let f: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The marks, top to bottom, are the truth's nose and mouth: `--names` names them so.
    assert_eq!(f["marks"], serde_json::json!(["nose", "mouth"]), "{f}");
    let found: BTreeMap<String, Vec<String>> =
        ron::from_str(&std::fs::read_to_string(&out_ron).unwrap()).unwrap();
    let truth = truth_touching(&set);
    assert!(
        truth.len() >= 10,
        "only {} boundary poses by the truth",
        truth.len()
    );
    // Nearly every boundary pose of the truth is found, under the mark the truth names.
    let labelled: BTreeMap<&str, &str> = found
        .iter()
        .flat_map(|(m, names)| names.iter().map(move |n| (n.as_str(), m.as_str())))
        .collect();
    let right = truth
        .iter()
        .filter(|(name, mark)| labelled.get(name.as_str()) == Some(&mark.as_str()))
        .count();
    // (About 90 %: the rest are within a pixel of the body, where the anti-aliased rim and
    // the exact geometry disagree; docs/body-schema.md.)
    let found_any = truth
        .keys()
        .filter(|name| labelled.contains_key(name.as_str()))
        .count();
    assert!(
        found_any * 100 >= truth.len() * 85 && right * 100 >= truth.len() * 80,
        "{found_any} of {} boundary poses of the truth found, {right} with its mark",
        truth.len()
    );
    // The found set is larger (a one-pixel radius of anti-aliased pixels reaches farther
    // than the truth's 0.016), but not by much, and every image is listed once.
    let all: BTreeSet<&str> = labelled.keys().copied().collect();
    assert_eq!(all.len(), found.values().map(Vec::len).sum::<usize>());
    assert!(all.len() <= 2 * truth.len() + 5, "{} found", all.len());
    // The command's own comparison agrees with this one.
    assert_eq!(f["truth_touching"].as_u64().unwrap() as usize, truth.len());
    assert_eq!(f["found_touching"].as_u64().unwrap() as usize, all.len());
    eprintln!(
        "marks: {} found, {} by the truth, {found_any} of them found, {right} with the truth's mark",
        all.len(),
        truth.len()
    );

    // The table as printed names the same counts.
    let out = roadmap(&["body", "marks", s(&set), "--names", "nose,mouth"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains(&format!(
            "{} found from the images, {} by the truth",
            all.len(),
            truth.len()
        )),
        "{text}"
    );

    // Bad input: a missing set, and a set without the `hand` view.
    let missing = dir.path().join("nowhere");
    let out = roadmap(&["body", "marks", s(&missing)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("nowhere"), "{err}");
    let no_hand = dir.path().join("no-hand");
    copy_dir(&set, &no_hand);
    std::fs::rename(no_hand.join("images/hand"), no_hand.join("images/paw")).unwrap();
    std::fs::rename(
        no_hand.join("background/hand.png"),
        no_hand.join("background/paw.png"),
    )
    .unwrap();
    let _ = std::fs::rename(no_hand.join("masks/hand"), no_hand.join("masks/paw"));
    let out = roadmap(&[
        "body",
        "marks",
        s(&no_hand),
        "-o",
        s(&dir.path().join("x.ron")),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("`hand`"), "{err}");
    assert!(
        !dir.path().join("x.ron").exists(),
        "nothing written on an error"
    );
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// The header line of the first table in `doc` whose header starts with `start`.
fn doc_header(doc: &str, start: &str) -> String {
    doc.lines()
        .find(|l| l.starts_with(start))
        .unwrap_or_else(|| panic!("docs/body-schema.md has no table starting {start:?}"))
        .to_string()
}

#[test]
fn experiment_body_schema_prints_the_tables_the_docs_name() {
    let dir = tempfile::tempdir().unwrap();
    let work = dir.path().join("work");
    let args = [
        "experiment",
        "body-schema",
        "--work",
        s(&work),
        "--sizes",
        "30,90",
        "--growing",
        "90",
        "--targets",
        "6",
        "--updates",
        "8",
        "--size",
        "64",
        "--seed",
        "3",
    ];
    let out = roadmap(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let columns = |h: &str| h.matches('|').count() - 1;
    for (header, rows) in [(SWATTING_HEADER, 2 * 4), (GROWING_HEADER, 3)] {
        let at = lines
            .iter()
            .position(|l| *l == header)
            .unwrap_or_else(|| panic!("no table {header} in\n{text}"));
        let body: Vec<&str> = lines[at + 2..]
            .iter()
            .take_while(|l| l.starts_with('|'))
            .copied()
            .collect();
        assert_eq!(body.len(), rows, "{text}");
        for row in body {
            assert_eq!(columns(row), columns(header), "{row}");
        }
    }
    assert!(text.contains("Update on the t3 body"), "{text}");

    // The same run as JSON: the rows the tables print.
    let mut json_args = args.to_vec();
    json_args.push("--json");
    let out = roadmap(&json_args);
    assert!(out.status.success());
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = r["swatting"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    for row in rows {
        assert_eq!(row["targets"], 6);
        assert!(row["reached"].as_u64() <= row["targets"].as_u64());
        assert!(row["mean_turning_hand_scale_deg"].as_f64().unwrap() >= 0.0);
    }
    assert_eq!(r["growing"]["ages"].as_array().unwrap().len(), 3);

    // Bad input: a scene the set does not have; a set size too small to plan on.
    let mut bad = args.to_vec();
    bad.extend(["--scene", "nowhere"]);
    let out = roadmap(&bad);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("nowhere"), "{err}");
    let out = roadmap(&[
        "experiment",
        "body-schema",
        "--work",
        s(&work),
        "--sizes",
        "1",
        "--growing",
        "0",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("--sizes"), "{err}");

    // The tables as docs/body-schema.md shows them.
    let docs = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/body-schema.md"),
    )
    .unwrap();
    assert_eq!(doc_header(&docs, "| poses | manifold |"), SWATTING_HEADER);
    assert_eq!(doc_header(&docs, "| age |"), GROWING_HEADER);
}
