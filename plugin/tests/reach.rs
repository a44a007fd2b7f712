//! Headless reaching on the bundled avatar arm (`assets/body/arm.roadmap.ron`, 3,000 poses of
//! `roadmap generate body`), loaded through the asset server as a game loads it. Every played
//! frame is checked against the generator's truth (exact geometry): the arm never touches
//! its body at any frame nor at 1-degree steps between frames, the hand ends within one hand
//! width of the target, the return ends at the rest pose, and a failed reach does not move.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy_visual_roadmap::{
    Reach, ReachDone, ReachFailed, ReachPhase, ReachPose, ReachReady, ReachRequest, ReachStarted,
    ReachState, ReachTarget,
};
use visual_roadmap_worlds::body::world::JOINT_LIMITS;
use visual_roadmap_worlds::body::{BodyRenderer, BodySet, BodyTruth, BodyView, sample_pose};

mod common;

const FRAME: Duration = Duration::from_micros(16_667);

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

/// What the arm announced, in order.
#[derive(Resource, Default)]
struct Log(Vec<String>);

fn arm_app() -> (App, Entity) {
    let mut app = common::headless_app(Some(&assets()), FRAME);
    app.init_resource::<Log>();
    app.add_observer(|ev: On<ReachReady>, mut log: ResMut<Log>| {
        log.0.push(format!("ready {}", ev.rest))
    });
    app.add_observer(|ev: On<ReachStarted>, mut log: ResMut<Log>| {
        log.0.push(format!(
            "started {} {} {:.2}",
            ev.goal, ev.nodes, ev.query_ms
        ))
    });
    app.add_observer(|ev: On<ReachDone>, mut log: ResMut<Log>| {
        log.0.push(format!("done {}", ev.goal))
    });
    app.add_observer(|ev: On<ReachFailed>, mut log: ResMut<Log>| {
        log.0.push(format!("failed {}", ev.reason))
    });
    let roadmap = app
        .world()
        .resource::<AssetServer>()
        .load("body/arm.roadmap.ron");
    let arm = app.world_mut().spawn(Reach::new(roadmap)).id();
    // The body is learned on the arm's worker thread: wait (in wall-clock time) for it.
    let t0 = Instant::now();
    while !app.world().get::<ReachState>(arm).unwrap().is_ready() {
        let state = app.world().get::<ReachState>(arm).unwrap();
        assert!(state.error().is_none(), "{:?}", state.error());
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "the arm never got ready"
        );
        app.update();
        std::thread::sleep(Duration::from_millis(5));
    }
    (app, arm)
}

fn body() -> BodySet {
    BodySet::open(&assets().join("body/arm")).unwrap()
}

fn state(app: &App, arm: Entity) -> &ReachState {
    app.world().get::<ReachState>(arm).unwrap()
}

/// What one played reach did.
struct Played {
    /// The pose of every frame from the request to the end of the return, degrees.
    frames: Vec<([f64; 3], ReachPhase)>,
    /// The pose when the hold began.
    at_target: Option<[f64; 3]>,
    log: Vec<String>,
}

/// Sends `target` and plays frames until the reach is done or failed (and 30 frames more),
/// checking the `ReachPose` of every frame against the state's exact pose.
fn play(app: &mut App, arm: Entity, target: ReachTarget) -> Played {
    app.world_mut().resource_mut::<Log>().0.clear();
    app.world_mut().write_message(ReachRequest {
        entity: arm,
        target,
    });
    let mut played = Played {
        frames: Vec::new(),
        at_target: None,
        log: Vec::new(),
    };
    let t0 = Instant::now();
    let mut after_end = None;
    while after_end.is_none_or(|n| n > 0) {
        app.update();
        let s = state(app, arm);
        let (q, phase) = (s.pose_deg(), s.phase());
        let pose = app.world().get::<ReachPose>(arm).unwrap();
        assert_eq!(pose.phase, phase);
        for (r, d) in [pose.shoulder, pose.elbow, pose.wrist].iter().zip(q) {
            assert!(
                (*r as f64 - d.to_radians()).abs() < 1e-5,
                "{pose:?} vs {q:?}"
            );
        }
        if phase == ReachPhase::Holding && played.at_target.is_none() {
            played.at_target = Some(q);
        }
        played.frames.push((q, phase));
        let log = &app.world().resource::<Log>().0;
        let ended = log
            .iter()
            .any(|l| l.starts_with("done") || l.starts_with("failed"));
        after_end = match after_end {
            Some(n) => Some(n - 1),
            None if ended => Some(30),
            None => None,
        };
        if phase == ReachPhase::Planning {
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the reach never ended"
        );
        assert!(played.frames.len() < 100_000, "the reach never ended");
    }
    played.log = app.world().resource::<Log>().0.clone();
    played
}

