//! `roadmap export`: take a baked roadmap to other tools as CSV.

use super::plan::ObstacleShadowsArg;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;
use visual_roadmap::export::{edges_csv, free_csv_with};
use visual_roadmap::io::write_atomic;
use visual_roadmap::roadmap::Roadmap;

/// Export parts of a baked roadmap as CSV files.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The baked roadmap (`*.roadmap.ron`).
    pub roadmap: PathBuf,
    /// Write the edges as `u,v,weight` (u, v = image names), one undirected edge per row.
    #[arg(long)]
    pub edges: Option<PathBuf>,
    /// Write the semantic labels as `image,category,confidence`.
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Write `image,free` (free = not in collision with the obstacles) to this file.
    #[arg(long, requires = "obstacles")]
    pub free: Option<PathBuf>,
    /// Obstacle folders for --free, each holding `obstacle_scene/<view>.png`.
    #[arg(long)]
    pub obstacles: Vec<PathBuf>,
    /// Cast shadows in the obstacle scenes of --free: remove (not obstacle) or keep (obstacle),
    /// as `roadmap plan --obstacle-shadows`.
    #[arg(long, value_enum, default_value = "remove")]
    pub obstacle_shadows: ObstacleShadowsArg,
}

/// Runs `roadmap export`. Every output is checked first (no two the same, none the roadmap
/// or inside an obstacle folder), then every file's contents are computed, and only then
/// are they written (each atomically): a failure leaves every existing file as it was.
pub fn run(args: &ExportArgs) -> Result<()> {
    let outputs: Vec<(&str, &PathBuf)> = [
        ("--edges", &args.edges),
        ("--labels", &args.labels),
        ("--free", &args.free),
    ]
    .into_iter()
    .filter_map(|(flag, p)| p.as_ref().map(|p| (flag, p)))
    .collect();
    if outputs.is_empty() {
        bail!(
            "nothing to export: add --edges FILE, --labels FILE and/or --free FILE --obstacles FOLDER"
        );
    }
    let mut inputs = vec![("the roadmap", args.roadmap.clone())];
    inputs.extend(args.obstacles.iter().map(|o| ("--obstacles", o.clone())));
    crate::outputs::check(&outputs, &inputs)?;
    let r = Roadmap::load(&args.roadmap)?;
    let mut files: Vec<(&PathBuf, Vec<u8>, String)> = Vec::new();
    if let Some(path) = &args.edges {
        let note = format!(
            "wrote {} edges to {}",
            r.graph().edge_count(),
            path.display()
        );
        files.push((path, edges_csv(&r).into_bytes(), note));
    }
    if let Some(path) = &args.labels {
        let Some(labels) = r.semantics() else {
            bail!(
                "{} has no semantic labels: bake it from an image set with exemplars.ron",
                args.roadmap.display()
            );
        };
        let names: Vec<String> = (0..r.len() as u32).map(|u| r.name(u).to_string()).collect();
        let mut buf = Vec::new();
        labels.write_csv(&names, &mut buf)?;
        files.push((
            path,
            buf,
            format!("wrote {} labels to {}", r.len(), path.display()),
        ));
    }
    if let Some(path) = &args.free {
        let (csv, free) = free_csv_with(&r, &args.obstacles, args.obstacle_shadows.into())?;
        let note = format!(
            "wrote {} nodes ({free} free) to {}",
            r.len(),
            path.display()
        );
        files.push((path, csv.into_bytes(), note));
    }
    for (path, bytes, note) in files {
        write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))?;
        println!("{note}");
    }
    Ok(())
}
