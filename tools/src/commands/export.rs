//! `roadmap export`: take a baked roadmap to other tools as CSV.

use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;
use visual_roadmap::export::{edges_csv, free_csv};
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
}

/// Runs `roadmap export`.
pub fn run(args: &ExportArgs) -> Result<()> {
    let r = Roadmap::load(&args.roadmap)?;
    let mut wrote = false;
    if let Some(path) = &args.edges {
        write_atomic(path, edges_csv(&r).as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        println!(
            "wrote {} edges to {}",
            r.graph().edge_count(),
            path.display()
        );
        wrote = true;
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
        write_atomic(path, &buf).with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {} labels to {}", r.len(), path.display());
        wrote = true;
    }
    if let Some(path) = &args.free {
        let (csv, free) = free_csv(&r, &args.obstacles)?;
        write_atomic(path, csv.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        println!(
            "wrote {} nodes ({free} free) to {}",
            r.len(),
            path.display()
        );
        wrote = true;
    }
    if !wrote {
        bail!(
            "nothing to export: add --edges FILE, --labels FILE and/or --free FILE --obstacles FOLDER"
        );
    }
    Ok(())
}
