//! Path shortcutting against the exact geometry of the swept-disc world: every connection of
//! a shortcut path is clear by the exact swept disc, lengths never increase, an open world
//! gives the straight segment, and the result is deterministic; the same for the stepping
//! planner's walks among a moving obstacle.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use visual_roadmap::collision::{LocalPlanner, NodeMasks, ObstacleMasks};
use visual_roadmap::graph::{Graph, NodeId};
use visual_roadmap::imageset::PoseParam;
use visual_roadmap::planning::{DynamicPlanner, Endpoint, Planner, ShortcutMode, StepEvent};

#[path = "support/point_world.rs"]
mod point_world;
use point_world::{H, SweptDisc, W, dist, rect, swept, world_weighted};

/// Disc robots at random points, k-NN edges weighted by the exact distance (the pose metric of
/// the linear poses `x, y`: joint-space weights).
struct MotionWorld {
    pos: Vec<(f32, f32)>,
    poses: Vec<f64>,
    graph: Graph,
    masks: NodeMasks,
}

fn motion_world(rng: &mut ChaCha8Rng, n: usize, k: usize) -> MotionWorld {
    // The pose metric of linear columns: the Euclidean norm, computed as the planner computes
    // it (in f64 from the poses).
    let w = world_weighted(rng, n, k, |a, b, _| {
        let (dx, dy) = (
            f64::from(a.0) - f64::from(b.0),
            f64::from(a.1) - f64::from(b.1),
        );
        (dx.powi(2) + dy.powi(2)).sqrt() as f32
    });
    let (_, poses) = point_world::xy_poses(&w.pos);
    MotionWorld {
        pos: w.pos,
        poses,
        graph: w.graph,
        masks: w.masks,
    }
}

fn params() -> Vec<PoseParam> {
    vec![PoseParam::from_name("x"), PoseParam::from_name("y")]
}

fn exact_length(pos: &[(f32, f32)], nodes: &[NodeId]) -> f64 {
    nodes
        .windows(2)
        .map(|e| f64::from(dist(pos[e[0] as usize], pos[e[1] as usize])))
        .sum()
}

#[test]
fn shortcut_paths_are_clear_by_the_exact_swept_disc_and_never_longer() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let params = params();
    let (mut shortened, mut queries) = (0, 0);
    for round in 0..4 {
        let w = motion_world(&mut rng, 400, 8);
        let lp = SweptDisc { pos: w.pos.clone() };
        let obstacle = ObstacleMasks::new(vec![match round % 2 {
            0 => rect(28, 6, 34, 42),
            _ => rect(10, 20, 54, 26),
        }]);
        let mut on = Planner::new(&w.graph)
            .with_node_masks(&w.masks)
            .unwrap()
            .with_local_planner(&lp)
            .with_poses(&params, &w.poses)
            .with_motion_weights(true);
        on.set_obstacles(vec![obstacle.clone()]).unwrap();
        let mut off = Planner::new(&w.graph)
            .with_node_masks(&w.masks)
            .unwrap()
            .with_local_planner(&lp)
            .with_poses(&params, &w.poses)
            .with_motion_weights(true);
        off.shortcut.enabled = false;
        off.set_obstacles(vec![obstacle.clone()]).unwrap();
        let free: Vec<NodeId> = (0..400).filter(|&u| on.free().is_free(u)).collect();
        for _ in 0..40 {
            let a = free[rng.random_range(0..free.len())];
            let b = free[rng.random_range(0..free.len())];
            if a == b {
                continue;
            }
            let (Ok(p), Ok(q)) = (
                on.plan(&Endpoint::Node(a), &Endpoint::Node(b)),
                off.plan(&Endpoint::Node(a), &Endpoint::Node(b)),
            ) else {
                continue;
            };
            queries += 1;
            assert!(q.shortcut.is_none());
            let report = p.shortcut.expect("shortcut is on with a local planner");
            assert_eq!(report.mode, ShortcutMode::Poses);
            assert_eq!((p.nodes[0], *p.nodes.last().unwrap()), (a, b));
            // Every connection clear by the exact geometry, every node free.
            for e in p.nodes.windows(2) {
                let (u, v) = (e[0] as usize, e[1] as usize);
                assert!(
                    !obstacle.collides(&[swept(w.pos[u], w.pos[v])]),
                    "shortcut {u} -- {v} crosses the obstacle"
                );
                assert!(on.free().is_free(e[1]));
            }
            // Lengths: never longer, reported as measured.
            let (before, after) = (
                exact_length(&w.pos, &q.nodes),
                exact_length(&w.pos, &p.nodes),
            );
            assert!(after <= before + 1e-4, "{after} > {before}");
            assert!((f64::from(report.length_before) - before).abs() < 1e-3 * before.max(1.0));
            assert!((f64::from(report.length_after) - after).abs() < 1e-3 * after.max(1.0));
            assert!((f64::from(p.length) - after).abs() < 1e-3 * after.max(1.0));
            assert!((f64::from(q.length) - before).abs() < 1e-3 * before.max(1.0));
            if after < before - 1e-3 {
                shortened += 1;
            }
            // Deterministic.
            let again = on.plan(&Endpoint::Node(a), &Endpoint::Node(b)).unwrap();
            assert_eq!(again.nodes, p.nodes);
        }
    }
    assert!(queries > 100, "{queries} queries found paths");
    assert!(
        shortened * 2 > queries,
        "only {shortened} of {queries} shortened"
    );
}

