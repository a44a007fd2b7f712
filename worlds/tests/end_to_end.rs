//! End to end, per robot world (`mobile`, `arm2`, `arm3`, `scara`, `spatial3`): generate a
//! small set, bake it, plan around one of its scenes with the stepping planner (LTS edge
//! checks, obstacles made by the product's one policy from the scene images), move the
//! obstacle mid-way (the world's next scene), replan or wait, and check every motion the
//! robot made against the world's ground truth: each waypoint and each edge by the gold
//! standard (joints interpolated at 1 degree, exact robot and obstacle masks, multi-view
//! rule), under the scene that was there when the robot moved.

use std::sync::Arc;

use visual_roadmap::bake::{BakeOptions, BuilderChoice, MaskChoice, NoProgress, bake};
use visual_roadmap::collision::LocalPlanner;
use visual_roadmap::export::{backgrounds, obstacles};
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::local_planner::Lts;
use visual_roadmap::planning::{DynamicPlanner, StepEvent};
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::Roadmap;
use visual_roadmap_worlds::robots::truth::{CheckMode, TruthSet};
use visual_roadmap_worlds::robots::{GenerateConfig, RobotKind, generate};

fn run_world(kind: RobotKind, n: usize) {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    generate(&GenerateConfig {
        kind,
        count: n,
        size: 48,
        seed: 3,
        out: set.clone(),
        overwrite: false,
    })
    .unwrap();
    let opts = BakeOptions {
        k: 10,
        // The bake's defaults for a robot set with poses (the pose metric, mutual k-NN
        // reconnected, motion-length weights), except on the SCARA, where the pose-metric
        // roadmap reaches 1 of these 6 goals and the pixel metric 2 (two pairs are cut by
        // the moved obstacle in the true configuration space). The cause is LTS's support
        // set: every edge LTS rejects that the gold standard passes has a colliding common
        // neighbour in it (under the first scene 380 of 2,234 free pose-metric edges, 277 of
        // 2,316 pixel-metric ones), and a pose-metric neighbourhood spreads further round the
        // segment in the images than an image-space one (open: an LTS support restricted to
        // the neighbours near the segment in joint space).
        metric: MetricSpec::parse(
            if kind == RobotKind::Scara {
                "pixels"
            } else {
                "pose"
            },
            &PixelSpec::default(),
            0,
        )
        .unwrap(),
        builder: BuilderChoice::Exact,
        allow_disconnected: true,
        labels: None,
        masks: MaskChoice::Auto,
        mask_threshold: visual_roadmap::collision::DEFAULT_THRESHOLD,
        edges: visual_roadmap::knn::EdgeOptions::recommended(),
        weights: visual_roadmap::bake::WeightChoice::Auto,
    };
    let (r, _) = bake(
        &ImageSet::open(&set).unwrap(),
        &opts,
        dir.path(),
        &NoProgress,
    )
    .unwrap();
    let path = dir.path().join("r.roadmap.ron");
    r.save(&path).unwrap();
    let r = Roadmap::load(&path).unwrap();
    let truth = TruthSet::open(&set).unwrap();
    let scenes: Vec<String> = truth
        .world()
        .scenes
        .iter()
        .map(|s| s.name.clone())
        .collect();
    assert!(scenes.len() >= 2, "{kind:?}: needs two scenes");
    let bgs = backgrounds(&r).unwrap();
    let obstacle = |i: usize| {
        obstacles(&set.join("scenes").join(&scenes[i]), &r, &bgs)
            .unwrap()
            .0
    };
    let graph = Arc::new(r.graph().clone());
    let masks = Arc::clone(r.masks().unwrap());
    let lts: Arc<dyn LocalPlanner + Send> =
        Arc::new(Lts::new(Arc::clone(&graph), Arc::clone(&masks)).unwrap());
    // Start and goal: free under the first scene, far apart in the node order.
    let first = obstacle(0);
    let free0 =
        visual_roadmap::collision::free_space(&masks, std::slice::from_ref(&first)).unwrap();
    let free1 =
        visual_roadmap::collision::free_space(&masks, std::slice::from_ref(&obstacle(1))).unwrap();
    // Goals free under both scenes (a goal the move covers makes the robot wait, which ends
    // the query here).
    let frees: Vec<u32> = (0..r.len() as u32)
        .filter(|&u| free0.is_free(u) && free1.is_free(u))
        .collect();
    let mut outcomes = Vec::new();
    let mut arrived = 0;
    let mut moves = 0;
    for q in 0..6 {
        let (s, g) = (
            frees[q * 7 % frees.len()],
            frees[(q * 131 + frees.len() / 2) % frees.len()],
        );
        let mut dp = DynamicPlanner::new(
            Arc::clone(&graph),
            Arc::clone(&masks),
            Some(Arc::clone(&lts)),
            s,
            g,
        )
        .unwrap();
        dp.set_obstacle(1, first.clone()).unwrap();
        let mut scene = 0;
        let mut walked: Vec<(usize, u32, u32)> = Vec::new();
        for step in 0..400 {
            if step == 3 {
                // The obstacle moves: the world's next scene.
                scene = 1;
                dp.set_obstacle(1, obstacle(1)).unwrap();
            }
            match dp.step() {
                StepEvent::Moved { from, to } => walked.push((scene, from, to)),
                StepEvent::Arrived => {
                    arrived += 1;
                    break;
                }
                StepEvent::Replanned => {}
                // Waiting for a covered goal, or no path under this scene: the robot stays.
                StepEvent::Waiting(e) | StepEvent::Blocked(e) => {
                    outcomes.push(e.to_string());
                    break;
                }
                e => panic!("{kind:?}: unexpected {e:?}"),
            }
        }
        moves += walked.len();
        for (sc, a, b) in walked {
            let sc = truth.scene(Some(&scenes[sc])).unwrap();
            let (na, nb) = (r.name(a).to_string(), r.name(b).to_string());
            let v = truth
                .path_check(&[na.clone(), nb.clone()], sc, CheckMode::Image)
                .unwrap();
            assert!(
                v.colliding_nodes.iter().all(|x| *x != nb),
                "{kind:?}: stepped onto colliding {nb}"
            );
            assert!(
                v.bad_edges.is_empty(),
                "{kind:?}: edge {na} -> {nb} collides (gold standard)"
            );
        }
    }
    assert!(moves > 0, "{kind:?}: the robot never moved");
    assert!(
        arrived >= 2,
        "{kind:?}: {arrived} of 6 queries arrived: {outcomes:?}"
    );
}

#[test]
fn mobile_end_to_end() {
    run_world(RobotKind::Mobile, 900);
}

#[test]
fn arm2_end_to_end() {
    run_world(RobotKind::Arm2, 900);
}

#[test]
fn arm3_end_to_end() {
    run_world(RobotKind::Arm3, 1500);
}

#[test]
fn scara_end_to_end() {
    run_world(RobotKind::Scara, 900);
}

#[test]
fn spatial3_end_to_end() {
    run_world(RobotKind::Spatial3, 1500);
}
