//! `roadmap experiment local-planners`: the thesis's table "% bad edges remaining" (ch. 4
//! "Empirical Analysis: Metrics and local planners") and the fraction of unsafe edges against
//! the number of images (figure "Comparison of Metrics"), reproduced on a generated arm set.
//!
//! ```text
//! image set ─> node masks, obstacle masks ─> free nodes
//!     │                                        │
//!     ├─> Img L2 | RP L2 | theta-G | ITP L2 | ST-H ─> k-NN graph on the first N images,
//!     │                                               edges between free nodes kept
//!     └─> gold standard (joint interpolation at 1°) per edge: bad = unsafe
//!                   planners none | LTS | ITP | JNST reject edges ─> % bad among the rest
//! ```
//!
//! The core of the experiment ([`evaluate`]) takes the gold standard as a function, so it is
//! tested on synthetic data; [`run_local_planners`] wires it to a generated set's
//! `world.ron` through the worlds module.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use crate::robots::{CheckMode, TruthSet};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;
use visual_roadmap::collision::{
    CollisionError, DEFAULT_THRESHOLD, LocalPlanner, MeanBackground, NodeMasks, ObstacleMasks,
    RleMask, foreground_mask, mask_from_image,
};
use visual_roadmap::features::{
    LinkCornerSets, LinkPalette, LinksError, PointsError, ShiTomasiParams, TrackedPoints,
};
use visual_roadmap::graph::{Graph, NodeId};
use visual_roadmap::imageset::{ImageSet, ImageSetError, PixelOptions};
use visual_roadmap::knn::{KnnError, Metric, exact};
use visual_roadmap::local_planner::{DEFAULT_SEGMENT_RADIUS_PX, Itp, Jnst, LocalPlannerError, Lts};
use visual_roadmap::matrix::{F32Rows, U8Rows};
use visual_roadmap::repr::{
    F32L2, GaussianProjection, ItpL2, PixelL2, PoseMetric, ProjectionError, StHausdorff,
};