/// Checks a played reach against the truth; returns the end hand's error in hand widths.
fn check_reach(body: &BodySet, rest: [f64; 3], played: &Played, target_hand: [f64; 2]) -> f64 {
    let truth = body.truth();
    let log = &played.log;
    assert!(log[0].starts_with("started"), "{log:?}");
    assert!(log.iter().any(|l| l.starts_with("done")), "{log:?}");
    assert!(!log.iter().any(|l| l.starts_with("failed")), "{log:?}");
    let mut prev = rest;
    for (i, &(q, _)) in played.frames.iter().enumerate() {
        for (j, &(lo, hi)) in JOINT_LIMITS.iter().enumerate() {
            assert!(
                (lo..=hi).contains(&q[j]),
                "frame {i}: joint {j} at {} outside {lo}..{hi}",
                q[j]
            );
        }
        assert!(
            !truth.self_contact(&q),
            "frame {i}: pose {q:?} touches the body"
        );
        let steps = BodyTruth::interpolate(&prev, &q);
        if let Some(s) = steps.iter().find(|s| truth.self_contact(s)) {
            panic!(
                "between frames {} and {i}: pose {s:?} touches the body",
                i.max(1) - 1
            );
        }
        prev = q;
    }
    let (last, phase) = *played.frames.last().unwrap();
    assert_eq!(phase, ReachPhase::Idle);
    assert_eq!(last, rest, "the return ends at the rest pose");
    let q = played.at_target.expect("the arm held at the target");
    let hand = truth.hand_position(&q);
    let err = (hand[0] - target_hand[0]).hypot(hand[1] - target_hand[1]);
    err / body.world().hand_width()
}

/// New poses (another seed than the set's) free of the body, by the truth.
fn free_targets(body: &BodySet, n: usize) -> Vec<Vec<f64>> {
    (0..)
        .map(|i| sample_pose(4242, i))
        .filter(|q| !body.truth().self_contact(q))
        .take(n)
        .collect()
}

#[test]
fn reaches_hand_images_never_through_the_body_and_returns_to_rest() {
    let body = body();
    let renderer = BodyRenderer::new(body.world());
    let (mut app, arm) = arm_app();
    let rest = state(&app, arm).pose_deg();
    assert!(!body.truth().self_contact(&rest));
    let mut errors = Vec::new();
    for (t, q) in free_targets(&body, 6).iter().enumerate() {
        let (img, _) = renderer.render(q, BodyView::Hand, 1 << 40 | t as u64);
        let played = play(&mut app, arm, ReachTarget::Hand(img.into()));
        let err = check_reach(&body, rest, &played, body.truth().hand_position(q));
        println!(
            "target {t} {q:?}: {} frames, end hand {err:.2} hand widths off; {:?}",
            played.frames.len(),
            played.log
        );
        errors.push(err);
    }
    for (t, e) in errors.iter().enumerate() {
        assert!(
            *e <= 1.0,
            "target {t}: the hand ended {e:.2} hand widths off"
        );
    }
}

