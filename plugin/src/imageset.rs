//! Image sets as assets: a `*.imageset.ron` manifest names an image-set folder, its views,
//! its image names (or `poses.csv` gives them) and the bake options; the [`ImageSetLoader`]
//! reads every file through the `AssetServer` (so they are the asset's loader dependencies
//! and work from any asset source) and bakes the same [`RoadmapAsset`] a baked
//! `*.roadmap.ron` gives, off the main thread, in its own rayon pool of cores - 1.

use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};
use std::task::{Poll, Waker};

use bevy::asset::io::Reader;
use bevy::asset::{AssetLoader, AssetPath, LoadContext};
use bevy::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;
use visual_roadmap::bake::{
    BakeError, BakeOptions, BuilderChoice, LabelMethod, LabelOptions, MaskChoice, Progress,
    WeightChoice, bake_recording, default_metric,
};
use visual_roadmap::idle::{BehaviourConfig, IdleError};
use visual_roadmap::imageset::{ImageSet, ImageSetError, ImageSetFiles, Poses};
use visual_roadmap::knn::{EdgeOptions, EdgeRule};
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::{Roadmap, RoadmapFileError};

use crate::loader::RoadmapAsset;

/// A `*.imageset.ron` manifest: which image set to bake, and how (the options of
/// `roadmap bake`, same defaults). Every field may be left out.
///
/// ```ron
/// (
///     folder: "set",                 // the set, relative to this file
///     views: ["gaze", "head"],       // its view folders under images/ (none: a flat set)
///     // images: ["00000.png", ..], // default: the image column of poses.csv
///     bake: (views: ["head"], label_views: ["gaze", "head"]),
/// )
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImageSetManifest {
    /// The image-set folder, relative to the manifest's folder, or in another asset source
    /// (`"imagesets://office/set"`: a shipping build keeps the set's images out of the
    /// processed assets that way, see `docs/plugin.md`, "Shipping builds"). The roadmap
    /// records the set's path relative to the manifest's folder. Default: `"set"`.
    pub folder: String,
    /// The view folders under `images/` (an asset source cannot be listed, so they are
    /// named here); empty for a flat one-view set (images directly in `images/`).
    /// Default: none.
    pub views: Vec<String>,
    /// The image names; empty (the default) takes them from `poses.csv`'s `image` column.
    pub images: Vec<String>,
    /// Read `poses.csv` (needed when `images` is empty). Default: `true`.
    pub poses: bool,
    /// Read `joints.ron` (joint limits and wrap flags of the pose columns). Default: `false`.
    pub joints: bool,
    /// Read `exemplars.ron` (the semantic categories; needed for idle motion). Default:
    /// `true`.
    pub exemplars: bool,
    /// Read `background/<view>.png` for every view (masks by background difference).
    /// Default: `false`.
    pub backgrounds: bool,
    /// Read the exact foreground masks `masks/<view>/<name>` (`masks/<name>` for a flat set),
    /// one per image of every view, as `ImageSet::open` finds them on disk (a set with masks
    /// is meant for planning: `bake.masks: Auto` stores them). Default: `false`.
    pub exact_masks: bool,
    /// The bake options.
    pub bake: ManifestBake,
}

impl Default for ImageSetManifest {
    fn default() -> Self {
        ImageSetManifest {
            folder: "set".into(),
            views: Vec::new(),
            images: Vec::new(),
            poses: true,
            joints: false,
            exemplars: true,
            backgrounds: false,
            exact_masks: false,
            bake: ManifestBake::default(),
        }
    }
}

