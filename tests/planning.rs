//! Planning against oracles: the planner's paths vs plain `Graph::shortest_path` on the free
//! mask, lazy edge checking vs a search on the graph without the unsafe edges, endpoint
//! resolution vs brute force, and the dynamic planner's waiting / replanning behaviour.

use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use visual_roadmap::collision::{
    CollisionError, LocalPlanner, NodeMasks, ObstacleMasks, free_space,
};
use visual_roadmap::graph::{Graph, NodeId, NodeMask};
use visual_roadmap::planning::render::for_each_boundary_pixel;
use visual_roadmap::planning::{
    DynamicPlanner, Endpoint, ImageEndpoint, PlanError, Planner, StartPolicy, StepEvent, Strategy,
    render_path,
};

#[path = "support/point_world.rs"]
mod point_world;
use point_world::{H, SweptDisc, W, disc, dist, rect, world, xy_poses};

#[test]
fn planner_matches_plain_dijkstra_on_the_free_mask() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for round in 0..5 {
        let w = world(&mut rng, 300, 6);
        let obstacles: Vec<ObstacleMasks> = (0..1 + round % 3)
            .map(|_| {
                let (x0, y0) = (rng.random_range(0..W - 10), rng.random_range(0..H - 10));
                ObstacleMasks::new(vec![rect(
                    x0,
                    y0,
                    x0 + rng.random_range(3..20).min(W - x0),
                    y0 + rng.random_range(3..20).min(H - y0),
                )])
            })
            .collect();
        let free = free_space(&w.masks, &obstacles).unwrap();
        for strategy in [Strategy::Dijkstra, Strategy::Bidirectional] {
            let mut planner = Planner::new(&w.graph).with_node_masks(&w.masks).unwrap();
            planner.strategy = strategy;
            // The oracle rejects blocked starts; the robot-is-here policy is tested in
            // tests/endpoints.rs.
            planner.start_policy = StartPolicy::Reject;
            planner.set_obstacles(obstacles.clone()).unwrap();
            assert_eq!(planner.free(), &free);
            for _ in 0..60 {
                let (s, t) = (rng.random_range(0..300u32), rng.random_range(0..300u32));
                let got = planner.plan(&Endpoint::Node(s), &Endpoint::Node(t));
                let want = w.graph.shortest_path(s, t, Some(&free));
                match got {
                    Err(PlanError::StartInCollision { node }) => {
                        assert_eq!((node, free.is_free(s)), (Some(s), false))
                    }
                    Err(PlanError::GoalInCollision { node, .. }) => {
                        assert!(free.is_free(s));
                        assert_eq!((node, free.is_free(t)), (Some(t), false));
                    }
                    Err(PlanError::NoFreePath { .. }) => {
                        assert!(want.is_none() && free.is_free(s) && free.is_free(t))
                    }
                    Ok(p) => {
                        let want = want.expect("planner found a path the oracle did not");
                        assert_eq!(p.length, want.length, "{strategy:?} {s}->{t}");
                        assert_eq!((p.nodes[0], *p.nodes.last().unwrap()), (s, t));
                        assert!(p.nodes.iter().all(|&u| free.is_free(u)));
                        let sum: f32 = p
                            .nodes
                            .windows(2)
                            .map(|e| w.graph.edge_weight(e[0], e[1]).unwrap())
                            .sum();
                        assert_eq!(sum, p.length);
                    }
                    Err(e) => panic!("unexpected {e}"),
                }
            }
        }
    }
}

#[test]
fn lazy_edge_checks_equal_a_search_without_unsafe_edges() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut replans = 0;
    for _ in 0..4 {
        let w = world(&mut rng, 150, 10);
        let lp = SweptDisc { pos: w.pos.clone() };
        let obstacle = ObstacleMasks::new(vec![rect(30, 4, 31, 44)]);
        let free = free_space(&w.masks, std::slice::from_ref(&obstacle)).unwrap();
        // Oracle graph: only edges whose swept disc is clear.
        let safe: Vec<(NodeId, NodeId, f32)> = w
            .graph
            .edges()
            .filter(|&(u, v, _)| lp.edge_is_safe(u, v, &obstacle))
            .collect();
        let oracle = Graph::from_edges(150, &safe).unwrap();
        assert!(
            safe.len() < w.graph.edge_count(),
            "the obstacle must make some edges unsafe"
        );
        let mut planner = Planner::new(&w.graph)
            .with_node_masks(&w.masks)
            .unwrap()
            .with_local_planner(&lp);
        planner.set_obstacles(vec![obstacle.clone()]).unwrap();
        for _ in 0..80 {
            let (s, t) = (rng.random_range(0..150u32), rng.random_range(0..150u32));
            if !free.is_free(s) || !free.is_free(t) {
                continue;
            }
            let want = oracle.shortest_path(s, t, Some(&free));
            match planner.plan(&Endpoint::Node(s), &Endpoint::Node(t)) {
                Ok(p) => {
                    assert_eq!(Some(p.length), want.map(|q| q.length), "{s}->{t}");
                    assert!(
                        p.nodes
                            .windows(2)
                            .all(|e| lp.edge_is_safe(e[0], e[1], &obstacle))
                    );
                    replans += p.searches - 1;
                }
                Err(PlanError::NoFreePath { .. }) => assert!(want.is_none()),
                Err(e) => panic!("{e}"),
            }
        }
        assert!(
            planner.edge_cache().known() < w.graph.edge_count(),
            "lazy: not every edge is checked"
        );
    }
    assert!(
        replans > 0,
        "some first paths must cross the wall on edges that jump it"
    );
}