/// Errors of the local-planner experiment.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// Reading the image set failed.
    #[error(transparent)]
    ImageSet(#[from] ImageSetError),
    /// `links.ron` is missing or bad.
    #[error(transparent)]
    Links(#[from] LinksError),
    /// `points/<view>.csv` is missing or bad.
    #[error(transparent)]
    Points(#[from] PointsError),
    /// Masks do not fit together.
    #[error(transparent)]
    Collision(#[from] CollisionError),
    /// k-NN search failed.
    #[error(transparent)]
    Knn(#[from] KnnError),
    /// Random projection failed.
    #[error(transparent)]
    Projection(#[from] ProjectionError),
    /// A planner could not be built.
    #[error(transparent)]
    Planner(#[from] LocalPlannerError),
    /// The set lacks what a metric or planner needs.
    #[error("{0}")]
    Missing(String),
    /// An option is out of range.
    #[error("{0}")]
    BadOption(String),
    /// Writing the output failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The ground truth (world.ron, poses) could not be read.
    #[error("ground truth: {0}")]
    Truth(String),
}

/// The five metric columns of the thesis's table.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, clap::ValueEnum,
)]
pub enum MetricKind {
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

impl MetricKind {
    /// All five, in the thesis's column order.
    pub const ALL: [MetricKind; 5] = [
        MetricKind::Img,
        MetricKind::Rp,
        MetricKind::Theta,
        MetricKind::Itp,
        MetricKind::Sth,
    ];

    /// The thesis's column label.
    pub fn label(self) -> &'static str {
        match self {
            MetricKind::Img => "Img L2",
            MetricKind::Rp => "RP L2",
            MetricKind::Theta => "theta-G",
            MetricKind::Itp => "ITP L2",
            MetricKind::Sth => "ST-H",
        }
    }

    fn column(self) -> usize {
        self as usize
    }
}

/// Planner rows of the table, in the thesis's order.
pub const PLANNERS: [&str; 4] = ["none", "LTS", "ITP", "JNST"];

/// The thesis's Table "metrics_n_lp" (% bad edges remaining, 3-link arm, 20,000 nodes,
/// k = 10): rows none, LTS, ITP, JNST; columns as [`MetricKind::ALL`].
pub const THESIS_TABLE: [[f64; 5]; 4] = [
    [10.59, 10.79, 1.25, 0.39, 0.55],
    [9.18, 9.34, 0.43, 0.09, 0.19],
    [7.97, 8.11, 0.17, 0.11, 0.12],
    [9.58, 9.74, 0.16, 0.12, 0.12],
];

/// Which nodes the k-NN search runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum KnnOn {
    /// The thesis's order: the roadmap is built on every image, then colliding nodes and
    /// their edges are removed.
    All,
    /// The k-NN graph is built on the free nodes only (free nodes near the obstacle find
    /// replacement neighbours, often across it).
    Free,
}

/// Options of [`evaluate`].
#[derive(Debug, Clone, PartialEq)]
pub struct EvalConfig {
    /// Neighbours per node (thesis: 10).
    pub k: usize,
    /// Metric columns to compute.
    pub metrics: Vec<MetricKind>,
    /// Set sizes (prefixes of the set) for the unsafe-fraction sweep, ascending; the largest
    /// is also the table's size.
    pub sizes: Vec<usize>,
    /// Random-projection dimensions (thesis: 2000).
    pub rp_dims: usize,
    /// Seed of the projection matrix.
    pub seed: u64,
    /// Half-width of the ITP / JNST segments, pixels.
    pub segment_radius_px: f32,
    /// Where the k-NN search runs.
    pub knn_on: KnnOn,
}

/// What [`evaluate`] needs, loaded from an image set.
pub struct ExperimentInputs {
    /// Foreground of every node in every view.
    pub masks: Arc<NodeMasks>,
    /// The obstacle, one mask per view.
    pub obstacle: ObstacleMasks,
    /// Stitched RGB pixels per node (Img L2, RP L2).
    pub pixels: Option<U8Rows>,
    /// Joint angles (theta-G).
    pub poses: Option<PoseMetric>,
    /// Tracked points (ITP L2 and the ITP planner).
    pub points: Option<Arc<TrackedPoints>>,
    /// Per-link Shi-Tomasi corners (ST-H and the JNST planner).
    pub corners: Option<Arc<LinkCornerSets>>,
    /// What a link empty in one image only adds to ST-H, pixels.
    pub st_h_empty_penalty: f32,
}

/// One cell group of the table: a metric's graph and what each planner leaves of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricResult {
    /// The metric.
    pub metric: MetricKind,
    /// Edges between free nodes.
    pub edges: usize,
    /// Of those, unsafe by the gold standard.
    pub bad: usize,
    /// Of the bad ones, those with an end the gold standard itself finds colliding (nodes our
    /// obstacle foreground calls free): no planner working on the images can reject them.
    pub bad_at_ends: usize,
    /// Per planner row (none, LTS, ITP, JNST): `(kept, bad kept)`; `None` where the planner
    /// lacks its data.
    pub planners: Vec<Option<(usize, usize)>>,
}

impl MetricResult {
    /// % of the edges the planner keeps that are bad (the table's definition).
    pub fn pct_of_kept(&self, row: usize) -> Option<f64> {
        self.planners[row].map(|(kept, bad)| {
            if kept == 0 {
                0.0
            } else {
                100.0 * bad as f64 / kept as f64
            }
        })
    }

    /// % of all edges (before the planner) that are bad and kept.
    pub fn pct_of_all(&self, row: usize) -> Option<f64> {
        self.planners[row].map(|(_, bad)| {
            if self.edges == 0 {
                0.0
            } else {
                100.0 * bad as f64 / self.edges as f64
            }
        })
    }

    /// % of the good edges the planner rejects.
    pub fn pct_good_rejected(&self, row: usize) -> Option<f64> {
        let good = self.edges - self.bad;
        self.planners[row].map(|(kept, bad)| {
            let good_kept = kept - bad;
            if good == 0 {
                0.0
            } else {
                100.0 * (good - good_kept) as f64 / good as f64
            }
        })
    }
}

/// One point of the unsafe-fraction sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// Images used (a prefix of the set).
    pub images: usize,
    /// Free ones among them.
    pub free: usize,
    /// Per metric: (edges, bad edges).
    pub per_metric: Vec<(MetricKind, usize, usize)>,
}

/// The experiment's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Images of the table (the largest size).
    pub images: usize,
    /// Free nodes among them.
    pub free: usize,
    /// k.
    pub k: usize,
    /// Where the k-NN search ran.
    pub knn_on: KnnOn,
    /// The table.
    pub table: Vec<MetricResult>,
    /// The sweep, ascending sizes.
    pub sweep: Vec<SweepPoint>,
    /// Named phases and their wall-clock seconds.
    pub timings: Vec<(String, f64)>,
}

/// A metric restricted to a list of items.
struct Subset<'a, M: Metric> {
    inner: &'a M,
    ids: &'a [usize],
}

impl<M: Metric> Metric for Subset<'_, M> {
    fn len(&self) -> usize {
        self.ids.len()
    }
    fn distance(&self, i: usize, j: usize) -> f32 {
        self.inner.distance(self.ids[i], self.ids[j])
    }
}

fn gather_u8(rows: &U8Rows, ids: &[usize]) -> U8Rows {
    let mut data = Vec::with_capacity(ids.len() * rows.dim());
    for &i in ids {
        data.extend_from_slice(rows.row(i));
    }
    U8Rows::new(ids.len(), rows.dim(), data)
}