#[test]
fn on_an_open_world_the_shortcut_path_is_the_straight_segment() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let params = params();
    let w = motion_world(&mut rng, 700, 10);
    let lp = SweptDisc { pos: w.pos.clone() };
    let mut planner = Planner::new(&w.graph)
        .with_node_masks(&w.masks)
        .unwrap()
        .with_local_planner(&lp)
        .with_poses(&params, &w.poses)
        .with_motion_weights(true);
    // An obstacle in a corner, far from every query: edges are checked, none blocks.
    planner
        .set_obstacles(vec![ObstacleMasks::new(vec![rect(0, 0, 2, 2)])])
        .unwrap();
    let mut ratios = Vec::new();
    for _ in 0..200 {
        let a = rng.random_range(0..700) as NodeId;
        let b = rng.random_range(0..700) as NodeId;
        let (pa, pb) = (w.pos[a as usize], w.pos[b as usize]);
        // Away from the corner obstacle and the image border (the roadmap thins out there).
        let inner =
            |p: (f32, f32)| p.0 > 8.0 && p.0 < W as f32 - 8.0 && p.1 > 8.0 && p.1 < H as f32 - 8.0;
        if a == b
            || !inner(pa)
            || !inner(pb)
            || !planner.free().is_free(a)
            || !planner.free().is_free(b)
        {
            continue;
        }
        let p = planner
            .plan(&Endpoint::Node(a), &Endpoint::Node(b))
            .unwrap();
        let straight = f64::from(dist(pa, pb));
        ratios.push(exact_length(&w.pos, &p.nodes) / straight);
    }
    assert!(ratios.len() > 20);
    // The optimum is the straight segment; the shortcut reaches it within 1 % on almost every
    // query (a sample with no roadmap node nearby is never trusted) and never strays far.
    let at_optimum = ratios.iter().filter(|&&r| r <= 1.01).count();
    assert!(
        at_optimum * 10 >= ratios.len() * 9,
        "{at_optimum} of {} straight: {ratios:?}",
        ratios.len()
    );
    assert!(ratios.iter().all(|&r| r <= 1.15), "{ratios:?}");
}

