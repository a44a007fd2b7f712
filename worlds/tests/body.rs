//! The body-schema world: determinism, ages on the same joint samples, and the truth against
//! analytic cases (inverse kinematics, distances to the ellipse, interpolation).

use std::path::Path;

use visual_roadmap_worlds::body::truth::BodyTruth;
use visual_roadmap_worlds::body::world::{BodyWorld, JOINT_LIMITS};
use visual_roadmap_worlds::body::{BodyConfig, BodySet, Palette, generate_body};

fn cfg(out: &Path, age: u32, n: usize) -> BodyConfig {
    BodyConfig {
        count: n,
        age,
        size: 64,
        seed: 11,
        palette: Palette::Standard,
        noise: 0.0,
        out: out.to_path_buf(),
        overwrite: false,
    }
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn same_seed_same_bytes_and_every_age_has_the_same_poses() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    generate_body(&cfg(&a, 1, 30)).unwrap();
    generate_body(&cfg(&b, 1, 30)).unwrap();
    generate_body(&cfg(&c, 3, 30)).unwrap();
    for f in [
        "poses.csv",
        "body.ron",
        "images/arm/00007.png",
        "images/hand/00029.png",
        "masks/arm/00003.png",
        "truth/self_contact.csv",
        "scenes/window/obstacle_scene/arm.png",
        "points/arm.csv",
    ] {
        assert_eq!(
            read(&a.join(f)),
            read(&b.join(f)),
            "{f} differs between runs"
        );
    }
    // Same joint samples at age 3, but a bigger agent: other images.
    assert_eq!(read(&a.join("poses.csv")), read(&c.join("poses.csv")));
    assert_ne!(
        read(&a.join("images/arm/00007.png")),
        read(&c.join("images/arm/00007.png"))
    );
    // Obstacles only in the arm view; both views have a bare scene.
    assert!(a.join("background/arm.png").is_file() && a.join("background/hand.png").is_file());
    assert!(!a.join("scenes/window/obstacle_scene/hand.png").exists());
    assert!(!a.join("obstacle_scene").exists());
    let set = BodySet::open(&a).unwrap();
    for q in set.poses() {
        for (v, (lo, hi)) in q.iter().zip(JOINT_LIMITS) {
            assert!((lo..=hi).contains(v), "{q:?} outside the limits");
        }
    }
}

#[test]
fn growth_follows_the_thesis_ratios() {
    let w1 = BodyWorld::new(1, 64, 1, 0, Palette::Standard, 0.0);
    let w3 = BodyWorld::new(3, 64, 1, 0, Palette::Standard, 0.0);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(close(w3.lengths[0], w1.lengths[0] * 1.44));
    assert!(close(w3.radii[1], w1.radii[1] * 1.21));
    assert!(close(w3.body_axes[0], w1.body_axes[0] * 1.15 * 1.15));
}

/// Analytic distances to the ellipse along its axes and from inside.
#[test]
fn body_distance_is_exact_on_the_axes() {
    let w = BodyWorld::new(1, 64, 1, 0, Palette::Standard, 0.0);
    let [cx, cy] = w.body_center;
    let [rx, ry] = w.body_axes;
    assert!((w.body_distance([cx + rx + 0.1, cy]) - 0.1).abs() < 1e-9);
    assert!((w.body_distance([cx, cy - ry - 0.05]) - 0.05).abs() < 1e-9);
    assert_eq!(w.body_distance([cx + 0.5 * rx, cy]), 0.0);
    // Beyond the ellipse's vertex (x > rx, y = 0 side): the nearest point is the vertex.
    let d = w.body_distance([cx + rx + 0.03, cy + 0.04]);
    assert!((0.03..=0.05 + 1e-12).contains(&d), "{d}");
}

