//! `roadmap atlas`: one texture-atlas PNG of a view of a baked roadmap's images and its layout
//! file (the core's `visual_roadmap::atlas`), for the plugin's flip-book playback.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;
use visual_roadmap::atlas::{AtlasOptions, write_atlas};
use visual_roadmap::roadmap::Roadmap;

/// Write a texture atlas of one view of a baked roadmap's image set.
#[derive(Debug, Args)]
pub struct AtlasArgs {
    /// The baked roadmap (`*.roadmap.ron`); its `image_set` (relative to the file) is read.
    pub roadmap: PathBuf,
    /// The view to lay out (a folder under `images/`); may be left out for a one-view set.
    #[arg(long)]
    pub view: Option<String>,
    /// The atlas PNG to write; the layout goes next to it as `<name>.atlas.ron`.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Tiles per row (default: a near-square grid).
    #[arg(long)]
    pub columns: Option<u32>,
    /// Edge pixels repeated around each tile (0 = tiles touch; fine with nearest sampling).
    #[arg(long, default_value_t = 1)]
    pub padding: u32,
}

/// Runs `roadmap atlas`.
pub fn run(args: &AtlasArgs) -> Result<()> {
    let start = Instant::now();
    let roadmap = Roadmap::load(&args.roadmap)?;
    let opts = AtlasOptions {
        columns: args.columns,
        padding: args.padding,
    };
    let (layout, ron_path) = write_atlas(&roadmap, args.view.as_deref(), opts, &args.output)
        .with_context(|| format!("atlas of {}", args.roadmap.display()))?;
    let (w, h) = layout.size();
    println!(
        "wrote {} ({w}x{h}, {} tiles of {}x{} in {} columns, view `{}`) and {} in {:.2} s",
        args.output.display(),
        layout.names.len(),
        layout.tile_width,
        layout.tile_height,
        layout.columns,
        layout.view,
        ron_path.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
