//! The bake pipeline: image set -> representation -> k-NN graph -> [`Roadmap`].
//!
//! `roadmap bake` is a thin shell over [`bake`]; tests and other tools call it directly.

use crate::collision::{NodeMasks, RleMask};
use crate::features::{LinksError, PointsError};
use crate::graph::Components;
use crate::imageset::{ImageSet, ImageSetError, PixelOptions, PoseParam};
use crate::kernels::Metric;
use crate::knn::EdgeOptions;
use crate::knn::{self, ApproxParams, KnnError};
use crate::matrix::{F32Rows, U8Rows};
use crate::repr::pixels::PixelL2;
use crate::repr::projection::{F32L2, GaussianProjection, ProjectionError};
use crate::repr::{Combined, MetricSpec, PixelSpec, PoseMetric};
use crate::roadmap::{
    BakeParams, Builder, EdgeWeights, MaskSource, Roadmap, RoadmapFileError, ViewInfo,
};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use thiserror::Error;

/// Pairs sampled to measure each combined-metric term's scale.
const SCALE_PAIRS: usize = 4096;
/// Seed of the scale sampling (fixed: bakes are deterministic).
const SCALE_SEED: u64 = 0x5CA1E;

/// Which k-NN builder to use.
#[derive(Debug, Clone, PartialEq)]
pub enum BuilderChoice {
    /// Exact k-NN.
    Exact,
    /// Approximate k-NN (random projection candidates, exact re-rank); with `measure_recall`
    /// the exact graph is built too and the recall reported.
    Fast {
        /// Parameters of the approximate builder.
        params: ApproxParams,
        /// Dimensions of the candidate projection.
        projection_dims: usize,
        /// Seed of the candidate projection.
        seed: u64,
        /// Also build the exact graph and report recall against it.
        measure_recall: bool,
        /// Hold the lists to a recall target checked on sampled nodes, widening the
        /// candidates until its 95 % lower confidence bound reaches it
        /// ([`knn::approximate_to_recall`]); `None` builds once with `params`.
        target_recall: Option<knn::RecallTarget>,
    },
}

/// Everything `bake` needs besides the image set.
#[derive(Debug, Clone)]
pub struct BakeOptions {
    /// Neighbours per node (thesis: 10).
    pub k: usize,
    /// The representation and metric.
    pub metric: MetricSpec,
    /// The builder.
    pub builder: BuilderChoice,
    /// Accept a disconnected graph (a warning instead of an error).
    pub allow_disconnected: bool,
    /// Robot foreground masks stored for collision tests (thesis "Interval Based RLE").
    pub masks: MaskChoice,
    /// Foreground threshold for masks by background difference (per-channel absolute
    /// difference greater than this); see `docs/collision.md`.
    pub mask_threshold: u8,
    /// Semantic labelling from the set's `exemplars.ron` (thesis Algorithm "Learning
    /// Probabilities of Semantic Categories"); `None` skips it.
    pub labels: Option<LabelOptions>,
    /// Which k-NN pairs become edges (union, mutual, degree cap, pruning).
    pub edges: EdgeOptions,
    /// What the edge weights measure.
    pub weights: WeightChoice,
}

/// What the edge weights of a bake measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WeightChoice {
    /// [`EdgeWeights::Motion`] when the set has `poses.csv`, [`EdgeWeights::Image`]
    /// otherwise.
    #[default]
    Auto,
    /// Always the metric's distance.
    Image,
    /// Joint-space motion (an error without `poses.csv`).
    Motion,
}

/// Whether to store foreground masks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaskChoice {
    /// When the set is meant for planning: it has `masks/`, an `obstacle_scene/` or
    /// `scenes/`.
    Auto,
    /// Always (from `masks/`, else `background/`, else the mean image).
    On,
    /// Never.
    Off,
}

/// How images are labelled from exemplars.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelOptions {
    /// Exemplar votes per image (the k nearest exemplars).
    pub k: usize,
    /// The metric for finding exemplars; `None` = the roadmap's own metric (the thesis).
    /// Used by [`LabelMethod::Votes`].
    pub metric: Option<MetricSpec>,
    /// How labels are assigned.
    pub method: LabelMethod,
}

