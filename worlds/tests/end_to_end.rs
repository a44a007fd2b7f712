//! End to end, per robot world (`mobile`, `arm2`, `arm3`, `scara`, `spatial3`): generate a
//! small set, bake it, plan around one of its scenes with the stepping planner (LTS edge
//! checks, obstacles made by the product's one policy from the scene images), move the
//! obstacle mid-way (the world's next scene), replan or wait, and check every motion the
//! robot made against the world's ground truth: each waypoint and each edge by the gold
//! standard (joints interpolated at 1 degree, exact robot and obstacle masks, multi-view
//! rule), under the scene that was there when the robot moved. The robot plays shortcut
//! paths (joint-space segments checked by LTS), and LTS is the product's: supports
//! restricted in joint space. Each world also prints the bad edges kept and good edges
//! rejected by the thesis's LTS and by the restricted one (docs/local-planners.md).

use std::sync::Arc;

use rayon::prelude::*;
use visual_roadmap::bake::{BakeOptions, BuilderChoice, MaskChoice, NoProgress, bake};
use visual_roadmap::collision::{LocalPlanner, NodeMasks, ObstacleMasks};
use visual_roadmap::export::{backgrounds, lts, obstacles};
use visual_roadmap::graph::{Graph, NodeMask};
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::local_planner::Lts;
use visual_roadmap::planning::{DynamicPlanner, StepEvent};
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::Roadmap;
use visual_roadmap_worlds::robots::truth::{CheckMode, TruthSet};
use visual_roadmap_worlds::robots::{GenerateConfig, RobotKind, generate};

/// A generated world of `n` images baked with the bake's defaults, its truth and scenes.
struct Baked {
    _dir: tempfile::TempDir,
    set: std::path::PathBuf,
    r: Roadmap,
    truth: TruthSet,
    scenes: Vec<String>,
    bgs: Vec<image::RgbImage>,
}

impl Baked {
    fn new(kind: RobotKind, n: usize) -> Baked {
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
            // reconnected, motion-length weights).
            metric: MetricSpec::parse("pose", &PixelSpec::default(), 0).unwrap(),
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
        Baked {
            _dir: dir,
            set,
            r,
            truth,
            scenes,
            bgs,
        }
    }

    /// The obstacles of scene `i`, by the product's policy.
    fn obstacle(&self, i: usize) -> ObstacleMasks {
        obstacles(
            &self.set.join("scenes").join(&self.scenes[i]),
            &self.r,
            &self.bgs,
        )
        .unwrap()
        .0
    }
}

/// Bad edges kept and good edges rejected among the edges between free nodes under scene 0,
/// by the thesis's LTS (support from the graph alone) and by the product's (restricted in
/// joint space), against the gold standard (joints at 1 degree, exact masks).
fn edge_quality(
    kind: RobotKind,
    w: &Baked,
    graph: &Arc<Graph>,
    masks: &Arc<NodeMasks>,
    free: &NodeMask,
    restricted: &dyn LocalPlanner,
) {
    let plain = Lts::new(Arc::clone(graph), Arc::clone(masks)).unwrap();
    let o = w.obstacle(0);
    let scene = w.truth.scene(Some(&w.scenes[0])).unwrap();
    let edges: Vec<(u32, u32)> = (0..graph.node_count() as u32)
        .flat_map(|u| graph.neighbor_ids(u).iter().map(move |&v| (u, v)))
        .filter(|&(u, v)| u < v && free.is_free(u) && free.is_free(v))
        .collect();
    let verdicts: Vec<(bool, bool, bool)> = edges
        .par_iter()
        .map(|&(u, v)| {
            let gold = w
                .truth
                .edge_check_names(w.r.name(u), w.r.name(v), scene, CheckMode::Image)
                .unwrap()
                .safe();
            (
                gold,
                plain.edge_is_safe(u, v, &o),
                restricted.edge_is_safe(u, v, &o),
            )
        })
        .collect();
    let count = |f: &dyn Fn(&(bool, bool, bool)) -> bool| verdicts.iter().filter(|x| f(x)).count();
    let bad = count(&|x| !x.0);
    let (bad_plain, bad_restricted) = (count(&|x| !x.0 && x.1), count(&|x| !x.0 && x.2));
    let (rej_plain, rej_restricted) = (count(&|x| x.0 && !x.1), count(&|x| x.0 && !x.2));
    eprintln!(
        "{kind:?}: {} free edges, {bad} bad; bad kept: thesis LTS {bad_plain}, joint-space LTS {bad_restricted}; good rejected: {rej_plain} / {rej_restricted}",
        edges.len()
    );
    // The restriction's point: far fewer good edges rejected (measured: 25-40 % of the
    // thesis's rejections), while the edges kept stay almost all good (at most 2 % bad; the
    // arm3 keeps 67 of its 105 bad edges against the thesis's 50, the other worlds 0-2).
    assert!(
        rej_restricted * 2 < rej_plain,
        "{kind:?}: good rejected {rej_restricted} against {rej_plain}"
    );
    let kept = edges.len() - count(&|x| !x.2);
    assert!(
        bad_restricted * 50 <= kept,
        "{kind:?}: {bad_restricted} bad of {kept} kept"
    );
}

fn run_world(kind: RobotKind, n: usize) {
    let w = Baked::new(kind, n);
    let (r, truth, scenes) = (&w.r, &w.truth, &w.scenes);
    let obstacle = |i: usize| w.obstacle(i);
    let graph = Arc::new(r.graph().clone());
    let masks = Arc::clone(r.masks().unwrap());
    // LTS as the product builds it: supports restricted in joint space (the set has poses).
    let lts = lts(r, Arc::clone(&graph)).unwrap();
    assert!(lts.restricted_in_joint_space());
    let lts: Arc<dyn LocalPlanner + Send> = Arc::new(lts);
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
    edge_quality(kind, &w, &graph, &masks, &free0, lts.as_ref());
    let motion = r.bake_params().weights == visual_roadmap::roadmap::EdgeWeights::Motion;
    assert!(
        motion,
        "{kind:?}: the bake's default weights are joint-space motion"
    );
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
        .unwrap()
        // Paths shortcut by joint-space segments (motion-length weights), each move below
        // checked by the gold standard like an edge.
        .with_poses(r.pose_params(), r.poses().unwrap(), motion)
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
    eprintln!("{kind:?}: {arrived} of 6 queries arrived, {moves} moves: {outcomes:?}");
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
