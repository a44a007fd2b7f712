//! The metrics of the manifold figures, built over real image sets by the bake pipeline:
//! a pixel term restricted to one view equals the pixel metric of a set that has only that
//! view, and the pose-projection ("actuator") metric reads `poses.csv` with each joint's
//! wrap flag (179 and -179 degrees of a wrapping joint are close) and keeps distances within
//! the Johnson-Lindenstrauss bound of the exact feature distances.

use std::fs;
use std::path::Path;

use image::{Rgb, RgbImage};
use visual_roadmap::bake::{NoProgress, build_metric};
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::repr::{MetricSpec, MetricSpecError, PixelSpec};

fn pattern(w: u32, h: u32, seed: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        Rgb([
            ((x * 37 + y * 11 + seed * 53) % 256) as u8,
            ((x * 5 + y * 71 + seed * 19 + 7) % 256) as u8,
            ((x * 101 + y * 3 + seed * 29 + 200) % 256) as u8,
        ])
    })
}

/// The poses of the sets: q1 wraps (samples over the whole turn), q2 is limited.
fn poses(n: u32) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            [
                -180.0 + 360.0 * i as f64 / n as f64,
                -100.0 + 200.0 * ((i * 7) % n) as f64 / n as f64,
            ]
        })
        .collect();
    p[0] = [179.0, 10.0];
    p[1] = [-179.0, 10.0];
    p[2] = [177.0, 10.0];
    p
}

/// A set of `n` images with the given views (arm 6x5, hand 4x4) and poses.csv.
fn set(dir: &Path, views: &[&str], n: u32) -> ImageSet {
    for i in 0..n {
        let name = format!("{i:05}.png");
        for v in views {
            let (w, h, s) = if *v == "arm" {
                (6, 5, i)
            } else {
                (4, 4, 1000 + i)
            };
            let p = dir.join("images").join(v).join(&name);
            fs::create_dir_all(p.parent().unwrap()).unwrap();
            pattern(w, h, s).save(&p).unwrap();
        }
    }
    let mut csv = String::from("image,q1_deg,q2_deg\n");
    for (i, p) in poses(n).iter().enumerate() {
        csv.push_str(&format!("{i:05}.png,{},{}\n", p[0], p[1]));
    }
    fs::write(dir.join("poses.csv"), csv).unwrap();
    ImageSet::open(dir).unwrap()
}

fn all_distances(set: &ImageSet, spec: &MetricSpec) -> Vec<f32> {
    let built = build_metric(set, spec, None, &NoProgress).unwrap();
    let m = built.metric().unwrap();
    let n = m.len();
    let mut out = vec![0f32; n * n];
    m.block(0..n, 0..n, &mut out);
    out
}

fn parse(text: &str) -> MetricSpec {
    MetricSpec::parse(text, &PixelSpec::default(), 11).unwrap()
}

#[test]
fn a_view_filter_equals_the_pixel_metric_on_a_set_with_only_that_view() {
    let (both, arm, hand) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let n = 24;
    let both = set(both.path(), &["arm", "hand"], n);
    let arm = set(arm.path(), &["arm"], n);
    let hand = set(hand.path(), &["hand"], n);
    let filtered = all_distances(&both, &parse("pixels[arm]"));
    assert_eq!(filtered, all_distances(&arm, &parse("pixels")));
    assert_ne!(filtered, all_distances(&both, &parse("pixels")));
    // Projections of one view: the same matrix (seed) on the same pixels.
    assert_eq!(
        all_distances(&both, &parse("projection[hand]:64")),
        all_distances(&hand, &parse("projection:64"))
    );
    // Downscale and gray in the brackets mean what the command-line options mean.
    let opts = PixelSpec {
        views: vec!["arm".into()],
        grayscale: true,
        downscale: 2,
    };
    assert_eq!(
        all_distances(&both, &parse("pixels[arm,gray,/2]")),
        all_distances(&both, &MetricSpec::Pixels(opts))
    );
    // A view the set lacks is a bake error naming it and the views there are.
    let e = build_metric(&arm, &parse("pixels[hand]"), None, &NoProgress)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("hand") && e.contains("arm"), "{e}");
}

#[test]
fn the_actuator_metric_reads_the_wrap_flags_and_keeps_distances() {
    let dir = tempfile::tempdir().unwrap();
    let n = 60;
    let s = set(dir.path(), &["arm"], n);
    let d = all_distances(&s, &parse("actuator:1000"));
    let n = n as usize;
    // q1 wraps (its samples cover the turn): 179 and -179 are as close as 179 and 177.
    let two = 2.0 * (1f64.to_radians()).sin();
    assert!(((d[1] as f64) - two).abs() < 0.2 * two, "{}", d[1]);
    assert!(((d[2] as f64) - two).abs() < 0.2 * two, "{}", d[2]);
    // Every pair within the JL bound of the exact feature distance (cos, sin of q1, q2 in
    // radians).
    let p = poses(n as u32);
    let feat = |q: [f64; 2]| {
        let a = q[0].to_radians();
        [a.cos(), a.sin(), q[1].to_radians()]
    };
    let eps = (8.0 * (n as f64).ln() / 1000.0).sqrt();
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (feat(p[i]), feat(p[j]));
            let exact = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                .sqrt();
            let r = d[i * n + j] as f64 / exact;
            assert!((1.0 - eps..=1.0 + eps).contains(&r), "{i},{j}: ratio {r}");
        }
    }
    // The pose metric itself (theta-G) agrees that the seam is close.
    let theta = all_distances(&s, &parse("pose"));
    assert!((theta[1] as f64 - 2f64.to_radians()).abs() < 1e-4);
    // A column the set lacks names the columns there are.
    let e = build_metric(&s, &parse("actuator[q9_deg]:10"), None, &NoProgress)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("q9_deg") && e.contains("q1_deg"), "{e}");
}

#[test]
fn metric_parse_errors_name_the_text_and_the_forms() {
    let e: MetricSpecError =
        MetricSpec::parse("projection[hand:20", &PixelSpec::default(), 0).unwrap_err();
    let s = e.to_string();
    for needle in [
        "\"projection[hand:20\"",
        "pixels[views,gray,/N]",
        "actuator[cols]:D",
    ] {
        assert!(s.contains(needle), "{s}");
    }
}
