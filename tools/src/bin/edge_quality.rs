//! Bench binary: the bad-edge rate, degree and long-edge share of roadmap edge rules on a
//! generated robot set, against its ground truth (`docs/knn.md`, "Edge rules").
//!
//! ```text
//! edge_quality --set /tmp/arm3_2k [--k 10] [--metrics pixels,pose] [--images-only]
//! ```
//!
//! For each metric the k-NN lists are built once; each edge rule (union, mutual, degree cap
//! 2k, prune 3x, mutual + prune) selects edges from them. Per obstacle scene of the set's
//! `world.ron`, an edge between two nodes free by the geometric test is *bad* when the gold
//! standard (joints interpolated at 1 degree, the short way round only for fully rotating
//! joints) collides. Prints one table row per metric and rule, pooled over the scenes.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Parser;
use rayon::prelude::*;
use visual_roadmap::bake::{NoProgress, build_metric};
use visual_roadmap::graph::Graph;
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::knn::{self, EdgeOptions, EdgeRule};
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap_worlds::robots::truth::{CheckMode, TruthSet};

/// Edge rules measured on a generated robot set against its ground truth.
#[derive(Parser)]
struct Args {
    /// A set written by `roadmap generate robot`.
    #[arg(long)]
    set: PathBuf,
    /// Neighbours per node.
    #[arg(long, default_value_t = 10)]
    k: usize,
    /// Metrics, comma-separated (`pixels`, `pose`, ...).
    #[arg(long, value_delimiter = ',', default_value = "pixels,pose")]
    metrics: Vec<String>,
    /// Random free start/goal pairs planned per metric, rule and weighting (first scene).
    #[arg(long, default_value_t = 300)]
    pairs: usize,
}

/// Plans `pairs` seeded random free pairs of scene 0 on `edges` (weights replaced by the
/// motion length when `motion`); returns (found share, valid share of found, median joint
/// length / straight joint distance).
#[allow(clippy::too_many_arguments)]
fn plan_pairs(
    n: usize,
    edges: &[(u32, u32, f32)],
    motion: bool,
    params: &[visual_roadmap::imageset::PoseParam],
    poses: &[&[f64]],
    free: &[bool],
    truth: &TruthSet,
    pairs: usize,
) -> (f64, f64, f64) {
    use visual_roadmap::imageset::pose::pose_distance;
    let e: Vec<_> = edges
        .iter()
        .map(|&(u, v, w)| {
            let w = if motion {
                pose_distance(params, poses[u as usize], poses[v as usize]) as f32
            } else {
                w
            };
            (u, v, w)
        })
        .collect();
    let g = Graph::from_edges(n, &e).expect("valid edges");
    let mask = visual_roadmap::graph::NodeMask::from_flags(free.to_vec());
    let free_ids: Vec<u32> = (0..n as u32).filter(|&u| free[u as usize]).collect();
    let mut state: u64 = 0x9E3779B97F4A7C15;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) as usize
    };
    let qs: Vec<(u32, u32)> = (0..pairs)
        .map(|_| {
            let a = free_ids[next() % free_ids.len()];
            let mut b = free_ids[next() % free_ids.len()];
            if b == a {
                b = free_ids[(next() + 1) % free_ids.len()];
            }
            (a, b)
        })
        .collect();
    let res: Vec<Option<(bool, f64)>> = qs
        .par_iter()
        .map(|&(a, b)| {
            let p = g.shortest_path(a, b, Some(&mask))?;
            let mut len = 0.0;
            let mut valid = true;
            for w in p.nodes.windows(2) {
                let (x, y) = (poses[w[0] as usize], poses[w[1] as usize]);
                len += pose_distance(params, x, y);
                valid &= truth
                    .edge_check(x, y, 0, CheckMode::Geometric)
                    .first_collision
                    .is_none();
            }
            let direct = pose_distance(params, poses[a as usize], poses[b as usize]);
            Some((valid, if direct > 0.0 { len / direct } else { 1.0 }))
        })
        .collect();
    let found: Vec<(bool, f64)> = res.into_iter().flatten().collect();
    let mut ratios: Vec<f64> = found.iter().map(|f| f.1).collect();
    ratios.sort_by(f64::total_cmp);
    let median = if ratios.is_empty() {
        f64::NAN
    } else {
        ratios[ratios.len() / 2]
    };
    (
        found.len() as f64 / pairs as f64,
        found.iter().filter(|f| f.0).count() as f64 / found.len().max(1) as f64,
        median,
    )
}