#[test]
fn image_and_pose_endpoints_resolve_like_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let w = world(&mut rng, 200, 6);
    let (params, poses) = xy_poses(&w.pos);
    let mut planner = Planner::new(&w.graph)
        .with_node_masks(&w.masks)
        .unwrap()
        .with_poses(&params, &poses);
    planner.link_k = 4;
    let img = |x: f32, y: f32| {
        ImageEndpoint::from_distance_fn(vec![disc(x, y)], 200, |u| {
            (dist((x, y), w.pos[u as usize]) * 10.0).round()
        })
    };
    for _ in 0..20 {
        let (a, b) = (
            (rng.random_range(2.0..60.0), rng.random_range(2.0..46.0)),
            (rng.random_range(2.0..60.0), rng.random_range(2.0..46.0)),
        );
        let (ia, ib) = (img(a.0, a.1), img(b.0, b.1));
        let p = planner
            .plan(&Endpoint::Image(ia.clone()), &Endpoint::Image(ib.clone()))
            .unwrap();
        // Oracle: best over the 4 nearest of each side of offset + shortest path + offset.
        let near = |e: &ImageEndpoint| {
            let mut v: Vec<(f32, NodeId)> = e
                .distances
                .iter()
                .enumerate()
                .map(|(u, &d)| (d, u as NodeId))
                .collect();
            v.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            v.truncate(4);
            v
        };
        let mut best = f32::INFINITY;
        for &(da, s) in &near(&ia) {
            let sp = w.graph.shortest_paths(s, None);
            for &(db, t) in &near(&ib) {
                best = best.min(da + sp.distance(t) + db);
            }
        }
        assert_eq!(p.length, best);
        // Pose: the nearest node by Euclidean pose distance.
        let q = planner
            .plan(
                &Endpoint::Pose(vec![f64::from(a.0), f64::from(a.1)]),
                &Endpoint::Node(0),
            )
            .unwrap();
        let nearest = (0..200u32)
            .min_by(|&i, &j| {
                dist(a, w.pos[i as usize])
                    .total_cmp(&dist(a, w.pos[j as usize]))
                    .then(i.cmp(&j))
            })
            .unwrap();
        assert_eq!(q.nodes[0], nearest);
    }
    // Errors name what is wrong.
    assert_eq!(
        planner.plan(&Endpoint::Node(999), &Endpoint::Node(0)),
        Err(PlanError::UnknownNode { node: 999, n: 200 })
    );
    assert!(matches!(
        planner.plan(&Endpoint::Pose(vec![1.0]), &Endpoint::Node(0)),
        Err(PlanError::PoseLength {
            expected: 2,
            got: 1,
            ..
        })
    ));
    assert!(matches!(
        planner.plan(&Endpoint::Pose(vec![f64::NAN, 1.0]), &Endpoint::Node(0)),
        Err(PlanError::BadPose { index: 0, .. })
    ));
    let short = ImageEndpoint {
        masks: vec![disc(5.0, 5.0)],
        distances: vec![1.0; 3],
    };
    assert!(matches!(
        planner.plan(&Endpoint::Image(short), &Endpoint::Node(0)),
        Err(PlanError::DistanceCount { .. })
    ));
    let mut bare = Planner::new(&w.graph);
    assert_eq!(
        bare.plan(&Endpoint::Pose(vec![1.0, 1.0]), &Endpoint::Node(0)),
        Err(PlanError::NoPoses)
    );
    // An image inside an obstacle is reported as such (under the rejecting start policy).
    planner.start_policy = StartPolicy::Reject;
    planner
        .set_obstacles(vec![ObstacleMasks::new(vec![rect(0, 0, 20, 20)])])
        .unwrap();
    assert_eq!(
        planner.plan(&Endpoint::Image(img(10.0, 10.0)), &Endpoint::Node(0)),
        Err(PlanError::StartInCollision { node: None })
    );
    let blocked_goal = (0..200u32).find(|&u| !planner.free().is_free(u)).unwrap();
    let free_start = (0..200u32).find(|&u| planner.free().is_free(u)).unwrap();
    assert!(matches!(
        planner.plan(&Endpoint::Node(free_start), &Endpoint::Node(blocked_goal)),
        Err(PlanError::GoalInCollision {
            node: Some(g),
            ..
        }) if g == blocked_goal
    ));
}

