//! Image-set reader: every error variant (with what its message must name), a full
//! multi-view set parsed to exact values, and pixels checked against `image` decoding and
//! hand computation.

use std::fs;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use image::{GrayImage, Luma, Rgb, RgbImage};
use visual_roadmap::imageset::ParamKind;
use visual_roadmap::imageset::{ImageSet, ImageSetError, PixelOptions};

// ---------------------------------------------------------------- helpers

/// A deterministic RGB test image: every pixel differs from its neighbours and per `seed`.
fn pattern(w: u32, h: u32, seed: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        Rgb([
            ((x * 37 + y * 11 + seed * 53) % 256) as u8,
            ((x * 5 + y * 71 + seed * 19 + 7) % 256) as u8,
            ((x * 101 + y * 3 + seed * 29 + 200) % 256) as u8,
        ])
    })
}

fn mkdirs(p: &Path) {
    fs::create_dir_all(p).unwrap();
}

fn png(path: &Path, w: u32, h: u32, seed: u32) {
    mkdirs(path.parent().unwrap());
    pattern(w, h, seed).save(path).unwrap();
}

fn write(path: &Path, text: &str) {
    mkdirs(path.parent().unwrap());
    fs::write(path, text).unwrap();
}

/// A flat one-view set of `names` (4x3 images) in a fresh tempdir.
fn flat_set(names: &[&str]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for (i, n) in names.iter().enumerate() {
        png(&dir.path().join("images").join(n), 4, 3, i as u32);
    }
    dir
}

/// A two-view set: cam0 4x3, cam1 2x2, names 00000.png..0000{n-1}.png.
fn two_view_set(n: u32) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for i in 0..n {
        let name = format!("{i:05}.png");
        png(&dir.path().join("images/cam0").join(&name), 4, 3, i);
        png(&dir.path().join("images/cam1").join(&name), 2, 2, 100 + i);
    }
    dir
}

fn open_err(root: &Path) -> ImageSetError {
    match ImageSet::open(root) {
        Ok(_) => panic!("expected an error opening {}", root.display()),
        Err(e) => e,
    }
}

/// The message contains every part (and a fix hint).
fn assert_names(e: &ImageSetError, parts: &[&str]) {
    let msg = e.to_string();
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} should contain {p:?}");
    }
    assert!(
        msg.contains("to fix this"),
        "message {msg:?} should say how to fix it"
    );
}

fn no_progress(_: u64) {}

// ---------------------------------------------------------------- layout errors

#[test]
fn missing_folder() {
    let dir = tempfile::tempdir().unwrap();
    let e = open_err(&dir.path().join("nope"));
    assert!(matches!(e, ImageSetError::MissingFolder { .. }), "{e:?}");
    assert_names(&e, &["nope", "does not exist"]);
}

#[test]
fn not_a_folder() {
    let dir = tempfile::tempdir().unwrap();
    write(&dir.path().join("file.txt"), "x");
    let e = open_err(&dir.path().join("file.txt"));
    assert!(matches!(e, ImageSetError::NotAFolder { .. }), "{e:?}");
    assert_names(&e, &["file.txt"]);
}

#[test]
fn no_images_folder() {
    let dir = tempfile::tempdir().unwrap();
    mkdirs(&dir.path().join("imgs"));
    let e = open_err(dir.path());
    assert!(matches!(e, ImageSetError::NoImagesFolder { .. }), "{e:?}");
    assert_names(
        &e,
        &["no `images/` folder", &dir.path().display().to_string()],
    );
}

#[test]
fn empty_set() {
    let dir = tempfile::tempdir().unwrap();
    write(&dir.path().join("images/readme.txt"), "not an image");
    let e = open_err(dir.path());
    assert!(matches!(e, ImageSetError::EmptySet { .. }), "{e:?}");
    assert_names(&e, &["images", "no images"]);

    // View folders without images are empty too.
    let dir = tempfile::tempdir().unwrap();
    mkdirs(&dir.path().join("images/cam0"));
    mkdirs(&dir.path().join("images/cam1"));
    let e = open_err(dir.path());
    assert!(matches!(e, ImageSetError::EmptySet { .. }), "{e:?}");
    assert_names(&e, &["no image in any of them"]);
}

#[test]
fn mixed_layout() {
    let dir = flat_set(&["a.png"]);
    png(&dir.path().join("images/cam0/a.png"), 4, 3, 0);
    let e = open_err(dir.path());
    assert!(matches!(e, ImageSetError::MixedLayout { .. }), "{e:?}");
    assert_names(&e, &["`cam0/`", "`a.png`"]);
}

#[test]
fn corrupt_image_header_on_open() {
    let dir = flat_set(&["a.png"]);
    write(&dir.path().join("images/b.png"), "this is not a png at all");
    let e = open_err(dir.path());
    assert!(matches!(e, ImageSetError::UnreadableImage { .. }), "{e:?}");
    assert_names(&e, &["images/b.png"]);
}

