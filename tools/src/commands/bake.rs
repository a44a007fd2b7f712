//! `roadmap bake`: image set in, baked k-NN roadmap out.

use crate::progress::{Bars, peak_rss_bytes};
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;
use visual_roadmap::bake::{
    BakeOptions, BuilderChoice, LabelMethod, LabelOptions, MaskChoice, WeightChoice, bake,
    default_metric,
};
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::knn::{ApproxParams, EdgeOptions, EdgeRule};
use visual_roadmap::repr::{MetricSpec, PixelSpec};

/// `--masks`: whether the bake stores robot foreground masks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MasksArg {
    /// When the set has masks/, obstacle_scene/ or scenes/.
    Auto,
    /// Always.
    On,
    /// Never.
    Off,
}

// Choices without per-value help, so `--help` lists them on one line.
impl clap::ValueEnum for MasksArg {
    fn value_variants<'a>() -> &'a [Self] {
        &[MasksArg::Auto, MasksArg::On, MasksArg::Off]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(match self {
            MasksArg::Auto => "auto",
            MasksArg::On => "on",
            MasksArg::Off => "off",
        }))
    }
}

impl From<MasksArg> for MaskChoice {
    fn from(m: MasksArg) -> MaskChoice {
        match m {
            MasksArg::Auto => MaskChoice::Auto,
            MasksArg::On => MaskChoice::On,
            MasksArg::Off => MaskChoice::Off,
        }
    }
}

/// `--edges`: which k-NN pairs become edges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgesArg {
    /// Either is among the other's k nearest (the thesis).
    Union,
    /// Each is among the other's k nearest.
    Mutual,
}

impl clap::ValueEnum for EdgesArg {
    fn value_variants<'a>() -> &'a [Self] {
        &[EdgesArg::Union, EdgesArg::Mutual]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(match self {
            EdgesArg::Union => "union",
            EdgesArg::Mutual => "mutual",
        }))
    }
}

/// `--weights`: what edge weights measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightsArg {
    /// Motion when the set has poses.csv, image distance otherwise.
    Auto,
    /// The metric's image distance.
    Image,
    /// Joint-space motion (needs poses.csv).
    Motion,
}

impl clap::ValueEnum for WeightsArg {
    fn value_variants<'a>() -> &'a [Self] {
        &[WeightsArg::Auto, WeightsArg::Image, WeightsArg::Motion]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(match self {
            WeightsArg::Auto => "auto",
            WeightsArg::Image => "image",
            WeightsArg::Motion => "motion",
        }))
    }
}

/// `--label-method`: how images are labelled from exemplars.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelMethodArg {
    /// The majority of the k nearest exemplars under a metric (the thesis).
    Votes,
    /// The nearest exemplar along the baked roadmap.
    Geodesic,
}

// Choices without per-value help, so `--help` lists them on one line.
impl clap::ValueEnum for LabelMethodArg {
    fn value_variants<'a>() -> &'a [Self] {
        &[LabelMethodArg::Votes, LabelMethodArg::Geodesic]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(match self {
            LabelMethodArg::Votes => "votes",
            LabelMethodArg::Geodesic => "geodesic",
        }))
    }
}

impl From<LabelMethodArg> for LabelMethod {
    fn from(m: LabelMethodArg) -> LabelMethod {
        match m {
            LabelMethodArg::Votes => LabelMethod::Votes,
            LabelMethodArg::Geodesic => LabelMethod::Geodesic,
        }
    }
}

