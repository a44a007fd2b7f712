//! `roadmap manifold` end to end on the bundled office roadmap (two degrees of freedom:
//! head yaw and pitch), and its bad-input errors: nothing is written and the exit code is 1.

use std::path::{Path, PathBuf};
use std::process::Command;
use visual_roadmap::graph::Graph;
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::{BakeParams, Builder, Roadmap, ViewInfo};

fn office() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/office/office.roadmap.ron")
}

fn roadmap(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_roadmap"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn office_roadmap_has_two_degrees_of_freedom() {
    let dir = tempfile::tempdir().unwrap();
    let p = |f: &str| dir.path().join(f).display().to_string();
    let office = office().display().to_string();
    let (ok, out, err) = roadmap(&[
        "manifold",
        &office,
        "--json",
        &p("m.json"),
        "--embedding",
        &p("emb.csv"),
        "--plot",
        &p("rv.png"),
        "--scatter",
        &p("emb.png"),
        "--color-by",
        "category",
    ]);
    assert!(ok, "{out}\n{err}");
    assert!(
        out.lines().any(|l| l.trim_start().starts_with("dof 2")),
        "{out}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("m.json")).unwrap()).unwrap();
    let rv: Vec<f64> = json["residual_variance"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(rv.len(), 6);
    assert_eq!(json["dof"], 2);
    assert!(rv[0] > 0.1 && rv[1] < 0.1, "{rv:?}");
    assert!(json["landmarks"].is_null());
    let n = json["nodes_embedded"].as_u64().unwrap() as usize;
    let r = Roadmap::load(&office).unwrap();
    assert_eq!(n, r.len());
    let csv = std::fs::read_to_string(p("emb.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("image,c1,c2,c3,c4,c5,c6"));
    assert_eq!(lines.count(), n);
    for f in ["rv.png", "emb.png"] {
        let img = image::open(p(f)).unwrap();
        assert!(img.width() > 300, "{f}");
    }
    // Landmark mode on request agrees with exact Isomap.
    let (ok, out, err) = roadmap(&[
        "manifold",
        &office,
        "--landmarks",
        "400",
        "--json",
        &p("l.json"),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("400 random landmarks"), "{out}");
    let lj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("l.json")).unwrap()).unwrap();
    assert_eq!(lj["landmarks"].as_array().unwrap().len(), 400);
    // Uniform landmarks: within 0.02 of exact Isomap at every d.
    assert_eq!(lj["dof"], 2);
    for (d, (a, b)) in rv
        .iter()
        .zip(lj["residual_variance"].as_array().unwrap())
        .enumerate()
    {
        assert!(
            (a - b.as_f64().unwrap()).abs() < 0.02,
            "d {}: {a} vs {b}",
            d + 1
        );
    }
}

fn tiny(dir: &Path, n: usize) -> PathBuf {
    let edges: Vec<_> = (0..n as u32 - 1).map(|i| (i, i + 1, 1.0)).collect();
    let r = Roadmap::new(
        "set".into(),
        BakeParams {
            k: 1,
            metric: MetricSpec::Pixels(PixelSpec {
                views: vec![],
                grayscale: false,
                downscale: 1,
            }),
            metric_scales: vec![],
            builder: Builder::Exact,
            allow_disconnected: false,
            edges: Default::default(),
            weights: Default::default(),
        },
        vec![ViewInfo {
            name: String::new(),
            width: 4,
            height: 4,
        }],
        vec![],
        (0..n).map(|i| format!("{i:03}.png")).collect(),
        None,
        Graph::from_edges(n, &edges).unwrap(),
    )
    .unwrap();
    let path = dir.join(format!("tiny{n}.roadmap.ron"));
    r.save(&path).unwrap();
    path
}

#[test]
fn bad_input_is_a_clear_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("m.json");
    let j = json.display().to_string();
    let office = office().display().to_string();
    let cases: Vec<(Vec<String>, &[&str])> = vec![
        (
            vec![
                "--scatter".into(),
                "e.png".into(),
                "--color-by".into(),
                "roll_deg".into(),
            ],
            &["roll_deg", "yaw_deg, pitch_deg"],
        ),
        (
            vec!["--max-dims".into(), "0".into()],
            &["max dims 0", "1..="],
        ),
        (
            vec!["--max-dims".into(), "99999".into()],
            &["max dims 99999"],
        ),
    ];
    for (extra, needles) in cases {
        let mut args = vec![
            "manifold".to_string(),
            office.clone(),
            "--json".into(),
            j.clone(),
        ];
        args.extend(extra);
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let (ok, out, err) = roadmap(&a);
        assert!(!ok, "{args:?}: {out}");
        for needle in needles {
            assert!(err.contains(needle), "{args:?}: '{needle}' not in {err}");
        }
        assert!(!json.exists());
    }
    // No poses: colouring by a pose column says there are none.
    let t = tiny(dir.path(), 10).display().to_string();
    let (ok, _, err) = roadmap(&[
        "manifold",
        &t,
        "--json",
        &j,
        "--scatter",
        "e.png",
        "--color-by",
        "x",
    ]);
    assert!(!ok);
    assert!(err.contains("no poses"), "{err}");
    // Two nodes cannot be embedded.
    let t = tiny(dir.path(), 2).display().to_string();
    let (ok, _, err) = roadmap(&["manifold", &t, "--json", &j]);
    assert!(!ok);
    assert!(err.contains("at least 3"), "{err}");
    assert!(!json.exists());
}

#[test]
fn a_generated_limited_arm2_has_two_degrees_of_freedom() {
    let dir = tempfile::tempdir().unwrap();
    let p = |f: &str| dir.path().join(f).display().to_string();
    let (ok, out, err) = roadmap(&[
        "generate",
        "robot",
        "--kind",
        "arm2",
        "-n",
        "600",
        "--size",
        "32",
        "--limits=-135,135",
        "-o",
        &p("arm2"),
    ]);
    assert!(ok, "{out}\n{err}");
    let joints = std::fs::read_to_string(p("arm2/joints.ron")).unwrap();
    assert!(
        joints.contains("\"q1_deg\": (min: -135.0, max: 135.0)") && !joints.contains("wraps"),
        "{joints}"
    );
    for metric in ["actuator:200", "pose"] {
        let (ok, out, err) = roadmap(&[
            "bake",
            &p("arm2"),
            "--metric",
            metric,
            "--edges",
            "union",
            "--weights",
            "image",
            "-o",
            &p("arm2.roadmap.ron"),
        ]);
        assert!(ok, "{metric}: {out}\n{err}");
        let (ok, out, err) = roadmap(&["manifold", &p("arm2.roadmap.ron"), "--json", &p("m.json")]);
        assert!(ok, "{metric}: {out}\n{err}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p("m.json")).unwrap()).unwrap();
        assert_eq!(json["dof"], 2, "{metric}: {out}");
        let rv = json["residual_variance"].as_array().unwrap();
        assert!(rv[1].as_f64().unwrap() < 0.05, "{metric}: {out}");
        for stage in ["geodesics", "eigensolve", "residual"] {
            assert!(json["times_s"][stage].as_f64().unwrap() >= 0.0);
        }
    }
    // Limits out of range or on the mobile robot name the value and the fix.
    for (kind, limits, needle) in [
        ("arm2", "--limits=-200,135", "-180 <= MIN < MAX <= 180"),
        ("arm2", "--limits=10", "MIN,MAX"),
        ("mobile", "--limits=-90,90", "mobile"),
    ] {
        let (ok, _, err) = roadmap(&[
            "generate",
            "robot",
            "--kind",
            kind,
            "-n",
            "5",
            limits,
            "-o",
            &p("bad"),
        ]);
        assert!(!ok && err.contains(needle), "{limits}: {err}");
    }
}

#[test]
fn option_errors_name_the_value() {
    let office = office().display().to_string();
    let (ok, _, err) = roadmap(&["manifold", &office, "--landmarks", "many"]);
    assert!(
        !ok && err.contains("'many'") && err.contains("auto"),
        "{err}"
    );
    let (ok, _, err) = roadmap(&[
        "manifold",
        &office,
        "--max-dims",
        "2",
        "--scatter",
        "e.png",
        "--dims",
        "3",
    ]);
    assert!(!ok && err.contains("--max-dims 3"), "{err}");
}
