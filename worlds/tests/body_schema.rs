//! The body schema measured against the truth: self-contact found from the images alone (on
//! the standard renderer and on a second one with other colours and noise), and reaching to
//! hand images of new poses with every path checked at 1 degree.

use visual_roadmap::collision::SelfContactOptions;
use visual_roadmap::reach::ReachOptions;
use visual_roadmap_worlds::body::eval::{bake_body, measure_reach, measure_self_contact};
use visual_roadmap_worlds::body::{BodyConfig, Palette, generate_body};

fn make(
    dir: &std::path::Path,
    name: &str,
    n: usize,
    palette: Palette,
    noise: f64,
) -> std::path::PathBuf {
    let out = dir.join(name);
    generate_body(&BodyConfig {
        count: n,
        age: 1,
        size: 128,
        seed: 5,
        palette,
        noise,
        out: out.clone(),
        overwrite: false,
    })
    .unwrap();
    out
}

#[test]
fn self_contact_from_images_matches_the_truth_on_two_renderers() {
    let dir = tempfile::tempdir().unwrap();
    for (name, palette, noise) in [
        ("standard", Palette::Standard, 0.0),
        ("alternate_noisy", Palette::Alternate, 5.0),
    ] {
        let set = make(dir.path(), name, 600, palette, noise);
        let f = measure_self_contact(&set, SelfContactOptions::default()).unwrap();
        eprintln!("{name}: {f:?}");
        assert!(
            f.truth_contact > 60,
            "{name}: too few contacts to measure ({f:?})"
        );
        // The body is found: the static foreground is the exact body mask but for its rim.
        assert!(
            (f.static_body_disagreement as f64) < 0.25 * f.body_pixels as f64,
            "{name}: static foreground far from the body ({f:?})"
        );
        assert!(f.false_free_rate <= 0.03, "{name}: false free {f:?}");
        assert!(f.removed_free_rate <= 0.05, "{name}: removed free {f:?}");
    }
}

#[test]
fn reach_ends_near_the_target_and_never_through_the_body() {
    let dir = tempfile::tempdir().unwrap();
    let set = make(dir.path(), "reach", 1500, Palette::Standard, 0.0);
    let baked = bake_body(&set, "arm", 10, 4, dir.path()).unwrap();
    // Saved and loaded as the tool does, so its image-set path resolves from the file.
    let file = dir.path().join("reach.roadmap.ron");
    baked.save(&file).unwrap();
    let roadmap = visual_roadmap::roadmap::Roadmap::load(&file).unwrap();
    for scene in [None, Some("window")] {
        let f = measure_reach(&roadmap, scene, "hand", 30, 3, ReachOptions::default()).unwrap();
        eprintln!("{scene:?}: {f:?}");
        assert_eq!(
            f.bad_paths, 0,
            "{scene:?}: a path crosses the body or the obstacle: {f:?}"
        );
        assert!(
            f.within_hand_width as f64 >= 0.9 * f.targets as f64,
            "{scene:?}: {f:?}"
        );
    }
}