/// Bake a visual roadmap (k-NN graph of images) from an image set.
#[derive(Debug, Args)]
pub struct BakeArgs {
    /// The image-set folder (see docs/imageset-format.md).
    pub set: PathBuf,
    /// Neighbours per image: edge i--j when i is among j's k nearest or vice versa.
    #[arg(short, default_value_t = 10)]
    pub k: usize,
    /// The metric: `auto` (pose for a robot set with poses.csv, else pixels), `pixels`,
    /// `projection[:D]`, `pose[:col,..]`, or a weighted sum such as `1*pixels + 0.5*pose`
    /// (terms are normalised by their mean pair distance).
    #[arg(long, default_value = "auto")]
    pub metric: String,
    /// Which k-NN pairs become edges: mutual (each is among the other's k nearest; the
    /// default, measured in docs/knn.md) or union (either is: the thesis).
    #[arg(long, value_enum, default_value = "mutual")]
    pub edges: EdgesArg,
    /// At most this many edges per node (shortest kept first).
    #[arg(long)]
    pub degree_cap: Option<usize>,
    /// Drop edges longer than this factor times the median k-NN distance of either end.
    #[arg(long)]
    pub prune: Option<f32>,
    /// With mutual, --degree-cap or --prune: do not re-add the shortest union edges that
    /// join components (by default the roadmap keeps the union graph's components).
    #[arg(long)]
    pub no_reconnect: bool,
    /// Edge weights: auto (motion with poses.csv, else image), image, motion.
    #[arg(long, value_enum, default_value = "auto")]
    pub weights: WeightsArg,
    /// Views the pixel terms read, comma-separated (default: all, stitched).
    #[arg(long, value_delimiter = ',')]
    pub views: Vec<String>,
    /// Convert pixels to grayscale first.
    #[arg(long)]
    pub grayscale: bool,
    /// Integer box-filter downscale of the images before comparing.
    #[arg(long, default_value_t = 1)]
    pub downscale: u32,
    /// Seed of random projections.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Exact k-NN (the default).
    #[arg(long, conflicts_with = "fast")]
    pub exact: bool,
    /// Approximate k-NN: random-projection candidates re-ranked exactly (several times faster).
    #[arg(long)]
    pub fast: bool,
    /// With --fast: candidates re-ranked per image.
    #[arg(long)]
    pub candidates: Option<usize>,
    /// With --fast: dimensions of the candidate projection.
    #[arg(long, default_value_t = 256)]
    pub projection_dims: usize,
    /// With --fast: also build the exact graph and report the recall.
    #[arg(long)]
    pub recall: bool,
    /// With --fast: the recall@k to hold it to, checked on 1,000 sampled images against
    /// their exact neighbours; the candidates are doubled until the 95 % lower confidence
    /// bound (Wilson) reaches it. Default 0.995; 0 skips the check.
    #[arg(long)]
    pub fast_recall: Option<f64>,
    /// Keep a disconnected roadmap (a warning instead of an error).
    #[arg(long)]
    pub allow_disconnected: bool,
    /// Store robot foreground masks for collision tests: auto (when the set has masks/,
    /// obstacle_scene/ or scenes/), on, off.
    #[arg(long, value_enum, default_value = "auto")]
    pub masks: MasksArg,
    /// Foreground threshold for masks by background difference (0-255, per channel).
    #[arg(long, default_value_t = visual_roadmap::collision::DEFAULT_THRESHOLD)]
    pub mask_threshold: u8,
    /// Skip labelling images from the set's `exemplars.ron`.
    #[arg(long)]
    pub no_labels: bool,
    /// Exemplar votes per image when labelling (the k nearest exemplars). Measured on the
    /// bundled office set (7 exemplars per category): k = 3 labels 84.5 % of images right
    /// with `--label-views gaze,head`, k = 5 81.9 % (docs/semantics.md).
    #[arg(long, default_value_t = 3)]
    pub label_k: usize,
    /// Views whose pixels find each image's nearest exemplars (default: the roadmap's own
    /// metric, as the thesis). E.g. `--label-views gaze`: label by what the avatar sees.
    #[arg(long, value_delimiter = ',')]
    pub label_views: Vec<String>,
    /// Labelling: `votes` (the thesis: majority of the k nearest exemplars) or `geodesic`
    /// (nearest exemplar along the roadmap).
    #[arg(long, value_enum, default_value = "votes")]
    pub label_method: LabelMethodArg,
    /// Output file (default: `<set name>.roadmap.ron` in the current folder).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// No progress bars.
    #[arg(short, long)]
    pub quiet: bool,
}

