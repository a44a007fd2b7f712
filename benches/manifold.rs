//! Isomap speed per stage (graph, geodesics, eigensolve, residual) and landmark accuracy:
//! the bundled office roadmap (exact, 4,500 nodes), a 5,000-node k = 10 graph of 2-joint
//! poses (joints -135..135 degrees, not wrapping: dof 2), and 20,000 such poses in landmark
//! mode (1,000 landmarks drawn uniformly, seeded) against exact Isomap on its first 5,000
//! poses. Prints a table (no criterion: single runs of seconds).
//!
//! `cargo bench -p visual_roadmap --bench manifold`

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;
use visual_roadmap::graph::Graph;
use visual_roadmap::imageset::PoseParam;
use visual_roadmap::knn::pose_index::PoseIndex;
use visual_roadmap::manifold::{self, Isomap, IsomapParams, Landmarks};
use visual_roadmap::roadmap::Roadmap;

fn poses_graph(n: usize, seed: u64) -> (Graph, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let params: Vec<PoseParam> = ["q1", "q2"]
        .iter()
        .map(|n| PoseParam::from_name(n))
        .collect();
    let poses: Vec<f64> = (0..n * 2)
        .map(|_| rng.random_range(-135.0..135.0))
        .collect();
    let t = Instant::now();
    let index = PoseIndex::with_default_wrap(&params, &poses).unwrap();
    let g = index.knn_lists(10).unwrap().to_graph();
    (g, t.elapsed().as_secs_f64())
}

fn row(name: &str, graph_s: f64, iso: &Isomap) {
    let t = &iso.times;
    let rv: Vec<String> = iso
        .residual_variance
        .iter()
        .map(|v| format!("{v:.4}"))
        .collect();
    println!(
        "| {name} | {} | {graph_s:.2} | {:.2} | {:.2} | {:.2} | {} | [{}] |",
        iso.len(),
        t.geodesics.as_secs_f64(),
        t.eigensolve.as_secs_f64(),
        t.residual.as_secs_f64(),
        iso.dof,
        rv.join(", ")
    );
}

/// Dijkstra with a binary heap and lazy deletion (the geodesic stage's former frontier),
/// from every source in parallel: the baseline of the indexed 4-ary heap.
fn binary_heap_all_pairs(g: &Graph) -> Vec<f32> {
    use rayon::prelude::*;
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = g.node_count();
    let mut data = vec![0f32; n * n];
    data.par_chunks_mut(n)
        .enumerate()
        .for_each_init(BinaryHeap::new, |heap, (s, dist)| {
            dist.fill(f32::INFINITY);
            heap.clear();
            dist[s] = 0.0;
            heap.push(Reverse(s as u64));
            while let Some(Reverse(k)) = heap.pop() {
                let d = f32::from_bits((k >> 32) as u32);
                let u = k as u32;
                if d > dist[u as usize] {
                    continue;
                }
                for (v, w) in g.neighbors(u) {
                    let nd = d + w;
                    if nd < dist[v as usize] {
                        dist[v as usize] = nd;
                        heap.push(Reverse(((nd.to_bits() as u64) << 32) | v as u64));
                    }
                }
            }
        });
    data
}

/// CPU seconds of this process so far (user + system, from /proc/self/stat; 0 elsewhere).
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    let f: Vec<&str> = s
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

/// `MANIFOLD_SOLVER=<roadmap>`: the geodesics of that roadmap with the binary heap and
/// with the indexed 4-ary heap (wall and CPU seconds, distances compared), the pruned
/// rounds of `all_pairs` from several first-round sizes, then the
/// eigensolve under several tolerances: operator products, time, eigenvalues and residual
/// variances against the former setting (absolute tolerance 1e-10).
fn solver_sweep(path: &str) {
    use visual_roadmap::manifold::geodesic;
    use visual_roadmap::manifold::mds::{self, SolverParams};
    use visual_roadmap::manifold::residual;
    let r = Roadmap::load(path).unwrap();
    let g = r.graph();
    let (t, c) = (Instant::now(), cpu_seconds());
    let old = binary_heap_all_pairs(g);
    println!(
        "binary heap Dijkstra, all sources: {:.2} s wall, {:.2} s CPU",
        t.elapsed().as_secs_f64(),
        cpu_seconds() - c
    );
    let (t, c) = (Instant::now(), cpu_seconds());
    let d = geodesic::all_pairs_with(g, usize::MAX);
    println!(
        "one plain Dijkstra per source (4-ary heap + symmetrise): {:.2} s wall, {:.2} s CPU; {} nodes",
        t.elapsed().as_secs_f64(),
        cpu_seconds() - c,
        d.rows
    );
    let n = d.rows;
    let same = (0..n).all(|i| {
        (0..n).all(|j| d.get(i, j).to_bits() == old[i * n + j].min(old[j * n + i]).to_bits())
    });
    println!("distances bit-identical to the binary heap's (symmetrised): {same}");
    for first in [1usize, 8, geodesic::FIRST_ROUND, 128, 512] {
        let (t, c) = (Instant::now(), cpu_seconds());
        let dc = geodesic::all_pairs_with(g, first);
        let (secs, cpu) = (t.elapsed().as_secs_f64(), cpu_seconds() - c);
        let worst = dc
            .data
            .iter()
            .zip(&d.data)
            .map(|(a, b)| if a == b { 0.0 } else { ((a - b) / b).abs() })
            .fold(0f32, f32::max);
        println!(
            "pruned rounds from {first} sources: {secs:.2} s wall, {cpu:.2} s CPU, max relative difference to plain Dijkstra {worst:.1e}"
        );
    }
    drop(old);
    let dims = 6;
    let rho = mds::spectral_bound(&d);
    let mut settings = vec![(
        "absolute 1e-10".to_string(),
        SolverParams {
            tolerance: 1e-10 / rho,
            ..SolverParams::default()
        },
    )];
    for tol in [1e-8, 1e-10, 1e-12] {
        settings.push((
            format!("relative {tol:e}"),
            SolverParams {
                tolerance: tol,
                ..SolverParams::default()
            },
        ));
    }
    let mut base: Option<(Vec<f64>, Vec<f64>)> = None;
    for (name, sp) in settings {
        let (t, c) = (Instant::now(), cpu_seconds());
        let e = match mds::top_eigenpairs_with(&d, dims, &sp) {
            Ok(e) => e,
            Err(err) => {
                println!("| {name} | failed: {err} |");
                continue;
            }
        };
        let (secs, cpu) = (t.elapsed().as_secs_f64(), cpu_seconds() - c);
        let y = mds::coordinates(&e, dims);
        let (t, c) = (Instant::now(), cpu_seconds());
        let rv = residual::exact(&d, &y, dims);
        let (rsecs, rcpu) = (t.elapsed().as_secs_f64(), cpu_seconds() - c);
        let (dl, dr) = match &base {
            None => (0.0, 0.0),
            Some((l, v)) => (
                e.values
                    .iter()
                    .zip(l)
                    .map(|(a, b)| ((a - b) / b).abs())
                    .fold(0f64, f64::max),
                rv.iter()
                    .zip(v)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0f64, f64::max),
            ),
        };
        println!(
            "| {name} | {} products | eigensolve {secs:.3} s ({cpu:.2} s CPU) | residual {rsecs:.3} s ({rcpu:.2} s CPU) | eigenvalues {dl:.1e} | rv {dr:.1e} | {:?} |",
            e.products,
            rv.iter().map(|v| format!("{v:.6}")).collect::<Vec<_>>()
        );
        if base.is_none() {
            base = Some((e.values.clone(), rv));
        }
    }
}