/// Labelling algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelMethod {
    /// The thesis: the majority of the k nearest exemplars under a metric.
    Votes,
    /// The nearest exemplar along the baked roadmap (geodesic distance on the k-NN graph).
    Geodesic,
}

impl Default for LabelOptions {
    fn default() -> Self {
        LabelOptions {
            k: 3,
            metric: None,
            method: LabelMethod::Votes,
        }
    }
}

/// Progress reporting for long stages (the CLI shows bars; tests pass [`NoProgress`]).
pub trait Progress: Sync {
    /// A stage of `total` units starts.
    fn start(&self, stage: &str, total: u64);
    /// `n` more units are done.
    fn inc(&self, n: u64);
    /// The current stage is done.
    fn finish(&self);
}

/// Reports nothing.
pub struct NoProgress;
impl Progress for NoProgress {
    fn start(&self, _: &str, _: u64) {}
    fn inc(&self, _: u64) {}
    fn finish(&self) {}
}

/// What a bake did, for the summary.
#[derive(Debug, Clone)]
pub struct BakeReport {
    /// Nodes.
    pub nodes: usize,
    /// Undirected edges.
    pub edges: usize,
    /// Smallest and largest degree.
    pub degree_range: (usize, usize),
    /// Connected-component sizes, largest first.
    pub components: Vec<usize>,
    /// Wall time per stage.
    pub stages: Vec<(String, Duration)>,
    /// Recall@k of the fast builder against exact, when measured.
    pub recall: Option<knn::Recall>,
    /// The fast builder's recall on its sampled nodes and its lower confidence bound, when
    /// it was held to a target.
    pub sampled_recall: Option<knn::SampledRecall>,
    /// Notes from reading the set (skipped files) and warnings.
    pub notes: Vec<String>,
}