#[test]
fn without_joint_weights_only_roadmap_edges_shorten_and_shortest_paths_stay() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let w = motion_world(&mut rng, 300, 6);
    let lp = SweptDisc { pos: w.pos.clone() };
    let obstacle = ObstacleMasks::new(vec![rect(30, 0, 34, 40)]);
    let mut planner = Planner::new(&w.graph)
        .with_node_masks(&w.masks)
        .unwrap()
        .with_local_planner(&lp);
    planner.set_obstacles(vec![obstacle.clone()]).unwrap();
    let mut plain = Planner::new(&w.graph)
        .with_node_masks(&w.masks)
        .unwrap()
        .with_local_planner(&lp);
    plain.shortcut.enabled = false;
    plain.set_obstacles(vec![obstacle]).unwrap();
    let mut n = 0;
    for _ in 0..50 {
        let (a, b) = (rng.random_range(0..300), rng.random_range(0..300));
        match (
            planner.plan(&Endpoint::Node(a), &Endpoint::Node(b)),
            plain.plan(&Endpoint::Node(a), &Endpoint::Node(b)),
        ) {
            (Ok(p), Ok(q)) => {
                // Lazy PRM's path is shortest over the safe edges: edge shortcuts cannot
                // improve it, and equal-length swaps are not made.
                let r = p.shortcut.expect("a local planner is present");
                assert_eq!(r.mode, ShortcutMode::Edges);
                assert_eq!(p.nodes, q.nodes);
                assert_eq!(r.length_before, r.length_after);
                n += 1;
            }
            (Err(e), Err(f)) => assert_eq!(e, f),
            (p, q) => panic!("{p:?} vs {q:?}"),
        }
    }
    assert!(n > 10);
    // Without a local planner nothing could check a shortcut: none is made.
    let mut bare = Planner::new(&w.graph).with_node_masks(&w.masks).unwrap();
    let p = bare.plan(&Endpoint::Node(0), &Endpoint::Node(299)).unwrap();
    assert!(p.shortcut.is_none());
}

/// Walks a stepping planner to its goal (at most `limit` steps), moving `obstacle` to `moved`
/// after `move_at` steps; returns the moves (each with the obstacle present when it was
/// made) and whether it arrived.
fn walk(
    dp: &mut DynamicPlanner,
    first: &ObstacleMasks,
    moved: &ObstacleMasks,
    move_at: usize,
) -> (Vec<(NodeId, NodeId, bool)>, bool) {
    dp.set_obstacle(0, first.clone()).unwrap();
    let mut moves = Vec::new();
    let mut after_move = false;
    for step in 0..2000 {
        if step == move_at {
            dp.set_obstacle(0, moved.clone()).unwrap();
            after_move = true;
        }
        match dp.step() {
            StepEvent::Moved { from, to } => moves.push((from, to, after_move)),
            StepEvent::Replanned => {}
            StepEvent::Arrived => return (moves, true),
            _ => return (moves, false),
        }
    }
    (moves, false)
}