/// `MANIFOLD_STAGES=<roadmap>`: the exact stages of that roadmap (geodesics, eigensolve,
/// residual) `MANIFOLD_REPEAT` times (default 5), the fastest wall and CPU seconds of each:
/// the figures least disturbed by other work on a shared machine.
fn stages(path: &str) {
    use visual_roadmap::manifold::geodesic;
    use visual_roadmap::manifold::mds;
    use visual_roadmap::manifold::residual;
    let repeat: usize = std::env::var("MANIFOLD_REPEAT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5);
    let r = Roadmap::load(path).unwrap();
    let g = r.graph();
    let dims = 6;
    let mut best = [(f64::INFINITY, f64::INFINITY); 3];
    let mut keep = |i: usize, t: Instant, c: f64| {
        let (w, p) = (t.elapsed().as_secs_f64(), cpu_seconds() - c);
        best[i] = (best[i].0.min(w), best[i].1.min(p));
    };
    let mut products = 0;
    let mut rv = Vec::new();
    for _ in 0..repeat {
        let (t, c) = (Instant::now(), cpu_seconds());
        let d = geodesic::all_pairs(g);
        keep(0, t, c);
        let (t, c) = (Instant::now(), cpu_seconds());
        let e = mds::top_eigenpairs(&d, dims).unwrap();
        let y = mds::coordinates(&e, dims);
        keep(1, t, c);
        products = e.products;
        let (t, c) = (Instant::now(), cpu_seconds());
        rv = residual::exact(&d, &y, dims);
        keep(2, t, c);
    }
    for (name, (w, c)) in ["geodesics", "eigensolve", "residual"].iter().zip(best) {
        println!("{name}: {w:.3} s wall, {c:.2} s CPU (fastest of {repeat})");
    }
    println!("{} nodes, {products} products, rv {rv:?}", g.node_count());
}

fn main() {
    if let Ok(path) = std::env::var("MANIFOLD_STAGES") {
        stages(&path);
        return;
    }
    if let Ok(path) = std::env::var("MANIFOLD_SOLVER") {
        solver_sweep(&path);
        return;
    }
    println!(
        "| set | nodes | graph s | geodesics s | eigensolve s | residual s | dof | residual variance |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/office/office.roadmap.ron"
    );
    let t = Instant::now();
    let office = Roadmap::load(path).unwrap();
    let load = t.elapsed().as_secs_f64();
    let p = IsomapParams::default();
    row(
        "office (load)",
        load,
        &manifold::isomap_roadmap(&office, &p).unwrap(),
    );
    let (g5, s5) = poses_graph(5_000, 1);
    let exact = manifold::isomap(&g5, &p).unwrap();
    row("2-joint poses, exact", s5, &exact);
    let (g20, s20) = poses_graph(20_000, 1);
    let lm = manifold::isomap(
        &g20,
        &IsomapParams {
            landmarks: Landmarks::Auto,
            ..p
        },
    )
    .unwrap();
    row("2-joint poses, 1,000 landmarks", s20, &lm);
    let worst = exact
        .residual_variance
        .iter()
        .zip(&lm.residual_variance)
        .map(|(a, b)| (a - b).abs())
        .fold(0f64, f64::max);
    println!(
        "\nlandmark (20,000) vs exact (its first 5,000 poses): max |rv difference| {worst:.4}"
    );
}