/// The bake options of a manifest: `roadmap bake`'s flags, same names and defaults (exact
/// k-NN).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ManifestBake {
    /// Neighbours per image (`-k`). Default: 10.
    pub k: usize,
    /// The metric (`--metric`): `auto`, `pixels`, `projection[:D]`, `pose[:col,..]` or a
    /// weighted sum. Default: `"auto"`.
    pub metric: String,
    /// Which k-NN pairs become edges (`--edges`). Default: `Mutual`.
    pub edges: ManifestEdges,
    /// At most this many edges per node (`--degree-cap`). Default: none.
    pub degree_cap: Option<usize>,
    /// Drop edges longer than this factor times the median k-NN distance (`--prune`).
    /// Default: none.
    pub prune: Option<f32>,
    /// Do not re-add union edges that join components (`--no-reconnect`). Default: `false`.
    pub no_reconnect: bool,
    /// What the edge weights measure (`--weights`). Default: `Auto`.
    pub weights: ManifestWeights,
    /// Views the pixel terms read (`--views`). Default: all, stitched.
    pub views: Vec<String>,
    /// Grayscale pixels (`--grayscale`). Default: `false`.
    pub grayscale: bool,
    /// Integer box-filter downscale (`--downscale`). Default: 1.
    pub downscale: u32,
    /// Seed of random projections (`--seed`). Default: 0.
    pub seed: u64,
    /// Keep a disconnected roadmap (`--allow-disconnected`). Default: `false`.
    pub allow_disconnected: bool,
    /// Store foreground masks (`--masks`). Default: `Auto`.
    pub masks: ManifestMasks,
    /// Foreground threshold (`--mask-threshold`). Default: the CLI's.
    pub mask_threshold: u8,
    /// Label images from `exemplars.ron` (`--no-labels` turns it off). Default: `true`.
    pub labels: bool,
    /// Exemplar votes per image (`--label-k`). Default: 3.
    pub label_k: usize,
    /// Views whose pixels find the nearest exemplars (`--label-views`). Default: the
    /// roadmap's own metric.
    pub label_views: Vec<String>,
    /// Labelling method (`--label-method`). Default: `Votes`.
    pub label_method: ManifestLabelMethod,
}

impl Default for ManifestBake {
    fn default() -> Self {
        ManifestBake {
            k: 10,
            metric: "auto".into(),
            edges: ManifestEdges::Mutual,
            degree_cap: None,
            prune: None,
            no_reconnect: false,
            weights: ManifestWeights::Auto,
            views: Vec::new(),
            grayscale: false,
            downscale: 1,
            seed: 0,
            allow_disconnected: false,
            masks: ManifestMasks::Auto,
            mask_threshold: visual_roadmap::collision::DEFAULT_THRESHOLD,
            labels: true,
            label_k: 3,
            label_views: Vec::new(),
            label_method: ManifestLabelMethod::Votes,
        }
    }
}

/// `edges` of a manifest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ManifestEdges {
    /// Either is among the other's k nearest (the thesis).
    Union,
    /// Each is among the other's k nearest.
    Mutual,
}

/// `weights` of a manifest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ManifestWeights {
    /// Motion with `poses.csv`, else image distance.
    Auto,
    /// The metric's image distance.
    Image,
    /// Joint-space motion.
    Motion,
}

/// `masks` of a manifest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ManifestMasks {
    /// When the set is meant for planning (an obstacle scene).
    Auto,
    /// Always.
    On,
    /// Never.
    Off,
}

/// `label_method` of a manifest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ManifestLabelMethod {
    /// The majority of the k nearest exemplars (the thesis).
    Votes,
    /// The nearest exemplar along the roadmap.
    Geodesic,
}

impl ManifestBake {
    /// The core's bake options for `set`, checked as `roadmap bake` checks its flags (same
    /// messages, with the manifest's field names).
    ///
    /// # Errors
    /// A message naming the field and the fix.
    pub fn options(&self, set: &ImageSet) -> Result<BakeOptions, String> {
        if self.k == 0 {
            return Err(
                "k: 0: every image needs at least one neighbour; use k: 10 (the thesis's value)"
                    .into(),
            );
        }
        if self.downscale == 0 {
            return Err("downscale: 0: use 1 for full size, 2 for half size, ...".into());
        }
        if self.degree_cap == Some(0) {
            return Err(format!(
                "degree_cap: Some(0) leaves no edges; use at least k ({})",
                self.k
            ));
        }
        if let Some(f) = self.prune
            && !(f.is_finite() && f > 0.0)
        {
            return Err(format!(
                "prune: Some({f}): give a positive factor such as 3"
            ));
        }
        if self.label_k == 0 {
            return Err(
                "label_k: 0: each image needs at least one exemplar vote; use e.g. label_k: 5"
                    .into(),
            );
        }
        let base = PixelSpec {
            views: self.views.clone(),
            grayscale: self.grayscale,
            downscale: self.downscale,
        };
        let metric = if self.metric.trim() == "auto" {
            default_metric(set, &base)
        } else {
            MetricSpec::parse(&self.metric, &base, self.seed).map_err(|e| format!("metric: {e}"))?
        };
        let labels = self.labels.then(|| LabelOptions {
            method: match self.label_method {
                ManifestLabelMethod::Votes => LabelMethod::Votes,
                ManifestLabelMethod::Geodesic => LabelMethod::Geodesic,
            },
            k: self.label_k,
            metric: (!self.label_views.is_empty()).then(|| {
                MetricSpec::Pixels(PixelSpec {
                    views: self.label_views.clone(),
                    grayscale: self.grayscale,
                    downscale: self.downscale,
                })
            }),
        });
        Ok(BakeOptions {
            k: self.k,
            metric,
            builder: BuilderChoice::Exact,
            allow_disconnected: self.allow_disconnected,
            labels,
            masks: match self.masks {
                ManifestMasks::Auto => MaskChoice::Auto,
                ManifestMasks::On => MaskChoice::On,
                ManifestMasks::Off => MaskChoice::Off,
            },
            mask_threshold: self.mask_threshold,
            edges: EdgeOptions::from_settings(
                match self.edges {
                    ManifestEdges::Union => EdgeRule::Union,
                    ManifestEdges::Mutual => EdgeRule::Mutual,
                },
                self.degree_cap,
                self.prune,
                self.no_reconnect,
            ),
            weights: match self.weights {
                ManifestWeights::Auto => WeightChoice::Auto,
                ManifestWeights::Image => WeightChoice::Image,
                ManifestWeights::Motion => WeightChoice::Motion,
            },
        })
    }
}

