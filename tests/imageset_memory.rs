//! `ImageSet::from_files` (an image set held in memory, as an asset loader reads it) against
//! `ImageSet::open` on the same files on disk: the same set, the same pixels, the same baked
//! roadmap byte for byte, and the same error messages for the same broken files.

use std::fs;
use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use visual_roadmap::bake::{
    BakeOptions, BuilderChoice, LabelMethod, LabelOptions, MaskChoice, NoProgress, WeightChoice,
    bake,
};
use visual_roadmap::imageset::{ImageSet, ImageSetFiles, PixelOptions, Poses};
use visual_roadmap::knn::{EdgeOptions, EdgeRule};
use visual_roadmap::repr::{MetricSpec, PixelSpec};

/// The image of view `view` at (yaw, pitch) degrees: a bright square whose place follows
/// the pose on a dark gradient, so nearby poses look alike.
fn render(view: u32, yaw: f64, pitch: f64) -> RgbImage {
    let (cx, cy) = (6.0 + yaw / 10.0, 6.0 - pitch / 10.0 + view as f64);
    RgbImage::from_fn(12, 12, |x, y| {
        let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
        let v = (255.0 * (-d * d / 6.0).exp()) as u8;
        Rgb([v, (x * 9 + view * 40) as u8, (y * 9) as u8])
    })
}

/// A two-view (`a`, `b`) set of an 11 x 5 yaw/pitch grid with `poses.csv`,
/// `exemplars.ron` and `background/a.png`, in `dir/set`.
fn write_set(dir: &Path) -> PathBuf {
    let root = dir.join("set");
    let mut csv = String::from("image,yaw_deg,pitch_deg\n");
    let mut i = 0;
    for yi in 0..11 {
        for pi in 0..5 {
            let (yaw, pitch) = (-50.0 + 10.0 * yi as f64, -20.0 + 10.0 * pi as f64);
            let name = format!("{i:05}.png");
            for (v, view) in ["a", "b"].iter().enumerate() {
                let p = root.join("images").join(view).join(&name);
                fs::create_dir_all(p.parent().unwrap()).unwrap();
                render(v as u32, yaw, pitch).save(&p).unwrap();
            }
            csv.push_str(&format!("{name},{yaw},{pitch}\n"));
            i += 1;
        }
    }
    fs::write(root.join("poses.csv"), csv).unwrap();
    fs::write(
        root.join("exemplars.ron"),
        r#"{"left": ["00000.png", "00006.png"], "middle": ["00027.png", "00022.png"], "right": ["00054.png", "00048.png"]}"#,
    )
    .unwrap();
    fs::create_dir_all(root.join("background")).unwrap();
    RgbImage::from_pixel(12, 12, Rgb([0, 0, 0]))
        .save(root.join("background/a.png"))
        .unwrap();
    root
}

/// Every file under `root`, by relative `/`-separated path.
fn files_of(root: &Path) -> ImageSetFiles {
    fn walk(root: &Path, dir: &Path, out: &mut ImageSetFiles) {
        for e in fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p
                    .strip_prefix(root)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.insert(rel, fs::read(&p).unwrap());
            }
        }
    }
    let mut out = ImageSetFiles::new();
    walk(root, root, &mut out);
    out
}

/// The set from memory, rooted at the same (canonical) path as `ImageSet::open`'s, so the
/// two name files alike.
fn from_memory(root: &Path) -> Result<ImageSet, visual_roadmap::imageset::ImageSetError> {
    let root = fs::canonicalize(root).unwrap();
    let files = files_of(&root);
    let names = Poses::image_names(files.get("poses.csv").unwrap(), &root.join("poses.csv"))?;
    ImageSet::from_files(&root, &["b".into(), "a".into()], &names, &files)
}

fn options(masks: MaskChoice) -> BakeOptions {
    BakeOptions {
        k: 6,
        metric: MetricSpec::Pixels(PixelSpec {
            views: vec!["a".into()],
            grayscale: false,
            downscale: 1,
        }),
        builder: BuilderChoice::Exact,
        allow_disconnected: true,
        masks,
        mask_threshold: visual_roadmap::collision::DEFAULT_THRESHOLD,
        labels: Some(LabelOptions {
            k: 1,
            metric: Some(MetricSpec::Pixels(PixelSpec {
                views: vec!["a".into(), "b".into()],
                grayscale: false,
                downscale: 1,
            })),
            method: LabelMethod::Votes,
        }),
        edges: EdgeOptions {
            rule: EdgeRule::Mutual,
            degree_cap: None,
            prune_factor: None,
            reconnect: true,
        },
        weights: WeightChoice::Auto,
    }
}

