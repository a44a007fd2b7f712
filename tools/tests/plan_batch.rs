//! `roadmap plan --queries pairs.csv`: one load, one JSON line per query, each line equal to
//! what the single-query `roadmap plan --json` prints for that pair (the oracle: separate
//! runs), and the documented exit codes (0 all found, 2 some failed, 1 unreadable input).

use std::path::{Path, PathBuf};
use std::process::Command;
use visual_roadmap::export::{backgrounds, obstacles};
use visual_roadmap::planning::Planner;
use visual_roadmap::roadmap::Roadmap;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn roadmap_cmd(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_roadmap"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

const ROADMAP: &str = "assets/robots/arm3.roadmap.ron";
const SCENE: &str = "assets/robots/arm3/scenes/narrow";

#[test]
fn batch_lines_equal_single_queries_and_exit_codes_say_whether_all_were_found() {
    let r = Roadmap::load(root().join(ROADMAP)).unwrap();
    let bgs = backgrounds(&r).unwrap();
    let (o, _) = obstacles(&root().join(SCENE), &r, &bgs).unwrap();
    let mut planner = Planner::new(r.graph())
        .with_node_masks(r.masks().unwrap())
        .unwrap();
    planner.set_obstacles(vec![o]).unwrap();
    let free = planner.free().clone();
    let free_nodes: Vec<u32> = (0..r.len() as u32).filter(|&u| free.is_free(u)).collect();
    let blocked = (0..r.len() as u32).find(|&u| !free.is_free(u)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let ok_pairs: Vec<(String, String)> = (0..4)
        .map(|i| {
            (
                r.name(free_nodes[i * 97 % free_nodes.len()]).to_string(),
                free_nodes[(i * 389 + 1000) % free_nodes.len()].to_string(),
            )
        })
        .collect();
    let mut pairs = ok_pairs.clone();
    pairs.push((free_nodes[5].to_string(), blocked.to_string()));
    pairs.push(("\"pose:0,0,0\"".into(), "999999".into()));
    let csv = |p: &[(String, String)]| {
        let mut s = String::from("from,to\n");
        for (a, b) in p {
            s.push_str(&format!("{a},{b}\n"));
        }
        s
    };
    let all = dir.path().join("all.csv");
    std::fs::write(&all, csv(&pairs)).unwrap();
    let (code, stdout, _) = roadmap_cmd(&[
        "plan",
        ROADMAP,
        "--obstacles",
        SCENE,
        "--queries",
        all.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "some queries fail: exit 2");
    let lines: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), pairs.len());
    for (i, (line, (a, b))) in lines.iter().zip(&pairs).enumerate() {
        assert_eq!(line["row"], i + 2);
        let a = a.trim_matches('"');
        let (_, single, _) = roadmap_cmd(&[
            "plan",
            ROADMAP,
            "--obstacles",
            SCENE,
            "--from",
            a,
            "--to",
            b,
            "--json",
        ]);
        if b == "999999" {
            assert_eq!(line["found"], false);
            assert!(line["reason"].as_str().unwrap().contains("does not exist"));
            continue;
        }
        let single: serde_json::Value = serde_json::from_str(&single).unwrap();
        for key in [
            "found",
            "path",
            "length",
            "free_nodes",
            "reason",
            "nearest_free_goal",
        ] {
            assert_eq!(line[key], single[key], "query {a} -> {b}: {key}");
        }
    }
    assert!(lines[..4].iter().all(|l| l["found"] == true));
    // The blocked goal names the nearest free node ...
    let near = lines[4]["nearest_free_goal"].as_u64().unwrap() as u32;
    assert!(free.is_free(near));
    // ... and --nearest-free-goal plans to a free node instead.
    let (code, stdout, _) = roadmap_cmd(&[
        "plan",
        ROADMAP,
        "--obstacles",
        SCENE,
        "--from",
        &free_nodes[5].to_string(),
        "--to",
        &blocked.to_string(),
        "--json",
        "--nearest-free-goal",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    if code == 0 {
        let end = v["path"].as_array().unwrap().last().unwrap()["node"]
            .as_u64()
            .unwrap();
        assert!(free.is_free(end as u32));
        assert!(
            v["notes"][0]
                .as_str()
                .unwrap()
                .contains("nearest free node")
        );
    }
    // All found: exit 0.
    let good = dir.path().join("good.csv");
    std::fs::write(&good, csv(&ok_pairs)).unwrap();
    let (code, stdout, _) = roadmap_cmd(&[
        "plan",
        ROADMAP,
        "--obstacles",
        SCENE,
        "--queries",
        good.to_str().unwrap(),
    ]);
    assert_eq!((code, stdout.lines().count()), (0, 4));
    // Bad input: exit 1, naming the file and row, before any query runs.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "from,to\n1,2\n3\n").unwrap();
    let (code, stdout, stderr) = roadmap_cmd(&[
        "plan",
        ROADMAP,
        "--obstacles",
        SCENE,
        "--queries",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(stdout.is_empty());
    assert!(
        stderr.contains("bad.csv") && stderr.contains("row 3"),
        "{stderr}"
    );
    std::fs::write(&bad, "start,goal\n1,2\n").unwrap();
    let (code, _, stderr) = roadmap_cmd(&[
        "plan",
        ROADMAP,
        "--obstacles",
        SCENE,
        "--queries",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(stderr.contains("no `from` column"), "{stderr}");
}