#[test]
fn reaches_nodes_and_points_of_the_hand_view() {
    let body = body();
    let renderer = BodyRenderer::new(body.world());
    let (mut app, arm) = arm_app();
    let rest = state(&app, arm).pose_deg();
    // The rest node's own hand image: a one-node path, the arm holds where it is.
    let rest_node = state(&app, arm).rest().unwrap();
    let played = play(&mut app, arm, ReachTarget::Node(rest_node));
    assert!(
        played.log[0].starts_with(&format!("started {rest_node} 1 ")),
        "{:?}",
        played.log
    );
    assert!(played.frames.iter().all(|&(q, _)| q == rest));
    check_reach(&body, rest, &played, body.truth().hand_position(&rest));
    // A node's own hand image: the reach ends where that node's hand is.
    for name in ["00010.png", "00123.png", "02000.png"] {
        let u: u32 = name[..5].parse().unwrap();
        let q = body.pose(name).unwrap().to_vec();
        if body.truth().self_contact(&q) {
            continue;
        }
        let played = play(&mut app, arm, ReachTarget::Node(u));
        let err = check_reach(&body, rest, &played, body.truth().hand_position(&q));
        println!(
            "node {u}: end hand {err:.2} hand widths off; {:?}",
            played.log
        );
        assert!(
            err <= 1.0,
            "node {u}: the hand ended {err:.2} hand widths off"
        );
    }
    // A point of the `hand` view: where the truth puts the hand of a new free pose.
    for q in free_targets(&body, 3) {
        let hand = body.truth().hand_position(&q);
        let [x, y] = renderer.world_to_pixel(hand);
        let played = play(
            &mut app,
            arm,
            ReachTarget::Point(Vec2::new(x as f32, y as f32)),
        );
        let err = check_reach(&body, rest, &played, hand);
        println!("point ({x:.1}, {y:.1}): end hand {err:.2} hand widths off");
        assert!(
            err <= 1.0,
            "point ({x:.1}, {y:.1}): the hand ended {err:.2} hand widths off"
        );
    }
    // The points the virtual office reaches for (`OFFICE_POINTS`: pen at the left, keyboard in
    // front, mouse at the right of the agent, which faces up the image): the hand ends within
    // one hand width of the point itself (pixels back to the workspace).
    let w = body.world();
    let s = w.size as f64 / (2.0 * w.half_extent);
    for (name, [x, y]) in OFFICE_POINTS {
        let at = [x as f64 / s - w.half_extent, w.half_extent - y as f64 / s];
        let played = play(&mut app, arm, ReachTarget::Point(Vec2::new(x, y)));
        let err = check_reach(&body, rest, &played, at);
        println!(
            "{name} ({x}, {y}): end hand {err:.2} hand widths off; {:?}",
            played.log
        );
        assert!(
            err <= 1.0,
            "{name}: the hand ended {err:.2} hand widths off"
        );
    }
}

/// Where the office's objects are in the bundled arm's `hand` view (pixels).
const OFFICE_POINTS: [(&str, [f32; 2]); 3] = [
    ("pen", [17.0, 28.0]),
    ("keyboard", [29.0, 24.0]),
    ("mouse", [42.0, 33.0]),
];

#[test]
fn a_failed_reach_reports_the_cores_error_and_does_not_move() {
    let body = body();
    let (mut app, arm) = arm_app();
    let rest = state(&app, arm).pose_deg();
    let set = assets().join("body/arm");
    let floor = image::open(set.join("background/hand.png"))
        .unwrap()
        .to_rgb8();
    let small = image::RgbImage::new(32, 32);
    let cases = [
        (
            ReachTarget::Hand(floor.into()),
            "no image resembles the target",
        ),
        (ReachTarget::Hand(small.into()), "the target image is 32x32"),
        (
            ReachTarget::Node(99_999),
            "node 99999 is not in the roadmap",
        ),
        (
            ReachTarget::Point(Vec2::new(-50.0, -50.0)),
            "no pose of the roadmap puts its hand near",
        ),
    ];
    for (target, want) in cases {
        let played = play(&mut app, arm, target);
        let log = &played.log;
        assert_eq!(log.len(), 1, "{log:?}");
        assert!(
            log[0].starts_with("failed") && log[0].contains(want),
            "{log:?}"
        );
        for (i, &(q, phase)) in played.frames.iter().enumerate() {
            assert_eq!(q, rest, "frame {i} moved");
            assert!(
                matches!(phase, ReachPhase::Idle | ReachPhase::Planning),
                "frame {i}: {phase:?}"
            );
        }
        assert_eq!(played.frames.last().unwrap().1, ReachPhase::Idle);
    }
    // The arm still reaches afterwards.
    let q = free_targets(&body, 1).remove(0);
    let renderer = BodyRenderer::new(body.world());
    let (img, _) = renderer.render(&q, BodyView::Hand, 7);
    let played = play(&mut app, arm, ReachTarget::Hand(img.into()));
    let err = check_reach(&body, rest, &played, body.truth().hand_position(&q));
    assert!(err <= 1.0, "the hand ended {err:.2} hand widths off");
}

