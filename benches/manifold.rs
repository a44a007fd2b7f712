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

fn main() {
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
