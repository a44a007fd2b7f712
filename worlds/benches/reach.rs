//! Where the time of a reach query goes on a body-schema roadmap (thesis ch. 5, "Learning to
//! Reach"; bar: under 5 ms per query on 10,000 nodes, docs/body-schema.md).
//!
//! Setup (not timed as queries): a 10,000-pose body set is generated into a temporary folder
//! (age 1, seed 0, 128 x 128), baked as `roadmap bake <set> --metric "pixels[arm]"
//! --grayscale --downscale 4 --masks off` does, and opened as a [`BodySchema`]. Then 100 hand
//! targets of random free poses (truth) not in the set are reached, each from a random free
//! node, with no scene and with the `window` scene; each query is timed whole and by stage:
//! the target's distances to every hand image, and the search with its lazy edge checks.
//!
//! `cargo bench -p visual_roadmap_worlds --bench reach` (`-- 3000` for another set size).

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use visual_roadmap::collision::{DEFAULT_THRESHOLD, scene::obstacle_mask};
use visual_roadmap::graph::NodeId;
use visual_roadmap::planning::Endpoint;
use visual_roadmap::reach::{BodySchema, ReachOptions};
use visual_roadmap_worlds::body::eval::bake_body;
use visual_roadmap_worlds::body::world::JOINT_LIMITS;
use visual_roadmap_worlds::body::{
    BodyConfig, BodyRenderer, BodySet, BodyView, Palette, generate_body,
};

const TARGETS: usize = 100;

fn stats(name: &str, ms: &mut [f64]) {
    ms.sort_by(f64::total_cmp);
    let mean = ms.iter().sum::<f64>() / ms.len().max(1) as f64;
    let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
    println!(
        "  {name:<34} mean {mean:7.3} ms   median {:7.3} ms   p95 {:7.3} ms   max {:7.3} ms",
        at(0.5),
        at(0.95),
        at(1.0)
    );
}

fn main() {
    // `cargo bench` passes `--bench`; a bare number is the set size.
    let n: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(10_000);
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("body");
    let t = Instant::now();
    generate_body(&BodyConfig {
        count: n,
        age: 1,
        size: 128,
        seed: 0,
        palette: Palette::Standard,
        noise: 0.0,
        out: dir.clone(),
        overwrite: false,
    })
    .expect("generate");
    let gen_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let roadmap = bake_body(&dir, "arm", 10, 4, &tmp.path().join("bake")).expect("bake");
    let bake_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let schema = BodySchema::open(&roadmap, ReachOptions::default()).expect("schema");
    let open_s = t.elapsed().as_secs_f64();
    println!(
        "reach bench: {n} poses, k = 10 (generate {gen_s:.1} s, bake {bake_s:.1} s, open the body schema {open_s:.2} s; {} threads)",
        rayon::current_num_threads()
    );
    let body = BodySet::open(&dir).expect("truth");
    let truth = body.truth();
    let renderer = BodyRenderer::new(body.world());
    let hand = schema.view("hand").expect("hand view");
    for scene in [None, Some("window")] {
        let s = scene.map(|s| body.scene(s).expect("scene"));
        let obstacle = s.map(|s| {
            obstacle_mask(
                &renderer.scenes()[s].image,
                renderer.background(),
                DEFAULT_THRESHOLD,
            )
            .expect("obstacle mask")
        });
        let t = Instant::now();
        let rs = schema.scene(obstacle.as_ref()).expect("scene");
        let scene_ms = t.elapsed().as_secs_f64() * 1e3;
        let mut warm = schema.planner(&rs);
        let free: Vec<NodeId> = (0..roadmap.len() as NodeId)
            .filter(|&u| rs.free.is_free(u))
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (mut whole, mut dist, mut search, mut warm_ms) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut found, mut edges) = (0, 0);
        // Per cold query: (ms, search ms, edges checked, path nodes, rank of the end among
        // the free images nearest the target: > 0 when nearer ones could not be reached).
        let mut per_query: Vec<(f64, f64, usize, usize, usize)> = Vec::new();
        let mut k = 0u64;
        while whole.len() < TARGETS {
            k += 1;
            let q: Vec<f64> = JOINT_LIMITS
                .iter()
                .map(|&(lo, hi)| rng.random_range(lo..hi))
                .collect();
            if truth.collides(&q, s) {
                continue;
            }
            let (img, _) = renderer.render(&q, BodyView::Hand, (1u64 << 40) + k);
            let start = Endpoint::Node(free[rng.random_range(0..free.len())]);
            // Cold, as `roadmap reach` runs it: a fresh planner, no edge checked yet.
            let t0 = Instant::now();
            let (d, floor) = schema.target_distances(&img, hand).expect("distances");
            let t1 = Instant::now();
            let r = schema.planner(&rs).reach_with_distances(&start, &d, floor);
            let t2 = Instant::now();
            dist.push((t1 - t0).as_secs_f64() * 1e3);
            search.push((t2 - t1).as_secs_f64() * 1e3);
            whole.push((t2 - t0).as_secs_f64() * 1e3);
            let rank = |last: NodeId| {
                let dl = d[last as usize];
                (0..d.len())
                    .filter(|&u| rs.free.is_free(u as NodeId) && d[u] < floor)
                    .filter(|&u| d[u] < dl || (d[u] == dl && (u as NodeId) < last))
                    .count()
            };
            match &r {
                Ok(r) => {
                    found += 1;
                    edges += r.edges_checked;
                    per_query.push((
                        (t2 - t0).as_secs_f64() * 1e3,
                        (t2 - t1).as_secs_f64() * 1e3,
                        r.edges_checked,
                        r.path.len(),
                        rank(*r.path.last().expect("a path")),
                    ));
                }
                Err(_) => per_query.push((
                    (t2 - t0).as_secs_f64() * 1e3,
                    (t2 - t1).as_secs_f64() * 1e3,
                    0,
                    0,
                    usize::MAX,
                )),
            }
            // Warm: one planner for all queries, edge checks kept.
            let t = Instant::now();
            let r2 = warm.reach(&start, &img, hand);
            warm_ms.push(t.elapsed().as_secs_f64() * 1e3);
            assert_eq!(
                r.as_ref().ok().map(|r| r.path.last()),
                r2.as_ref().ok().map(|r| r.path.last()),
                "a warm planner ends where a cold one does"
            );
        }
        println!(
            "scene {}: {} free of {} nodes (free space {scene_ms:.2} ms), {found} of {TARGETS} reached, {:.1} edges checked per cold query",
            scene.unwrap_or("none"),
            free.len(),
            roadmap.len(),
            edges as f64 / TARGETS as f64
        );
        stats("query, cold (`roadmap reach`)", &mut whole);
        stats("  target distances (all images)", &mut dist);
        stats("  search and edge checks", &mut search);
        stats("query, warm (edge checks kept)", &mut warm_ms);
        // The slowest 5 %: what their searches did.
        per_query.sort_by(|a, b| b.0.total_cmp(&a.0));
        println!(
            "  slowest {} cold queries (ms whole / search, edges checked, path nodes, end's rank among the nearest free images):",
            TARGETS / 20
        );
        for &(ms, sm, e, nodes, rank) in per_query.iter().take(TARGETS / 20) {
            if rank == usize::MAX {
                println!("    {ms:7.2} / {sm:7.2} ms: not reached");
            } else {
                println!(
                    "    {ms:7.2} / {sm:7.2} ms: {e} edges checked, {nodes} nodes, end rank {rank}"
                );
            }
        }
    }
}