fn gather_f32(rows: &F32Rows, ids: &[usize]) -> F32Rows {
    let mut data = Vec::with_capacity(ids.len() * rows.dim());
    for &i in ids {
        data.extend_from_slice(rows.row(i));
    }
    F32Rows::new(ids.len(), rows.dim(), data)
}

/// k-NN graph over `ids` under `metric`, as global edges `(u < v)` (the whole graph, colliding
/// nodes included: LTS needs their images in the neighbourhoods).
fn knn_edges<M: Metric>(
    metric: &M,
    ids: &[usize],
    k: usize,
) -> Result<Vec<(NodeId, NodeId, f32)>, ExperimentError> {
    let lists = exact(metric, k, &|_| {})?;
    let g = lists.to_graph();
    let mut out: Vec<(NodeId, NodeId, f32)> = g
        .edges()
        .map(|(a, b, w)| (ids[a as usize] as NodeId, ids[b as usize] as NodeId, w))
        .map(|(u, v, w)| if u < v { (u, v, w) } else { (v, u, w) })
        .collect();
    out.sort_by_key(|a| (a.0, a.1));
    Ok(out)
}

/// Runs the experiment on loaded inputs; `gold(u, v)` is the gold standard (true = the
/// motion is safe). Deterministic for the same inputs.
///
/// # Complexity
/// Per metric and size N: O(N² · d) for the exact k-NN search (d = cost of a distance), then
/// O(E · (G + P)) for E edges, G the gold-standard cost and P a planner's.
pub fn evaluate(
    inputs: &ExperimentInputs,
    cfg: &EvalConfig,
    gold: &(dyn Fn(NodeId, NodeId) -> bool + Sync),
    log: &(dyn Fn(&str) + Sync),
) -> Result<Report, ExperimentError> {
    let n_all = inputs.masks.node_count();
    let mut sizes = cfg.sizes.clone();
    sizes.sort_unstable();
    sizes.dedup();
    sizes.retain(|&s| s > 0);
    let Some(&n_max) = sizes.last() else {
        return Err(ExperimentError::BadOption(
            "no set size given (e.g. --sizes 1000,2000,5000)".into(),
        ));
    };
    if n_max > n_all {
        return Err(ExperimentError::BadOption(format!(
            "size {n_max} is larger than the set ({n_all} images); generate more images or lower --sizes"
        )));
    }
    let mut timings = Vec::new();
    let t = Instant::now();
    let free: Vec<bool> = (0..n_all as NodeId)
        .map(|u| !inputs.obstacle.collides(inputs.masks.node(u)))
        .collect();
    timings.push(("free space".to_string(), t.elapsed().as_secs_f64()));

    for &m in &cfg.metrics {
        let missing = match m {
            MetricKind::Img | MetricKind::Rp => inputs.pixels.is_none().then_some("pixels"),
            MetricKind::Theta => inputs.poses.is_none().then_some("poses.csv"),
            MetricKind::Itp => inputs.points.is_none().then_some("points/<view>.csv"),
            MetricKind::Sth => inputs
                .corners
                .is_none()
                .then_some("links.ron (per-link corners)"),
        };
        if let Some(what) = missing {
            return Err(ExperimentError::Missing(format!(
                "metric {} needs {what}, which the set lacks",
                m.label()
            )));
        }
    }
    let projected = if cfg.metrics.contains(&MetricKind::Rp) {
        let px = inputs.pixels.as_ref().expect("checked above");
        let t = Instant::now();
        let p = GaussianProjection::new(px.dim(), cfg.rp_dims, cfg.seed)?
            .project(&px.rows_prefix(n_max))?;
        timings.push((
            format!("random projection to {} dims", cfg.rp_dims),
            t.elapsed().as_secs_f64(),
        ));
        Some(p)
    } else {
        None
    };

    // graphs[size][metric] = (metric, edges between free nodes, all edges)
    type Edges = Vec<(NodeId, NodeId, f32)>;
    let mut graphs: Vec<Vec<(MetricKind, Edges, Edges)>> = Vec::new();
    for &s in &sizes {
        let ids: Vec<usize> = match cfg.knn_on {
            KnnOn::All => (0..s).collect(),
            KnnOn::Free => (0..s).filter(|&u| free[u]).collect(),
        };
        let mut per = Vec::new();
        for &m in &cfg.metrics {
            let t = Instant::now();
            let edges = match m {
                MetricKind::Img => {
                    let rows = gather_u8(inputs.pixels.as_ref().expect("checked"), &ids);
                    knn_edges(&PixelL2::new(&rows), &ids, cfg.k)?
                }
                MetricKind::Rp => {
                    let rows = gather_f32(projected.as_ref().expect("projected"), &ids);
                    knn_edges(&F32L2::new(&rows)?, &ids, cfg.k)?
                }
                MetricKind::Theta => {
                    let pm = inputs.poses.as_ref().expect("checked");
                    knn_edges(
                        &Subset {
                            inner: pm,
                            ids: &ids,
                        },
                        &ids,
                        cfg.k,
                    )?
                }
                MetricKind::Itp => {
                    let pm = ItpL2::new(inputs.points.as_ref().expect("checked"));
                    knn_edges(
                        &Subset {
                            inner: &pm,
                            ids: &ids,
                        },
                        &ids,
                        cfg.k,
                    )?
                }
                MetricKind::Sth => {
                    let pm = StHausdorff::new(
                        inputs.corners.as_ref().expect("checked"),
                        inputs.st_h_empty_penalty,
                    );
                    knn_edges(
                        &Subset {
                            inner: &pm,
                            ids: &ids,
                        },
                        &ids,
                        cfg.k,
                    )?
                }
            };
            let secs = t.elapsed().as_secs_f64();
            log(&format!(
                "  {:>7} images, {:<7}: {} edges, k-NN {:.1} s",
                s,
                m.label(),
                edges.len(),
                secs
            ));
            timings.push((format!("k-NN {} on {} images", m.label(), ids.len()), secs));
            let free_edges: Vec<_> = edges
                .iter()
                .copied()
                .filter(|&(u, v, _)| free[u as usize] && free[v as usize])
                .collect();
            per.push((m, free_edges, edges));
        }
        graphs.push(per);
    }

    // Gold standard once per distinct edge.
    let t = Instant::now();
    let mut all: Vec<(NodeId, NodeId)> = graphs
        .iter()
        .flatten()
        .flat_map(|(_, es, _)| es.iter().map(|&(u, v, _)| (u, v)))
        .collect();
    all.sort_unstable();
    all.dedup();
    log(&format!(
        "  gold standard on {} distinct edges ...",
        all.len()
    ));
    let safe: Vec<bool> = all.par_iter().map(|&(u, v)| gold(u, v)).collect();
    let gold_of: BTreeMap<(NodeId, NodeId), bool> = all.iter().copied().zip(safe).collect();
    // The gold standard on a single pose (an edge from a node to itself).
    let node_gold: Vec<bool> = (0..n_max as NodeId)
        .into_par_iter()
        .map(|u| !free[u as usize] || gold(u, u))
        .collect();
    timings.push(("gold standard".to_string(), t.elapsed().as_secs_f64()));

    let sweep = sizes
        .iter()
        .zip(&graphs)
        .map(|(&s, per)| SweepPoint {
            images: s,
            free: free[..s].iter().filter(|&&f| f).count(),
            per_metric: per
                .iter()
                .map(|(m, es, _)| {
                    (
                        *m,
                        es.len(),
                        es.iter().filter(|e| !gold_of[&(e.0, e.1)]).count(),
                    )
                })
                .collect(),
        })
        .collect();

    // Planners on the largest size.
    let t = Instant::now();
    let main = graphs.last().expect("at least one size");
    let itp = match &inputs.points {
        Some(p) => Some(Itp::new(
            inputs.masks.clone(),
            p.clone(),
            cfg.segment_radius_px,
        )?),
        None => None,
    };
    let jnst = match &inputs.corners {
        Some(c) => Some(Jnst::new(
            inputs.masks.clone(),
            c.clone(),
            cfg.segment_radius_px,
        )?),
        None => None,
    };
    let mut table = Vec::new();
    for (m, edges, all_edges) in main {
        // LTS neighbourhoods come from the roadmap as baked (all images of the size): with
        // only free neighbours the superimposed images could never meet the obstacle.
        let graph = Arc::new(
            Graph::from_edges(n_all, all_edges)
                .map_err(|e| ExperimentError::BadOption(format!("graph: {e}")))?,
        );
        let lts = Lts::new(graph, inputs.masks.clone())?;
        let planners: [Option<&dyn LocalPlanner>; 3] = [
            Some(&lts),
            itp.as_ref().map(|p| p as &dyn LocalPlanner),
            jnst.as_ref().map(|p| p as &dyn LocalPlanner),
        ];
        let verdicts: Vec<[Option<bool>; 3]> = edges
            .par_iter()
            .map(|&(u, v, _)| planners.map(|p| p.map(|p| p.edge_is_safe(u, v, &inputs.obstacle))))
            .collect();
        let bad_of = |e: &(NodeId, NodeId, f32)| !gold_of[&(e.0, e.1)];
        let bad = edges.iter().filter(|e| bad_of(e)).count();
        let bad_at_ends = edges
            .iter()
            .filter(|e| bad_of(e) && !(node_gold[e.0 as usize] && node_gold[e.1 as usize]))
            .count();
        let mut rows = vec![Some((edges.len(), bad))];
        for p in 0..3 {
            if planners[p].is_none() {
                rows.push(None);
                continue;
            }
            let (mut kept, mut bad_kept) = (0, 0);
            for (e, v) in edges.iter().zip(&verdicts) {
                if v[p] == Some(true) {
                    kept += 1;
                    if bad_of(e) {
                        bad_kept += 1;
                    }
                }
            }
            rows.push(Some((kept, bad_kept)));
        }
        table.push(MetricResult {
            metric: *m,
            edges: edges.len(),
            bad,
            bad_at_ends,
            planners: rows,
        });
    }
    timings.push(("local planners".to_string(), t.elapsed().as_secs_f64()));
    Ok(Report {
        images: n_max,
        free: free[..n_max].iter().filter(|&&f| f).count(),
        k: cfg.k,
        knn_on: cfg.knn_on,
        table,
        sweep,
        timings,
    })
}