impl ImageSetManifest {
    /// The core bake's stages expected for this manifest before the set is read (the
    /// progress estimate; refined from the set once it is built).
    fn expected_stages(&self) -> usize {
        // `auto` is the pose metric for a set with poses meant for planning (masks).
        let metric = self.bake.metric.trim();
        let pose_only =
            metric.starts_with("pose") || (metric == "auto" && self.poses && self.exact_masks);
        // Decoding and the exact k-NN for a pixel metric; neither for a pose metric.
        let mut n = 2 * usize::from(!pose_only);
        if self.exemplars && self.bake.labels {
            n += 1 + usize::from(!self.bake.label_views.is_empty());
        }
        if self.bake.masks == ManifestMasks::On
            || (self.bake.masks == ManifestMasks::Auto && self.exact_masks)
        {
            n += 2;
        }
        n
    }
}

/// Per-asset load settings of an image set (a `.meta` file or
/// `AssetServer::load_with_settings`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ImageSetLoaderSettings {
    /// The behaviour of the idle model; `None` (the default) takes the plugin's.
    pub behaviour: Option<BehaviourConfig>,
    /// Bake options replacing the manifest's `bake`; `None` (the default) keeps them.
    pub bake: Option<ManifestBake>,
}

/// Loads `*.imageset.ron` manifests into [`RoadmapAsset`]s: every file of the set read
/// through the `LoadContext` (loader dependencies: editing one reloads the asset under
/// Bevy's file watcher), then baked by the core in the loader's rayon pool (cores - 1
/// threads, at least 1), so the main thread and one core stay free for the game.
#[derive(Debug, Clone, Default, TypePath)]
pub struct ImageSetLoader {
    /// The behaviour config used when the load settings give none.
    pub behaviour: BehaviourConfig,
    /// Where the loader reports its loads' progress (the plugin shares it as the
    /// [`ImageSetBakes`] resource).
    pub progress: ImageSetBakes,
}