#[test]
fn the_set_from_memory_is_the_set_on_disk() {
    let dir = tempfile::tempdir().unwrap();
    let root = write_set(dir.path());
    let disk = ImageSet::open(&root).unwrap();
    let mem = from_memory(&root).unwrap();
    assert_eq!(mem.root(), disk.root());
    assert_eq!(mem.names(), disk.names());
    assert_eq!(mem.views(), disk.views());
    assert_eq!(
        mem.poses().unwrap().params(),
        disk.poses().unwrap().params()
    );
    assert_eq!(
        mem.poses().unwrap().values(),
        disk.poses().unwrap().values()
    );
    assert_eq!(
        mem.exemplars().unwrap().categories(),
        disk.exemplars().unwrap().categories()
    );
    let opts = PixelOptions::default();
    let (a, b) = (
        disk.load_pixels(&opts, &|_| {}).unwrap(),
        mem.load_pixels(&opts, &|_| {}).unwrap(),
    );
    assert_eq!(a.as_slice(), b.as_slice());
    assert_eq!(
        mem.load_background(0).unwrap(),
        disk.load_background(0).unwrap()
    );
    assert!(mem.load_background(1).unwrap().is_none());
}

#[test]
fn a_bake_from_memory_is_byte_identical_to_one_from_disk() {
    let dir = tempfile::tempdir().unwrap();
    let root = write_set(dir.path());
    let out = fs::canonicalize(dir.path()).unwrap();
    for masks in [MaskChoice::Auto, MaskChoice::On] {
        let disk = ImageSet::open(&root).unwrap();
        let mem = from_memory(&root).unwrap();
        let (a, _) = bake(&disk, &options(masks), &out, &NoProgress).unwrap();
        let (b, _) = bake(&mem, &options(masks), &out, &NoProgress).unwrap();
        assert!(a.semantics().is_some());
        assert_eq!(a.masks().is_some(), masks == MaskChoice::On);
        assert_eq!(a.to_ron_string().unwrap(), b.to_ron_string().unwrap());
    }
}

/// The message of `ImageSet::open` + bake on disk and of the same from memory, for a set
/// broken by `breaks`.
fn both_errors(breaks: impl Fn(&Path)) -> (String, String) {
    let dir = tempfile::tempdir().unwrap();
    let root = write_set(dir.path());
    breaks(&root);
    let out = fs::canonicalize(dir.path()).unwrap();
    let run = |set: Result<ImageSet, visual_roadmap::imageset::ImageSetError>| -> String {
        match set {
            Err(e) => e.to_string(),
            Ok(set) => match bake(&set, &options(MaskChoice::Auto), &out, &NoProgress) {
                Err(e) => e.to_string(),
                Ok(_) => "baked".into(),
            },
        }
    };
    (run(ImageSet::open(&root)), run(from_memory(&root)))
}

#[test]
fn broken_files_fail_with_the_same_messages() {
    // A corrupt header (fails at open), corrupt pixel data (fails in the bake), a
    // truncated file, an exemplar that is not an image, a bad pose value.
    type Breaks = Box<dyn Fn(&Path)>;
    let cases: Vec<(&str, Breaks)> = vec![
        (
            "cannot read the image header",
            Box::new(|r: &Path| fs::write(r.join("images/b/00003.png"), b"not a png").unwrap()),
        ),
        (
            "cannot decode image",
            Box::new(|r: &Path| {
                let p = r.join("images/a/00007.png");
                let mut bytes = fs::read(&p).unwrap();
                let at = bytes.windows(4).position(|w| w == b"IDAT").unwrap() + 4;
                let len = u32::from_be_bytes(bytes[at - 8..at - 4].try_into().unwrap()) as usize;
                for b in &mut bytes[at..at + len] {
                    *b = 0xAB;
                }
                fs::write(&p, bytes).unwrap();
            }),
        ),
        (
            "truncated",
            Box::new(|r: &Path| {
                let p = r.join("images/a/00002.png");
                let bytes = fs::read(&p).unwrap();
                fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
            }),
        ),
        (
            "which is not in images/",
            Box::new(|r: &Path| {
                fs::write(
                    r.join("exemplars.ron"),
                    r#"{"left": ["00000.png", "99999.png"]}"#,
                )
                .unwrap()
            }),
        ),
        (
            "is not a finite number",
            Box::new(|r: &Path| {
                let p = r.join("poses.csv");
                let text = fs::read_to_string(&p)
                    .unwrap()
                    .replace("00004.png,-50,20", "00004.png,-50,up");
                fs::write(&p, text).unwrap();
            }),
        ),
    ];
    for (want, breaks) in cases {
        let (disk, mem) = both_errors(breaks);
        assert!(disk.contains(want), "disk: {disk}");
        assert_eq!(mem, disk);
    }
}

