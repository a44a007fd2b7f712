//! The baked roadmap file: round trips byte for byte, and every kind of damage gives a clear
//! error instead of a panic.

use visual_roadmap::collision::{NodeMasks, RleMask};
use visual_roadmap::graph::Graph;
use visual_roadmap::imageset::PoseParam;
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::{
    BakeParams, Builder, CHECKSUM_PREFIX, MaskSource, Roadmap, RoadmapFileError, ViewInfo, seal,
};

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

#[test]
fn a_byte_order_mark_before_the_file_is_ignored_and_nothing_else_is() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.roadmap.ron");
    let r = sample();
    r.save(&path).unwrap();
    let text = std::fs::read(&path).unwrap();
    let mut with_bom = b"\xEF\xBB\xBF".to_vec();
    with_bom.extend_from_slice(&text);
    let back = Roadmap::from_bytes(&with_bom, &path).unwrap();
    assert_eq!(back.to_ron_string().unwrap().as_bytes(), &text[..]);
    // Any other bytes before the checksum line are still refused.
    let mut junk = b"x".to_vec();
    junk.extend_from_slice(&text);
    assert!(Roadmap::from_bytes(&junk, &path).is_err());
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

/// The RON body of a file (its text after the checksum line).
fn body(text: &str) -> &str {
    assert!(text.starts_with(CHECKSUM_PREFIX), "{text}");
    &text[text.find('\n').unwrap() + 1..]
}

/// `good` with `from` replaced by `to`, sealed again (a consistent checksum, so the
/// content checks behind it are what is tested).
fn edited(good: &str, from: &str, to: &str) -> String {
    let b = body(good);
    assert!(b.contains(from), "{from:?} not in the file");
    seal(&b.replace(from, to))
}

#[test]
fn damaged_files_give_clear_errors() {
    let good = sample().to_ron_string().unwrap();
    // Truncated anywhere: an integrity error, never a panic.
    for cut in 0..good.len() {
        let err = load_text(&good[..cut]);
        assert!(
            matches!(
                err,
                RoadmapFileError::Checksum { .. } | RoadmapFileError::Parse { .. }
            ),
            "cut at {cut}: {err}"
        );
        assert!(err.to_string().contains("re-bake"), "{err}");
    }
    // Edited by hand without sealing: the checksum says so.
    let e = load_text(&good.replace("(2, 3, 3.0)", "(2, 3, 4.0)"));
    assert!(
        matches!(e, RoadmapFileError::Checksum { .. }) && e.to_string().contains("edited by hand"),
        "{e}"
    );
    let e = load_text(&edited(&good, "version: 2", "version: 99"));
    assert!(
        matches!(e, RoadmapFileError::WrongVersion { found: 99, .. }),
        "{e}"
    );
    // A version-1 file (no checksum line, the old layout) gets the re-bake error.
    let v1 = body(&good).replace("version: 2", "version: 1");
    let e = load_text(&v1);
    assert!(
        matches!(e, RoadmapFileError::WrongVersion { found: 1, .. })
            && e.to_string().contains("re-bake it"),
        "{e}"
    );
    // Unknown fields and variants name the nearest known one.
    let e = load_text(&edited(&good, "  edges: [", "  evil: 1,\n  edges: ["));
    assert!(
        matches!(e, RoadmapFileError::UnknownField(_)) && e.to_string().contains("`evil`"),
        "{e}"
    );
    let e = load_text(&edited(&good, "allow_disconnected", "allow_disconected"));
    let msg = e.to_string();
    assert!(
        msg.contains("unknown field `allow_disconected`")
            && msg.contains("did you mean `allow_disconnected`?"),
        "{msg}"
    );
    let e = load_text(&edited(&good, "builder: Exact", "builder: Exakt"));
    assert!(
        e.to_string().contains("unknown variant `Exakt`")
            && e.to_string().contains("did you mean `Exact`?"),
        "{e}"
    );
    let e = load_text(&edited(
        &good,
        "(name: \"top\", width: 8",
        "(name: \"top\", widht: 8",
    ));
    assert!(e.to_string().contains("did you mean `width`?"), "{e}");
    let good = body(&good).to_string();
    let seal_edit = |from: &str, to: &str| load_text(&seal(&good.replace(from, to)));
    let e = seal_edit("\"visual_roadmap\"", "\"something_else\"");
    assert!(matches!(e, RoadmapFileError::WrongFormat { .. }), "{e}");
    let e = seal_edit("(2, 3, 3.0)", "(2, 9, 3.0)");
    assert!(e.to_string().contains("node 9"), "{e}");
    let e = seal_edit("(2, 3, 3.0)", "(3, 2, 3.0)");
    assert!(e.to_string().contains("u < v"), "{e}");
    let e = seal_edit("(2, 3, 3.0)", "(2, 3, -3.0)");
    assert!(e.to_string().contains("weight -3"), "{e}");
    let e = seal_edit("\"00002.png\"", "\"00001.png\"");
    assert!(
        e.to_string()
            .contains("repeats the image name \"00001.png\""),
        "{e}"
    );
    let e = seal_edit("[3.25, 7.0]", "[3.25]");
    assert!(e.to_string().contains("1 pose values"), "{e}");
    let e = seal_edit("k: 2", "k: 0");
    assert!(e.to_string().contains("bake.k is 0"), "{e}");
    let e = load_text("\u{0}\u{1}garbage");
    assert!(matches!(e, RoadmapFileError::Checksum { .. }), "{e}");
}