trait RowsPrefix {
    fn rows_prefix(&self, n: usize) -> U8Rows;
}

impl RowsPrefix for U8Rows {
    fn rows_prefix(&self, n: usize) -> U8Rows {
        U8Rows::new(n, self.dim(), self.rows(0..n).to_vec())
    }
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map_or("-".to_string(), |v| format!("{v:.2}"))
}

/// One Markdown table with a row per planner and, per metric, the two columns `labels`
/// filled by `cells(metric, planner row)`.
fn planner_table(
    s: &mut String,
    r: &Report,
    labels: (&str, &str),
    cells: impl Fn(&MetricResult, usize) -> (String, String),
) {
    use std::fmt::Write as _;
    let mut head = "| planner |".to_string();
    let mut rule = "|---|".to_string();
    for m in &r.table {
        let _ = write!(head, " {} {} | {} |", m.metric.label(), labels.0, labels.1);
        rule.push_str("---|---|");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for (row, name) in PLANNERS.iter().enumerate() {
        let mut line = format!("| {name} |");
        for m in &r.table {
            let (a, b) = cells(m, row);
            let _ = write!(line, " {a} | {b} |");
        }
        let _ = writeln!(s, "{line}");
    }
}

/// The report as Markdown: our table beside the thesis's, the alternative denominators, the
/// sweep and the timings.
pub fn format_report(r: &Report) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "% bad edges remaining (of the edges the planner keeps), {} images ({} free), k = {}, k-NN on {:?} nodes",
        r.images, r.free, r.k, r.knn_on
    );
    let _ = writeln!(s);
    planner_table(&mut s, r, ("ours", "thesis"), |m, row| {
        (
            fmt_opt(m.pct_of_kept(row)),
            format!("{:.2}", THESIS_TABLE[row][m.metric.column()]),
        )
    });
    let _ = writeln!(
        s,
        "\nSame, as % of all edges before the planner (bad and kept / all), and % of good edges rejected:\n"
    );
    planner_table(&mut s, r, ("bad/all", "good rejected"), |m, row| {
        (
            fmt_opt(m.pct_of_all(row)),
            fmt_opt(m.pct_good_rejected(row)),
        )
    });
    let _ = writeln!(s, "\nEdges (free-free) and bad edges per metric: ");
    for m in &r.table {
        let _ = writeln!(
            s,
            "- {}: {} edges, {} bad, of which {} have an end the gold standard finds colliding",
            m.metric.label(),
            m.edges,
            m.bad,
            m.bad_at_ends
        );
    }
    let _ = writeln!(
        s,
        "\nFraction of unsafe edges (%) against the number of images (no local planner):\n"
    );
    let mut head = "| images | free |".to_string();
    let mut rule = "|---|---|".to_string();
    if let Some(p) = r.sweep.first() {
        for (m, _, _) in &p.per_metric {
            let _ = write!(head, " {} |", m.label());
            rule.push_str("---|");
        }
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for p in &r.sweep {
        let mut line = format!("| {} | {} |", p.images, p.free);
        for &(_, e, b) in &p.per_metric {
            let _ = write!(
                line,
                " {} |",
                if e == 0 {
                    "-".to_string()
                } else {
                    format!("{:.2}", 100.0 * b as f64 / e as f64)
                }
            );
        }
        let _ = writeln!(s, "{line}");
    }
    let _ = writeln!(s, "\nTimings:");
    for (name, secs) in &r.timings {
        let _ = writeln!(s, "- {name}: {secs:.1} s");
    }
    s
}

