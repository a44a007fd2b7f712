//! The baked roadmap file: round trips byte for byte, and every kind of damage gives a clear
//! error instead of a panic.

use visual_roadmap::graph::Graph;
use visual_roadmap::imageset::PoseParam;
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::{BakeParams, Builder, Roadmap, RoadmapFileError, ViewInfo};

fn sample() -> Roadmap {
    let g = Graph::from_edges(4, &[(0, 1, 1.5), (1, 2, 0.25), (2, 3, 3.0), (0, 3, 10.0)]).unwrap();
    let bake = BakeParams {
        k: 2,
        metric: MetricSpec::Pixels(PixelSpec::default()),
        metric_scales: vec![],
        builder: Builder::Exact,
        allow_disconnected: false,
        edges: Default::default(),
        weights: Default::default(),
    };
    let poses = [0.0, 1.0, 10.0, -20.5, 3.25, 7.0, 359.0, 0.125];
    Roadmap::new(
        "../set".into(),
        bake,
        vec![ViewInfo {
            name: "top".into(),
            width: 8,
            height: 6,
        }],
        vec![
            PoseParam::from_name("q1_deg"),
            PoseParam::from_name("q2_deg"),
        ],
        (0..4).map(|i| format!("{i:05}.png")).collect(),
        Some(&poses),
        g,
    )
    .unwrap()
}

#[test]
fn save_load_round_trip_is_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.roadmap.ron");
    let r = sample();
    r.save(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let back = Roadmap::load(&path).unwrap();
    assert_eq!(back.graph(), r.graph());
    assert_eq!(back.pose(2), &[3.25, 7.0]);
    assert_eq!(back.name(3), "00003.png");
    assert_eq!(back.image_set_path(), dir.path().join("../set"));
    let path2 = dir.path().join("b.roadmap.ron");
    back.save(&path2).unwrap();
    assert_eq!(std::fs::read(&path2).unwrap(), text.as_bytes());
    // No temporary files left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

fn load_text(text: &str) -> RoadmapFileError {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.roadmap.ron");
    std::fs::write(&path, text).unwrap();
    let err = Roadmap::load(&path).unwrap_err();
    assert!(
        err.to_string().contains("bad.roadmap.ron"),
        "error names the file: {err}"
    );
    err
}

#[test]
fn damaged_files_give_clear_errors() {
    let good = sample().to_ron_string().unwrap();
    // Truncated anywhere: a parse error with a position, never a panic.
    for cut in (0..good.len()).step_by(7) {
        let err = load_text(&good[..cut]);
        assert!(
            matches!(err, RoadmapFileError::Parse { .. }),
            "cut at {cut}: {err}"
        );
    }
    let current = format!("version: {}", visual_roadmap::roadmap::FORMAT_VERSION);
    assert!(good.contains(&current));
    let e = load_text(&good.replace(&current, "version: 99"));
    assert!(
        matches!(e, RoadmapFileError::WrongVersion { found: 99, .. }),
        "{e}"
    );
    // A file of the previous version (before joint limits, edge rules and weights).
    let e = load_text(&good.replace(&current, "version: 1"));
    assert!(
        matches!(e, RoadmapFileError::WrongVersion { found: 1, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("re-bake"), "{e}");
    let e = load_text(&good.replace("\"visual_roadmap\"", "\"something_else\""));
    assert!(matches!(e, RoadmapFileError::WrongFormat { .. }), "{e}");
    let e = load_text(&good.replace("(2, 3, 3.0)", "(2, 9, 3.0)"));
    assert!(e.to_string().contains("node 9"), "{e}");
    let e = load_text(&good.replace("(2, 3, 3.0)", "(3, 2, 3.0)"));
    assert!(e.to_string().contains("u < v"), "{e}");
    let e = load_text(&good.replace("(2, 3, 3.0)", "(2, 3, -3.0)"));
    assert!(e.to_string().contains("weight -3"), "{e}");
    let e = load_text(&good.replace("\"00002.png\"", "\"00001.png\""));
    assert!(
        e.to_string()
            .contains("repeats the image name \"00001.png\""),
        "{e}"
    );
    let e = load_text(&good.replace("[3.25, 7.0]", "[3.25]"));
    assert!(e.to_string().contains("1 pose values"), "{e}");
    let e = load_text(&good.replace("k: 2", "k: 0"));
    assert!(e.to_string().contains("bake.k is 0"), "{e}");
    let e = load_text("\u{0}\u{1}garbage");
    assert!(matches!(e, RoadmapFileError::Parse { .. }), "{e}");
}

#[test]
fn file_layout_is_readable() {
    let text = sample().to_ron_string().unwrap();
    // One node / edge per line, fields at the top level: readable and diffable.
    assert!(text.contains("\n  edges: [\n    (0, 1, 1.5),\n"), "{text}");
    assert!(
        text.contains("(name: \"00002.png\", pose: [3.25, 7.0])"),
        "{text}"
    );
}
