//! `roadmap experiment local-planners` and `roadmap experiment body-schema`: the
//! command-line options of the worlds crate's experiments (`visual_roadmap_worlds::experiment`,
//! `visual_roadmap_worlds::body::experiment`).

use std::path::PathBuf;

use visual_roadmap::collision::DEFAULT_THRESHOLD;
use visual_roadmap::local_planner::DEFAULT_SEGMENT_RADIUS_PX;
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap_worlds::experiment::{
    KnnOn, LocalPlannersOptions, format_report, run_local_planners,
};
use visual_roadmap_worlds::robots::CheckMode;

/// `--metrics`: the five metric columns of the thesis's table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MetricArg {
    /// Raw RGB pixels, L2 ("Img L2").
    Img,
    /// Gaussian random projection of the pixels, L2 ("RP L2").
    Rp,
    /// Joint angles, circular distance summed ("theta-G").
    Theta,
    /// Tracked points, L2 ("ITP L2").
    Itp,
    /// Shi-Tomasi corners per link, Hausdorff summed ("ST-H").
    Sth,
}

/// `roadmap experiment local-planners` options.
#[derive(Debug, Clone, clap::Args)]
pub struct LocalPlannersArgs {
    /// The arm image set (from `roadmap generate robot --kind arm3`; needs world.ron for the
    /// gold standard).
    #[arg(long)]
    pub set: PathBuf,
    /// Obstacle scene: `scenes/<scene>/obstacle_scene/<view>.png`; without it the set's own
    /// `obstacle_scene/`.
    #[arg(long)]
    pub scene: Option<String>,
    /// Neighbours per node (thesis: 10).
    #[arg(short = 'k', long, default_value_t = 10)]
    pub k: usize,
    /// Set sizes for the unsafe-fraction sweep (prefixes of the set); the largest is the
    /// table's. Default: 1000,2000,5000,10000,20000 cut at the set's size.
    #[arg(long, value_delimiter = ',')]
    pub sizes: Vec<usize>,
    /// Metric columns (default: all five).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub metrics: Vec<MetricArg>,
    /// Random-projection dimensions (thesis: 2000).
    #[arg(long, default_value_t = 2000)]
    pub rp_dims: usize,
    /// Seed of the random projection.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Half-width in pixels of the segments ITP and JNST draw.
    #[arg(long, default_value_t = DEFAULT_SEGMENT_RADIUS_PX)]
    pub segment_radius: f32,
    /// Where the k-NN graph is built: `all` images then colliding nodes removed (the
    /// thesis), or `free` nodes only.
    #[arg(long, value_enum, default_value = "all")]
    pub knn_on: KnnOn,
    /// Collision test of the gold standard at each interpolated pose: `image` (robot mask
    /// AND obstacle mask in every view, as the planners see it) or `geometric` (exact
    /// workspace shapes).
    #[arg(long, value_enum, default_value = "image")]
    pub gold: CheckMode,
    /// Obstacle foreground threshold: a pixel of the obstacle scene is obstacle when a channel
    /// differs from the background by more than this. 0 suits rendered sets with an exact
    /// background (it recovers the anti-aliased rim of the obstacle).
    #[arg(long, default_value_t = DEFAULT_THRESHOLD)]
    pub obstacle_threshold: u8,
    /// Also write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

impl LocalPlannersArgs {
    /// The experiment's options: each `--metrics` column as the core's [`MetricSpec`], the
    /// projection with `--rp-dims` and `--seed`.
    pub fn options(&self) -> LocalPlannersOptions {
        let metrics = self
            .metrics
            .iter()
            .map(|m| match m {
                MetricArg::Img => MetricSpec::Pixels(PixelSpec::default()),
                MetricArg::Rp => MetricSpec::Projection {
                    pixels: PixelSpec::default(),
                    dims: self.rp_dims,
                    seed: self.seed,
                },
                MetricArg::Theta => MetricSpec::Pose { params: Vec::new() },
                MetricArg::Itp => MetricSpec::TrackedPoints,
                MetricArg::Sth => MetricSpec::CornerHausdorff,
            })
            .collect();
        LocalPlannersOptions {
            set: self.set.clone(),
            scene: self.scene.clone(),
            k: self.k,
            sizes: self.sizes.clone(),
            metrics,
            rp_dims: self.rp_dims,
            seed: self.seed,
            segment_radius: self.segment_radius,
            knn_on: self.knn_on,
            gold: self.gold,
            obstacle_threshold: self.obstacle_threshold,
            json: self.json.clone(),
        }
    }
}

/// Runs `roadmap experiment local-planners`: progress on stderr, the report on stdout.
pub fn run(args: &LocalPlannersArgs) -> anyhow::Result<()> {
    let report = run_local_planners(&args.options(), &|line| eprintln!("{line}"))?;
    print!("{}", format_report(&report));
    Ok(())
}

/// `--manifolds` of `roadmap experiment body-schema`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BodyManifoldArg {
    /// The joint angles (the pose metric).
    Actuator,
    /// The hand images.
    Hand,
    /// The full-arm images.
    Arm,
    /// `1*pixels[arm] + 1*pixels[hand] + 1*pose`.
    Joint,
}