#[test]
fn the_stepping_planner_walks_shortcut_paths_clear_by_the_exact_swept_disc_and_never_longer() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let params = params();
    let (mut shortened, mut arrived) = (0, 0);
    for round in 0..3 {
        let w = motion_world(&mut rng, 400, 8);
        let graph = Arc::new(w.graph.clone());
        let masks = Arc::new(w.masks.clone());
        let lp: Arc<dyn LocalPlanner + Send> = Arc::new(SweptDisc { pos: w.pos.clone() });
        let (first, moved) = match round % 2 {
            0 => (rect(28, 6, 34, 42), rect(20, 10, 26, 46)),
            _ => (rect(10, 20, 54, 26), rect(6, 14, 50, 20)),
        };
        let (first, moved) = (
            ObstacleMasks::new(vec![first]),
            ObstacleMasks::new(vec![moved]),
        );
        let free_both: Vec<NodeId> = (0..400)
            .filter(|&u| !first.collides(w.masks.node(u)) && !moved.collides(w.masks.node(u)))
            .collect();
        for _ in 0..25 {
            let a = free_both[rng.random_range(0..free_both.len())];
            let b = free_both[rng.random_range(0..free_both.len())];
            if a == b {
                continue;
            }
            let planner = |enabled: bool| {
                let mut dp = DynamicPlanner::new(
                    Arc::clone(&graph),
                    Arc::clone(&masks),
                    Some(Arc::clone(&lp)),
                    a,
                    b,
                )
                .unwrap()
                .with_poses(&params, &w.poses, true)
                .unwrap();
                dp.shortcut.enabled = enabled;
                dp
            };
            // A fixed obstacle: the same search, so the walk is the plain path shortcut.
            let (mut on, mut off) = (planner(true), planner(false));
            let (walked, on_arrived) = walk(&mut on, &first, &first, usize::MAX);
            let (plain, off_arrived) = walk(&mut off, &first, &first, usize::MAX);
            assert_eq!(on_arrived, off_arrived, "{a} -> {b}");
            // The obstacle moves after the first few moves: the path ahead is kept when the
            // move leaves it clear (its segments re-checked), replanned otherwise.
            let (dodged, _) = walk(&mut planner(true), &first, &moved, 4);
            for &(u, v, after) in walked.iter().chain(&dodged) {
                let o = if after { &moved } else { &first };
                let (pu, pv) = (w.pos[u as usize], w.pos[v as usize]);
                assert!(
                    !o.collides(&[swept(pu, pv)]),
                    "{a} -> {b}: move {u} -- {v} crosses the obstacle"
                );
                assert!(!o.collides(w.masks.node(v)), "{a} -> {b}: stepped onto {v}");
            }
            if !on_arrived {
                continue;
            }
            arrived += 1;
            assert_eq!(walked.last().map(|m| m.1), Some(b));
            let moves = |m: &[(NodeId, NodeId, bool)]| -> Vec<NodeId> {
                std::iter::once(a).chain(m.iter().map(|x| x.1)).collect()
            };
            let (after, before) = (
                exact_length(&w.pos, &moves(&walked)),
                exact_length(&w.pos, &moves(&plain)),
            );
            assert!(after <= before + 1e-3, "{a} -> {b}: {after} > {before}");
            let r = on
                .last_shortcut()
                .expect("shortcut is on with a local planner");
            assert_eq!(r.mode, ShortcutMode::Poses);
            assert!((f64::from(r.length_before) - before).abs() < 1e-3 * before.max(1.0));
            assert!((f64::from(r.length_after) - after).abs() < 1e-3 * after.max(1.0));
            if after < before - 1e-3 {
                shortened += 1;
            }
            // Deterministic.
            let mut again = planner(true);
            assert_eq!(walk(&mut again, &first, &moved, 4).0, dodged);
        }
    }
    assert!(arrived > 30, "{arrived} arrived");
    assert!(
        shortened * 2 > arrived,
        "only {shortened} of {arrived} shortened"
    );
}

#[test]
fn the_stepping_planner_without_poses_shortcuts_by_roadmap_edges_only() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let w = motion_world(&mut rng, 300, 6);
    let graph = Arc::new(w.graph.clone());
    let lp: Arc<dyn LocalPlanner + Send> = Arc::new(SweptDisc { pos: w.pos.clone() });
    let o = ObstacleMasks::new(vec![rect(30, 0, 34, 40)]);
    let mut n = 0;
    for _ in 0..40 {
        let (a, b) = (rng.random_range(0..300), rng.random_range(0..300));
        if a == b || o.collides(w.masks.node(a)) || o.collides(w.masks.node(b)) {
            continue;
        }
        let mut dp = DynamicPlanner::new(
            Arc::clone(&graph),
            Arc::new(w.masks.clone()),
            Some(Arc::clone(&lp)),
            a,
            b,
        )
        .unwrap();
        let (walked, ok) = walk(&mut dp, &o, &o, usize::MAX);
        if !ok {
            continue;
        }
        n += 1;
        let r = dp.last_shortcut().expect("a local planner is present");
        assert_eq!(r.mode, ShortcutMode::Edges);
        // Every move is a roadmap edge (nothing else could be checked).
        for (u, v, _) in walked {
            assert!(
                graph.edge_weight(u, v).is_some(),
                "{u} -- {v} is not an edge"
            );
        }
    }
    assert!(n > 10, "{n}");
}