/// Why an image set did not load.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ImageSetLoaderError {
    /// The manifest could not be read.
    #[error("{path}: could not read the manifest: {source}")]
    Io {
        /// The manifest's asset path.
        path: PathBuf,
        /// The reader's error.
        source: std::io::Error,
    },
    /// The manifest is not valid RON of an [`ImageSetManifest`].
    #[error(
        "{path}:{line}:{col}: {message}; to fix this, write the manifest as \
         `(folder: \"set\", views: [\"head\"], bake: (..))` (fields of ImageSetManifest)"
    )]
    Manifest {
        /// The manifest's asset path.
        path: PathBuf,
        /// Line of the error (1-based).
        line: usize,
        /// Column (1-based).
        col: usize,
        /// The parser's message.
        message: String,
    },
    /// A file of the set could not be read through the asset source.
    #[error(
        "{manifest}: cannot read {file} of the image set `{folder}`: {message}; to fix this, \
         check the manifest's `folder`, `views` and `images` against the set"
    )]
    Read {
        /// The manifest's asset path.
        manifest: PathBuf,
        /// The manifest's `folder`.
        folder: String,
        /// The file's asset path.
        file: String,
        /// The asset reader's message.
        message: String,
    },
    /// The manifest's bake options are invalid.
    #[error("{path}: bake options: {message}")]
    Options {
        /// The manifest's asset path.
        path: PathBuf,
        /// What is wrong and the fix.
        message: String,
    },
    /// The set's contents (the same checks and messages as `roadmap bake`).
    #[error(transparent)]
    ImageSet(#[from] ImageSetError),
    /// The bake failed (the same messages as `roadmap bake`).
    #[error(transparent)]
    Bake(Box<BakeError>),
    /// The baked roadmap did not round-trip (a bug: the core rejected its own output).
    #[error(transparent)]
    Roadmap(Box<RoadmapFileError>),
    /// The idle model could not be built.
    #[error("{path}: cannot build the idle-motion model: {source}")]
    Idle {
        /// The manifest's asset path.
        path: PathBuf,
        /// The core's error.
        source: IdleError,
    },
    /// The bake panicked (a bug; the message is the panic's).
    #[error("{path}: the bake failed unexpectedly: {message}")]
    Panicked {
        /// The manifest's asset path.
        path: PathBuf,
        /// The panic message.
        message: String,
    },
}

impl From<BakeError> for ImageSetLoaderError {
    fn from(e: BakeError) -> Self {
        ImageSetLoaderError::Bake(Box::new(e))
    }
}

impl From<RoadmapFileError> for ImageSetLoaderError {
    fn from(e: RoadmapFileError) -> Self {
        ImageSetLoaderError::Roadmap(Box::new(e))
    }
}

/// The stage name of the loader's own first stage: reading the set's files through the
/// asset source.
pub const READING_STAGE: &str = "reading the image set";

/// Where an image-set bake stands: the stage running (the loader's [`READING_STAGE`], then
/// the core bake's own stages: `decode images`, `k-NN (exact)`, `labels from exemplars`,
/// ...) and how far it is. Read it from the [`ImageSetBakes`] resource.
#[derive(Debug, Clone, PartialEq)]
pub struct BakeStatus {
    /// The stage running (the last one once `finished`).
    pub stage: String,
    /// How far the stage is, 0 to 1.
    pub stage_fraction: f32,
    /// How far the whole load is, 0 to 1, never decreasing: (stages done + the stage's
    /// fraction) / the stages expected for the manifest's options (`stages`); 1 once
    /// `finished`.
    pub fraction: f32,
    /// The stages done, in order.
    pub completed: Vec<String>,
    /// The stages expected (the loader's estimate from the options; grows if the bake runs
    /// more).
    pub stages: usize,
    /// The load ended (the asset's `LoadState` says whether it loaded or failed).
    pub finished: bool,
}

/// The progress of every image-set load, by manifest asset path: inserted as a resource by
/// `RoadmapAssetPlugin` and shared with its [`ImageSetLoader`]. An entry appears when a load
/// of that path starts, is updated from the bake pool while it runs (a progress bar reads it
/// each frame) and stays, `finished`, until the next load of the same path.
///
/// ```no_run
/// use bevy::prelude::*;
/// use bevy_visual_roadmap::ImageSetBakes;
///
/// fn show(bakes: Res<ImageSetBakes>) {
///     if let Some(s) = bakes.get("office/office.imageset.ron") {
///         info!("{}: {:.0} % ({:.0} % of the load)", s.stage, 100.0 * s.stage_fraction, 100.0 * s.fraction);
///     }
/// }
/// ```
#[derive(Resource, Debug, Clone, Default)]
pub struct ImageSetBakes {
    board: Arc<Mutex<HashMap<AssetPath<'static>, Arc<Mutex<BakeStatus>>>>>,
}

impl ImageSetBakes {
    /// The status of the latest load of the manifest at `path` (`None`: none started).
    pub fn get<'a>(&self, path: impl Into<AssetPath<'a>>) -> Option<BakeStatus> {
        let path = path.into();
        let board = self.board.lock().unwrap_or_else(|e| e.into_inner());
        board
            .get(&path)
            .map(|s| s.lock().unwrap_or_else(|e| e.into_inner()).clone())
    }

    /// The status of the latest load of the image set behind `handle`.
    pub fn of(&self, server: &AssetServer, handle: &Handle<RoadmapAsset>) -> Option<BakeStatus> {
        self.get(server.get_path(handle.id())?)
    }

    /// A tracker for a new load of `path`, replacing the previous entry.
    fn start(&self, path: AssetPath<'static>, stages: usize) -> Tracker {
        let status = Arc::new(Mutex::new(BakeStatus {
            stage: READING_STAGE.into(),
            stage_fraction: 0.0,
            fraction: 0.0,
            completed: Vec::new(),
            stages: stages.max(1),
            finished: false,
        }));
        self.board
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(path, status.clone());
        Tracker {
            status,
            open: Mutex::new(Vec::new()),
        }
    }
}

