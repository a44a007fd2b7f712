//! Endpoints that hold: a start the image test rejects is still where the robot is (linked to
//! its nearest free nodes, links checked against the obstacles less its own pixels, with a
//! warning); a rejected goal says by how much it overlaps and offers the nearest free node,
//! which `GoalPolicy::NearestFree` plans to. Oracles: brute-force pixel overlaps, plain
//! Dijkstra (`Graph::shortest_path`), a brute-force nearest-by-pose scan, and an exact swept
//! disc for every link.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use visual_roadmap::collision::{LocalPlanner, ObstacleMasks, RleMask, free_space};
use visual_roadmap::graph::NodeId;
use visual_roadmap::imageset::pose::pose_distance;
use visual_roadmap::planning::{Endpoint, GoalPolicy, PlanError, PlanNote, Planner, StartPolicy};

#[path = "support/point_world.rs"]
mod point_world;
use point_world::{H, SweptDisc, W, rect, swept, world, xy_poses};

fn brute_overlap(a: &RleMask, b: &RleMask) -> u64 {
    a.to_bits()
        .iter()
        .zip(b.to_bits())
        .filter(|(x, y)| **x && *y)
        .count() as u64
}

/// `m` grown by `r` pixels (Chebyshev), by brute force over every pixel pair.
fn brute_grow(m: &RleMask, r: u32) -> RleMask {
    let (w, h) = (m.width() as i64, m.height() as i64);
    let bits = m.to_bits();
    let on: Vec<(i64, i64)> = (0..w * h)
        .filter(|&i| bits[i as usize])
        .map(|i| (i % w, i / w))
        .collect();
    RleMask::from_predicate(m.width(), m.height(), |i| {
        let (x, y) = ((i as i64) % w, (i as i64) / w);
        on.iter()
            .any(|&(a, b)| (a - x).abs() <= r as i64 && (b - y).abs() <= r as i64)
    })
}

#[test]
fn a_blocked_start_is_linked_to_free_nodes_by_safe_links_and_warned_about() {
    // The default slack (1/16 of the image side) and none.
    for slack in [None, Some(0)] {
        blocked_starts_are_linked(slack);
    }
}

fn blocked_starts_are_linked(slack: Option<u32>) {
    let r = slack.unwrap_or(visual_roadmap::planning::default_start_slack_px(W, H));
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut cases = 0;
    for _ in 0..6 {
        let w = world(&mut rng, 300, 8);
        let lp = SweptDisc { pos: w.pos.clone() };
        let (x0, y0) = (rng.random_range(8..W - 24), rng.random_range(8..H - 24));
        let wall = rect(x0, y0, x0 + 12, y0 + 12);
        let obstacle = ObstacleMasks::new(vec![wall.clone()]);
        let free = free_space(&w.masks, std::slice::from_ref(&obstacle)).unwrap();
        let mut planner = Planner::new(&w.graph)
            .with_node_masks(&w.masks)
            .unwrap()
            .with_local_planner(&lp);
        planner.set_obstacles(vec![obstacle.clone()]).unwrap();
        planner.start_slack_px = slack;
        let blocked: Vec<NodeId> = (0..300).filter(|&u| !free.is_free(u)).collect();
        for &s in blocked.iter().take(5) {
            let t = loop {
                let t = rng.random_range(0..300u32);
                if free.is_free(t) {
                    break t;
                }
            };
            planner.start_policy = StartPolicy::Reject;
            assert_eq!(
                planner.plan(&Endpoint::Node(s), &Endpoint::Node(t)),
                Err(PlanError::StartInCollision { node: Some(s) })
            );
            planner.start_policy = StartPolicy::RobotIsHere;
            let p = match planner.plan(&Endpoint::Node(s), &Endpoint::Node(t)) {
                Ok(p) => p,
                Err(PlanError::NotConnected { .. } | PlanError::NoFreePath { .. }) => continue,
                Err(e) => panic!("unexpected {e}"),
            };
            cases += 1;
            assert_eq!(p.nodes[0], s);
            assert_eq!(*p.nodes.last().unwrap(), t);
            assert!(p.nodes[1..].iter().all(|&u| free.is_free(u)));
            // The warning says how much the start's own image overlaps (brute force).
            assert_eq!(
                p.notes,
                vec![PlanNote::StartOverlaps {
                    node: Some(s),
                    overlap_px: vec![brute_overlap(w.masks.get(s, 0), &wall)],
                }]
            );
            // The link leaves the start without sweeping through obstacle pixels other than
            // those within the slack of the start's own image (exact swept disc).
            let link = swept(w.pos[s as usize], w.pos[p.nodes[1] as usize]);
            let reduced = wall.difference(&brute_grow(w.masks.get(s, 0), r));
            assert_eq!(
                brute_overlap(&link, &reduced),
                0,
                "link {s}->{}",
                p.nodes[1]
            );
            // The rest is a shortest path on the free roadmap with safe edges.
            let rest: f32 = p.nodes[1..]
                .windows(2)
                .map(|e| w.graph.edge_weight(e[0], e[1]).unwrap())
                .sum();
            for e in p.nodes[1..].windows(2) {
                assert!(lp.edge_is_safe(e[0], e[1], &obstacle));
            }
            let oracle = w.graph.shortest_path(p.nodes[1], t, Some(&free)).unwrap();
            assert!(rest >= oracle.length, "{rest} < {}", oracle.length);
            // The link's offset is the start's graph distance to the linked node.
            let offset = w.graph.shortest_path(s, p.nodes[1], None).unwrap().length;
            assert!(p.length >= rest + offset - 1e-3);
        }
    }
    assert!(
        cases >= 10,
        "only {cases} blocked starts planned (slack {slack:?})"
    );
}

