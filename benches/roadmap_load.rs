//! Where the time of loading a baked roadmap goes: a 5,000-node, 2-view robot roadmap with
//! masks (k = 10, three joints), saved once, then each load step timed on its own (best of
//! several runs). Prints a table; `cargo bench --bench roadmap_load` (docs/roadmap-file.md).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::{Duration, Instant};
use visual_roadmap::collision::{NodeMasks, RleMask};
use visual_roadmap::graph::Graph;
use visual_roadmap::imageset::PoseParam;
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::{BakeParams, Builder, MaskSource, Roadmap, RoadmapFile, ViewInfo};

const N: usize = 5000;
const K: usize = 10;
const SIDE: u32 = 64;

/// A roadmap shaped like a baked 3-joint arm set: random k-NN-like edges, poses, and per
/// view an arm-like blob (one or two runs on each of ~30 rows).
fn sample() -> Roadmap {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut edges = Vec::new();
    for u in 0..N as u32 {
        for _ in 0..K {
            let v = rng.random_range(0..N as u32);
            if v != u {
                edges.push((u.min(v), u.max(v), rng.random_range(100.0f32..5000.0)));
            }
        }
    }
    edges.sort_by_key(|a| (a.0, a.1));
    edges.dedup_by(|a, b| a.0 == b.0 && a.1 == b.1);
    let graph = Graph::from_edges(N, &edges).unwrap();
    let poses: Vec<f64> = (0..N * 3)
        .map(|_| (rng.random_range(-180.0f64..180.0) * 1e4).round() / 1e4)
        .collect();
    let views: Vec<ViewInfo> = ["front", "top"]
        .iter()
        .map(|n| ViewInfo {
            name: n.to_string(),
            width: SIDE,
            height: SIDE,
        })
        .collect();
    let mut r = Roadmap::new(
        "set".into(),
        BakeParams {
            k: K,
            metric: MetricSpec::Pixels(PixelSpec::default()),
            metric_scales: vec![],
            builder: Builder::Exact,
            allow_disconnected: true,
            edges: Default::default(),
            weights: Default::default(),
        },
        views,
        vec![
            PoseParam::from_name("q1_deg"),
            PoseParam::from_name("q2_deg"),
            PoseParam::from_name("q3_deg"),
        ],
        (0..N).map(|i| format!("{i:05}.png")).collect(),
        Some(&poses),
        graph,
    )
    .unwrap();
    let per_node: Vec<Vec<RleMask>> = (0..N)
        .map(|_| {
            (0..2)
                .map(|_| {
                    let top = rng.random_range(0..30u32);
                    let mut runs = Vec::new();
                    for y in top..top + 30 {
                        let x0 = rng.random_range(0..20u32);
                        let len = rng.random_range(1..15u32);
                        runs.push((y * SIDE + x0, y * SIDE + x0 + len));
                        if rng.random_bool(0.3) {
                            runs.push((y * SIDE + 40, y * SIDE + 40 + rng.random_range(1..20u32)));
                        }
                    }
                    RleMask::from_runs(SIDE, SIDE, runs).unwrap()
                })
                .collect()
        })
        .collect();
    let masks = NodeMasks::new(vec![(SIDE, SIDE); 2], per_node).unwrap();
    r.set_masks(masks, vec![MaskSource::Background; 2], 30)
        .unwrap();
    r
}

fn best<T>(runs: usize, mut f: impl FnMut() -> T) -> Duration {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed()
        })
        .min()
        .unwrap()
}

fn main() {
    let dir = std::env::temp_dir().join(format!("roadmap_load_bench.{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("big.roadmap.ron");
    let r = sample();
    r.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let text = std::str::from_utf8(&bytes).unwrap();
    let body = &text[text.find('\n').unwrap() + 1..];
    let file: RoadmapFile = ron::from_str(body).unwrap();
    let mask_b64 = file.masks.as_ref().unwrap().data.clone();
    println!(
        "roadmap: {N} nodes, {} edges, 2 views {SIDE}x{SIDE} with masks; file {:.2} MB ({:.2} MB mask base64)",
        r.graph().edge_count(),
        bytes.len() as f64 / 1e6,
        mask_b64.len() as f64 / 1e6
    );
    let mut bare = r.to_file();
    bare.masks = None;
    let bare = Roadmap::from_file(bare, &path, None).unwrap();
    let no_masks = bare.to_ron_string().unwrap().into_bytes();
    let runs = 15;
    let rows: Vec<(&str, Duration)> = vec![
        (
            "read the file",
            best(runs, || std::fs::read(&path).unwrap()),
        ),
        (
            "UTF-8 check",
            best(runs, || std::str::from_utf8(&bytes).is_ok()),
        ),
        (
            "CRC-32 of the body",
            best(runs, || crc32fast::hash(body.as_bytes())),
        ),
        (
            "RON parse (serde, whole file)",
            best(runs, || ron::from_str::<RoadmapFile>(body).unwrap()),
        ),
        (
            "base64 decode of the masks",
            best(runs, || {
                use base64::Engine;
                base64::engine::general_purpose::STANDARD
                    .decode(mask_b64.as_bytes())
                    .unwrap()
            }),
        ),
        (
            "NodeMasks::from_bytes",
            best(runs, || {
                NodeMasks::from_bytes(&r.masks().unwrap().to_bytes()).unwrap()
            }),
        ),
        (
            "Graph::from_edges",
            best(runs, || Graph::from_edges(N, &r.to_file().edges).unwrap()),
        ),
        (
            "RoadmapFile clone (subtract from the next row)",
            best(runs, || file.clone()),
        ),
        (
            "Roadmap::from_file (validate, masks, graph) + clone",
            best(runs, || {
                Roadmap::from_file(file.clone(), &path, None).unwrap()
            }),
        ),
        (
            "Roadmap::from_bytes (checksum, parse, from_file)",
            best(runs, || Roadmap::from_bytes(&bytes, &path).unwrap()),
        ),
        (
            "the edges' lines alone: split and number parse",
            best(runs, || {
                let es = body.find("  edges: [\n").unwrap();
                let ee = es + body[es..].find("  ],\n").unwrap();
                body[es..ee]
                    .lines()
                    .skip(1)
                    .filter_map(|l| {
                        let inner = l.strip_prefix("    (")?.strip_suffix("),")?;
                        let mut p = inner.split(", ");
                        let u: u32 = p.next()?.parse().ok()?;
                        let v: u32 = p.next()?.parse().ok()?;
                        let w: f32 = p.next()?.parse().ok()?;
                        Some((u, v, w))
                    })
                    .count()
            }),
        ),
        (
            "Roadmap::from_bytes of the same roadmap without masks",
            best(runs, || Roadmap::from_bytes(&no_masks, &path).unwrap()),
        ),
        (
            "Roadmap::load (everything)",
            best(runs, || Roadmap::load(&path).unwrap()),
        ),
    ];
    println!("| step | best of {runs} |");
    println!("|---|---|");
    for (what, d) in rows {
        println!("| {what} | {:.2} ms |", d.as_secs_f64() * 1e3);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