#[test]
fn file_layout_is_readable() {
    let text = sample().to_ron_string().unwrap();
    assert!(
        text.starts_with(CHECKSUM_PREFIX) && text.as_bytes()[CHECKSUM_PREFIX.len() + 8] == b'\n'
    );
    // One node / edge per line, fields at the top level: readable and diffable.
    assert!(text.contains("\n  edges: [\n    (0, 1, 1.5),\n"), "{text}");
    assert!(
        text.contains("(name: \"00002.png\", pose: [3.25, 7.0])"),
        "{text}"
    );
}

/// A small roadmap with every section: poses, masks (two views) and the graph.
fn sample_with_masks() -> Roadmap {
    let mut r = sample();
    let mask = |runs: Vec<(u32, u32)>| RleMask::from_runs(8, 6, runs).unwrap();
    let per_node = (0..4u32)
        .map(|i| vec![mask(vec![(i, i + 3), (10 + i, 20)])])
        .collect();
    let masks = NodeMasks::new(vec![(8, 6)], per_node).unwrap();
    r.set_masks(masks, vec![MaskSource::Background], 30)
        .unwrap();
    r
}

#[test]
fn every_truncation_and_bit_flip_fails_or_loads_equal() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("small.roadmap.ron");
    sample_with_masks().save(&path).unwrap();
    let good = std::fs::read(&path).unwrap();
    let original = Roadmap::load(&path).unwrap();
    assert!(original.masks().is_some());
    let check = |bytes: &[u8], what: &str| match Roadmap::from_bytes(bytes, &path) {
        Ok(r) => assert_eq!(r, original, "{what} loads different data"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains("small.roadmap.ron"), "{what}: {msg}");
        }
    };
    let (mut loaded, mut tried) = (0usize, 0usize);
    for cut in 0..good.len() {
        check(&good[..cut], &format!("cut at {cut}"));
        tried += 1;
        loaded += usize::from(Roadmap::from_bytes(&good[..cut], &path).is_ok());
    }
    let mut flipped = good.clone();
    for bit in 0..good.len() * 8 {
        flipped[bit / 8] ^= 1 << (bit % 8);
        check(&flipped, &format!("bit {bit} flipped"));
        tried += 1;
        loaded += usize::from(Roadmap::from_bytes(&flipped, &path).is_ok());
        flipped[bit / 8] ^= 1 << (bit % 8);
    }
    // CRC-32 catches every single-bit flip and truncation of the body, the strict checksum
    // line every change of itself: nothing but the original loads.
    assert_eq!(loaded, 0, "of {tried} mutations");
    assert!(tried > 5_000, "{tried}");
}
