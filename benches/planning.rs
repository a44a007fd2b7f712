//! Path-query benchmarks on a 20,000-node k = 10 roadmap of a 3-joint arm (joint-angle
//! k-NN, a torus) with an obstacle region removed (bar: under 5 ms per query): the core's
//! `Graph::shortest_path`, our Dijkstra with early exit and reused buffers, and bidirectional
//! Dijkstra.
//!
//! `cargo bench --bench planning`

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::f32::consts::TAU;
use visual_roadmap::graph::{Graph, NodeId, NodeMask};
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
    let pairs: Vec<(NodeId, NodeId)> = (0..64)
        .map(|_| {
            loop {
                let (s, t) = (
                    rng.random_range(0..N as NodeId),
                    rng.random_range(0..N as NodeId),
                );
                if free.is_free(s) && free.is_free(t) {
                    break (s, t);
                }
            }
        })
        .collect();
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
    targets = benches
}
criterion_main!(planning);
