//! The `roadmap generate office` command: clap arguments and the entry point the binary calls.

use anyhow::Context as _;
use std::path::PathBuf;
use visual_roadmap_worlds::office::DEFAULT_SCENE_RON;
use visual_roadmap_worlds::office::generate::{OfficeConfig, THESIS_EXEMPLARS, generate_office};
use visual_roadmap_worlds::office::render::OfficeRenderer;
use visual_roadmap_worlds::office::scene::{Category, OfficeScene};
use visual_roadmap_worlds::office::sheet::{exemplar_sheet, sample_sheet, save_png_atomic};

/// The thesis's learned category probabilities (ch. 6, Table "probabilities"), for comparison.
pub const THESIS_SHARES: [(Category, f64); 7] = [
    (Category::Mouse, 0.033011),
    (Category::Keyboard, 0.204710),
    (Category::Screen, 0.454308),
    (Category::Pen, 0.076288),
    (Category::Wall, 0.189815),
    (Category::Floor, 0.038245),
    (Category::Space, 0.003623),
];

/// Generate the virtual office (thesis ch. 6): an avatar's head at a desk in N head poses,
/// with first-person (`gaze`) and third-person (`head`) images, `poses.csv`, `exemplars.ron`
/// and the ground truth in `truth/` (which the product never reads).
#[derive(Debug, Clone, clap::Args)]
pub struct GenerateOfficeArgs {
    /// Number of head poses (images per view); the thesis used about 4,500.
    #[arg(short = 'n', long = "count", default_value_t = 4500)]
    pub n: usize,
    /// Seed of every random choice; the same seed gives byte-identical output.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (refused if it exists and is not empty, unless --overwrite).
    #[arg(short = 'o', long)]
    pub out: PathBuf,
    /// Scene file (RON); default: the bundled assets/office/scene.ron.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Exemplars per category, chosen among images that truly look at it (thesis: 7).
    /// Small test sets may need fewer.
    #[arg(long, default_value_t = THESIS_EXEMPLARS)]
    pub exemplars: usize,
    /// Replace an existing output folder whole.
    #[arg(long)]
    pub overwrite: bool,
    /// Also write contact sheets `office-exemplars.png` and `office-samples.png` into this
    /// folder (gaze image beside head image, 2x, the centre ray marked in magenta).
    #[arg(long)]
    pub contact_sheets: Option<PathBuf>,
}

/// Runs `roadmap generate office`: validates the arguments, generates the set and prints the
/// achieved category shares next to the thesis's.
pub fn run(args: &GenerateOfficeArgs) -> anyhow::Result<()> {
    let (text, origin) = match &args.scene {
        Some(p) => (
            std::fs::read_to_string(p)
                .with_context(|| format!("cannot read scene file {}", p.display()))?,
            p.display().to_string(),
        ),
        None => (
            DEFAULT_SCENE_RON.to_string(),
            "assets/office/scene.ron (bundled)".to_string(),
        ),
    };
    let scene = OfficeScene::from_ron(&text, &origin)?;
    let cfg = OfficeConfig {
        n: args.n,
        seed: args.seed,
        exemplars: args.exemplars,
        overwrite: args.overwrite,
    };
    let start = std::time::Instant::now();
    let (path, truth) = generate_office(&scene, &text, &cfg, &args.out)
        .with_context(|| format!("cannot generate the office set {}", args.out.display()))?;
    for (c, added) in &truth.extra {
        eprintln!(
            "note: `{}` is rare among the {} poses asked for: drew extra poses and added the {added} \
             that look at it, so it has its {} exemplars",
            c.as_str(),
            cfg.n,
            cfg.exemplars
        );
    }
    eprintln!(
        "wrote {} ({} poses x 2 views) in {:.2} s",
        path.display(),
        truth.poses.len(),
        start.elapsed().as_secs_f64()
    );
    println!("category   share   thesis");
    for (c, share) in truth.shares(&scene) {
        let thesis = THESIS_SHARES
            .iter()
            .find(|t| t.0 == c)
            .map_or("-".into(), |t| format!("{:.3}", t.1));
        println!("{:<9} {share:.3}   {thesis}", c.as_str());
    }
    if let Some(dir) = &args.contact_sheets {
        let renderer = OfficeRenderer::new(&scene);
        let ex = dir.join("office-exemplars.png");
        save_png_atomic(&exemplar_sheet(&renderer, &truth, 2), &ex)
            .with_context(|| format!("cannot write {}", ex.display()))?;
        let sm = dir.join("office-samples.png");
        save_png_atomic(&sample_sheet(&renderer, &truth, 24, 4, 2), &sm)
            .with_context(|| format!("cannot write {}", sm.display()))?;
        eprintln!("wrote {} and {}", ex.display(), sm.display());
    }
    Ok(())
}