/// Feeds one load's [`BakeStatus`]: the loader's reads and the core's [`Progress`] calls
/// (stages may nest: the labels stage decodes its label views inside it). Dropping it marks
/// the load finished (also on an error or a panic).
struct Tracker {
    status: Arc<Mutex<BakeStatus>>,
    /// The open stages, innermost last: name, units done, units in all.
    open: Mutex<Vec<(String, u64, u64)>>,
}

impl Tracker {
    /// Applies `f` to the open stages and the status, then recomputes the status from the
    /// innermost open stage.
    fn apply(&self, f: impl FnOnce(&mut Vec<(String, u64, u64)>, &mut BakeStatus)) {
        let mut open = self.open.lock().unwrap_or_else(|e| e.into_inner());
        let mut s = self.status.lock().unwrap_or_else(|e| e.into_inner());
        f(&mut open, &mut s);
        match open.last() {
            Some((name, done, total)) => {
                s.stage.clone_from(name);
                s.stage_fraction = (*done as f32 / (*total).max(1) as f32).clamp(0.0, 1.0);
            }
            None => s.stage_fraction = 0.0,
        }
        s.stages = s.stages.max(s.completed.len() + open.len()).max(1);
        let done = s.completed.len() as f32 + s.stage_fraction;
        let overall = (done / s.stages as f32).clamp(0.0, 1.0);
        s.fraction = s.fraction.max(overall);
    }

    /// Sets the stages expected in all.
    fn expect(&self, stages: usize) {
        self.apply(|_, s| s.stages = stages.max(1));
    }

    /// Sets the innermost stage's units to `done` of `total`.
    fn restart_units(&self, done: u64, total: u64) {
        self.apply(|open, _| {
            if let Some(top) = open.last_mut() {
                top.1 = done;
                top.2 = total.max(1);
            }
        });
    }
}

impl Progress for Tracker {
    fn start(&self, stage: &str, total: u64) {
        self.apply(|open, _| open.push((stage.to_string(), 0, total.max(1))));
    }

    fn inc(&self, n: u64) {
        self.apply(|open, _| {
            if let Some(top) = open.last_mut() {
                top.1 = (top.1 + n).min(top.2);
            }
        });
    }

    fn finish(&self) {
        self.apply(|open, s| {
            if let Some((name, ..)) = open.pop() {
                s.completed.push(name);
            }
        });
    }
}

impl Drop for Tracker {
    fn drop(&mut self) {
        let mut s = self.status.lock().unwrap_or_else(|e| e.into_inner());
        s.finished = true;
        s.fraction = 1.0;
    }
}

/// The stages a bake of `set` with `opts` runs, as the core's `bake_recording` starts them
/// (an estimate for the progress bar: the tracker grows it if more come).
fn expected_core_stages(set: &ImageSet, opts: &BakeOptions) -> usize {
    let decodes = |m: &MetricSpec| usize::from(!matches!(m, MetricSpec::Pose { .. }));
    // A pixel metric decodes the images, then the exact k-NN runs as a stage; a pose-only
    // metric does neither (its k-d tree builds the lists at once).
    let mut n = 2 * decodes(&opts.metric);
    if let (Some(lo), Some(_)) = (&opts.labels, set.exemplars()) {
        n += 1;
        if lo.method == LabelMethod::Votes
            && let Some(m) = &lo.metric
        {
            n += decodes(m);
        }
    }
    let planning = set
        .views()
        .iter()
        .any(|v| v.has_masks() || v.obstacle_scene_path().is_some())
        || set.has_scenes();
    if matches!(opts.masks, MaskChoice::On) || (matches!(opts.masks, MaskChoice::Auto) && planning)
    {
        // The foreground masks, after a mean background of each view that has neither
        // exact masks nor a background image.
        n += 1 + set
            .views()
            .iter()
            .filter(|v| !v.has_masks() && v.background_path().is_none())
            .count();
    }
    n
}