#[test]
fn non_png_format_is_unsupported_at_open() {
    let dir = flat_set(&["a.png"]);
    // A JPEG start-of-image and JFIF marker.
    let jpeg = [
        0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x10, b'J', b'F', b'I', b'F', 0, 1, 1, 0, 0, 1, 0, 1,
    ];
    fs::write(dir.path().join("images/b.jpg"), jpeg).unwrap();
    let e = open_err(dir.path());
    assert!(
        matches!(e, ImageSetError::UnsupportedFormat { .. }),
        "{e:?}"
    );
    assert_names(
        &e,
        &[
            "images/b.jpg",
            "Jpeg",
            "not supported in this build",
            "*.jpg",
        ],
    );
}

/// A valid PNG whose compressed pixel data is overwritten: the header reads, decoding fails.
fn corrupt_idat(path: &Path) {
    let mut bytes = fs::read(path).unwrap();
    let at = bytes.windows(4).position(|w| w == b"IDAT").unwrap() + 4;
    let len = u32::from_be_bytes(bytes[at - 8..at - 4].try_into().unwrap()) as usize;
    for b in &mut bytes[at..at + len] {
        *b = 0xAB;
    }
    fs::write(path, bytes).unwrap();
}

#[test]
fn corrupt_pixel_data_fails_on_load_naming_the_file() {
    let dir = two_view_set(3);
    corrupt_idat(&dir.path().join("images/cam1/00001.png"));
    let set = ImageSet::open(dir.path()).expect("headers are intact");
    let e = set
        .load_pixels(&PixelOptions::default(), &no_progress)
        .unwrap_err();
    assert!(matches!(e, ImageSetError::DecodeFailed { .. }), "{e:?}");
    assert_names(&e, &["images/cam1/00001.png", "cannot decode"]);
    let e = set.load_image(1, 1).unwrap_err();
    assert!(matches!(e, ImageSetError::DecodeFailed { .. }), "{e:?}");
    assert!(set.load_image(1, 0).is_ok());
}

#[test]
fn image_changed_after_open() {
    let dir = two_view_set(2);
    let set = ImageSet::open(dir.path()).unwrap();
    png(&dir.path().join("images/cam0/00001.png"), 5, 3, 0);
    let e = set.load_image(0, 1).unwrap_err();
    assert!(matches!(e, ImageSetError::ImageChanged { .. }), "{e:?}");
    assert_names(&e, &["images/cam0/00001.png", "5x3", "4x3"]);
}

#[test]
fn sizes_differ_within_a_view() {
    let dir = two_view_set(3);
    png(&dir.path().join("images/cam1/00002.png"), 3, 2, 0);
    let e = open_err(dir.path());
    assert!(matches!(e, ImageSetError::SizeMismatch { .. }), "{e:?}");
    assert_names(&e, &["cam1/00000.png is 2x2", "cam1/00002.png is 3x2"]);
}

#[test]
fn name_missing_from_a_view() {
    let dir = two_view_set(3);
    fs::remove_file(dir.path().join("images/cam1/00001.png")).unwrap();
    fs::remove_file(dir.path().join("images/cam1/00002.png")).unwrap();
    let e = open_err(dir.path());
    match &e {
        ImageSetError::NameMissing { name, count, .. } => {
            assert_eq!(name, "00001.png");
            assert_eq!(*count, 2);
        }
        other => panic!("{other:?}"),
    }
    assert_names(
        &e,
        &[
            "`00001.png`",
            "images/cam0",
            "missing from",
            "images/cam1",
            "2 name(s)",
        ],
    );

    // Missing from the first view, present in the second.
    let dir = two_view_set(2);
    fs::remove_file(dir.path().join("images/cam0/00000.png")).unwrap();
    let e = open_err(dir.path());
    let msg = e.to_string();
    let (in_part, from_part) = msg.split_once("missing from").unwrap();
    assert!(
        in_part.contains("images/cam1") && from_part.contains("images/cam0"),
        "{msg}"
    );
}

// ---------------------------------------------------------------- poses.csv errors

fn poses_err(csv: &str) -> ImageSetError {
    let dir = flat_set(&["a.png", "b.png", "c.png"]);
    write(&dir.path().join("poses.csv"), csv);
    open_err(dir.path())
}

#[test]
fn poses_missing_header() {
    let e = poses_err("");
    assert!(matches!(e, ImageSetError::PosesHeader { .. }), "{e:?}");
    assert_names(&e, &["poses.csv", "empty"]);
    let e = poses_err("name,x\na.png,1\n");
    assert!(matches!(e, ImageSetError::PosesHeader { .. }), "{e:?}");
    assert_names(&e, &["poses.csv line 1", "`name`, not `image`"]);
    let e = poses_err("image,x,,y\n");
    assert_names(&e, &["column 3 has no name"]);
}