/// Grid world for the dynamic tests: nodes on a 4-pixel lattice, 4-neighbour edges.
fn grid_world() -> (Arc<Graph>, Arc<NodeMasks>, Vec<(f32, f32)>) {
    let (nx, ny) = (15u32, 11u32);
    let mut pos = Vec::new();
    let mut edges = Vec::new();
    for y in 0..ny {
        for x in 0..nx {
            pos.push((2.0 + 4.0 * x as f32, 2.0 + 4.0 * y as f32));
            let id = y * nx + x;
            if x + 1 < nx {
                edges.push((id, id + 1, 4.0));
            }
            if y + 1 < ny {
                edges.push((id, id + nx, 4.0));
            }
        }
    }
    let graph = Graph::from_edges(pos.len(), &edges).unwrap();
    let masks = NodeMasks::new(
        vec![(W, H)],
        pos.iter().map(|&(x, y)| vec![disc(x, y)]).collect(),
    )
    .unwrap();
    (Arc::new(graph), Arc::new(masks), pos)
}

#[test]
fn dynamic_planner_waits_while_the_goal_is_blocked_and_resumes() {
    let (graph, masks, pos) = grid_world();
    let (start, goal) = (0, 14); // along the top row, left to right
    let mut dp =
        DynamicPlanner::new(Arc::clone(&graph), Arc::clone(&masks), None, start, goal).unwrap();
    assert_eq!(dp.step(), StepEvent::Replanned);
    assert!(matches!(dp.step(), StepEvent::Moved { from: 0, to: 1 }));
    // An obstacle sits on the goal.
    let (gx, gy) = pos[goal as usize];
    let on_goal = ObstacleMasks::new(vec![rect(
        gx as u32 - 1,
        gy as u32 - 1,
        gx as u32 + 2,
        gy as u32 + 2,
    )]);
    dp.set_obstacle(1, on_goal.clone()).unwrap();
    for _ in 0..5 {
        assert!(matches!(
            dp.step(),
            StepEvent::Waiting(PlanError::GoalInCollision { node: Some(g), .. }) if g == goal
        ));
        assert_eq!(dp.current(), 1, "waits in place");
    }
    // It moves away (down, in steps within the bound); the robot resumes once the goal frees.
    let mut o = on_goal;
    let mut freed = false;
    for _ in 0..6 {
        o = ObstacleMasks::new(vec![o.views[0].translated(0, 3)]);
        dp.set_obstacle(1, o.clone()).unwrap();
        let ev = dp.step();
        if dp.free().is_free(goal) {
            assert_eq!(ev, StepEvent::Replanned);
            freed = true;
            break;
        }
        assert!(matches!(ev, StepEvent::Waiting(_)));
    }
    assert!(freed);
    let mut moves = 0;
    loop {
        match dp.step() {
            StepEvent::Moved { from, to } => {
                assert!(graph.edge_weight(from, to).is_some() && dp.free().is_free(to));
                moves += 1;
            }
            StepEvent::Arrived => break,
            other => panic!("unexpected {other:?}"),
        }
    }
    assert_eq!((dp.current(), moves), (goal, 13));
    assert_eq!(dp.step(), StepEvent::Arrived);
}