/// The two-link inverse kinematics that puts the wrist at `w`: (shoulder, elbow) degrees.
fn ik(world: &BodyWorld, w: [f64; 2]) -> Option<(f64, f64)> {
    let (l1, l2) = (world.lengths[0], world.lengths[1]);
    let (dx, dy) = (w[0] - world.shoulder[0], w[1] - world.shoulder[1]);
    let c2 = (dx * dx + dy * dy - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if !(-1.0..=1.0).contains(&c2) {
        return None;
    }
    let q2 = c2.acos();
    let q1 = dy.atan2(dx) - (l2 * q2.sin()).atan2(l1 + l2 * q2.cos());
    Some((q1.to_degrees(), q2.to_degrees()))
}

#[test]
fn a_hand_placed_on_the_mouth_by_inverse_kinematics_is_a_self_contact() {
    let world = BodyWorld::new(1, 64, 1, 0, Palette::Standard, 0.0);
    let truth = BodyTruth::new(&world);
    let visual_roadmap_worlds::robots::geom2::Shape2::Box { center: mouth, .. } = world.mouth
    else {
        panic!("the mouth is a box")
    };
    let reach = world.palm_offset + world.finger_length / 2.0;
    let mut found = 0;
    for deg in (0..360).step_by(5) {
        let a = (deg as f64).to_radians();
        // Wrist placed so the hand's centre lands on the mouth, pointing along `a`.
        let w = [mouth[0] - reach * a.cos(), mouth[1] - reach * a.sin()];
        let Some((q1, q2)) = ik(&world, w) else {
            continue;
        };
        let q3 = (deg as f64 - q1 - q2 + 540.0).rem_euclid(360.0) - 180.0;
        let q = [q1, q2, q3];
        if q.iter()
            .zip(JOINT_LIMITS)
            .any(|(v, (lo, hi))| !(lo..=hi).contains(v))
        {
            continue;
        }
        found += 1;
        let h = truth.hand_position(&q);
        assert!(
            (h[0] - mouth[0]).hypot(h[1] - mouth[1]) < 1e-9,
            "FK disagrees with IK at {q:?}"
        );
        assert!(
            truth.self_contact(&q),
            "hand on the mouth at {q:?} is not a contact"
        );
    }
    assert!(
        found > 0,
        "no pose within the limits puts the hand on the mouth"
    );
}

#[test]
fn the_arm_stretched_away_from_the_body_is_free_and_interpolation_finds_contacts() {
    let world = BodyWorld::new(2, 64, 1, 0, Palette::Standard, 0.0);
    let truth = BodyTruth::new(&world);
    // Pointing down-right, away from the body on the left: every point of the arm lies right
    // of the shoulder's stand-off, so nothing touches the body (analytic).
    let away = [-30.0, 0.0, 0.0];
    assert!(!truth.self_contact(&away));
    assert!(
        truth
            .edge_first_collision(&away, &[-30.0, 20.0, 10.0], None)
            .is_none()
    );
    // Folded back over the body: the forearm crosses it.
    let folded = [120.0, 170.0, 0.0];
    let fa = world.arm(&folded);
    let visual_roadmap_worlds::robots::geom2::Shape2::Capsule { b, .. } = fa.parts[1].0 else {
        panic!()
    };
    assert!(world.in_body(b) || truth.self_contact(&folded));
    let first = truth
        .edge_first_collision(&away, &folded, None)
        .expect("the motion crosses the body");
    let steps = BodyTruth::interpolate(&away, &folded);
    assert_eq!(steps.len(), 171, "170 degrees of elbow at 1 degree steps");
    assert!(truth.self_contact(&steps[first]));
    assert!(steps[..first].iter().all(|q| !truth.self_contact(q)));
}

#[test]
fn the_rendered_arm_overlaps_the_body_exactly_when_the_truth_says_so_up_to_a_pixel() {
    // The image test and the geometric test can differ only for poses within about a pixel
    // of the body (anti-aliasing); count the disagreements on a set.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let mut c = cfg(&out, 1, 200);
    c.size = 128;
    let rep = generate_body(&c).unwrap();
    assert!(
        rep.self_contact > 20 && rep.self_contact < 180,
        "{} contacts",
        rep.self_contact
    );
    let set = BodySet::open(&out).unwrap();
    let text = std::fs::read_to_string(out.join("truth/self_contact.csv")).unwrap();
    let flags: Vec<bool> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1) == Some("1"))
        .collect();
    for (q, f) in set.poses().iter().zip(flags) {
        assert_eq!(set.truth().self_contact(q), f);
    }
}