/// Why a bake failed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum BakeError {
    /// Reading the image set failed.
    #[error(transparent)]
    ImageSet(#[from] ImageSetError),
    /// The k-NN search failed (e.g. k >= n).
    #[error(transparent)]
    Knn(#[from] KnnError),
    /// `k` is 0.
    #[error("k must be at least 1")]
    ZeroK,
    /// A random projection or projected vectors are invalid.
    #[error(transparent)]
    Projection(#[from] ProjectionError),
    /// The pixel metric names a view the set does not have.
    #[error(
        "view {view:?} is not in {} (views: {})",
        .set.display(),
        .views.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(", ")
    )]
    UnknownView {
        /// The requested view.
        view: String,
        /// The image set's folder.
        set: PathBuf,
        /// The set's views.
        views: Vec<String>,
    },
    /// The pose metric on a set without `poses.csv`.
    #[error("the pose metric needs {}, which this set does not have", .path.display())]
    NoPoses {
        /// Where `poses.csv` was looked for.
        path: PathBuf,
    },
    /// The pose metric names a column `poses.csv` does not have.
    #[error("pose column {column:?} is not in poses.csv (columns: {})", .columns.join(", "))]
    UnknownPoseColumn {
        /// The requested column.
        column: String,
        /// The file's columns.
        columns: Vec<String>,
    },
    /// The ITP metric without readable tracked points.
    #[error("the itp metric needs tracked points: {0}")]
    TrackedPoints(#[from] PointsError),
    /// The ST-H metric without a readable `links.ron`.
    #[error("the st-h metric needs the set's links.ron: {source}")]
    LinkPalette {
        /// Why `links.ron` could not be read.
        source: LinksError,
    },
    /// A combined metric inside a combined metric.
    #[error("a combined metric cannot contain another combination")]
    NestedCombination,
    /// Recorded term scales that do not match the metric's terms.
    #[error("{recorded} scales recorded for a metric of {terms} terms")]
    ScaleCount {
        /// Scales recorded.
        recorded: usize,
        /// Terms of the metric.
        terms: usize,
    },
    /// No background to compute foreground masks against: the view has no images.
    #[error("view {view:?} has no images to average")]
    NoImagesToAverage {
        /// The view's name.
        view: String,
    },
    /// A view's exact masks disappeared while the masks were computed.
    #[error("view {view} lost its masks/ folder")]
    MasksMissing {
        /// The view's index.
        view: usize,
    },
    /// The graph is disconnected.
    #[error(
        "the k = {k} roadmap is disconnected: {count} components of sizes {sizes}. Raise -k (e.g. -k {suggest}) so every image links to the rest, or pass --allow-disconnected to keep it"
    )]
    Disconnected {
        /// k used.
        k: usize,
        /// Number of components.
        count: usize,
        /// Their sizes (abbreviated).
        sizes: String,
        /// A k to try.
        suggest: usize,
    },
    /// Building the roadmap failed.
    #[error(transparent)]
    File(#[from] RoadmapFileError),
    /// Computing masks failed.
    #[error(transparent)]
    Collision(#[from] crate::collision::CollisionError),
    /// Reading link colours failed.
    #[error(transparent)]
    Links(#[from] LinksError),
    /// Labelling from exemplars failed.
    #[error("labelling from {}: {source}", .path.display())]
    Semantics {
        /// The exemplars file.
        path: std::path::PathBuf,
        /// What went wrong.
        source: crate::semantics::SemanticsError,
    },
}

/// Bakes a roadmap of `set`. `out_dir` is the folder the roadmap will be written to (the
/// image-set path is recorded relative to it).
///
/// # Complexity
/// Dominated by the k-NN search: exact O(n^2 d) time, O(n d) memory for n images of d
/// values; fast O(n d D + n^2 D + n c d) for projection dims D and c candidates.
pub fn bake(
    set: &ImageSet,
    opts: &BakeOptions,
    out_dir: &Path,
    progress: &dyn Progress,
) -> Result<(Roadmap, BakeReport), BakeError> {
    let rel = crate::roadmap::relative_path(set.root(), out_dir);
    bake_recording(set, opts, rel, progress)
}

/// [`bake`] for a set that is not on disk (an [`ImageSet::from_files`], read by an asset
/// loader): the roadmap records `image_set_ref` as its image-set path (the set's folder
/// relative to where the roadmap would be saved, e.g. `set`) instead of a path computed on
/// the file system. Same roadmap as [`bake`] otherwise, byte for byte.
///
/// # Complexity
/// As [`bake`].
pub fn bake_recording(
    set: &ImageSet,
    opts: &BakeOptions,
    image_set_ref: String,
    progress: &dyn Progress,
) -> Result<(Roadmap, BakeReport), BakeError> {
    let rel = image_set_ref;
    let n = set.len();
    if opts.k == 0 {
        return Err(BakeError::ZeroK);
    }
    if opts.k >= n {
        return Err(KnnError::KTooLarge { k: opts.k, n }.into());
    }
    let mut stages = Vec::new();
    let mut notes: Vec<String> = set.notes().to_vec();
    let t = Instant::now();
    let built = build_metric(set, &opts.metric, None, progress)?;
    let metric = built.metric()?;
    stages.push(("load + represent".to_string(), t.elapsed()));

    let inc = |d: u64| progress.inc(d);
    let t = Instant::now();
    let mut sampled_recall = None;
    let (lists, recall) = match &opts.builder {
        BuilderChoice::Exact => match pose_index(set, &opts.metric)? {
            // A pose-only metric: the pose index gives the exact builder's lists, ties and
            // all (tests/pose_index.rs), 31-38x faster on 20,000 arm poses (docs/knn.md).
            Some(index) => (index.knn_lists(opts.k)?, None),
            None => {
                progress.start("k-NN (exact)", knn::exact_progress_total(n));
                let l = knn::exact(metric.as_ref(), opts.k, &inc)?;
                progress.finish();
                (l, None)
            }
        },
        BuilderChoice::Fast {
            params,
            projection_dims,
            seed,
            measure_recall,
            target_recall,
        } => match coarse_space(&built, *projection_dims, *seed)? {
            None => {
                notes.push("the metric has no pixel term: the fast builder has nothing to speed up, used the exact builder".into());
                progress.start("k-NN (exact)", knn::exact_progress_total(n));
                let l = knn::exact(metric.as_ref(), opts.k, &inc)?;
                progress.finish();
                (l, None)
            }
            Some(coarse) => {
                progress.start("k-NN (fast)", 2 * n as u64);
                let l = match target_recall {
                    Some(t) => {
                        let (l, r) = knn::approximate_to_recall(
                            metric.as_ref(),
                            &coarse,
                            opts.k,
                            params,
                            t,
                            &inc,
                        )?;
                        sampled_recall = Some(r);
                        l
                    }
                    None => knn::approximate(metric.as_ref(), &coarse, opts.k, params, &inc)?,
                };
                progress.finish();
                let recall = if *measure_recall {
                    progress.start("k-NN (exact, for recall)", knn::exact_progress_total(n));
                    let e = knn::exact(metric.as_ref(), opts.k, &inc)?;
                    progress.finish();
                    Some(knn::recall(&l, &e))
                } else {
                    None
                };
                (l, recall)
            }
        },
    };
    stages.push(("k-NN graph".to_string(), t.elapsed()));
    let mut edges = knn::select_edges(&lists, &opts.edges);
    let weights = match (opts.weights, set.poses()) {
        (WeightChoice::Image, _) | (WeightChoice::Auto, None) => EdgeWeights::Image,
        (WeightChoice::Motion | WeightChoice::Auto, Some(p)) => {
            for e in &mut edges {
                e.2 = motion_length(p.params(), p.row(e.0 as usize), p.row(e.1 as usize));
            }
            EdgeWeights::Motion
        }
        (WeightChoice::Motion, None) => {
            return Err(BakeError::NoPoses {
                path: set.root().join("poses.csv"),
            });
        }
    };
    let graph = crate::graph::Graph::from_edges(n, &edges)
        .expect("k-NN ids are in range, distances finite and >= 0");
    let comps = Components::compute(&graph, None);
    if !comps.is_connected() {
        let sizes = abbreviate(&comps.sizes);
        if !opts.allow_disconnected {
            return Err(BakeError::Disconnected {
                k: opts.k,
                count: comps.count(),
                sizes,
                suggest: (opts.k * 2).min(n - 1),
            });
        }
        notes.push(format!(
            "warning: the roadmap is disconnected ({} components of sizes {sizes})",
            comps.count()
        ));
    }

    let builder = match &opts.builder {
        BuilderChoice::Exact => Builder::Exact,
        BuilderChoice::Fast {
            params,
            projection_dims,
            seed,
            ..
        } => Builder::Fast {
            projection_dims: *projection_dims,
            // The candidates the accepted lists were built with (widened to the target).
            candidates: sampled_recall
                .as_ref()
                .map_or(params.candidates, |r| r.candidates),
            seed: *seed,
        },
    };
    let bake = BakeParams {
        k: opts.k,
        metric: opts.metric.clone(),
        metric_scales: built.scales().to_vec(),
        builder,
        allow_disconnected: opts.allow_disconnected,
        edges: opts.edges,
        weights,
    };
    let views = set.views().iter().map(ViewInfo::from).collect();
    let (params, poses): (Vec<PoseParam>, Option<&[f64]>) = match set.poses() {
        Some(p) => (p.params().to_vec(), Some(p.values())),
        None => (Vec::new(), None),
    };
    let mut report = BakeReport {
        nodes: n,
        edges: graph.edge_count(),
        degree_range: graph.degree_range(),
        components: comps.sizes.clone(),
        stages,
        recall,
        sampled_recall,
        notes,
    };
    let mut roadmap = Roadmap::new(rel, bake, views, params, set.names().to_vec(), poses, graph)?;
    if let (Some(lo), Some(ex)) = (&opts.labels, set.exemplars()) {
        let t = Instant::now();
        let exemplars: Vec<(String, Vec<usize>)> = ex
            .categories()
            .iter()
            .map(|c| (c.name.clone(), c.nodes.clone()))
            .collect();
        let err = |source| BakeError::Semantics {
            path: set.root().join("exemplars.ron"),
            source,
        };
        progress.start("labels from exemplars", 1);
        let labels = match &lo.metric {
            _ if lo.method == LabelMethod::Geodesic => {
                crate::semantics::geodesic_labels(roadmap.graph(), &exemplars).map_err(err)?
            }
            None => {
                crate::semantics::learn_labels(metric.as_ref(), &exemplars, lo.k).map_err(err)?
            }
            Some(spec) => {
                let built = build_metric(set, spec, None, progress)?;
                let m = built.metric()?;
                crate::semantics::learn_labels(m.as_ref(), &exemplars, lo.k).map_err(err)?
            }
        };
        progress.finish();
        roadmap.set_semantics(labels)?;
        report.stages.push(("labels".to_string(), t.elapsed()));
    }
    let want_masks = match opts.masks {
        MaskChoice::On => true,
        MaskChoice::Off => false,
        MaskChoice::Auto => {
            set.views()
                .iter()
                .any(|v| v.has_masks() || v.obstacle_scene_path().is_some())
                || set.has_scenes()
        }
    };
    if want_masks {
        let t = Instant::now();
        let (masks, sources) = node_masks(set, opts.mask_threshold, progress)?;
        roadmap.set_masks(masks, sources, opts.mask_threshold)?;
        report.stages.push(("masks".to_string(), t.elapsed()));
    }
    Ok((roadmap, report))
}

/// The background of view `vi`: `background/<view>.png` when the set has it, else the mean
/// of the view's images (the thesis's background subtraction), with which of the two it is.
pub fn view_background(
    set: &ImageSet,
    vi: usize,
    progress: &dyn Progress,
) -> Result<(image::RgbImage, MaskSource), BakeError> {
    if let Some(bg) = set.load_background(vi)? {
        return Ok((bg, MaskSource::Background));
    }
    let view = &set.views()[vi];
    progress.start("mean background", set.len() as u64);
    let mut mean = crate::collision::MeanBackground::new(view.width, view.height);
    for i in 0..set.len() {
        mean.add(&set.load_image(vi, i)?)?;
        progress.inc(1);
    }
    progress.finish();
    let bg = mean.mean().ok_or_else(|| BakeError::NoImagesToAverage {
        view: view.name.clone(),
    })?;
    Ok((bg, MaskSource::MeanImage))
}

/// The robot foreground mask of every image in every view (thesis "Collision Detection in
/// VCS"): the set's exact `masks/` where given, else the difference from `background/`, else
/// from the mean image of the view, above `threshold`.
///
/// # Complexity
/// O(n P) time for n configurations of P pixels, parallel; O(P) memory per thread plus the
/// masks (O(runs)).
pub fn node_masks(
    set: &ImageSet,
    threshold: u8,
    progress: &dyn Progress,
) -> Result<(NodeMasks, Vec<MaskSource>), BakeError> {
    use crate::collision::{foreground_mask, mask_from_image};
    use rayon::prelude::*;
    let mut sources = Vec::new();
    // `None`: the view's exact masks are read.
    let mut backgrounds = Vec::new();
    for (vi, view) in set.views().iter().enumerate() {
        if view.has_masks() {
            sources.push(MaskSource::Exact);
            backgrounds.push(None);
        } else {
            let (bg, source) = view_background(set, vi, progress)?;
            sources.push(source);
            backgrounds.push(Some(bg));
        }
    }
    progress.start("foreground masks", set.len() as u64);
    let per_node: Vec<Vec<RleMask>> = (0..set.len())
        .into_par_iter()
        .map(|i| {
            let masks = (0..set.views().len())
                .map(|vi| match &backgrounds[vi] {
                    None => {
                        let m = set
                            .load_mask(vi, i)?
                            .ok_or(BakeError::MasksMissing { view: vi })?;
                        Ok(mask_from_image(&image::DynamicImage::ImageLuma8(m)))
                    }
                    Some(bg) => Ok(foreground_mask(&set.load_image(vi, i)?, bg, threshold)?),
                })
                .collect::<Result<Vec<_>, BakeError>>();
            progress.inc(1);
            masks
        })
        .collect::<Result<_, _>>()?;
    progress.finish();
    let sizes = set.views().iter().map(|v| (v.width, v.height)).collect();
    Ok((NodeMasks::new(sizes, per_node)?, sources))
}

fn abbreviate(sizes: &[usize]) -> String {
    let mut s: Vec<String> = sizes.iter().take(8).map(|x| x.to_string()).collect();
    if sizes.len() > 8 {
        s.push(format!("... ({} more)", sizes.len() - 8));
    }
    s.join(", ")
}

/// A metric's data built over an image set (pixels, projections, pose tables); the
/// [`Metric`] itself borrows it ([`BuiltMetric::metric`]).
pub struct BuiltMetric {
    terms: Vec<(f64, TermData)>,
    /// Per-term scales (empty for a single, uncombined term).
    scales: Vec<f64>,
}

enum TermData {
    Pixels(std::sync::Arc<U8Rows>),
    Projected(F32Rows),
    Pose(PoseMetric),
    Points(crate::features::TrackedPoints),
    Corners(crate::features::LinkCornerSets, f32),
}

impl TermData {
    fn metric(&self) -> Result<Box<dyn Metric + Send + '_>, BakeError> {
        Ok(match self {
            TermData::Pixels(rows) => Box::new(PixelL2::new(rows)),
            TermData::Projected(rows) => Box::new(F32L2::new(rows)?),
            TermData::Pose(m) => Box::new(m.clone()),
            TermData::Points(p) => Box::new(crate::repr::hausdorff::ItpL2::new(p)),
            TermData::Corners(c, penalty) => {
                Box::new(crate::repr::hausdorff::StHausdorff::new(c, *penalty))
            }
        })
    }
}

impl BuiltMetric {
    /// The metric over the built data.
    pub fn metric(&self) -> Result<Box<dyn Metric + Send + '_>, BakeError> {
        if self.scales.is_empty() {
            return self.terms[0].1.metric();
        }
        let terms = self
            .terms
            .iter()
            .map(|(w, t)| Ok((*w, t.metric()?)))
            .collect::<Result<Vec<_>, BakeError>>()?;
        Ok(Box::new(Combined::new(terms, self.scales.clone())))
    }

    /// Per-term scales (empty for a single term).
    pub fn scales(&self) -> &[f64] {
        &self.scales
    }
}