#[test]
fn arms_on_one_roadmap_share_its_body_and_reach_side_by_side() {
    let body = body();
    let renderer = BodyRenderer::new(body.world());
    let (mut app, arm) = arm_app();
    let rest_node = state(&app, arm).rest().unwrap();
    let rest = state(&app, arm).pose_deg();
    let handle = app.world().get::<Reach>(arm).unwrap().roadmap.clone();
    // A second arm resting where the first does, and a third whose rest is no node: the
    // body is learned already, the second is ready at once and the third fails alone.
    let second = app
        .world_mut()
        .spawn(Reach::new(handle.clone()).with_rest(rest_node))
        .id();
    let third = app
        .world_mut()
        .spawn(Reach::new(handle).with_rest(99_999))
        .id();
    let t0 = Instant::now();
    while !state(&app, second).is_ready() || state(&app, third).error().is_none() {
        assert!(state(&app, second).error().is_none());
        assert!(!state(&app, third).is_ready());
        assert!(t0.elapsed() < Duration::from_secs(60), "never bound");
        app.update();
        std::thread::sleep(Duration::from_millis(2));
    }
    let e = state(&app, third).error().unwrap();
    assert!(e.contains("rest node 99999 is not in the roadmap"), "{e}");
    assert!(state(&app, arm).error().is_none());
    assert_eq!(state(&app, second).pose_deg(), rest);
    // Both reach, each for its own target, requested in the same frame.
    let targets = free_targets(&body, 2);
    for (&a, (t, q)) in [arm, second].iter().zip(targets.iter().enumerate()) {
        let (img, _) = renderer.render(q, BodyView::Hand, 77 + t as u64);
        app.world_mut().write_message(ReachRequest {
            entity: a,
            target: ReachTarget::Hand(img.into()),
        });
    }
    let truth = body.truth();
    let mut held: [Option<[f64; 3]>; 2] = [None; 2];
    let mut moved = [false; 2];
    let t0 = Instant::now();
    loop {
        app.update();
        for (i, &a) in [arm, second].iter().enumerate() {
            let s = state(&app, a);
            let q = s.pose_deg();
            assert!(!truth.self_contact(&q), "arm {i}: {q:?} touches the body");
            moved[i] |= s.phase() == ReachPhase::Reaching;
            if s.phase() == ReachPhase::Holding {
                held[i].get_or_insert(q);
            }
        }
        let idle = [arm, second]
            .iter()
            .all(|&a| state(&app, a).phase() == ReachPhase::Idle);
        if idle && moved.iter().all(|&m| m) {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "never done");
        std::thread::sleep(Duration::from_millis(1));
    }
    for (i, &a) in [arm, second].iter().enumerate() {
        assert_eq!(state(&app, a).pose_deg(), rest, "arm {i} is back at rest");
        let q = held[i].expect("held at the target");
        let hand = truth.hand_position(&q);
        let want = truth.hand_position(&targets[i]);
        let err = (hand[0] - want[0]).hypot(hand[1] - want[1]) / body.world().hand_width();
        assert!(
            err <= 1.0,
            "arm {i}: the hand ended {err:.2} hand widths off"
        );
    }
}