/// `target` relative to `from_dir`, both normalised asset paths (no file system involved):
/// `..` for each of `from_dir`'s components past the common prefix, then the rest of
/// `target`, `/`-separated; `.` when they are equal.
fn relative_asset_path(target: &Path, from_dir: &Path) -> String {
    let parts = |p: &Path| -> Vec<String> {
        p.components()
            .filter_map(|c| match c {
                Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
                Component::ParentDir => Some("..".into()),
                _ => None,
            })
            .collect()
    };
    let (t, f) = (parts(target), parts(from_dir));
    let common = t.iter().zip(&f).take_while(|(a, b)| a == b).count();
    let mut out: Vec<String> = std::iter::repeat_n("..".to_string(), f.len() - common).collect();
    out.extend(t[common..].iter().cloned());
    if out.is_empty() {
        ".".into()
    } else {
        out.join("/")
    }
}

/// The bake pool: cores - 1 threads (at least 1), created on first use.
fn bake_pool() -> &'static rayon::ThreadPool {
    static POOL: OnceLock<rayon::ThreadPool> = OnceLock::new();
    POOL.get_or_init(|| {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        rayon::ThreadPoolBuilder::new()
            .num_threads(cores.saturating_sub(1).max(1))
            .thread_name(|i| format!("visual-roadmap-bake-{i}"))
            .build()
            .expect("a rayon pool of at least one thread")
    })
}

/// Runs `job` in the bake pool; the future resolves with its result (a panic becomes
/// `Err(message)`).
async fn in_bake_pool<T: Send + 'static>(
    job: impl FnOnce() -> T + Send + 'static,
) -> Result<T, String> {
    type Slot<T> = Arc<Mutex<(Option<Result<T, String>>, Option<Waker>)>>;
    let slot: Slot<T> = Arc::new(Mutex::new((None, None)));
    let theirs = slot.clone();
    bake_pool().spawn(move || {
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job)).map_err(|p| {
            p.downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "panic".into())
        });
        let mut g = theirs.lock().unwrap_or_else(|e| e.into_inner());
        g.0 = Some(result);
        if let Some(w) = g.1.take() {
            w.wake();
        }
    });
    std::future::poll_fn(move |cx| {
        let mut g = slot.lock().unwrap_or_else(|e| e.into_inner());
        match g.0.take() {
            Some(r) => Poll::Ready(r),
            None => {
                g.1 = Some(cx.waker().clone());
                Poll::Pending
            }
        }
    })
    .await
}

impl ImageSetLoader {
    /// Reads `rel` of the set through the load context (a loader dependency).
    async fn read(
        ctx: &mut LoadContext<'_>,
        manifest: &ImageSetManifest,
        folder: &AssetPath<'static>,
        rel: &str,
    ) -> Result<Vec<u8>, ImageSetLoaderError> {
        let path = folder
            .resolve_str(rel)
            .map_err(|e| ImageSetLoaderError::Read {
                manifest: ctx.path().path().to_path_buf(),
                folder: manifest.folder.clone(),
                file: format!("{folder}/{rel}"),
                message: e.to_string(),
            })?;
        ctx.read_asset_bytes(path.clone())
            .await
            .map_err(|e| ImageSetLoaderError::Read {
                manifest: ctx.path().path().to_path_buf(),
                folder: manifest.folder.clone(),
                file: path.to_string(),
                message: e.to_string(),
            })
    }
}