impl BakeArgs {
    fn options(&self, set: &ImageSet) -> Result<BakeOptions> {
        if self.k == 0 {
            bail!("-k 0: every image needs at least one neighbour; use -k 10 (the thesis's value)");
        }
        if self.downscale == 0 {
            bail!("--downscale 0: use 1 for full size, 2 for half size, ...");
        }
        if (self.candidates.is_some() || self.recall || self.fast_recall.is_some()) && !self.fast {
            bail!("--candidates, --recall and --fast-recall only apply with --fast");
        }
        let base = PixelSpec {
            views: self.views.clone(),
            grayscale: self.grayscale,
            downscale: self.downscale,
        };
        let metric = if self.metric.trim() == "auto" {
            default_metric(set, &base)
        } else {
            MetricSpec::parse(&self.metric, &base, self.seed)?
        };
        if self.degree_cap == Some(0) {
            bail!(
                "--degree-cap 0 leaves no edges; use at least -k ({})",
                self.k
            );
        }
        if let Some(f) = self.prune
            && !(f.is_finite() && f > 0.0)
        {
            bail!("--prune {f}: give a positive factor such as 3");
        }
        let builder = if self.fast {
            let mut params = ApproxParams::default();
            if let Some(c) = self.candidates {
                if c < self.k {
                    bail!(
                        "--candidates {c} is fewer than -k {}: re-ranking needs at least k candidates",
                        self.k
                    );
                }
                params.candidates = c;
            }
            BuilderChoice::Fast {
                params,
                projection_dims: self.projection_dims,
                seed: self.seed,
                measure_recall: self.recall,
                target_recall: match self
                    .fast_recall
                    .unwrap_or(visual_roadmap::knn::DEFAULT_TARGET_RECALL)
                {
                    0.0 => None,
                    r if r > 0.0 && r < 1.0 => Some(visual_roadmap::knn::RecallTarget {
                        target: r,
                        ..Default::default()
                    }),
                    r => bail!(
                        "--fast-recall {r}: give a recall between 0 and 1 (exclusive) such as 0.995, or 0 to skip the check"
                    ),
                },
            }
        } else {
            BuilderChoice::Exact
        };
        if self.label_k == 0 {
            bail!("--label-k 0: each image needs at least one exemplar vote; use e.g. --label-k 5");
        }
        let labels = (!self.no_labels).then(|| LabelOptions {
            method: self.label_method.into(),
            k: self.label_k,
            metric: (!self.label_views.is_empty()).then(|| {
                MetricSpec::Pixels(PixelSpec {
                    views: self.label_views.clone(),
                    grayscale: self.grayscale,
                    downscale: self.downscale,
                })
            }),
        });
        let masks = MaskChoice::from(self.masks);
        Ok(BakeOptions {
            k: self.k,
            metric,
            builder,
            allow_disconnected: self.allow_disconnected,
            labels,
            masks,
            mask_threshold: self.mask_threshold,
            edges: EdgeOptions::from_settings(
                match self.edges {
                    EdgesArg::Union => EdgeRule::Union,
                    EdgesArg::Mutual => EdgeRule::Mutual,
                },
                self.degree_cap,
                self.prune,
                self.no_reconnect,
            ),
            weights: match self.weights {
                WeightsArg::Auto => WeightChoice::Auto,
                WeightsArg::Image => WeightChoice::Image,
                WeightsArg::Motion => WeightChoice::Motion,
            },
        })
    }

    /// The output path.
    pub fn output_path(&self) -> PathBuf {
        self.output.clone().unwrap_or_else(|| {
            let name = self
                .set
                .canonicalize()
                .ok()
                .and_then(|p| p.file_name().map(|s| s.to_string_lossy().into_owned()));
            PathBuf::from(format!(
                "{}.roadmap.ron",
                name.unwrap_or_else(|| "roadmap".into())
            ))
        })
    }
}

/// The roadmap file stores its image set as UTF-8 text relative to its own folder: refuses a
/// set whose stored path would not lead back to it (a folder name that is not UTF-8), before
/// any work, so no roadmap ever points nowhere.
fn check_set_path_storable(set: &Path, out_dir: &Path) -> Result<()> {
    let rel = visual_roadmap::roadmap::relative_path(set, out_dir);
    let canon = |p: &Path| std::fs::canonicalize(p).ok();
    if canon(&out_dir.join(&rel)).is_none() || canon(&out_dir.join(&rel)) != canon(set) {
        bail!(
            "the image-set path {} cannot be stored in the roadmap file: the file keeps it as \
             UTF-8 text relative to {} (`{rel}`), which would not lead back to the set; to fix \
             this, rename the folders on the path to UTF-8 names",
            set.display(),
            out_dir.display()
        );
    }
    Ok(())
}

