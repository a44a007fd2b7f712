//! `roadmap generate body` and `roadmap body ...`: the body-schema world (thesis ch. 5), its
//! self-contact found from images, reach measured against the truth, contact sheets.

use std::path::PathBuf;

use anyhow::Context;

use visual_roadmap::collision::SelfContactOptions;
use visual_roadmap::reach::ReachOptions;
use visual_roadmap::roadmap::Roadmap;
use visual_roadmap_worlds::body::eval::{measure_reach, measure_self_contact};
use visual_roadmap_worlds::body::sheet::body_contact_sheet;
use visual_roadmap_worlds::body::{BodyConfig, Palette, generate_body};

/// Generate the body-schema agent's image set (views `arm` and `hand`) with ground truth.
#[derive(Debug, Clone, clap::Args)]
pub struct GenerateBodyArgs {
    /// Number of poses (images per view).
    #[arg(short = 'n', long = "count", default_value_t = 3000)]
    pub count: usize,
    /// Age 1, 2 or 3: arm width x1.1, arm length x1.2, body x1.15 per step (same poses).
    #[arg(long, default_value_t = 1)]
    pub age: u32,
    /// Image side in pixels (square images).
    #[arg(long, default_value_t = 128)]
    pub size: u32,
    /// Seed of the joint samples (the same for every age).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Colours: standard (the thesis's) or alternate (for testing what is learned).
    #[arg(long, value_enum, default_value = "standard")]
    pub palette: Palette,
    /// Gaussian noise per image channel (standard deviation, levels of 255).
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    /// Output folder (must not exist or be empty, unless --overwrite).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Replace an existing output folder whole.
    #[arg(long)]
    pub overwrite: bool,
}

/// Runs `roadmap generate body`.
pub fn run_generate(args: &GenerateBodyArgs) -> anyhow::Result<()> {
    let cfg = BodyConfig {
        count: args.count,
        age: args.age,
        size: args.size,
        seed: args.seed,
        palette: args.palette,
        noise: args.noise,
        out: args.out.clone(),
        overwrite: args.overwrite,
    };
    let t = std::time::Instant::now();
    let rep = generate_body(&cfg)
        .with_context(|| format!("generating the body set in {}", args.out.display()))?;
    println!(
        "wrote {} poses (age {}) to {} in {:.2} s: {} in self-contact, {} touching the body",
        rep.count,
        args.age,
        rep.out.display(),
        t.elapsed().as_secs_f64(),
        rep.self_contact,
        rep.touching
    );
    for (name, n) in &rep.scenes {
        println!("scene {name}: {n} poses touch its obstacles");
    }
    Ok(())
}

/// `roadmap body ...`.
#[derive(Debug, clap::Subcommand)]
pub enum BodyCommand {
    /// Find the body and the poses with the arm over it from the `arm` images alone, and
    /// compare with the set's truth (false-free and removed-free rates).
    SelfContact(SelfContactArgs),
    /// Reach to hand images of random new poses on a roadmap of a body set, and check every
    /// path with the truth at 1 degree.
    ReachEval(ReachEvalArgs),
    /// Find the boundary poses (the hand touching the body) from the images, label each by
    /// the body mark it touches, compare with the truth, and optionally write them as
    /// exemplars (`exemplars.ron`, one category per mark).
    Marks(MarksArgs),
    /// Write a contact sheet of a body set (frames: red = arm over the body, blue = hand
    /// touching it, green = free).
    Sheet(SheetArgs),
}

