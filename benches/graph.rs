//! Our Dijkstra vs petgraph's on a 20,000-node k = 10 k-NN graph of 3-joint arm poses (the
//! pose metric, a torus), the graph seen by petgraph through the visit traits of
//! `visual_roadmap::graph::petgraph`: single-source to every node, point-to-point with early
//! exit, and single-source over a free-space mask (`NodeFiltered`).
//!
//! `cargo bench -p visual_roadmap --bench graph`

mod support;

use criterion::{Criterion, criterion_group, criterion_main};
use petgraph::algo::dijkstra;
use petgraph::visit::{EdgeRef, NodeFiltered};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Duration;
use visual_roadmap::graph::{Graph, NodeMask};
use visual_roadmap::imageset::PoseParam;
use visual_roadmap::knn::pose_index::PoseIndex;

const N: usize = 20_000;
const K: usize = 10;

/// The k-NN graph of `N` random arm poses and a free-space mask (a slab over joint 1 with a
/// passage in joint 2).
fn roadmap() -> (Graph, NodeMask) {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let params: Vec<PoseParam> = ["q1_deg", "q2_deg", "q3_deg"]
        .iter()
        .map(|n| PoseParam::from_name(n))
        .collect();
    let poses: Vec<f64> = (0..N * 3)
        .map(|_| rng.random_range(-180.0..180.0))
        .collect();
    let index = PoseIndex::with_default_wrap(&params, &poses).unwrap();
    let graph = index.knn_lists(K).unwrap().to_graph();
    let free = NodeMask::from_flags(
        poses
            .chunks_exact(3)
            .map(|p| !((-30.0..30.0).contains(&p[0]) && p[1] < 120.0))
            .collect(),
    );
    (graph, free)
}

fn benches(c: &mut Criterion) {
    let (graph, free) = roadmap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let pairs = support::free_pairs(&mut rng, N, &free, 64);
    let mut g = c.benchmark_group("dijkstra_20000_k10");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(4));
    let mut i = 0;
    let mut next = || {
        i = (i + 1) % pairs.len();
        pairs[i]
    };
    g.bench_function("all_ours", |b| {
        b.iter(|| graph.shortest_paths(next().0, None).distances().len())
    });
    g.bench_function("all_petgraph", |b| {
        b.iter(|| dijkstra(&graph, next().0, None, |e| *e.weight()).len())
    });
    g.bench_function("to_target_ours", |b| {
        b.iter(|| {
            let (s, t) = next();
            graph.shortest_path(s, t, None).map(|p| p.length)
        })
    });
    g.bench_function("to_target_petgraph", |b| {
        b.iter(|| {
            let (s, t) = next();
            dijkstra(&graph, s, Some(t), |e| *e.weight())
                .get(&t)
                .copied()
        })
    });
    g.bench_function("masked_all_ours", |b| {
        b.iter(|| {
            graph
                .shortest_paths(next().0, Some(&free))
                .distances()
                .len()
        })
    });
    let filtered = NodeFiltered(&graph, &free);
    g.bench_function("masked_all_petgraph", |b| {
        b.iter(|| dijkstra(&filtered, next().0, None, |e| *e.weight()).len())
    });
    g.finish();
}

criterion_group!(graph, benches);
criterion_main!(graph);
