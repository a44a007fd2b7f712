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
    Ok(())
}