/// `roadmap body self-contact`.
#[derive(Debug, Clone, clap::Args)]
pub struct SelfContactArgs {
    /// A body set (`roadmap generate body`).
    pub set: PathBuf,
    /// Share of images a pixel must be foreground in to be the body.
    #[arg(long, default_value_t = 0.95)]
    pub static_share: f64,
    /// Changed body pixels that make a contact.
    #[arg(long, default_value_t = 2)]
    pub min_pixels: u64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `roadmap body reach-eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReachEvalArgs {
    /// A roadmap baked from a body set (e.g. `roadmap bake <set> --metric "pixels[arm]"
    /// --grayscale --downscale 4 --masks off`).
    pub roadmap: PathBuf,
    /// Obstacle scene of the set (`window`, `box`); none by default.
    #[arg(long)]
    pub scene: Option<String>,
    /// View the targets are given in.
    #[arg(long, default_value = "hand")]
    pub view: String,
    /// Targets.
    #[arg(long, default_value_t = 100)]
    pub targets: usize,
    /// Nearest images a target is linked to.
    #[arg(short = 'k', long, default_value_t = 10)]
    pub k: usize,
    /// Seed of the targets and starts.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Pixels the body is grown by for edge checks (a margin cuts off poses beside the body).
    #[arg(long, default_value_t = 0)]
    pub edge_margin: u32,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `roadmap body marks`.
#[derive(Debug, Clone, clap::Args)]
pub struct MarksArgs {
    /// A body set (`roadmap generate body`).
    pub set: PathBuf,
    /// A hand within this many pixels of the body touches it.
    #[arg(long, default_value_t = 1)]
    pub radius: u32,
    /// Category names of the marks found, top to bottom in the image (default mark1,
    /// mark2, ...).
    #[arg(long, value_delimiter = ',')]
    pub names: Vec<String>,
    /// Write the boundary poses as exemplars here (a RON map from category to image names,
    /// the format of `exemplars.ron`).
    #[arg(short = 'o', long = "out")]
    pub out: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `roadmap body sheet`.
#[derive(Debug, Clone, clap::Args)]
pub struct SheetArgs {
    /// A body set.
    pub set: PathBuf,
    /// Output PNG.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Poses shown (each in both views).
    #[arg(long, default_value_t = 12)]
    pub tiles: usize,
    /// Upscale factor per tile.
    #[arg(long, default_value_t = 2)]
    pub scale: u32,
}

/// Runs `roadmap body ...`.
pub fn run(cmd: &BodyCommand) -> anyhow::Result<()> {
    match cmd {
        BodyCommand::SelfContact(a) => {
            anyhow::ensure!(
                a.static_share > 0.5 && a.static_share <= 1.0,
                "--static-share {} must be in (0.5, 1]: the body is what is foreground in nearly all images",
                a.static_share
            );
            let opts = SelfContactOptions {
                static_share: a.static_share,
                min_pixels: a.min_pixels.max(1),
                ..SelfContactOptions::default()
            };
            let f = measure_self_contact(&a.set, opts)
                .with_context(|| format!("measuring self-contact on {}", a.set.display()))?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&f)?);
            } else {
                println!(
                    "{} poses: {} in self-contact by the truth, {} found from the images",
                    f.poses, f.truth_contact, f.found_contact
                );
                println!(
                    "false free {} ({:.2} %), free removed {} ({:.2} %), boundary poses kept {} of {}",
                    f.false_free,
                    100.0 * f.false_free_rate,
                    f.removed_free,
                    100.0 * f.removed_free_rate,
                    f.touching_kept,
                    f.touching
                );
                println!(
                    "body: {} static pixels found, {} in the exact mask, {} differ",
                    f.static_pixels, f.body_pixels, f.static_body_disagreement
                );
            }
            Ok(())
        }
        BodyCommand::ReachEval(a) => {
            let r = Roadmap::load(&a.roadmap)?;
            let opts = ReachOptions {
                k: a.k.max(1),
                edge_margin_px: a.edge_margin.min(8),
                ..ReachOptions::default()
            };
            let f = measure_reach(&r, a.scene.as_deref(), &a.view, a.targets, a.seed, opts)
                .with_context(|| format!("reaching on {}", a.roadmap.display()))?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&f)?);
            } else {
                println!(
                    "{} targets: {} reached, {} ({:.1} %) within one hand width ({:.3}); median error {:.2} hand widths",
                    f.targets,
                    f.found,
                    f.within_hand_width,
                    100.0 * f.within_hand_width as f64 / f.targets.max(1) as f64,
                    f.hand_width,
                    f.median_error_hand_widths
                );
                println!(
                    "paths through the body or an obstacle (truth, 1 degree): {} of {}; bad edges {} of {}; mean query {:.2} ms",
                    f.bad_paths, f.found, f.bad_edges, f.edges, f.mean_query_ms
                );
                for e in &f.failures {
                    println!("  failed: {e}");
                }
            }
            Ok(())
        }
        BodyCommand::Marks(a) => run_marks(a),
        BodyCommand::Sheet(a) => {
            anyhow::ensure!(
                (1..=16).contains(&a.scale),
                "--scale {} must be 1..=16",
                a.scale
            );
            let img = body_contact_sheet(&a.set, a.tiles, a.scale)?;
            visual_roadmap::io::write_png_atomic(&a.out, &img)
                .with_context(|| format!("writing {}", a.out.display()))?;
            println!("wrote {}", a.out.display());
            Ok(())
        }
    }
}

fn run_marks(a: &MarksArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.radius <= 8, "--radius {} must be 0..=8 pixels", a.radius);
    if let Some(bad) = a.names.iter().find(|n| n.trim().is_empty()) {
        anyhow::bail!("--names {bad:?}: give a non-empty name per mark, e.g. --names nose,mouth");
    }
    let opts = SelfContactOptions::default();
    let f = visual_roadmap_worlds::body::eval::measure_marks(&a.set, opts, a.radius)
        .with_context(|| format!("finding the boundary poses of {}", a.set.display()))?;
    if let Some(out) = &a.out {
        let set = visual_roadmap::imageset::ImageSet::open(&a.set)?;
        let found = visual_roadmap::reach::boundary_poses(&set, opts, a.radius)?;
        let names = set.names();
        let map: std::collections::BTreeMap<String, Vec<String>> = found
            .exemplars(&a.names)
            .into_iter()
            .map(|(c, nodes)| (c, nodes.into_iter().map(|i| names[i].clone()).collect()))
            .collect();
        let text = ron::ser::to_string_pretty(&map, ron::ser::PrettyConfig::new())?;
        visual_roadmap::io::write_atomic(out, (text + "\n").as_bytes())
            .with_context(|| format!("writing {}", out.display()))?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&f)?);
        return Ok(());
    }
    println!(
        "{} poses: {} marks found on the body ({}), nearest truth marks",
        f.poses,
        f.marks.len(),
        f.marks
            .iter()
            .zip(&f.mark_centroids)
            .map(|(m, c)| format!("{m} at ({:.1}, {:.1})", c[0], c[1]))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "boundary poses: {} found from the images, {} by the truth, {} both; {} of {} labelled with the truth's mark; {} found are in self-contact by the truth",
        f.found_touching, f.truth_touching, f.both, f.labelled_right, f.both, f.found_in_contact
    );
    for (m, t, found) in &f.per_mark {
        println!("  {m}: {t} touching by the truth, {found} labelled {m}");
    }
    if let Some(out) = &a.out {
        println!("wrote {}", out.display());
    }
    Ok(())
}
