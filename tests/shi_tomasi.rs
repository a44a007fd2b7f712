//! The Shi-Tomasi detector against OpenCV `goodFeaturesToTrack` on the committed fixtures
//! (`tests/fixtures/shi_tomasi/`, made by `scripts/shi_tomasi_opencv.py`).
//!
//! Rule: corners are matched one-to-one, greedily in OpenCV's order (strongest first), each
//! OpenCV corner to the nearest unmatched Rust corner of the same link within 1 px in x and in
//! y (Chebyshev distance <= 1). A fixture passes when >= 95% of OpenCV's corners are matched
//! and the unmatched Rust corners are <= 5% of OpenCV's count.

use std::path::{Path, PathBuf};

use visual_roadmap::features::{LinkPalette, ShiTomasiParams, good_features_to_track};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/shi_tomasi")
}

fn params() -> Vec<(String, ShiTomasiParams)> {
    let text = std::fs::read_to_string(dir().join("params.csv")).unwrap();
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].to_string(),
                ShiTomasiParams {
                    max_corners: f[1].parse().unwrap(),
                    quality_level: f[2].parse().unwrap(),
                    min_distance: f[3].parse().unwrap(),
                    block_size: f[4].parse().unwrap(),
                },
            )
        })
        .collect()
}

/// (link, x, y) rows of an OpenCV csv.
fn expected(name: &str) -> Vec<(i32, f32, f32)> {
    let text = std::fs::read_to_string(dir().join(format!("{name}.csv"))).unwrap();
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            )
        })
        .collect()
}

fn ours(name: &str, p: &ShiTomasiParams) -> Vec<(i32, f32, f32)> {
    let img = image::open(dir().join(format!("{name}.png"))).unwrap();
    if name.starts_with("arm") {
        let pal = LinkPalette::read(&dir().join("arm_links.ron")).unwrap();
        let pal = LinkPalette::new(pal.links, 0).unwrap(); // exact colours, as the script
        let per_link = pal.link_corners(&img.to_rgb8(), p).unwrap();
        per_link
            .iter()
            .enumerate()
            .flat_map(|(l, pts)| pts.iter().map(move |q| (l as i32, q[0], q[1])))
            .collect()
    } else {
        good_features_to_track(&img.to_luma8(), p)
            .unwrap()
            .iter()
            .map(|c| (-1, c.x as f32, c.y as f32))
            .collect()
    }
}

/// (matched, extra, exact) under the rule of the module docs.
fn score(want: &[(i32, f32, f32)], got: &[(i32, f32, f32)]) -> (usize, usize, usize) {
    let mut used = vec![false; got.len()];
    let (mut matched, mut exact) = (0, 0);
    for &(l, x, y) in want {
        let best = got
            .iter()
            .enumerate()
            .filter(|(i, g)| {
                !used[*i] && g.0 == l && (g.1 - x).abs() <= 1.0 && (g.2 - y).abs() <= 1.0
            })
            .min_by(|a, b| {
                let da = (a.1.1 - x).powi(2) + (a.1.2 - y).powi(2);
                let db = (b.1.1 - x).powi(2) + (b.1.2 - y).powi(2);
                da.total_cmp(&db).then(a.0.cmp(&b.0))
            });
        if let Some((i, g)) = best {
            used[i] = true;
            matched += 1;
            if g.1 == x && g.2 == y {
                exact += 1;
            }
        }
    }
    (matched, got.len() - matched, exact)
}

#[test]
fn matches_opencv_good_features_to_track() {
    let cases = params();
    assert!(
        cases.len() >= 5,
        "fixtures missing; run scripts/shi_tomasi_opencv.py"
    );
    for (name, p) in &cases {
        let want = expected(name);
        let got = ours(name, p);
        let (matched, extra, exact) = score(&want, &got);
        eprintln!(
            "{name}: opencv {} ours {} matched {matched} exact {exact} extra {extra}",
            want.len(),
            got.len()
        );
        assert!(!want.is_empty(), "{name}: fixture has no corners");
        assert!(
            matched as f64 >= 0.95 * want.len() as f64,
            "{name}: only {matched} of {} OpenCV corners matched",
            want.len()
        );
        assert!(
            extra as f64 <= 0.05 * want.len() as f64,
            "{name}: {extra} extra corners (OpenCV has {})",
            want.len()
        );
    }
}

#[test]
fn the_score_rule_can_fail() {
    // A shifted set must fail the rule: guards against a scorer that always passes.
    let want = vec![(-1, 10.0, 10.0), (-1, 20.0, 20.0)];
    let got = vec![(-1, 12.0, 10.0), (-1, 20.0, 21.0), (-1, 50.0, 50.0)];
    assert_eq!(score(&want, &got), (1, 2, 0));
}