/// Builds the metric `spec` over the images of `set`. `scales` given (from a baked roadmap)
/// are used as they are; otherwise they are measured.
pub fn build_metric(
    set: &ImageSet,
    spec: &MetricSpec,
    scales: Option<&[f64]>,
    progress: &dyn Progress,
) -> Result<BuiltMetric, BakeError> {
    let mut terms = Vec::new();
    let mut pixel_cache: Vec<(PixelSpec, std::sync::Arc<U8Rows>)> = Vec::new();
    for (w, term) in spec.terms() {
        let data = match term {
            MetricSpec::Pixels(px) | MetricSpec::Projection { pixels: px, .. } => {
                let rows = match pixel_cache.iter().find(|(p, _)| p == px) {
                    Some((_, r)) => r.clone(),
                    None => {
                        let r = std::sync::Arc::new(load_pixels(set, px, progress)?);
                        pixel_cache.push((px.clone(), r.clone()));
                        r
                    }
                };
                if let MetricSpec::Projection { dims, seed, .. } = term {
                    progress.start("random projection", 1);
                    let p = project(&rows, *dims, *seed)?;
                    progress.finish();
                    TermData::Projected(p)
                } else {
                    TermData::Pixels(rows)
                }
            }
            MetricSpec::Pose { params } => TermData::Pose(pose_metric(set, params)?),
            MetricSpec::PoseProjection { params, dims, seed } => {
                let m = pose_metric(set, params)?;
                TermData::Projected(crate::repr::actuator::project_poses(
                    m.params(),
                    m.values(),
                    *dims,
                    *seed,
                )?)
            }
            MetricSpec::TrackedPoints => {
                let views: Vec<String> = set.views().iter().map(|v| v.name.clone()).collect();
                let points = crate::features::TrackedPoints::read(set.root(), &views, set.names())?;
                TermData::Points(points)
            }
            MetricSpec::CornerHausdorff => {
                let views: Vec<String> = set.views().iter().map(|v| v.name.clone()).collect();
                let palette = crate::features::LinkPalette::read(&set.root().join("links.ron"))
                    .map_err(|source| BakeError::LinkPalette { source })?;
                progress.start("Shi-Tomasi corners", set.len() as u64);
                let corners = crate::features::LinkCornerSets::compute(
                    views.clone(),
                    &palette,
                    &crate::features::ShiTomasiParams::default(),
                    set.len(),
                    |i| {
                        let imgs = (0..views.len())
                            .map(|v| set.load_image(v, i))
                            .collect::<Result<Vec<_>, _>>()
                            .map_err(BakeError::from);
                        progress.inc(1);
                        imgs
                    },
                )?;
                progress.finish();
                let v = &set.views()[0];
                let diagonal = ((v.width as f32).powi(2) + (v.height as f32).powi(2)).sqrt();
                TermData::Corners(corners, diagonal)
            }
            MetricSpec::Combined(_) => {
                return Err(BakeError::NestedCombination);
            }
        };
        terms.push((w, data));
    }
    if !matches!(spec, MetricSpec::Combined(_)) {
        return Ok(BuiltMetric {
            terms,
            scales: Vec::new(),
        });
    }
    let scales: Vec<f64> = match scales {
        Some(s) if s.len() == terms.len() => s.to_vec(),
        Some(s) => {
            return Err(BakeError::ScaleCount {
                recorded: s.len(),
                terms: terms.len(),
            });
        }
        None => terms
            .iter()
            .map(|(_, t)| {
                Ok(Combined::measure_scale(
                    t.metric()?.as_ref(),
                    SCALE_PAIRS,
                    SCALE_SEED,
                ))
            })
            .collect::<Result<_, BakeError>>()?,
    };
    Ok(BuiltMetric { terms, scales })
}

