//! Command-line arguments and entry points of `roadmap generate robot`, `roadmap truth
//! edge-check`, `roadmap truth path-check` and the contact-sheet helper.

use std::path::PathBuf;

use anyhow::Context;

use visual_roadmap_worlds::robots::generate::{GenerateConfig, generate_limited};
use visual_roadmap_worlds::robots::sheet::contact_sheet;
use visual_roadmap_worlds::robots::truth::{CheckMode, TruthSet, read_path_file};
use visual_roadmap_worlds::robots::world::RobotKind;

/// Generate a synthetic robot image set with ground truth (thesis ch. 4 worlds).
#[derive(Debug, Clone, clap::Args)]
pub struct GenerateRobotArgs {
    /// Robot: mobile, arm2, arm3, scara or spatial3.
    #[arg(long, value_enum)]
    pub kind: RobotKind,
    /// Number of configurations (images per view).
    #[arg(short = 'n', long = "count", default_value_t = 1000)]
    pub count: usize,
    /// Image side in pixels (square images).
    #[arg(long, default_value_t = 100)]
    pub size: u32,
    /// Random seed; the same seed, count and size give byte-identical sets.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (must not exist or be empty, unless --overwrite).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Replace an existing output folder whole.
    #[arg(long)]
    pub overwrite: bool,
    /// Limit every angle joint to MIN,MAX degrees, not wrapping (e.g. `--limits=-135,135`:
    /// non-wrapping arm2 / arm3 sets, the thesis's SCARA ranges). Default: the kind's own.
    #[arg(long, value_parser = parse_limits, allow_hyphen_values = true)]
    pub limits: Option<[f64; 2]>,
}

fn parse_limits(s: &str) -> Result<[f64; 2], String> {
    let bad = || format!("'{s}' is not MIN,MAX in degrees: write e.g. --limits=-135,135");
    let (a, b) = s.split_once(',').ok_or_else(bad)?;
    Ok([
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    ])
}

/// Runs `roadmap generate robot`; prints a summary per scene on stdout.
pub fn run_generate(args: &GenerateRobotArgs) -> anyhow::Result<()> {
    let cfg = GenerateConfig {
        kind: args.kind,
        count: args.count,
        size: args.size,
        seed: args.seed,
        out: args.out.clone(),
        overwrite: args.overwrite,
    };
    let t = std::time::Instant::now();
    let rep = generate_limited(&cfg, args.limits).with_context(|| {
        format!(
            "generating the {} set in {}",
            args.kind.name(),
            args.out.display()
        )
    })?;
    println!(
        "wrote {} configurations to {} in {:.2} s",
        rep.count,
        rep.out.display(),
        t.elapsed().as_secs_f64()
    );
    for (name, g, i, a) in &rep.scenes {
        println!(
            "scene {name}: {g} geometric collisions, {i} image-overlap collisions, tests agree on {:.2} %",
            100.0 * *a as f64 / rep.count as f64
        );
    }
    Ok(())
}

/// Gold-standard check of one motion between two images of a generated set.
#[derive(Debug, Clone, clap::Args)]
pub struct EdgeCheckArgs {
    /// The generated set (folder with world.ron and poses.csv).
    pub set: PathBuf,
    /// Obstacle scene (default: the set's own obstacle_scene, the first in world.ron).
    #[arg(long)]
    pub scene: Option<String>,
    /// Start image name, e.g. 00012.png.
    #[arg(long)]
    pub from: String,
    /// End image name.
    #[arg(long)]
    pub to: String,
    /// Collision test (default: both, reported separately).
    #[arg(long, value_enum)]
    pub test: Option<CheckMode>,
}

fn modes(m: Option<CheckMode>) -> Vec<CheckMode> {
    m.map_or(vec![CheckMode::Geometric, CheckMode::Image], |m| vec![m])
}

fn mode_name(m: CheckMode) -> &'static str {
    match m {
        CheckMode::Geometric => "geometric",
        CheckMode::Image => "image",
    }
}

/// Runs `roadmap truth edge-check`: prints `<test>: safe|collides ...` per test.
pub fn run_edge_check(args: &EdgeCheckArgs) -> anyhow::Result<()> {
    let set =
        TruthSet::open(&args.set).with_context(|| format!("opening {}", args.set.display()))?;
    let scene = set.scene(args.scene.as_deref())?;
    for m in modes(args.test) {
        let v = set.edge_check_names(&args.from, &args.to, scene, m)?;
        match &v.first_collision {
            None => println!("{}: safe ({} poses tested)", mode_name(m), v.poses_tested),
            Some((i, q)) => {
                let q: Vec<String> = set
                    .world()
                    .joints
                    .iter()
                    .zip(q)
                    .map(|(j, v)| format!("{}={v:.2}", j.name))
                    .collect();
                println!("{}: collides at step {i} ({})", mode_name(m), q.join(", "));
            }
        }
    }
    Ok(())
}

/// Gold-standard check of a path (waypoint images) through a generated set.
#[derive(Debug, Clone, clap::Args)]
pub struct PathCheckArgs {
    /// The generated set.
    pub set: PathBuf,
    /// Obstacle scene (default: the set's own).
    #[arg(long)]
    pub scene: Option<String>,
    /// File with image names, one per line, or a JSON array of names.
    #[arg(long)]
    pub path: PathBuf,
    /// Collision test (default: both).
    #[arg(long, value_enum)]
    pub test: Option<CheckMode>,
}

/// Runs `roadmap truth path-check`: prints the verdict per test.
pub fn run_path_check(args: &PathCheckArgs) -> anyhow::Result<()> {
    let set =
        TruthSet::open(&args.set).with_context(|| format!("opening {}", args.set.display()))?;
    let scene = set.scene(args.scene.as_deref())?;
    let path = read_path_file(&args.path)?;
    for m in modes(args.test) {
        let v = set.path_check(&path, scene, m)?;
        let verdict = if v.safe() { "safe" } else { "collides" };
        println!(
            "{}: {verdict} ({} waypoints, {} edges; {} colliding waypoints, {} bad edges)",
            mode_name(m),
            path.len(),
            v.edges,
            v.colliding_nodes.len(),
            v.bad_edges.len()
        );
        for n in &v.colliding_nodes {
            println!("  waypoint {n} collides");
        }
        for (a, b, i) in &v.bad_edges {
            println!("  edge {a} -> {b} collides at step {i}");
        }
    }
    Ok(())
}

/// Write a contact sheet of a generated robot set (obstacle scenes, then images composited
/// over the default scene, framed green = free / red = colliding by the geometric truth).
#[derive(Debug, Clone, clap::Args)]
pub struct ContactSheetArgs {
    /// The generated set.
    pub set: PathBuf,
    /// Output PNG.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Tiles in the sheet (per view block for multi-view sets: half each).
    #[arg(long, default_value_t = 24)]
    pub tiles: usize,
    /// Upscale factor per tile.
    #[arg(long, default_value_t = 2)]
    pub scale: u32,
}

/// Runs the contact sheet helper.
pub fn run_contact_sheet(args: &ContactSheetArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        (1..=16).contains(&args.scale),
        "--scale {} must be 1..=16 (2 keeps sheets small)",
        args.scale
    );
    let img = contact_sheet(&args.set, args.tiles, args.scale)?;
    visual_roadmap::io::write_png_atomic(&args.out, &img)
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    Ok(())
}