/// Loads the experiment's inputs from an image set: node masks (`masks/` or the difference
/// from `background/` or the mean image, above [`DEFAULT_THRESHOLD`]), the obstacle of
/// `scenes/<scene>/obstacle_scene/<view>.png` (or the set's own `obstacle_scene/` when `scene`
/// is `None`) against the background above `obstacle_threshold`, pixels, poses, tracked points and per-link corners
/// (whichever the set has). Only the first `n` images are read.
pub fn load_inputs(
    set: &ImageSet,
    scene: Option<&str>,
    n: usize,
    need_pixels: bool,
    obstacle_threshold: u8,
) -> Result<ExperimentInputs, ExperimentError> {
    let views = set.views();
    let n = n.min(set.len());
    // Backgrounds: given, else the mean image.
    let mut backgrounds = Vec::new();
    for (v, view) in views.iter().enumerate() {
        let bg = match set.load_background(v)? {
            Some(b) => b,
            None => {
                let mut mean = MeanBackground::new(view.width, view.height);
                for i in 0..set.len() {
                    mean.add(&set.load_image(v, i)?)?;
                }
                mean.mean()
                    .ok_or_else(|| ExperimentError::Missing("the set has no images".into()))?
            }
        };
        backgrounds.push(bg);
    }
    let per_node: Vec<Vec<RleMask>> = (0..n)
        .into_par_iter()
        .map(|i| {
            (0..views.len())
                .map(|v| match set.load_mask(v, i)? {
                    Some(m) => Ok(mask_from_image(&image::DynamicImage::ImageLuma8(m))),
                    None => Ok(foreground_mask(
                        &set.load_image(v, i)?,
                        &backgrounds[v],
                        DEFAULT_THRESHOLD,
                    )?),
                })
                .collect::<Result<Vec<_>, ExperimentError>>()
        })
        .collect::<Result<_, _>>()?;
    let sizes: Vec<(u32, u32)> = views.iter().map(|v| (v.width, v.height)).collect();
    let masks = Arc::new(NodeMasks::new(sizes.clone(), per_node)?);
    let mut obstacle_views = Vec::new();
    for (v, view) in views.iter().enumerate() {
        let img = match scene {
            Some(name) => {
                let file = if view.name.is_empty() { "obstacle_scene.png".to_string() } else { format!("{}.png", view.name) };
                let path = set.root().join("scenes").join(name).join("obstacle_scene").join(file);
                image::open(&path)
                    .map_err(|e| {
                        ExperimentError::Missing(format!(
                            "scene {name:?}: cannot read {}: {e}; name a folder under {}",
                            path.display(),
                            set.root().join("scenes").display()
                        ))
                    })?
                    .to_rgb8()
            }
            None => set.load_obstacle_scene(v)?.ok_or_else(|| {
                ExperimentError::Missing(format!(
                    "view {:?} has no obstacle_scene/ image; give --scene <name> or add obstacle_scene/<view>.png",
                    view.name
                ))
            })?,
        };
        obstacle_views.push(foreground_mask(&img, &backgrounds[v], obstacle_threshold)?);
    }
    let obstacle = ObstacleMasks::new(obstacle_views);
    obstacle.check_against(&sizes)?;
    let names: Vec<String> = set.names()[..n].to_vec();
    let view_names: Vec<String> = views.iter().map(|v| v.name.clone()).collect();
    let pixels = if need_pixels {
        let all = set.load_pixels(&PixelOptions::default(), &|_| {})?;
        Some(all.rows_prefix(n))
    } else {
        None
    };
    let poses = set.poses().map(|p| {
        PoseMetric::new(
            p.params().to_vec(),
            p.values()[..n * p.params().len()].to_vec(),
        )
    });
    let points = if set.root().join("points").is_dir() {
        Some(Arc::new(TrackedPoints::read(
            set.root(),
            &view_names,
            &names,
        )?))
    } else {
        None
    };
    let links = set.root().join("links.ron");
    let corners = if links.is_file() {
        let palette = LinkPalette::read(&links)?;
        let params = ShiTomasiParams::default();
        let c =
            LinkCornerSets::compute::<_, ExperimentError>(view_names, &palette, &params, n, |i| {
                (0..views.len())
                    .map(|v| set.load_image(v, i).map_err(ExperimentError::from))
                    .collect()
            })?;
        Some(Arc::new(c))
    } else {
        None
    };
    let diag = views
        .iter()
        .map(|v| ((v.width as f32).powi(2) + (v.height as f32).powi(2)).sqrt())
        .fold(0.0, f32::max);
    Ok(ExperimentInputs {
        masks,
        obstacle,
        pixels,
        poses,
        points,
        corners,
        st_h_empty_penalty: diag,
    })
}