/// Runs `roadmap bake`.
pub fn run(args: &BakeArgs) -> Result<()> {
    let out = args.output_path();
    let t0 = Instant::now();
    let set = ImageSet::open(&args.set)?;
    let opts = args.options(&set)?;
    let out_dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !out_dir.is_dir() {
        bail!(
            "output folder {} does not exist: create it or choose another -o",
            out_dir.display()
        );
    }
    check_set_path_storable(set.root(), &out_dir)?;
    let bars = Bars::new(args.quiet);
    let (roadmap, report) = bake(&set, &opts, &out_dir, &bars)?;
    roadmap
        .save(&out)
        .with_context(|| format!("writing {}", out.display()))?;
    for note in &report.notes {
        eprintln!("note: {note}");
    }
    println!("baked {}", out.display());
    println!(
        "  image set    {} ({} views: {})",
        args.set.display(),
        set.views().len(),
        view_list(
            set.views()
                .iter()
                .map(|v| (v.name.as_str(), v.width, v.height))
        )
    );
    println!("  metric       {} (k = {})", opts.metric.describe(), opts.k);
    println!(
        "  edge rule    {}; weights {:?}",
        roadmap.bake_params().edges.describe(),
        roadmap.bake_params().weights
    );
    println!("  nodes        {}", report.nodes);
    println!(
        "  edges        {} (degree {}..{}, mean {:.1})",
        report.edges,
        report.degree_range.0,
        report.degree_range.1,
        2.0 * report.edges as f64 / report.nodes as f64
    );
    println!(
        "  components   {} (sizes {})",
        report.components.len(),
        sizes(&report.components)
    );
    if let Some(r) = &report.sampled_recall {
        println!(
            "  recall@{}    {:.4} on {} sampled images, 95 % lower bound {:.4} (target {}{}), {} candidates",
            opts.k,
            r.recall,
            r.sample.len(),
            r.lower_bound,
            r.target,
            if r.exhaustive {
                "; not met, exact by exhaustive candidates"
            } else {
                ""
            },
            r.candidates
        );
    }
    if let Some(r) = &report.recall {
        println!(
            "  recall@{}    {:.4} (worst node {} at {:.2})",
            opts.k, r.mean, r.worst_item, r.worst
        );
    }
    for (stage, d) in &report.stages {
        println!("  {stage:<12} {:.2?}", d);
    }
    if let (Some(m), Some((sources, t))) = (roadmap.masks(), roadmap.mask_info()) {
        println!(
            "  masks        {} runs, {:?} (threshold {t})",
            m.run_count(),
            sources
        );
    }
    if let Some(labels) = roadmap.semantics() {
        println!(
            "  semantics    {} categories from exemplars.ron:",
            labels.categories().len()
        );
        for line in labels.probability_table().lines() {
            println!("    {line}");
        }
    }
    println!("  total time   {:.2?}", t0.elapsed());
    if let Some(peak) = peak_rss_bytes() {
        println!("  peak memory  {:.0} MiB", peak as f64 / (1024.0 * 1024.0));
    }
    Ok(())
}

/// `"gaze 48x48, head 48x48"` (a flat set's one view is `(flat)`), for the bake report and
/// `roadmap inspect`.
pub(crate) fn view_list<'a>(views: impl IntoIterator<Item = (&'a str, u32, u32)>) -> String {
    views
        .into_iter()
        .map(|(name, w, h)| format!("{} {w}x{h}", if name.is_empty() { "(flat)" } else { name }))
        .collect::<Vec<_>>()
        .join(", ")
}

pub(crate) fn sizes(s: &[usize]) -> String {
    let mut parts: Vec<String> = s.iter().take(6).map(|x| x.to_string()).collect();
    if s.len() > 6 {
        parts.push(format!("... {} more", s.len() - 6));
    }
    parts.join(", ")
}