fn project(rows: &U8Rows, dims: usize, seed: u64) -> Result<F32Rows, BakeError> {
    Ok(GaussianProjection::new(rows.dim(), dims, seed)?.project(rows)?)
}

fn load_pixels(
    set: &ImageSet,
    px: &PixelSpec,
    progress: &dyn Progress,
) -> Result<U8Rows, BakeError> {
    let opts = PixelOptions {
        grayscale: px.grayscale,
        downscale: px.downscale,
    };
    let views: Vec<usize> = if px.views.is_empty() {
        (0..set.views().len()).collect()
    } else {
        px.views
            .iter()
            .map(|name| {
                set.view_index(name).ok_or_else(|| BakeError::UnknownView {
                    view: name.clone(),
                    set: set.root().to_path_buf(),
                    views: set.views().iter().map(|v| v.name.clone()).collect(),
                })
            })
            .collect::<Result<_, _>>()?
    };
    progress.start("decode images", set.len() as u64);
    let inc = |d: u64| progress.inc(d);
    let rows = set.load_pixels_of(&views, &opts, &inc)?;
    progress.finish();
    Ok(rows)
}

/// An edge's motion length: the pose metric (theta-G: radians summed over angle columns,
/// the short way round only for wrapping ones, plus the Euclidean norm of linear columns) as
/// `f32`, clamped to be finite and >= 0.
fn motion_length(params: &[PoseParam], a: &[f64], b: &[f64]) -> f32 {
    let d = crate::imageset::pose::pose_distance(params, a, b) as f32;
    if d.is_finite() { d.max(0.0) } else { f32::MAX }
}