/// `roadmap experiment body-schema` options.
#[derive(Debug, Clone, clap::Args)]
pub struct BodySchemaArgs {
    /// Folder the sets and roadmaps are generated in (its `body-*` and `roadmap-*`
    /// sub-folders are replaced).
    #[arg(long, default_value = "body-schema-experiment")]
    pub work: PathBuf,
    /// Seed of the joint samples, targets and starts.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Set sizes of the swatting table.
    #[arg(long, value_delimiter = ',', default_value = "100,1000,10000")]
    pub sizes: Vec<usize>,
    /// Manifolds of the swatting table (default: all four).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub manifolds: Vec<BodyManifoldArg>,
    /// Reach targets per swatting row.
    #[arg(long, default_value_t = 100)]
    pub targets: usize,
    /// Poses of the growing-body table (0 skips it).
    #[arg(long, default_value_t = 10_000)]
    pub growing: usize,
    /// Obstacle scene of the growing-body table.
    #[arg(long, default_value = "window")]
    pub scene: String,
    /// Reach queries of the update on the age-3 body.
    #[arg(long, default_value_t = 200)]
    pub updates: usize,
    /// Roadmap neighbours.
    #[arg(short = 'k', long, default_value_t = 10)]
    pub k: usize,
    /// Image side in pixels.
    #[arg(long, default_value_t = 128)]
    pub size: u32,
    /// Print the report as JSON instead of tables.
    #[arg(long)]
    pub json: bool,
}

impl BodySchemaArgs {
    /// The experiment's options.
    pub fn options(&self) -> visual_roadmap_worlds::body::experiment::BodyExperimentOptions {
        use visual_roadmap_worlds::body::experiment::{BodyExperimentOptions, Manifold};
        let manifolds = if self.manifolds.is_empty() {
            Manifold::ALL.to_vec()
        } else {
            self.manifolds
                .iter()
                .map(|m| match m {
                    BodyManifoldArg::Actuator => Manifold::Actuator,
                    BodyManifoldArg::Hand => Manifold::Hand,
                    BodyManifoldArg::Arm => Manifold::Arm,
                    BodyManifoldArg::Joint => Manifold::Joint,
                })
                .collect()
        };
        BodyExperimentOptions {
            work: self.work.clone(),
            seed: self.seed,
            sizes: self.sizes.clone(),
            manifolds,
            targets: self.targets,
            growing: self.growing,
            scene: self.scene.clone(),
            updates: self.updates,
            k: self.k,
            size: self.size,
        }
    }
}

/// Runs `roadmap experiment body-schema`: progress on stderr, the tables (or JSON) on stdout.
pub fn run_body_schema(args: &BodySchemaArgs) -> anyhow::Result<()> {
    use visual_roadmap_worlds::body::experiment::{format_report, run_body_experiment};
    let report = run_body_experiment(&args.options(), &|line| eprintln!("{line}"))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", format_report(&report));
    }
    Ok(())
}
