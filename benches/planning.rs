//! Path-query benchmarks on a 20,000-node k = 10 roadmap of a 3-joint arm (joint-angle
//! k-NN, a torus) with an obstacle region removed (bar: under 5 ms per query): the core's
//! `Graph::shortest_path`, our Dijkstra with early exit and reused buffers, and bidirectional
//! Dijkstra; and full in-process queries on a 5,000-node roadmap with node masks, an obstacle
//! and LTS edge checks (bar: under 5 ms per query; docs/planning.md, "Many queries").
//!
//! `cargo bench --bench planning`

mod support;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::f32::consts::TAU;
use visual_roadmap::collision::{NodeMasks, ObstacleMasks, RleMask};
use visual_roadmap::graph::{Graph, NodeId, NodeMask};
use visual_roadmap::imageset::PoseParam;
use visual_roadmap::local_planner::Lts;
use visual_roadmap::planning::{Endpoint, Planner, Strategy};

const N: usize = 20_000;
const K: usize = 10;

fn torus(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let d = (x - y).abs() % TAU;
            d.min(TAU - d)
        })
        .sum()
}

/// Joint-space k-NN graph (torus metric) of `n` random 3-joint poses.
fn knn_graph(q: &[[f32; 3]]) -> Graph {
    let n = q.len();
    let edges: Vec<(NodeId, NodeId, f32)> = (0..n)
        .into_par_iter()
        .flat_map_iter(|i| {
            let mut d: Vec<(f32, usize)> = (0..n)
                .filter(|&j| j != i)
                .map(|j| (torus(&q[i], &q[j]), j))
                .collect();
            d.select_nth_unstable_by(K, |a, b| a.0.total_cmp(&b.0));
            d.truncate(K);
            d.into_iter()
                .map(move |(w, j)| (i as NodeId, j as NodeId, w))
                .collect::<Vec<_>>()
        })
        .collect();
    Graph::from_edges(n, &edges).unwrap()
}

const SIDE: u32 = 64;

/// A top view of a planar 3-link arm at joint angles `q` (links 12, 10, 8 px from the
/// centre, 3 px thick) as run-length rows.
fn arm_mask(q: &[f32; 3]) -> RleMask {
    let mut on = vec![false; (SIDE * SIDE) as usize];
    let (mut x, mut y, mut a) = (32.0f32, 32.0f32, 0.0f32);
    for (len, dq) in [12.0f32, 10.0, 8.0].iter().zip(q) {
        a += dq;
        let steps = (len * 2.0) as usize;
        for s in 0..=steps {
            let t = s as f32 / steps as f32;
            let (px, py) = (x + t * len * a.cos(), y + t * len * a.sin());
            for oy in -1..=1 {
                for ox in -1..=1 {
                    let (ix, iy) = ((px + ox as f32) as i32, (py + oy as f32) as i32);
                    if (0..SIDE as i32).contains(&ix) && (0..SIDE as i32).contains(&iy) {
                        on[(iy as u32 * SIDE + ix as u32) as usize] = true;
                    }
                }
            }
        }
        x += len * a.cos();
        y += len * a.sin();
    }
    let mut runs = Vec::new();
    let mut i = 0u32;
    while i < SIDE * SIDE {
        if on[i as usize] {
            let start = i;
            while i < SIDE * SIDE && on[i as usize] && (i == start || !i.is_multiple_of(SIDE)) {
                i += 1;
            }
            runs.push((start, i));
        } else {
            i += 1;
        }
    }
    RleMask::from_runs(SIDE, SIDE, runs).unwrap()
}

/// A box obstacle in the arm's view.
fn box_mask(x0: u32, x1: u32, y0: u32, y1: u32) -> RleMask {
    RleMask::from_runs(
        SIDE,
        SIDE,
        (y0..y1).map(|y| (y * SIDE + x0, y * SIDE + x1)).collect(),
    )
    .unwrap()
}

/// Full queries on a 5,000-node roadmap: node masks, an obstacle, LTS edge checks.
fn queries_5000(c: &mut Criterion) {
    let n = 5000;
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let q: Vec<[f32; 3]> = (0..n)
        .map(|_| std::array::from_fn(|_| rng.random_range(0.0..TAU)))
        .collect();
    let graph = std::sync::Arc::new(knn_graph(&q));
    let masks = std::sync::Arc::new(
        NodeMasks::new(
            vec![(SIDE, SIDE)],
            q.iter().map(|p| vec![arm_mask(p)]).collect(),
        )
        .unwrap(),
    );
    // The poses as a roadmap with `poses.csv` has them (radians, as `_rad` columns: the
    // roadmap's joint-space LTS and motion weights read the same values).
    let params: Vec<PoseParam> = ["q0_rad", "q1_rad", "q2_rad"]
        .iter()
        .map(|name| PoseParam::from_name(name))
        .collect();
    let poses: Vec<f64> = q.iter().flat_map(|p| p.map(f64::from)).collect();
    let obstacle = ObstacleMasks::new(vec![box_mask(46, 54, 18, 46)]);
    bench_queries(
        c,
        "query_5000_obstacle_lts",
        &graph,
        &masks,
        &obstacle,
        None,
        &mut rng,
    );
    bench_queries(
        c,
        "query_5000_obstacle_joint_lts",
        &graph,
        &masks,
        &obstacle,
        Some((&params, &poses)),
        &mut rng,
    );
}