#[test]
fn a_missing_image_and_no_names_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let root = fs::canonicalize(write_set(dir.path())).unwrap();
    let files = files_of(&root);
    let e = ImageSet::from_files(
        &root,
        &["a".into()],
        &["00000.png".into(), "77777.png".into()],
        &files,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("images/a/77777.png") && e.contains("not among"),
        "{e}"
    );
    let e = ImageSet::from_files(&root, &["a".into()], &[], &files)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no images") || e.contains("no image"), "{e}");
}

/// Writes exact masks `masks/<view>/<name>` for the views `views` of the set at `root`: the
/// blob's bright pixels (red channel over 128) as foreground.
fn write_masks(root: &Path, views: &[&str]) {
    for view in views {
        let dir = root.join("masks").join(view);
        fs::create_dir_all(&dir).unwrap();
        for e in fs::read_dir(root.join("images").join(view)).unwrap() {
            let p = e.unwrap().path();
            let img = image::open(&p).unwrap().into_rgb8();
            let mask = image::GrayImage::from_fn(12, 12, |x, y| {
                image::Luma([if img.get_pixel(x, y)[0] > 128 { 255 } else { 0 }])
            });
            mask.save(dir.join(p.file_name().unwrap())).unwrap();
        }
    }
}

#[test]
fn exact_masks_from_memory_are_the_masks_on_disk() {
    let dir = tempfile::tempdir().unwrap();
    let root = write_set(dir.path());
    // Masks for view `a` only: `b` has none, as on disk.
    write_masks(&root, &["a"]);
    let disk = ImageSet::open(&root).unwrap();
    let mem = from_memory(&root).unwrap();
    assert_eq!(mem.views(), disk.views());
    assert!(mem.views()[0].has_masks() && !mem.views()[1].has_masks());
    for i in 0..disk.len() {
        assert_eq!(mem.load_mask(0, i).unwrap(), disk.load_mask(0, i).unwrap());
        assert!(mem.load_mask(0, i).unwrap().is_some());
        assert!(mem.load_mask(1, i).unwrap().is_none());
    }
    // Auto now stores the masks (a set with masks/ is meant for planning), from the exact
    // masks; both bakes byte-identical, masks and all.
    let out = fs::canonicalize(dir.path()).unwrap();
    for masks in [MaskChoice::Auto, MaskChoice::On] {
        let (a, _) = bake(&disk, &options(masks), &out, &NoProgress).unwrap();
        let (b, _) = bake(&mem, &options(masks), &out, &NoProgress).unwrap();
        assert!(a.masks().is_some());
        assert_eq!(a.to_ron_string().unwrap(), b.to_ron_string().unwrap());
    }
}

#[test]
fn broken_masks_fail_with_the_same_messages() {
    // A mask missing, a mask naming no image, a mask of the wrong size.
    let cases: [&dyn Fn(&Path); 3] = [
        &|root| fs::remove_file(root.join("masks/a/00007.png")).unwrap(),
        &|root| {
            fs::copy(
                root.join("masks/a/00000.png"),
                root.join("masks/a/99999.png"),
            )
            .unwrap();
        },
        &|root| {
            image::GrayImage::new(5, 5)
                .save(root.join("masks/a/00003.png"))
                .unwrap()
        },
    ];
    for breaks in cases {
        let dir = tempfile::tempdir().unwrap();
        let root = write_set(dir.path());
        write_masks(&root, &["a"]);
        breaks(&root);
        let disk = ImageSet::open(&root).map(|_| ()).unwrap_err().to_string();
        let mem = from_memory(&root).map(|_| ()).unwrap_err().to_string();
        assert_eq!(mem, disk);
    }
}
