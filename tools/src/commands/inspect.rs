//! `roadmap inspect`: the summary of a baked roadmap.

use crate::commands::bake::{sizes, view_list};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use visual_roadmap::roadmap::{Builder, Roadmap};

/// Print what a baked roadmap holds: nodes, edges, degrees, components, views, poses, bake
/// parameters.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The baked roadmap (`*.roadmap.ron`).
    pub roadmap: PathBuf,
}

/// Runs `roadmap inspect`.
pub fn run(args: &InspectArgs) -> Result<()> {
    let r = Roadmap::load(&args.roadmap)?;
    print!("{}", summary(&r, &args.roadmap.display().to_string()));
    Ok(())
}

/// The summary text (shared with `bake`'s output format).
pub fn summary(r: &Roadmap, label: &str) -> String {
    use std::fmt::Write;
    let g = r.graph();
    let comps = g.components(None);
    let (dmin, dmax) = g.degree_range();
    let b = r.bake_params();
    let mut s = String::new();
    let _ = writeln!(s, "roadmap {label}");
    let _ = writeln!(
        s,
        "  image set    {} (resolved: {})",
        r.image_set_ref(),
        r.image_set_path().display()
    );
    let views = view_list(
        r.views()
            .iter()
            .map(|v| (v.name.as_str(), v.width, v.height)),
    );
    let _ = writeln!(s, "  views        {views}");
    let builder = match &b.builder {
        Builder::Exact => "exact".to_string(),
        Builder::Fast {
            projection_dims,
            candidates,
            seed,
        } => format!(
            "fast (projection {projection_dims} dims, {candidates} candidates, seed {seed})"
        ),
    };
    let _ = writeln!(
        s,
        "  metric       {} (k = {}, {builder})",
        b.metric.describe(),
        b.k
    );
    if !b.metric_scales.is_empty() {
        let _ = writeln!(s, "  term scales  {:?}", b.metric_scales);
    }
    let _ = writeln!(s, "  nodes        {}", r.len());
    let _ = writeln!(
        s,
        "  edges        {} (degree {dmin}..{dmax}, mean {:.1})",
        g.edge_count(),
        2.0 * g.edge_count() as f64 / r.len() as f64
    );
    let weights: Vec<f32> = g.edges().map(|e| e.2).collect();
    if !weights.is_empty() {
        let (lo, hi) = weights
            .iter()
            .fold((f32::INFINITY, 0.0f32), |(lo, hi), &w| {
                (lo.min(w), hi.max(w))
            });
        let mean = weights.iter().map(|&w| w as f64).sum::<f64>() / weights.len() as f64;
        let _ = writeln!(s, "  edge weight  {lo:.4} .. {hi:.4} (mean {mean:.4})");
    }
    let _ = writeln!(
        s,
        "  components   {} (sizes {}){}",
        comps.count(),
        sizes(&comps.sizes),
        if comps.is_connected() {
            ""
        } else {
            "  DISCONNECTED"
        }
    );
    if let (Some(m), Some((sources, t))) = (r.masks(), r.mask_info()) {
        let _ = writeln!(
            s,
            "  masks        {} runs over {} views, {:?} (threshold {t})",
            m.run_count(),
            m.view_count(),
            sources
        );
    }
    if let Some(labels) = r.semantics() {
        let _ = writeln!(
            s,
            "  semantics    {} categories (k = {} exemplar votes); P beside the thesis's:",
            labels.categories().len(),
            labels.k()
        );
        for line in labels.probability_table().lines() {
            let _ = writeln!(s, "    {line}");
        }
    }
    if let Some(poses) = r.poses() {
        let p = r.pose_params().len();
        for (c, param) in r.pose_params().iter().enumerate() {
            let col = poses.iter().skip(c).step_by(p);
            let (lo, hi) = col.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
            let _ = writeln!(
                s,
                "  pose {:<8} {lo:.2} .. {hi:.2} ({:?})",
                param.name, param.kind
            );
        }
    }
    s
}