#[test]
fn dynamic_planner_replans_around_an_obstacle_moving_onto_its_path() {
    let (graph, masks, pos) = grid_world();
    let lp: Arc<dyn LocalPlanner + Send> = Arc::new(SweptDisc { pos: pos.clone() });
    let (start, goal) = (5 * 15, 5 * 15 + 14); // middle row, left to right
    let mut dp = DynamicPlanner::new(
        Arc::clone(&graph),
        Arc::clone(&masks),
        Some(lp),
        start,
        goal,
    )
    .unwrap();
    assert_eq!(dp.step(), StepEvent::Replanned);
    let straight = dp.path().to_vec();
    assert_eq!(straight.len(), 15);
    // A wall slides down into the middle of the straight path, 3 pixels per move; the game
    // steps again at once after a Replanned, as a plugin does.
    let mut wall = rect(30, 0, 34, 8);
    let mut events = Vec::new();
    for tick in 0..200 {
        if tick < 6 {
            if tick > 0 {
                wall = wall.translated(0, 3);
            }
            dp.set_obstacle(9, ObstacleMasks::new(vec![wall.clone()]))
                .unwrap();
        }
        let mut ev = dp.step();
        if ev == StepEvent::Replanned {
            events.push(ev);
            ev = dp.step();
        }
        if let StepEvent::Moved { to, .. } = ev {
            // The robot never stands on a colliding node.
            let o = ObstacleMasks::new(vec![wall.clone()]);
            assert!(
                !o.collides(masks.node(to)),
                "tick {tick}: moved into the obstacle"
            );
        }
        events.push(ev.clone());
        if ev == StepEvent::Arrived {
            break;
        }
    }
    assert_eq!(events.last(), Some(&StepEvent::Arrived));
    assert!(
        events
            .iter()
            .filter(|e| **e == StepEvent::Replanned)
            .count()
            >= 1,
        "replans once the wall reaches the path (changes that leave it free keep it)"
    );
    assert!(dp.replans() >= 2);
    let moved: Vec<NodeId> = events
        .iter()
        .filter_map(|e| {
            if let StepEvent::Moved { to, .. } = e {
                Some(*to)
            } else {
                None
            }
        })
        .collect();
    assert!(
        moved.len() > 14,
        "the detour is longer than the straight path"
    );
    // Incremental free space equals a full recomputation at the end.
    assert_eq!(
        dp.free(),
        &free_space(&masks, &[ObstacleMasks::new(vec![wall])]).unwrap()
    );
    // A wall across the whole height blocks every path: the robot is told, then freed.
    let full = ObstacleMasks::new(vec![rect(40, 0, 44, H)]);
    dp.set_goal(5 * 15).unwrap();
    dp.set_obstacle(3, full).unwrap();
    assert!(matches!(
        dp.step(),
        StepEvent::Blocked(PlanError::NoFreePath { .. })
    ));
    assert!(matches!(dp.step(), StepEvent::Blocked(_)));
    assert!(dp.remove_obstacle(3));
    assert_eq!(dp.step(), StepEvent::Replanned);
}

#[test]
fn render_draws_outlines_over_the_scene() {
    let (_, masks, _) = grid_world();
    let scene = RgbImage::from_pixel(W, H, Rgb([10, 10, 10]));
    let out = render_path(std::slice::from_ref(&scene), &masks, &[0, 1, 2]).unwrap();
    assert_eq!(out.len(), 1);
    let mut want = NodeMask::all_free((W * H) as usize);
    for u in [0, 1, 2] {
        for_each_boundary_pixel(masks.get(u, 0), |x, y| want.set(y * W + x, false));
    }
    for (i, p) in out[0].pixels().enumerate() {
        assert_eq!(p == &Rgb([10, 10, 10]), want.is_free(i as u32), "pixel {i}");
    }
    // Start green, goal orange.
    let first = masks.get(0, 0).runs()[0].0;
    assert_eq!(
        out[0].get_pixel(first % W, first / W),
        &Rgb(visual_roadmap::planning::render::START_COLOR)
    );
    assert!(matches!(
        render_path(&[], &masks, &[0]),
        Err(PlanError::Collision(CollisionError::ViewCount {
            expected: 1,
            got: 0
        }))
    ));
    assert_eq!(
        render_path(std::slice::from_ref(&scene), &masks, &[]).unwrap(),
        vec![scene.clone()]
    );
    // Masks from another roadmap are refused.
    let other = Graph::from_edges(3, &[(0, 1, 1.0)]).unwrap();
    assert!(matches!(
        Planner::new(&other).with_node_masks(&masks),
        Err(PlanError::MaskCount {
            masks: 165,
            nodes: 3
        })
    ));
    assert!(matches!(
        DynamicPlanner::new(Arc::new(other), Arc::clone(&masks), None, 0, 1),
        Err(PlanError::MaskCount { .. })
    ));
    assert!(matches!(
        render_path(&[RgbImage::new(3, 3)], &masks, &[0]),
        Err(PlanError::Collision(CollisionError::ViewSize {
            got_w: 3,
            got_h: 3,
            ..
        }))
    ));
    assert!(matches!(
        render_path(std::slice::from_ref(&scene), &masks, &[9999]),
        Err(PlanError::UnknownNode { node: 9999, .. })
    ));
}

#[test]
fn hop_candidates_are_the_boundary_and_its_neighbourhood() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let w = world(&mut rng, 300, 6);
    let mut t = visual_roadmap::collision::FreeSpaceTracker::new(Arc::new(w.masks.clone()));
    t.set_obstacle(0, ObstacleMasks::new(vec![rect(20, 10, 34, 30)]))
        .unwrap();
    let boundary = t.boundary_nodes(0, 6);
    assert!(!boundary.is_empty());
    assert_eq!(t.hop_candidates(&w.graph, 0, 6, 0), boundary);
    let mut one: Vec<NodeId> = boundary.clone();
    for &u in &boundary {
        one.extend_from_slice(w.graph.neighbor_ids(u));
    }
    one.sort_unstable();
    one.dedup();
    assert_eq!(t.hop_candidates(&w.graph, 0, 6, 1), one);
}