/// The metric a bake uses when none is asked for: the pose metric (thesis "theta-G") for a
/// robot set with poses (one with `poses.csv` and `masks/`, an `obstacle_scene/` or
/// `scenes/`), else pixels under `base`. Measured in `docs/knn.md` ("Edge rules").
pub fn default_metric(set: &ImageSet, base: &PixelSpec) -> MetricSpec {
    let planning = set
        .views()
        .iter()
        .any(|v| v.has_masks() || v.obstacle_scene_path().is_some())
        || set.has_scenes();
    if planning && set.poses().is_some() {
        MetricSpec::Pose { params: Vec::new() }
    } else {
        MetricSpec::Pixels(base.clone())
    }
}

/// The pose index for a metric that is the pose metric alone, where its k-d tree serves
/// (up to [`knn::pose_index::MAX_TREE_COLUMNS`] columns, finite poses); `None` otherwise.
fn pose_index(
    set: &ImageSet,
    spec: &MetricSpec,
) -> Result<Option<knn::pose_index::PoseIndex>, BakeError> {
    let MetricSpec::Pose { params } = spec else {
        return Ok(None);
    };
    let m = pose_metric(set, params)?;
    Ok(
        knn::pose_index::PoseIndex::with_default_wrap(m.params(), m.values())
            .ok()
            .filter(knn::pose_index::PoseIndex::uses_tree),
    )
}