/// Writes `text` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, text: &str) -> Result<(), ExperimentError> {
    let err = |source| ExperimentError::Write {
        path: path.to_path_buf(),
        source,
    };
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        path.file_name()
            .map_or("out".into(), |f| f.to_string_lossy().into_owned()),
        std::process::id()
    ));
    std::fs::write(&tmp, text).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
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
    pub metrics: Vec<MetricKind>,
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
    /// The validated [`EvalConfig`] for a set of `n` images.
    pub fn config(&self, n: usize) -> Result<EvalConfig, ExperimentError> {
        if self.k == 0 {
            return Err(ExperimentError::BadOption(
                "-k must be at least 1 (the thesis uses 10)".into(),
            ));
        }
        if !(self.segment_radius.is_finite() && self.segment_radius >= 0.0) {
            return Err(ExperimentError::BadOption(format!(
                "--segment-radius {} must be a finite number of pixels >= 0",
                self.segment_radius
            )));
        }
        if self.rp_dims == 0 {
            return Err(ExperimentError::BadOption(
                "--rp-dims must be at least 1 (thesis: 2000)".into(),
            ));
        }
        let mut sizes = if self.sizes.is_empty() {
            let mut s: Vec<usize> = [1000, 2000, 5000, 10000, 20000]
                .into_iter()
                .filter(|&s| s < n)
                .collect();
            s.push(n.min(20000));
            s
        } else {
            self.sizes.clone()
        };
        sizes.sort_unstable();
        sizes.dedup();
        if let Some(&big) = sizes.last()
            && big > n
        {
            return Err(ExperimentError::BadOption(format!(
                "--sizes asks for {big} images but the set has {n}; generate more or lower --sizes"
            )));
        }
        if sizes.first().is_some_and(|&s| s <= self.k) {
            return Err(ExperimentError::BadOption(format!(
                "every size must exceed k = {}",
                self.k
            )));
        }
        let metrics = if self.metrics.is_empty() {
            MetricKind::ALL.to_vec()
        } else {
            self.metrics.clone()
        };
        Ok(EvalConfig {
            k: self.k,
            metrics,
            sizes,
            rp_dims: self.rp_dims,
            seed: self.seed,
            segment_radius_px: self.segment_radius,
            knn_on: self.knn_on,
        })
    }
}