fn rules(k: usize) -> Vec<(&'static str, EdgeOptions)> {
    let base = EdgeOptions::default();
    vec![
        ("union", base),
        (
            "mutual",
            EdgeOptions {
                rule: EdgeRule::Mutual,
                ..base
            },
        ),
        (
            "union, degree cap 2k",
            EdgeOptions {
                degree_cap: Some(2 * k),
                ..base
            },
        ),
        (
            "union, prune 3x",
            EdgeOptions {
                prune_factor: Some(3.0),
                ..base
            },
        ),
        (
            "union, prune 2x",
            EdgeOptions {
                prune_factor: Some(2.0),
                ..base
            },
        ),
        (
            "mutual, reconnected",
            EdgeOptions {
                rule: EdgeRule::Mutual,
                reconnect: true,
                ..base
            },
        ),
        (
            "mutual, prune 2x",
            EdgeOptions {
                rule: EdgeRule::Mutual,
                prune_factor: Some(2.0),
                ..base
            },
        ),
    ]
}

fn main() -> Result<()> {
    let args = Args::parse();
    let set = ImageSet::open(&args.set)?;
    let truth = TruthSet::open(&args.set).with_context(|| format!("{}", args.set.display()))?;
    let world = truth.world();
    let poses: Vec<&[f64]> = set
        .names()
        .iter()
        .map(|n| truth.pose(n))
        .collect::<Result<_, _>>()?;
    let scenes = world.scenes.len();
    // free[s][u]
    let free: Vec<Vec<bool>> = (0..scenes)
        .map(|s| {
            poses
                .par_iter()
                .map(|q| !truth.collides(q, s, CheckMode::Geometric))
                .collect()
        })
        .collect();
    println!(
        "set {} ({} nodes, {} scenes: {}), k = {}",
        args.set.display(),
        set.len(),
        scenes,
        world
            .scenes
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        args.k
    );
    let params = set
        .poses()
        .context("the set has no poses.csv")?
        .params()
        .to_vec();
    let mut path_rows = Vec::new();
    println!(
        "| metric | edge rule | edges | max degree | components | edges > 90 deg (%) | bad edges (%) | free-free edges |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for m in &args.metrics {
        let spec = MetricSpec::parse(m, &PixelSpec::default(), 0)?;
        let built = build_metric(&set, &spec, None, &NoProgress)?;
        let metric = built.metric()?;
        let lists = knn::exact(metric.as_ref(), args.k, &|_| {})?;
        for (name, opts) in rules(args.k) {
            let edges = knn::select_edges(&lists, &opts);
            if name == "union" || name == "mutual, reconnected" {
                for (wname, motion) in [("image", false), ("motion", true)] {
                    let (f, v, r) = plan_pairs(
                        set.len(),
                        &edges,
                        motion,
                        &params,
                        &poses,
                        &free[0],
                        &truth,
                        args.pairs,
                    );
                    path_rows.push(format!(
                        "| {m} | {name} | {wname} | {f:.3} | {v:.3} | {r:.2} |"
                    ));
                }
            }
            let graph = Graph::from_edges(set.len(), &edges)?;
            let comps = graph.components(None);
            let long = edges
                .iter()
                .filter(|&&(u, v, _)| {
                    world
                        .joints
                        .iter()
                        .zip(poses[u as usize].iter().zip(poses[v as usize]))
                        .any(|(j, (&a, &b))| {
                            let d = if j.wraps {
                                let d = (b - a).rem_euclid(360.0);
                                if d > 180.0 { 360.0 - d } else { d }
                            } else {
                                (b - a).abs()
                            };
                            j.name.ends_with("_deg") && d > 90.0
                        })
                })
                .count();
            let (mut ff, mut bad) = (0usize, 0usize);
            for (s, fr) in free.iter().enumerate() {
                let cand: Vec<_> = edges
                    .iter()
                    .filter(|&&(u, v, _)| fr[u as usize] && fr[v as usize])
                    .collect();
                ff += cand.len();
                bad += cand
                    .par_iter()
                    .filter(|&&&(u, v, _)| {
                        truth
                            .edge_check(
                                poses[u as usize],
                                poses[v as usize],
                                s,
                                CheckMode::Geometric,
                            )
                            .first_collision
                            .is_some()
                    })
                    .count();
            }
            println!(
                "| {m} | {name} | {} | {} | {} | {:.2} | {:.2} | {ff} |",
                edges.len(),
                graph.degree_range().1,
                comps.count(),
                100.0 * long as f64 / edges.len().max(1) as f64,
                100.0 * bad as f64 / ff.max(1) as f64,
            );
        }
    }
    println!(
        "\nscene {}: {} random free pairs per row (joint length: theta-G along the path / theta-G start to goal)",
        world.scenes[0].name, args.pairs
    );
    println!(
        "| metric | edge rule | weights | found | valid / found | median joint length / straight |"
    );
    println!("|---|---|---|---|---|---|");
    for r in path_rows {
        println!("{r}");
    }
    Ok(())
}