fn pose_metric(set: &ImageSet, params: &[String]) -> Result<PoseMetric, BakeError> {
    let poses = set.poses().ok_or_else(|| BakeError::NoPoses {
        path: set.root().join("poses.csv"),
    })?;
    let all = poses.params();
    let cols: Vec<usize> = if params.is_empty() {
        (0..all.len()).collect()
    } else {
        params
            .iter()
            .map(|name| {
                poses
                    .param_index(name)
                    .ok_or_else(|| BakeError::UnknownPoseColumn {
                        column: name.clone(),
                        columns: all.iter().map(|p| p.name.clone()).collect(),
                    })
            })
            .collect::<Result<_, _>>()?
    };
    let mut values = Vec::with_capacity(set.len() * cols.len());
    for i in 0..set.len() {
        let row = poses.row(i);
        values.extend(cols.iter().map(|&c| row[c]));
    }
    Ok(PoseMetric::new(
        cols.iter().map(|&c| all[c].clone()).collect(),
        values,
    ))
}

/// The cheap space the fast builder searches for candidates: every pixel term projected to
/// `dims` dimensions, every term scaled by its weight / scale, poses embedded (angles as
/// points on a circle of that radius, so small chords match arcs). `None` when no term reads
/// pixels (then exact search is as cheap).
fn coarse_space(built: &BuiltMetric, dims: usize, seed: u64) -> Result<Option<F32Rows>, BakeError> {
    if !built
        .terms
        .iter()
        .any(|(_, t)| matches!(t, TermData::Pixels(..)))
    {
        return Ok(None);
    }
    let mut parts: Vec<(F32Rows, f64)> = Vec::new();
    for (i, (w, t)) in built.terms.iter().enumerate() {
        let w = w / built.scales.get(i).copied().unwrap_or(1.0);
        match t {
            TermData::Pixels(rows) => parts.push((project(rows, dims, seed)?, w)),
            TermData::Projected(p) => parts.push((p.clone(), w)),
            TermData::Points(_) | TermData::Corners(..) => {}
            TermData::Pose(m) => {
                let ps = m.params();
                let dim: usize = ps.iter().map(|p| if p.is_angle() { 2 } else { 1 }).sum();
                let mut v = Vec::with_capacity(m.len() * dim);
                for i in 0..m.len() {
                    for (p, &x) in ps.iter().zip(m.row(i)) {
                        if p.is_angle() {
                            let r = p.to_radians(x);
                            v.extend([r.cos() as f32, r.sin() as f32]);
                        } else {
                            v.push(x as f32);
                        }
                    }
                }
                parts.push((F32Rows::new(m.len(), dim, v), w));
            }
        }
    }
    if parts.len() == 1 && parts[0].1 == 1.0 {
        return Ok(parts.pop().map(|p| p.0));
    }
    let n = parts[0].0.len();
    let dim: usize = parts.iter().map(|(p, _)| p.dim()).sum();
    let mut out = Vec::with_capacity(n * dim);
    for i in 0..n {
        for (p, w) in &parts {
            out.extend(p.row(i).iter().map(|&x| (x as f64 * w) as f32));
        }
    }
    Ok(Some(F32Rows::new(n, dim, out)))
}