#[test]
fn poses_duplicate_column() {
    let e = poses_err("image,x,y_deg,x\n");
    match &e {
        ImageSetError::PosesDuplicateColumn {
            column,
            first,
            second,
            ..
        } => {
            assert_eq!((column.as_str(), *first, *second), ("x", 2, 4));
        }
        other => panic!("{other:?}"),
    }
    assert_names(&e, &["poses.csv line 1", "`x`", "columns 2 and 4"]);
}

#[test]
fn poses_duplicate_row() {
    let e = poses_err("image,x\na.png,1\nb.png,2\n\na.png,3\nc.png,4\n");
    match &e {
        ImageSetError::PosesDuplicateRow {
            name,
            first_line,
            line,
            ..
        } => {
            assert_eq!((name.as_str(), *first_line, *line), ("a.png", 2, 5));
        }
        other => panic!("{other:?}"),
    }
    assert_names(&e, &["poses.csv line 5", "`a.png`", "line 2"]);
    // CRLF line ends, a byte-order mark and several blank lines count the same way.
    let e = poses_err("\u{feff}image,x\r\n\r\na.png,1\r\nb.png,2\r\n\r\n\r\na.png,3\r\n");
    assert!(
        matches!(
            e,
            ImageSetError::PosesDuplicateRow {
                first_line: 3,
                line: 7,
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn poses_unknown_image() {
    let e = poses_err("image,x\na.png,1\nA.png,2\n");
    assert!(
        matches!(e, ImageSetError::PosesUnknownImage { line: 3, .. }),
        "{e:?}"
    );
    assert_names(&e, &["poses.csv line 3", "`A.png`"]);
}

#[test]
fn poses_missing_rows() {
    let e = poses_err("image,x\nb.png,1\n");
    match &e {
        ImageSetError::PosesMissingRows { name, count, .. } => {
            assert_eq!((name.as_str(), *count), ("a.png", 2));
        }
        other => panic!("{other:?}"),
    }
    assert_names(&e, &["poses.csv", "`a.png`", "2 image(s)"]);
}

#[test]
fn poses_wrong_field_count() {
    let e = poses_err("image,x,y\na.png,1,2\nb.png,1\n");
    assert!(
        matches!(
            e,
            ImageSetError::PosesFieldCount {
                line: 3,
                expected: 3,
                found: 2,
                ..
            }
        ),
        "{e:?}"
    );
    assert_names(&e, &["poses.csv line 3", "2 field(s)", "has 3"]);
}

#[test]
fn poses_non_numeric_and_non_finite_values() {
    for (bad, shown) in [
        ("1.5x", "`1.5x`"),
        ("inf", "`inf`"),
        ("NaN", "`NaN`"),
        ("", "``"),
    ] {
        let e = poses_err(&format!(
            "image,x,elbow_deg\na.png,1,2\nb.png,3,{bad}\nc.png,5,6\n"
        ));
        match &e {
            ImageSetError::PosesValue {
                line,
                column,
                value,
                ..
            } => {
                assert_eq!(
                    (*line, column.as_str(), value.as_str()),
                    (3, "elbow_deg", bad)
                );
            }
            other => panic!("{other:?}"),
        }
        assert_names(&e, &["poses.csv line 3", "column `elbow_deg`", shown]);
    }
}

#[test]
fn poses_invalid_utf8() {
    let dir = flat_set(&["a.png"]);
    fs::write(dir.path().join("poses.csv"), b"image,x\na.png,\xff\xfe\n").unwrap();
    let e = open_err(dir.path());
    assert!(
        matches!(e, ImageSetError::PosesCsv { line: 2, .. }),
        "{e:?}"
    );
    assert_names(&e, &["poses.csv line 2", "UTF-8"]);
}

// ---------------------------------------------------------------- exemplars.ron errors

fn exemplars_err(ron: &str) -> ImageSetError {
    let dir = flat_set(&["a.png", "b.png", "c.png"]);
    write(&dir.path().join("exemplars.ron"), ron);
    open_err(dir.path())
}

#[test]
fn exemplars_syntax_error_has_line_and_column() {
    let e = exemplars_err("{\n  \"screen\": [\"a.png\",\n  \"keyboard\" [\"b.png\"],\n}");
    match &e {
        ImageSetError::ExemplarsSyntax { line, col, .. } => {
            assert_eq!(*line, 3, "{e}");
            assert!(*col > 1, "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert_names(&e, &["exemplars.ron:3:"]);
    // Right syntax, wrong shape.
    let e = exemplars_err("[\"a.png\"]");
    assert!(
        matches!(e, ImageSetError::ExemplarsSyntax { line: 1, .. }),
        "{e:?}"
    );
}

#[test]
fn exemplars_unknown_image() {
    let e = exemplars_err(r#"{"screen": ["a.png", "z.png"]}"#);
    assert!(
        matches!(e, ImageSetError::ExemplarsUnknownImage { .. }),
        "{e:?}"
    );
    assert_names(&e, &["exemplars.ron", "`screen`", "`z.png`"]);
}

#[test]
fn exemplars_image_in_two_categories() {
    let e = exemplars_err(r#"{"screen": ["a.png"], "mouse": ["b.png", "a.png"]}"#);
    match &e {
        ImageSetError::ExemplarsTwoCategories {
            name,
            first,
            second,
            ..
        } => {
            assert_eq!(
                (name.as_str(), first.as_str(), second.as_str()),
                ("a.png", "screen", "mouse")
            );
        }
        other => panic!("{other:?}"),
    }
    assert_names(&e, &["`a.png`", "`screen`", "`mouse`"]);
}

#[test]
fn exemplars_repeated_in_one_category() {
    let e = exemplars_err(r#"{"screen": ["a.png", "a.png"]}"#);
    assert!(
        matches!(e, ImageSetError::ExemplarsRepeated { .. }),
        "{e:?}"
    );
    assert_names(&e, &["`screen`", "`a.png`", "twice"]);
}

#[test]
fn exemplars_empty_category() {
    let e = exemplars_err(r#"{"screen": ["a.png"], "wall": []}"#);
    assert!(
        matches!(e, ImageSetError::ExemplarsEmptyCategory { .. }),
        "{e:?}"
    );
    assert_names(&e, &["`wall`", "no exemplars"]);
}

#[test]
fn exemplars_duplicate_category() {
    let e = exemplars_err(r#"{"screen": ["a.png"], "pen": ["b.png"], "screen": ["c.png"]}"#);
    assert!(
        matches!(e, ImageSetError::ExemplarsDuplicateCategory { .. }),
        "{e:?}"
    );
    assert_names(&e, &["`screen`", "appears twice"]);
}

// ---------------------------------------------------------------- scenes and masks errors

#[test]
fn background_and_obstacle_scene_size_must_match_the_view() {
    for folder in ["background", "obstacle_scene"] {
        let dir = two_view_set(2);
        png(&dir.path().join(folder).join("cam0.png"), 4, 3, 0);
        png(&dir.path().join(folder).join("cam1.png"), 3, 3, 0);
        let e = open_err(dir.path());
        assert!(matches!(e, ImageSetError::SceneSize { .. }), "{e:?}");
        assert_names(
            &e,
            &[
                &format!("{folder}/cam1.png is 3x3"),
                "images/cam1/",
                "are 2x2",
            ],
        );
    }
}

#[test]
fn mask_size_must_match_the_view() {
    let dir = two_view_set(2);
    for i in 0..2 {
        let name = format!("{i:05}.png");
        png(&dir.path().join("masks/cam0").join(&name), 4, 3, 0);
    }
    png(&dir.path().join("masks/cam0/00001.png"), 4, 4, 0);
    let e = open_err(dir.path());
    assert!(matches!(e, ImageSetError::SceneSize { .. }), "{e:?}");
    assert_names(&e, &["masks/cam0/00001.png is 4x4", "are 4x3"]);
}

#[test]
fn mask_names_must_match_the_images() {
    let dir = two_view_set(3);
    png(&dir.path().join("masks/cam1/00000.png"), 2, 2, 0);
    let e = open_err(dir.path());
    match &e {
        ImageSetError::MaskMissing { name, count, .. } => {
            assert_eq!((name.as_str(), *count), ("00001.png", 2));
        }
        other => panic!("{other:?}"),
    }
    assert_names(&e, &["masks/cam1", "`00001.png`", "2 mask(s)"]);

    let dir = two_view_set(1);
    png(&dir.path().join("masks/cam1/00000.png"), 2, 2, 0);
    png(&dir.path().join("masks/cam1/00007.png"), 2, 2, 0);
    let e = open_err(dir.path());
    assert!(matches!(e, ImageSetError::MaskUnknown { .. }), "{e:?}");
    assert_names(&e, &["masks/cam1/00007.png", "images/cam1/"]);
}

#[test]
fn two_backgrounds_for_one_view_are_ambiguous() {
    let dir = flat_set(&["a.png", "b.png"]);
    png(&dir.path().join("background/bg.png"), 4, 3, 0);
    png(&dir.path().join("background/other.png"), 4, 3, 0);
    let e = open_err(dir.path());
    assert!(matches!(e, ImageSetError::SceneAmbiguous { .. }), "{e:?}");
    assert_names(&e, &["background/bg.png", "background/other.png"]);
}

#[test]
fn bad_downscale_factors() {
    let dir = two_view_set(1);
    let set = ImageSet::open(dir.path()).unwrap();
    let opts = PixelOptions {
        grayscale: false,
        downscale: 0,
    };
    let e = set.load_pixels(&opts, &no_progress).unwrap_err();
    assert!(matches!(e, ImageSetError::BadDownscale), "{e:?}");
    assert_names(&e, &["factor 0"]);
    let opts = PixelOptions {
        grayscale: false,
        downscale: 3,
    };
    let e = set.load_pixels(&opts, &no_progress).unwrap_err();
    assert!(
        matches!(e, ImageSetError::DownscaleTooLarge { max: 2, .. }),
        "{e:?}"
    );
    assert_names(&e, &["factor 3", "images/cam1/", "2x2", "at most 2"]);
    assert_eq!(opts.row_len(set.views()), 3); // cam0 -> 1x1 RGB, cam1 -> 0x0
}

#[test]
fn out_of_range_indices_are_errors() {
    let dir = two_view_set(2);
    let set = ImageSet::open(dir.path()).unwrap();
    let e = set.load_image(2, 0).unwrap_err();
    assert!(
        matches!(
            e,
            ImageSetError::NoSuchImage {
                views: 2,
                len: 2,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(matches!(
        set.load_image(0, 2),
        Err(ImageSetError::NoSuchImage {
            view: 0,
            index: 2,
            ..
        })
    ));
    assert!(matches!(
        set.load_mask(0, 5),
        Err(ImageSetError::NoSuchImage {
            view: 0,
            index: 5,
            ..
        })
    ));
    assert!(matches!(
        set.load_background(9),
        Err(ImageSetError::NoSuchImage { view: 9, .. })
    ));
    assert!(matches!(
        set.load_obstacle_scene(9),
        Err(ImageSetError::NoSuchImage { view: 9, .. })
    ));
}

// ---------------------------------------------------------------- good sets

/// Two views, poses, exemplars, backgrounds, one obstacle scene, masks and junk to skip.
fn full_set() -> tempfile::TempDir {
    let dir = two_view_set(4);
    let r = dir.path();
    write(&r.join("images/cam0/.DS_Store"), "junk");
    write(&r.join("images/cam1/notes.txt"), "junk");
    mkdirs(&r.join("images/cam1/thumbs"));
    write(
        &r.join("poses.csv"),
        "image,shoulder_deg,x,q_rad,extra\n\
         00002.png,-90,2.5,3.0,7\n\
         00000.png,10,0,0.5,7\n\
         00003.png, 359.5 ,1e-3,-1,7\n\
         00001.png,0,-4,0,7\n",
    );
    write(
        &r.join("exemplars.ron"),
        "// picked by hand\n{\n  \"screen\": [\"00003.png\", \"00001.png\"],\n  \"keyboard\": [\"00000.png\"],\n}\n",
    );
    png(&r.join("background/cam0.png"), 4, 3, 900);
    png(&r.join("background/cam1.png"), 2, 2, 901);
    png(&r.join("background/cam9.png"), 2, 2, 0);
    png(&r.join("obstacle_scene/cam1.png"), 2, 2, 902);
    for i in 0..4u32 {
        let name = format!("{i:05}.png");
        let mask = GrayImage::from_fn(4, 3, |x, y| {
            Luma([if (x + y + i) % 2 == 0 { 255 } else { 0 }])
        });
        mkdirs(&r.join("masks/cam0"));
        mask.save(r.join("masks/cam0").join(&name)).unwrap();
    }
    dir
}

#[test]
fn full_multi_view_set_parses_to_exact_values() {
    let dir = full_set();
    let set = ImageSet::open(dir.path()).unwrap();
    assert_eq!(set.root(), fs::canonicalize(dir.path()).unwrap());
    assert_eq!(set.len(), 4);
    assert_eq!(
        set.names(),
        ["00000.png", "00001.png", "00002.png", "00003.png"]
    );
    assert_eq!(set.index_of("00002.png"), Some(2));
    assert_eq!(set.index_of("00002.PNG"), None);

    let views = set.views();
    assert_eq!(views.len(), 2);
    assert_eq!(
        (views[0].name.as_str(), views[0].width, views[0].height),
        ("cam0", 4, 3)
    );
    assert_eq!(
        (views[1].name.as_str(), views[1].width, views[1].height),
        ("cam1", 2, 2)
    );
    assert_eq!(
        views[1].image_path("00003.png"),
        set.root().join("images/cam1/00003.png")
    );
    assert!(views[0].has_masks() && !views[1].has_masks());
    assert_eq!(
        views[0].background_path(),
        Some(set.root().join("background/cam0.png").as_path())
    );
    assert_eq!(views[0].obstacle_scene_path(), None);
    assert!(views[1].obstacle_scene_path().is_some());

    let poses = set.poses().unwrap();
    assert_eq!(poses.len(), 4);
    let names: Vec<&str> = poses.params().iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["shoulder_deg", "x", "q_rad", "extra"]);
    let kinds: Vec<ParamKind> = poses.params().iter().map(|p| p.kind).collect();
    assert_eq!(
        kinds,
        [
            ParamKind::Degrees,
            ParamKind::Linear,
            ParamKind::Radians,
            ParamKind::Linear
        ]
    );
    assert_eq!(poses.param_index("q_rad"), Some(2));
    assert_eq!(poses.param_index("Q_rad"), None);
    // Rows in name order, not file order.
    assert_eq!(poses.row(0), [10.0, 0.0, 0.5, 7.0]);
    assert_eq!(poses.row(1), [0.0, -4.0, 0.0, 7.0]);
    assert_eq!(poses.row(2), [-90.0, 2.5, 3.0, 7.0]);
    assert_eq!(poses.row(3), [359.5, 1e-3, -1.0, 7.0]);
    assert_eq!(poses.values().len(), 16);
    assert_eq!(&poses.values()[4..8], poses.row(1));

    // Categories in file order ("screen" before "keyboard"), nodes in listed order.
    let ex = set.exemplars().unwrap();
    let cats: Vec<(&str, &[usize])> = ex
        .categories()
        .iter()
        .map(|c| (c.name.as_str(), c.nodes.as_slice()))
        .collect();
    assert_eq!(cats, [("screen", &[3usize, 1][..]), ("keyboard", &[0][..])]);
    assert_eq!(ex.category_of(1), Some(0));
    assert_eq!(ex.category_of(2), None);

    assert_eq!(
        set.notes(),
        [
            "skipped hidden file images/cam0/.DS_Store",
            "skipped non-image file images/cam1/notes.txt",
            "skipped folder images/cam1/thumbs",
            "skipped background/cam9.png: no view named `cam9`",
            "no obstacle_scene image for view images/cam0/",
            "no masks for view images/cam1/",
        ]
    );

    // Optional images decode to what was written.
    assert_eq!(set.load_background(0).unwrap().unwrap(), pattern(4, 3, 900));
    assert_eq!(set.load_background(1).unwrap().unwrap(), pattern(2, 2, 901));
    assert_eq!(set.load_obstacle_scene(0).unwrap(), None);
    assert_eq!(
        set.load_obstacle_scene(1).unwrap().unwrap(),
        pattern(2, 2, 902)
    );
    let mask = set.load_mask(0, 1).unwrap().unwrap();
    assert_eq!((mask.width(), mask.height()), (4, 3));
    for (x, y, p) in mask.enumerate_pixels() {
        assert_eq!(p.0[0], if (x + y + 1) % 2 == 0 { 255 } else { 0 });
    }
    assert_eq!(set.load_mask(1, 1).unwrap(), None);
    assert_eq!(set.load_image(1, 3).unwrap(), pattern(2, 2, 103));
}

#[test]
fn flat_set_with_background_and_masks() {
    let dir = flat_set(&["b.png", "a.png"]);
    let r = dir.path();
    png(&r.join("background/anything.png"), 4, 3, 7);
    png(&r.join("masks/a.png"), 4, 3, 0);
    png(&r.join("masks/b.png"), 4, 3, 0);
    let set = ImageSet::open(r).unwrap();
    assert_eq!(set.views().len(), 1);
    assert_eq!(set.views()[0].name, "");
    assert_eq!(
        set.views()[0].image_path("a.png"),
        set.root().join("images/a.png")
    );
    assert!(set.views()[0].has_masks());
    assert_eq!(set.load_background(0).unwrap().unwrap(), pattern(4, 3, 7));
    assert!(set.poses().is_none() && set.exemplars().is_none());
    assert!(set.notes().is_empty(), "{:?}", set.notes());
}

#[test]
fn names_are_sorted_in_byte_order() {
    let dir = flat_set(&["b.png", "a2.png", "a10.png", "B.png", "_x.png"]);
    let set = ImageSet::open(dir.path()).unwrap();
    assert_eq!(
        set.names(),
        ["B.png", "_x.png", "a10.png", "a2.png", "b.png"]
    );
    for (i, n) in set.names().iter().enumerate() {
        assert_eq!(set.index_of(n), Some(i));
    }
}

#[test]
fn notes_for_skipped_files() {
    let dir = flat_set(&["a.png"]);
    let r = dir.path();
    write(&r.join("images/.hidden.png"), "x");
    mkdirs(&r.join("images/.thumbnails"));
    write(&r.join("images/README"), "x");
    write(&r.join("images/labels.json"), "{}");
    let set = ImageSet::open(r).unwrap();
    assert_eq!(set.names(), ["a.png"]);
    assert_eq!(
        set.notes(),
        [
            "skipped hidden file images/.hidden.png",
            "skipped hidden folder images/.thumbnails",
            "skipped non-image file images/README",
            "skipped non-image file images/labels.json",
        ]
    );
}

#[test]
fn opened_from_a_sub_path() {
    let dir = two_view_set(2);
    let root = fs::canonicalize(dir.path()).unwrap();
    for sub in ["images", "images/cam1", "images/../images/cam0"] {
        let set = ImageSet::open(dir.path().join(sub)).unwrap();
        assert_eq!(set.root(), root, "{sub}");
        assert_eq!(set.views().len(), 2);
        assert!(
            set.notes()[0].starts_with("opened the image set"),
            "{:?}",
            set.notes()
        );
    }
    // A folder that merely contains a set is not one.
    let outer = tempfile::tempdir().unwrap();
    let e = open_err(outer.path());
    assert!(matches!(e, ImageSetError::NoImagesFolder { .. }));
}

// ---------------------------------------------------------------- pixels

#[test]
fn load_pixels_stitches_views_pixel_by_pixel() {
    let dir = full_set();
    let set = ImageSet::open(dir.path()).unwrap();
    let calls = AtomicU64::new(0);
    let rows = set
        .load_pixels(&PixelOptions::default(), &|k| {
            calls.fetch_add(k, Ordering::Relaxed);
        })
        .unwrap();
    assert_eq!(calls.load(Ordering::Relaxed), 4);
    assert_eq!(rows.len(), 4);
    assert_eq!(rows.dim(), 4 * 3 * 3 + 2 * 2 * 3);
    assert_eq!(PixelOptions::default().row_len(set.views()), rows.dim());
    for (i, name) in set.names().iter().enumerate() {
        let row = rows.row(i);
        let mut k = 0;
        for view in ["cam0", "cam1"] {
            let img = image::open(dir.path().join("images").join(view).join(name))
                .unwrap()
                .to_rgb8();
            for y in 0..img.height() {
                for x in 0..img.width() {
                    let p = img.get_pixel(x, y).0;
                    assert_eq!(&row[k..k + 3], &p, "{view}/{name} ({x},{y})");
                    k += 3;
                }
            }
        }
        assert_eq!(k, row.len());
    }
}

#[test]
fn grayscale_and_downscale_match_hand_computation() {
    let dir = tempfile::tempdir().unwrap();
    // A 5x2 image (the 5th column is dropped by a factor of 2).
    let px: [[u8; 3]; 10] = [
        [10, 20, 30],
        [12, 22, 32],
        [0, 0, 0],
        [255, 255, 255],
        [1, 2, 3],
        [14, 24, 34],
        [17, 27, 37],
        [255, 0, 0],
        [0, 0, 255],
        [4, 5, 6],
    ];
    let img = RgbImage::from_fn(5, 2, |x, y| Rgb(px[(y * 5 + x) as usize]));
    mkdirs(&dir.path().join("images"));
    img.save(dir.path().join("images/a.png")).unwrap();
    let set = ImageSet::open(dir.path()).unwrap();

    let rgb2 = set
        .load_pixels(
            &PixelOptions {
                grayscale: false,
                downscale: 2,
            },
            &no_progress,
        )
        .unwrap();
    // Block 0: R (10+12+14+17)/4 = 13.25 -> 13; G 93/4 = 23.25 -> 23; B 133/4 = 33.25 -> 33.
    // Block 1: R (0+255+255+0)/4 = 127.5 -> 128 (half up); G 255/4 = 63.75 -> 64;
    //          B (0+255+0+255)/4 = 127.5 -> 128.
    assert_eq!(rgb2.dim(), 6);
    assert_eq!(rgb2.row(0), [13, 23, 33, 128, 64, 128]);

    let gray1 = set
        .load_pixels(
            &PixelOptions {
                grayscale: true,
                downscale: 1,
            },
            &no_progress,
        )
        .unwrap();
    // Luma = round((2126 R + 7152 G + 722 B) / 10000):
    // (10,20,30): 21260+143040+21660 = 185960 -> 18.596 -> 19
    // (255,0,0): 542130 -> 54.213 -> 54; (0,0,255): 184110 -> 18.411 -> 18
    assert_eq!(gray1.dim(), 10);
    assert_eq!(gray1.row(0)[0], 19);
    assert_eq!(gray1.row(0)[2], 0);
    assert_eq!(gray1.row(0)[3], 255);
    assert_eq!(gray1.row(0)[7], 54);
    assert_eq!(gray1.row(0)[8], 18);

    let gray2 = set
        .load_pixels(
            &PixelOptions {
                grayscale: true,
                downscale: 2,
            },
            &no_progress,
        )
        .unwrap();
    // Luma per pixel first: (12,22,32) -> 25492+157344+23104 = 205940 -> 21;
    // (14,24,34) -> 29764+171648+24548 = 225960 -> 23; (17,27,37) -> 36142+193104+26714
    // = 255960 -> 26. Block 0: (19+21+23+26)/4 = 22.25 -> 22.
    // Block 1: (0+255+54+18)/4 = 81.75 -> 82.
    assert_eq!(gray2.dim(), 2);
    assert_eq!(gray2.row(0), [22, 82]);
}

#[test]
fn gray_and_alpha_sources_load_as_rgb() {
    let dir = tempfile::tempdir().unwrap();
    mkdirs(&dir.path().join("images/v"));
    GrayImage::from_fn(3, 1, |x, _| Luma([x as u8 * 100]))
        .save(dir.path().join("images/v/a.png"))
        .unwrap();
    image::RgbaImage::from_fn(3, 1, |x, _| image::Rgba([x as u8, 9, 8, 0]))
        .save(dir.path().join("images/v/b.png"))
        .unwrap();
    let set = ImageSet::open(dir.path()).unwrap();
    let rows = set
        .load_pixels(&PixelOptions::default(), &no_progress)
        .unwrap();
    assert_eq!(rows.row(0), [0, 0, 0, 100, 100, 100, 200, 200, 200]);
    assert_eq!(rows.row(1), [0, 9, 8, 1, 9, 8, 2, 9, 8]);
    let gray = set
        .load_pixels(
            &PixelOptions {
                grayscale: true,
                downscale: 1,
            },
            &no_progress,
        )
        .unwrap();
    assert_eq!(gray.row(0), [0, 100, 200], "a gray image keeps its values");
}

#[test]
fn pixel_options_round_trip_through_serde_with_defaults() {
    let o: PixelOptions = ron::from_str("(grayscale: true)").unwrap();
    assert_eq!(
        o,
        PixelOptions {
            grayscale: true,
            downscale: 1
        }
    );
    let s = ron::to_string(&PixelOptions {
        grayscale: false,
        downscale: 4,
    })
    .unwrap();
    assert_eq!(ron::from_str::<PixelOptions>(&s).unwrap().downscale, 4);
}

#[test]
fn loading_twice_is_identical() {
    let dir = full_set();
    let set = ImageSet::open(dir.path()).unwrap();
    let opts = PixelOptions {
        grayscale: false,
        downscale: 2,
    };
    let a = set.load_pixels(&opts, &no_progress).unwrap();
    let b = ImageSet::open(dir.path())
        .unwrap()
        .load_pixels(&opts, &no_progress)
        .unwrap();
    assert_eq!(a, b);
}

#[cfg(unix)]
#[test]
fn non_utf8_names_are_errors() {
    use std::os::unix::ffi::OsStrExt;
    let dir = flat_set(&["a.png"]);
    let bad = std::ffi::OsStr::from_bytes(b"caf\xe9.png");
    png(&dir.path().join("images").join(bad), 4, 3, 0);
    let e = open_err(dir.path());
    assert!(matches!(e, ImageSetError::NonUtf8Name { .. }), "{e:?}");
    assert_names(&e, &["images/caf", "not valid UTF-8"]);
}

/// A PNG with a header (IHDR) but almost no pixel data: `open` reads it, decoding fails.
fn png_header_only(width: u32, height: u32) -> Vec<u8> {
    let chunk = |out: &mut Vec<u8>, kind: &[u8], data: &[u8]| {
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc32(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]); // 8-bit RGB, no interlace
    let mut bytes = b"\x89PNG\r\n\x1a\n".to_vec();
    chunk(&mut bytes, b"IHDR", &ihdr);
    chunk(&mut bytes, b"IDAT", &[0x78, 0x9c, 0x03, 0x00]); // a zlib stream far too short
    chunk(&mut bytes, b"IEND", &[]);
    bytes
}

/// CRC-32 (IEEE), bitwise: the check value of hand-made PNG chunks.
fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

#[test]
fn an_image_over_the_decoder_limit_is_too_large() {
    // 100000 x 100000 RGB (30 GB decoded): the header reads, decoding is refused.
    let dir = tempfile::tempdir().unwrap();
    mkdirs(&dir.path().join("images"));
    fs::write(
        dir.path().join("images/huge.png"),
        png_header_only(100_000, 100_000),
    )
    .unwrap();
    let set = ImageSet::open(dir.path()).unwrap();
    let e = set.load_image(0, 0).unwrap_err();
    assert!(matches!(e, ImageSetError::ImageTooLarge { .. }), "{e:?}");
    assert_names(&e, &["images/huge.png", "too large"]);
    // At the format's maximum the header itself is refused at open.
    fs::write(
        dir.path().join("images/huge.png"),
        png_header_only(0x7fff_ffff, 0x7fff_ffff),
    )
    .unwrap();
    let e = open_err(dir.path());
    assert!(matches!(e, ImageSetError::ImageTooLarge { .. }), "{e:?}");
    assert_names(&e, &["images/huge.png", "too large"]);
}

#[test]
fn an_impossible_pixel_matrix_is_an_error_not_an_abort() {
    // 200 headers of 13000x13000 RGB (507 MB each, under the decoder limit): the matrix is
    // about 101 GB. On a kernel with heuristic overcommit (Linux's default) the allocation is
    // refused -> OutOfMemory; where it is granted lazily, decoding the first (header-only)
    // image fails first. Either way a clean error, never an abort.
    let dir = tempfile::tempdir().unwrap();
    mkdirs(&dir.path().join("images"));
    let bytes = png_header_only(13_000, 13_000);
    for i in 0..200 {
        fs::write(dir.path().join(format!("images/{i:03}.png")), &bytes).unwrap();
    }
    let set = ImageSet::open(dir.path()).unwrap();
    assert_eq!((set.len(), set.views()[0].width), (200, 13_000));
    let e = set
        .load_pixels(&PixelOptions::default(), &no_progress)
        .unwrap_err();
    match &e {
        ImageSetError::OutOfMemory { bytes } => {
            assert_eq!(*bytes, 200 * 13_000 * 13_000 * 3);
            assert_names(&e, &["cannot allocate 101400000000 bytes"]);
        }
        ImageSetError::DecodeFailed { .. } => assert_names(&e, &["images/"]),
        other => panic!("{other:?}"),
    }
}