impl AssetLoader for ImageSetLoader {
    type Asset = RoadmapAsset;
    type Settings = ImageSetLoaderSettings;
    type Error = ImageSetLoaderError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        settings: &ImageSetLoaderSettings,
        ctx: &mut LoadContext<'_>,
    ) -> Result<RoadmapAsset, ImageSetLoaderError> {
        let manifest_path = ctx.path().path().to_path_buf();
        let tracker = Arc::new(self.progress.start(ctx.path().clone_owned(), 1));
        let mut bytes = Vec::new();
        reader
            .read_to_end(&mut bytes)
            .await
            .map_err(|source| ImageSetLoaderError::Io {
                path: manifest_path.clone(),
                source,
            })?;
        let mut manifest: ImageSetManifest =
            ron::Options::default().from_bytes(&bytes).map_err(|e| {
                ImageSetLoaderError::Manifest {
                    path: manifest_path.clone(),
                    line: e.span.start.line,
                    col: e.span.start.col,
                    message: e.code.to_string(),
                }
            })?;
        if let Some(b) = &settings.bake {
            manifest.bake = b.clone();
        }
        tracker.expect(1 + manifest.expected_stages());
        let folder = ctx
            .path()
            .resolve_embed_str(&manifest.folder)
            .map_err(|e| ImageSetLoaderError::Read {
                manifest: manifest_path.clone(),
                folder: manifest.folder.clone(),
                file: manifest.folder.clone(),
                message: e.to_string(),
            })?;
        // The set's root as messages name it: its asset path (e.g. `office/set`).
        let root = folder.path().to_path_buf();
        // What the roadmap records as its image set: the set's path relative to the
        // manifest's folder (`set`; `office/set` for `imagesets://office/set` beside a manifest
        // at the root), as `roadmap bake` records it for a roadmap saved beside the manifest.
        let image_set_ref = relative_asset_path(
            folder.path(),
            ctx.path().path().parent().unwrap_or(Path::new("")),
        );
        let mut files = ImageSetFiles::new();
        let mut optional = Vec::new();
        if manifest.poses {
            optional.push("poses.csv".to_string());
        }
        if manifest.joints {
            optional.push("joints.ron".to_string());
        }
        if manifest.exemplars {
            optional.push("exemplars.ron".to_string());
        }
        if manifest.backgrounds {
            optional.extend(manifest.views.iter().map(|v| format!("background/{v}.png")));
        }
        // The reading stage's total: the optional files, then the images once named.
        tracker.start(READING_STAGE, optional.len() as u64);
        let mut read = 0;
        for rel in optional {
            let b = Self::read(ctx, &manifest, &folder, &rel).await?;
            files.insert(rel, b);
            read += 1;
            tracker.inc(1);
        }
        let names = if manifest.images.is_empty() {
            let Some(csv) = files.get("poses.csv") else {
                return Err(ImageSetLoaderError::Options {
                    path: manifest_path,
                    message: "no image names: list them in `images`, or keep `poses: true` so \
                              that poses.csv's image column gives them"
                        .into(),
                });
            };
            Poses::image_names(csv, &root.join("poses.csv"))?
        } else {
            manifest.images.clone()
        };
        let mut view_dirs: Vec<String> = if manifest.views.is_empty() {
            vec!["images".into()]
        } else {
            manifest
                .views
                .iter()
                .map(|v| format!("images/{v}"))
                .collect()
        };
        if manifest.exact_masks {
            let masks: Vec<String> = view_dirs
                .iter()
                .map(|d| d.replacen("images", "masks", 1))
                .collect();
            view_dirs.extend(masks);
        }
        tracker.restart_units(read, read + (view_dirs.len() * names.len()) as u64);
        for dir in &view_dirs {
            for name in &names {
                let rel = format!("{dir}/{name}");
                let b = Self::read(ctx, &manifest, &folder, &rel).await?;
                files.insert(rel, b);
                tracker.inc(1);
            }
        }
        tracker.finish();
        let behaviour = settings
            .behaviour
            .clone()
            .unwrap_or_else(|| self.behaviour.clone());
        let path = manifest_path.clone();
        in_bake_pool(move || -> Result<RoadmapAsset, ImageSetLoaderError> {
            let set = ImageSet::from_files(&root, &manifest.views, &names, &files)?;
            drop(files);
            let opts =
                manifest
                    .bake
                    .options(&set)
                    .map_err(|message| ImageSetLoaderError::Options {
                        path: path.clone(),
                        message,
                    })?;
            tracker.expect(1 + expected_core_stages(&set, &opts));
            let (roadmap, _) = bake_recording(&set, &opts, image_set_ref, tracker.as_ref())?;
            // Exactly what the baked file gives: written, then read back through the same
            // checks as a `*.roadmap.ron`.
            let text = roadmap.to_ron_string()?;
            let roadmap = Roadmap::from_bytes(text.as_bytes(), &path)?;
            RoadmapAsset::new(roadmap, &behaviour)
                .map_err(|source| ImageSetLoaderError::Idle { path, source })
        })
        .await
        .map_err(|message| ImageSetLoaderError::Panicked {
            path: manifest_path,
            message,
        })?
    }

    fn extensions(&self) -> &[&str] {
        &["imageset.ron"]
    }
}