/// Runs `roadmap experiment local-planners`: loads the set, evaluates, returns the report
/// (also written as JSON when asked). Progress lines go to `log` (stderr in the CLI).
pub fn run_local_planners(
    args: &LocalPlannersArgs,
    log: &(dyn Fn(&str) + Sync),
) -> Result<Report, ExperimentError> {
    let t0 = Instant::now();
    let set = ImageSet::open(&args.set)?;
    let truth = TruthSet::open(&args.set).map_err(|e| ExperimentError::Truth(e.to_string()))?;
    let scene = truth
        .scene(args.scene.as_deref())
        .map_err(|e| ExperimentError::Truth(e.to_string()))?;
    let cfg = args.config(set.len())?;
    let n = *cfg.sizes.last().expect("config has sizes");
    log(&format!(
        "loading {} of {} images of {} ...",
        n,
        set.len(),
        args.set.display()
    ));
    let need_pixels = cfg
        .metrics
        .iter()
        .any(|m| matches!(m, MetricKind::Img | MetricKind::Rp));
    let inputs = load_inputs(
        &set,
        args.scene.as_deref(),
        n,
        need_pixels,
        args.obstacle_threshold,
    )?;
    let load_secs = t0.elapsed().as_secs_f64();
    let poses: Vec<Vec<f64>> = set.names()[..n]
        .iter()
        .map(|name| truth.pose(name).map(<[f64]>::to_vec))
        .collect::<Result<_, _>>()
        .map_err(|e| ExperimentError::Truth(e.to_string()))?;
    let mode = args.gold;
    let gold = |u: NodeId, v: NodeId| {
        truth
            .edge_check(&poses[u as usize], &poses[v as usize], scene, mode)
            .safe()
    };
    let mut report = evaluate(&inputs, &cfg, &gold, log)?;
    report
        .timings
        .insert(0, ("load images, masks, features".to_string(), load_secs));
    report
        .timings
        .push(("total".to_string(), t0.elapsed().as_secs_f64()));
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report).expect("report serialises");
        write_atomic(path, &text)?;
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use visual_roadmap::features::LinkCornerSets;

    /// A 1-DOF "robot": a 2x2 square at x = node position on a 40x6 strip; obstacle column
    /// at x = 20; gold standard: the segment between the two positions crosses 19..=21.
    fn inputs(n: usize) -> (ExperimentInputs, Vec<u32>) {
        let (w, h) = (40u32, 6u32);
        let xs: Vec<u32> = (0..n as u32).map(|i| (i * 7919) % 37).collect();
        let masks: Vec<Vec<RleMask>> = xs
            .iter()
            .map(|&x| {
                vec![RleMask::from_predicate(w, h, |i| {
                    let (px, py) = (i as u32 % w, i as u32 / w);
                    px >= x && px < x + 2 && (2..4).contains(&py)
                })]
            })
            .collect();
        let obstacle =
            ObstacleMasks::new(vec![RleMask::from_predicate(w, h, |i| i as u32 % w == 20)]);
        let rows: Vec<Vec<[f32; 2]>> = xs
            .iter()
            .map(|&x| vec![[x as f32, 2.0], [x as f32 + 1.0, 3.0]])
            .collect();
        let points = TrackedPoints::new(
            vec!["v".into()],
            vec![vec![("l".into(), "0".into()), ("l".into(), "1".into())]],
            rows.clone(),
        );
        let mut corners = LinkCornerSets::new(vec!["v".into()], vec!["l".into()]);
        for r in &rows {
            corners.push_node(&[vec![r.clone()]]).unwrap();
        }
        let pixels = U8Rows::new(
            n,
            (w * h) as usize,
            masks
                .iter()
                .flat_map(|m| m[0].to_bits().into_iter().map(|b| if b { 255 } else { 0 }))
                .collect(),
        );
        let poses = PoseMetric::new(
            vec![visual_roadmap::repr::PoseParam::from_name("x")],
            xs.iter().map(|&x| x as f64).collect(),
        );
        (
            ExperimentInputs {
                masks: Arc::new(NodeMasks::new(vec![(w, h)], masks).unwrap()),
                obstacle,
                pixels: Some(pixels),
                poses: Some(poses),
                points: Some(Arc::new(points)),
                corners: Some(Arc::new(corners)),
                st_h_empty_penalty: 50.0,
            },
            xs,
        )
    }

    #[test]
    fn counts_match_a_direct_recount() {
        let (inp, xs) = inputs(60);
        let gold = |u: NodeId, v: NodeId| {
            let (a, b) = (
                xs[u as usize].min(xs[v as usize]),
                xs[u as usize].max(xs[v as usize]),
            );
            // The square spans [x, x + 2): it sweeps [a, b + 2), which must miss column 20.
            !(a <= 20 && b + 1 >= 20)
        };
        let cfg = EvalConfig {
            k: 4,
            metrics: MetricKind::ALL.to_vec(),
            sizes: vec![30, 60],
            rp_dims: 16,
            seed: 1,
            segment_radius_px: 0.5,
            knn_on: KnnOn::All,
        };
        let r = evaluate(&inp, &cfg, &gold, &|_| {}).unwrap();
        assert_eq!(r.table.len(), 5);
        assert_eq!(r.sweep.len(), 2);
        let free = xs.iter().filter(|&&x| !(x == 19 || x == 20)).count();
        assert_eq!(r.free, free);
        for m in &r.table {
            assert!(m.edges > 0);
            // In 1-D, ITP's segments are exactly the swept region: it keeps no bad edge and
            // rejects no good one.
            let (kept_itp, bad_itp) = m.planners[2].unwrap();
            assert_eq!(bad_itp, 0, "{:?}", m.metric);
            assert_eq!(kept_itp, m.edges - m.bad, "{:?}", m.metric);
            for row in 1..4 {
                let (kept, bad) = m.planners[row].unwrap();
                assert!(kept <= m.edges && bad <= m.bad.min(kept));
            }
            // Direct recount of the "none" row from the theta metric's k-NN by brute force.
            if m.metric == MetricKind::Theta {
                let mut want = std::collections::BTreeSet::new();
                for u in 0..60usize {
                    let mut d: Vec<(f64, usize)> = (0..60)
                        .filter(|&v| v != u)
                        .map(|v| ((xs[u] as f64 - xs[v] as f64).abs(), v))
                        .collect();
                    d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    for &(_, v) in &d[..4] {
                        let fu = !(xs[u] == 19 || xs[u] == 20);
                        let fv = !(xs[v] == 19 || xs[v] == 20);
                        if fu && fv {
                            want.insert((u.min(v), u.max(v)));
                        }
                    }
                }
                assert_eq!(m.edges, want.len());
                let bad = want
                    .iter()
                    .filter(|&&(u, v)| !gold(u as NodeId, v as NodeId))
                    .count();
                assert_eq!(m.bad, bad);
            }
        }
        let text = format_report(&r);
        assert!(text.contains("10.59") && text.contains("ST-H"), "{text}");
        // Same inputs, same report.
        assert_eq!(evaluate(&inp, &cfg, &gold, &|_| {}).unwrap().table, r.table);
    }

    #[test]
    fn bad_sizes_are_errors() {
        let (inp, _) = inputs(20);
        let cfg = EvalConfig {
            k: 3,
            metrics: vec![MetricKind::Theta],
            sizes: vec![50],
            rp_dims: 4,
            seed: 0,
            segment_radius_px: 1.0,
            knn_on: KnnOn::Free,
        };
        let e = evaluate(&inp, &cfg, &|_, _| true, &|_| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains("larger than the set"), "{e}");
    }
}