/// Queries on `graph` with LTS edge checks: the thesis's supports (`joints` `None`) or
/// supports restricted to each edge's joint-space ellipse with joint-space motion weights
/// and shortcuts (the defaults of a roadmap baked with poses).
fn bench_queries(
    c: &mut Criterion,
    name: &str,
    graph: &std::sync::Arc<Graph>,
    masks: &std::sync::Arc<NodeMasks>,
    obstacle: &ObstacleMasks,
    joints: Option<(&[PoseParam], &[f64])>,
    rng: &mut ChaCha8Rng,
) {
    let n = graph.node_count();
    let mut lts = Lts::new(graph.clone(), masks.clone()).unwrap();
    if let Some((params, poses)) = joints {
        lts = lts.with_poses(params, poses).unwrap();
    }
    let mut planner = Planner::new(graph)
        .with_node_masks(masks)
        .unwrap()
        .with_local_planner(&lts);
    if let Some((params, poses)) = joints {
        planner = planner.with_poses(params, poses).with_motion_weights(true);
    }
    planner.set_obstacles(vec![obstacle.clone()]).unwrap();
    let free = planner.free().clone();
    let pairs = support::free_pairs(rng, n, &free, 64);
    let found = pairs
        .iter()
        .filter(|&&(s, t)| planner.plan(&Endpoint::Node(s), &Endpoint::Node(t)).is_ok())
        .count();
    eprintln!(
        "{name}: {} of {n} nodes free, {found} of {} pairs found, {} edges",
        free.free_count(),
        pairs.len(),
        graph.edge_count()
    );
    let mut g = c.benchmark_group(name);
    let mut k = 0;
    g.bench_function("plan_warm_edge_cache", |b| {
        b.iter(|| {
            k = (k + 1) % pairs.len();
            planner
                .plan(&Endpoint::Node(pairs[k].0), &Endpoint::Node(pairs[k].1))
                .map(|p| p.length)
        })
    });
    g.bench_function("set_obstacles_then_plan_cold", |b| {
        b.iter(|| {
            k = (k + 1) % pairs.len();
            planner.set_obstacles(vec![obstacle.clone()]).unwrap();
            planner
                .plan(&Endpoint::Node(pairs[k].0), &Endpoint::Node(pairs[k].1))
                .map(|p| p.length)
        })
    });
    g.finish();
}

fn roadmap() -> (Graph, NodeMask) {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let q: Vec<[f32; 3]> = (0..N)
        .map(|_| std::array::from_fn(|_| rng.random_range(0.0..TAU)))
        .collect();
    let edges: Vec<(NodeId, NodeId, f32)> = (0..N)
        .into_par_iter()
        .flat_map_iter(|i| {
            let mut d: Vec<(f32, usize)> = (0..N)
                .filter(|&j| j != i)
                .map(|j| (torus(&q[i], &q[j]), j))
                .collect();
            d.select_nth_unstable_by(K, |a, b| a.0.total_cmp(&b.0));
            d.truncate(K);
            d.into_iter()
                .map(move |(w, j)| (i as NodeId, j as NodeId, w))
                .collect::<Vec<_>>()
        })
        .collect();
    let graph = Graph::from_edges(N, &edges).unwrap();
    // An obstacle region in C-space: a slab over joint 0 with a passage in joint 1.
    let free = NodeMask::from_flags(
        q.iter()
            .map(|p| !((1.0..1.6).contains(&p[0]) && p[1] < 5.0))
            .collect(),
    );
    (graph, free)
}

fn benches(c: &mut Criterion) {
    let (graph, free) = roadmap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let pairs = support::free_pairs(&mut rng, N, &free, 64);
    let mut g = c.benchmark_group("path_query_20000");
    let mut k = 0;
    g.bench_function("graph_shortest_path", |b| {
        b.iter(|| {
            k = (k + 1) % pairs.len();
            graph
                .shortest_path(pairs[k].0, pairs[k].1, Some(&free))
                .map(|p| p.length)
        })
    });
    for (name, strategy) in [
        ("dijkstra_early_exit", Strategy::Dijkstra),
        ("bidirectional", Strategy::Bidirectional),
    ] {
        let mut planner = Planner::new(&graph);
        planner.set_free_mask(free.clone(), Vec::new());
        planner.strategy = strategy;
        let mut settled = 0;
        for &(s, t) in &pairs {
            planner
                .plan(&Endpoint::Node(s), &Endpoint::Node(t))
                .unwrap();
            settled += planner.last_settled();
        }
        eprintln!(
            "{name}: {:.0} nodes settled per query on average",
            settled as f64 / pairs.len() as f64
        );
        g.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % pairs.len();
                planner
                    .plan(&Endpoint::Node(pairs[k].0), &Endpoint::Node(pairs[k].1))
                    .map(|p| p.length)
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = planning;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = benches, queries_5000
}
criterion_main!(planning);