#[test]
fn a_rejected_goal_offers_the_nearest_free_node_and_nearest_free_goal_plans_to_it() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let w = world(&mut rng, 300, 8);
    let wall = rect(20, 14, 36, 30);
    let obstacle = ObstacleMasks::new(vec![wall.clone()]);
    let free = free_space(&w.masks, std::slice::from_ref(&obstacle)).unwrap();
    let (params, poses) = xy_poses(&w.pos);
    let start = (0..300u32).find(|&u| free.is_free(u)).unwrap();
    let blocked: Vec<NodeId> = (0..300).filter(|&u| !free.is_free(u)).collect();
    assert!(blocked.len() >= 5);
    for with_poses in [false, true] {
        let mut planner = Planner::new(&w.graph).with_node_masks(&w.masks).unwrap();
        if with_poses {
            planner = planner.with_poses(&params, &poses);
        }
        planner.set_obstacles(vec![obstacle.clone()]).unwrap();
        for &g in &blocked {
            // Oracle for "nearest": by pose (brute force) with poses, else by graph distance.
            let d_of = |v: NodeId| -> f64 {
                if with_poses {
                    pose_distance(
                        &params,
                        &poses[2 * g as usize..][..2],
                        &poses[2 * v as usize..][..2],
                    )
                } else {
                    w.graph
                        .shortest_path(g, v, None)
                        .map_or(f64::INFINITY, |p| p.length as f64)
                }
            };
            let best = (0..300u32)
                .filter(|&v| free.is_free(v))
                .map(d_of)
                .fold(f64::INFINITY, f64::min);
            planner.goal_policy = GoalPolicy::Reject;
            let err = planner
                .plan(&Endpoint::Node(start), &Endpoint::Node(g))
                .unwrap_err();
            let PlanError::GoalInCollision {
                node,
                overlap_px,
                nearest_free,
            } = err.clone()
            else {
                panic!("{err}")
            };
            assert_eq!(node, Some(g));
            assert_eq!(overlap_px, vec![brute_overlap(w.masks.get(g, 0), &wall)]);
            let v = nearest_free.expect("a free node is offered");
            assert!(free.is_free(v));
            assert!((d_of(v) - best).abs() < 1e-4, "{} vs {best}", d_of(v));
            let msg = err.to_string();
            assert!(msg.contains(&format!("nearest free node is {v}")), "{msg}");
            assert!(msg.contains("--nearest-free-goal"), "{msg}");
            // NearestFree: the path ends at a free node near the goal (the nearest reachable).
            planner.goal_policy = GoalPolicy::NearestFree;
            if let Ok(p) = planner.plan(&Endpoint::Node(start), &Endpoint::Node(g)) {
                let end = *p.nodes.last().unwrap();
                assert!(free.is_free(end));
                assert!(p.notes.contains(&PlanNote::GoalReplaced {
                    requested: Some(g),
                    overlap_px: vec![brute_overlap(w.masks.get(g, 0), &wall)],
                    goal: end,
                }));
                let oracle = w.graph.shortest_path(start, end, Some(&free)).unwrap();
                assert_eq!(p.length, oracle.length);
                // When the nearest free node is reachable, it is the one planned to.
                if w.graph.shortest_path(start, v, Some(&free)).is_some() {
                    assert_eq!(end, v);
                }
            }
        }
    }
}

#[test]
fn a_start_that_cannot_be_linked_says_how_many_free_nodes_were_tried() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let w = world(&mut rng, 300, 8);
    let lp = SweptDisc { pos: w.pos.clone() };
    let (params, poses) = xy_poses(&w.pos);
    // A start inside a solid 20 x 20 block: what is left of it once the start's own pixels
    // (and the slack) are taken out still rings the start, so no link leaves it.
    let s = (0..300u32)
        .find(|&u| {
            let (x, y) = w.pos[u as usize];
            (12.0..W as f32 - 12.0).contains(&x) && (12.0..H as f32 - 12.0).contains(&y)
        })
        .unwrap();
    let (x, y) = w.pos[s as usize];
    let (x, y) = (x as u32, y as u32);
    let obstacle = ObstacleMasks::new(vec![rect(x - 10, y - 10, x + 10, y + 10)]);
    let free = free_space(&w.masks, std::slice::from_ref(&obstacle)).unwrap();
    assert!(!free.is_free(s));
    let mut planner = Planner::new(&w.graph)
        .with_node_masks(&w.masks)
        .unwrap()
        .with_local_planner(&lp)
        .with_poses(&params, &poses)
        .with_motion_weights(true);
    planner.set_obstacles(vec![obstacle]).unwrap();
    let t = (0..300u32).find(|&u| free.is_free(u)).unwrap();
    let got = planner.plan(&Endpoint::Node(s), &Endpoint::Node(t));
    let Err(PlanError::NotConnected { which, tried }) = got else {
        panic!("{got:?}");
    };
    assert_eq!(which, "start");
    // Its 10 nearest free nodes by graph distance, then its 16 nearest free nodes by pose
    // (brute force: 16 distinct ones), each counted once.
    let mut by_pose: Vec<(f64, NodeId)> = (0..300u32)
        .filter(|&u| free.is_free(u))
        .map(|u| {
            (
                pose_distance(
                    &params,
                    &poses[2 * s as usize..][..2],
                    &poses[2 * u as usize..][..2],
                ),
                u,
            )
        })
        .collect();
    by_pose.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(by_pose.len() >= 16);
    assert!((16..=26).contains(&tried), "{tried} tried");
    let text = PlanError::NotConnected { which, tried }.to_string();
    assert!(text.starts_with("the start could not be linked"), "{text}");
    assert!(
        text.contains(&format!("{tried} nearest free nodes")),
        "{text}"
    );
}
