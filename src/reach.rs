//! Reaching with a body schema (thesis ch. 5, "Learning to Reach"): a roadmap of an agent's
//! own images, its body learned from them ([`crate::collision::self_contact`]), and a reach
//! to a desired image of the hand (or of the whole arm).
//!
//! - The body is learned from the `arm` view; every node gets its **arm mask** (the moving
//!   part), and nodes whose arm lies over the body are removed as obstacle nodes are.
//! - The **obstacle rule** applies over the views that have an obstacle image: obstacles are
//!   seen in the `arm` view only, so the test (and every edge check) runs there, and a
//!   `hand`-only view never hides a collision of the forearm.
//! - The **target** image is placed on the roadmap by its k nearest free images in the
//!   chosen view (pixel L2 on the set's images, grayscale and downscaled as
//!   [`ReachOptions`] say); the path is the shortest path on the roadmap's graph to one of
//!   them, every edge checked by the LTS local planner on the arm masks against the body and
//!   the obstacles.
//! - A target **no image resembles** (its nearest image is no nearer than the bare floor) and
//!   an **unreachable** target (every image that resembles it is blocked, or none of them can
//!   be reached) are errors that say how far the nearest image is.

use std::sync::Arc;

use image::RgbImage;
use rayon::prelude::*;
use thiserror::Error;

use crate::collision::{
    BodyModel, CollisionError, NodeMasks, ObstacleMasks, RleMask, SelfContactOptions, free_space,
};
use crate::graph::{Graph, NodeId, NodeMask};
use crate::imageset::{ImageSet, ImageSetError, PixelOptions};
use crate::local_planner::{LocalPlannerError, Lts};
use crate::matrix::U8Rows;
use crate::planning::{Endpoint, PlanError, Planner};
use crate::roadmap::Roadmap;

/// Errors of reaching.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ReachError {
    /// The roadmap's image set could not be read.
    #[error("reading the roadmap's image set: {0}")]
    ImageSet(#[from] ImageSetError),
    /// A view the body schema needs is missing.
    #[error(
        "the image set has no `{view}` view (views: {available:?}); reach needs a body set with views `arm` and `hand` (`roadmap generate body`)"
    )]
    NoView {
        /// The view asked for.
        view: String,
        /// The set's views.
        available: Vec<String>,
    },
    /// The `arm` view has no bare scene.
    #[error(
        "the image set has no background/arm.png: the body is learned against the bare scene without the agent; add it"
    )]
    NoBackground,
    /// Masks or sizes do not fit.
    #[error(transparent)]
    Collision(#[from] CollisionError),
    /// The local planner could not be built.
    #[error(transparent)]
    LocalPlanner(#[from] LocalPlannerError),
    /// The roadmap and its image set disagree.
    #[error(
        "the roadmap has {roadmap} nodes but its image set has {set} images; re-bake the roadmap"
    )]
    SetChanged {
        /// Nodes of the roadmap.
        roadmap: usize,
        /// Images of the set.
        set: usize,
    },
    /// The target image has another size than the view.
    #[error(
        "the target image is {got_w}x{got_h} but the `{view}` view's images are {want_w}x{want_h}; give a target rendered like the set's images"
    )]
    TargetSize {
        /// The view.
        view: String,
        /// Target width.
        got_w: u32,
        /// Target height.
        got_h: u32,
        /// View width.
        want_w: u32,
        /// View height.
        want_h: u32,
    },
    /// No image of the view resembles the target.
    #[error(
        "no image resembles the target: the nearest, {nearest} (node {node}), is at distance {distance:.1}, no nearer than the bare floor ({floor:.1}); give an image of the agent's own hand (or arm) in that view"
    )]
    NoResemblance {
        /// Nearest node.
        node: NodeId,
        /// Its image name.
        nearest: String,
        /// Its distance to the target.
        distance: f32,
        /// The bare floor's distance to the target.
        floor: f32,
    },
    /// Every image resembling the target is blocked, or none can be reached.
    #[error(
        "the target cannot be reached: {why}; the nearest image, {nearest} (node {node}), is at distance {distance:.1} (bare floor {floor:.1})"
    )]
    Unreachable {
        /// Nearest node (blocked or not).
        node: NodeId,
        /// Its image name.
        nearest: String,
        /// Its distance to the target.
        distance: f32,
        /// The bare floor's distance to the target.
        floor: f32,
        /// What blocks it.
        why: String,
    },
    /// The image set given for the roadmap's poses is not a set of the same poses.
    #[error(
        "{dir} is not a set of the roadmap's poses: it has {set} images, the roadmap {roadmap} nodes (or their names differ); give a set generated with the same seed and count (`roadmap generate body --seed S -n N --age A`)"
    )]
    OtherSet {
        /// The set's folder.
        dir: String,
        /// Its images.
        set: usize,
        /// Nodes of the roadmap.
        roadmap: usize,
    },
    /// The start or another planning input is invalid.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// An obstacle folder could not be read ([`crate::export::obstacles`]).
    #[error(transparent)]
    Obstacles(Box<crate::export::ExportError>),
    /// An obstacle folder has no image for the `arm` view, the one reach checks.
    #[error(
        "{} has no obstacle image for the `arm` view: reach checks the arm against obstacles in the `arm` view, so the folder needs obstacle_scene/arm.png (e.g. <set>/scenes/window)",
        folder.display()
    )]
    ArmUnseen {
        /// The obstacle folder.
        folder: std::path::PathBuf,
    },
}

impl From<crate::export::ExportError> for ReachError {
    fn from(e: crate::export::ExportError) -> Self {
        ReachError::Obstacles(Box::new(e))
    }
}

/// How a body schema is built and queried.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachOptions {
    /// Nearest free images the target is linked to (default 10).
    pub k: usize,
    /// How the body and self-contacts are learned.
    pub self_contact: SelfContactOptions,
    /// Pixels compared for the target: grayscale and downscaled (default grayscale, 2).
    pub pixels: PixelOptions,
    /// Pixels the body is grown by for edge checks only (default 0). A margin cuts off the
    /// motions of poses beside the body (measured in `docs/body-schema.md`).
    pub edge_margin_px: u32,
}

impl Default for ReachOptions {
    fn default() -> Self {
        ReachOptions {
            k: 10,
            self_contact: SelfContactOptions::default(),
            pixels: PixelOptions {
                grayscale: true,
                downscale: 2,
            },
            edge_margin_px: 0,
        }
    }
}

/// Obstacles prepared for reaching: the body and the scene's obstacle in the `arm` view, and
/// the free nodes under them.
#[derive(Debug, Clone)]
pub struct ReachScene {
    /// The obstacle nodes are tested against (`arm` view): the body
    /// ([`BodyModel::body`]), plus the scene's obstacle mask when given.
    pub obstacle: ObstacleMasks,
    /// The obstacle edges are checked against: the same with the body grown by
    /// [`ReachOptions::edge_margin_px`] (a motion between two poses beside the body may graze
    /// it between them).
    pub edge_obstacle: ObstacleMasks,
    /// Free nodes (neither over the body nor touching the obstacle).
    pub free: NodeMask,
}

/// A reach found.
#[derive(Debug, Clone, PartialEq)]
pub struct Reach {
    /// Roadmap nodes from the start to the node nearest the target.
    pub path: Vec<NodeId>,
    /// The end pose (the last node's `poses.csv` row; empty without poses).
    pub end_pose: Vec<f64>,
    /// The last node's distance to the target in the chosen view.
    pub end_distance: f32,
    /// The nearest image's distance to the target (blocked or not).
    pub nearest_distance: f32,
    /// The bare floor's distance to the target.
    pub floor_distance: f32,
    /// Edges the local planner checked.
    pub edges_checked: usize,
}

/// A roadmap of an agent's own images with its body learned: what [`BodySchema::reach`]
/// plans on.
pub struct BodySchema<'r> {
    roadmap: &'r Roadmap,
    /// The roadmap's graph, less the edges [`BodySchema::remove_edges`] took out.
    graph: Graph,
    set: ImageSet,
    model: BodyModel,
    changed: Vec<u64>,
    masks: Arc<NodeMasks>,
    lts: Lts,
    /// Per view of the set: its index for target distances and its background row.
    rows: Vec<(TargetIndex, Vec<u8>)>,
    options: ReachOptions,
}

impl std::fmt::Debug for BodySchema<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BodySchema")
            .field("nodes", &self.changed.len())
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

impl<'r> BodySchema<'r> {
    /// Learns the body from the roadmap's image set (`arm` view against
    /// `background/arm.png`), the arm mask of every node, and loads the pixels of every view
    /// for target distances.
    ///
    /// # Errors
    /// [`ReachError::NoView`], [`ReachError::NoBackground`], image-set errors, a set that no
    /// longer matches the roadmap.
    ///
    /// # Complexity
    /// O(n P) for n images of P pixels (three decodes of each `arm` image, one of each other
    /// view's), parallel.
    pub fn open(roadmap: &'r Roadmap, options: ReachOptions) -> Result<BodySchema<'r>, ReachError> {
        let set = ImageSet::open(roadmap.image_set_path())?;
        if set.len() != roadmap.len() {
            return Err(ReachError::SetChanged {
                roadmap: roadmap.len(),
                set: set.len(),
            });
        }
        Self::with_set(roadmap, set, options)
    }

    /// Like [`BodySchema::open`], but with the images of another set of the same poses (the
    /// thesis's "Growing Body": the roadmap learned at one age used with the images of the
    /// grown body). Node `u` takes the image of the roadmap's name `u` in that set.
    ///
    /// # Errors
    /// As [`BodySchema::open`]; [`ReachError::OtherSet`] when the set's names are not the
    /// roadmap's.
    pub fn open_with_set(
        roadmap: &'r Roadmap,
        set_dir: &std::path::Path,
        options: ReachOptions,
    ) -> Result<BodySchema<'r>, ReachError> {
        let set = ImageSet::open(set_dir)?;
        let names = set.names();
        let same = names.len() == roadmap.len()
            && (0..roadmap.len()).all(|u| names[u] == roadmap.name(u as NodeId));
        if !same {
            return Err(ReachError::OtherSet {
                dir: set_dir.display().to_string(),
                set: set.len(),
                roadmap: roadmap.len(),
            });
        }
        Self::with_set(roadmap, set, options)
    }

    fn with_set(
        roadmap: &'r Roadmap,
        set: ImageSet,
        options: ReachOptions,
    ) -> Result<BodySchema<'r>, ReachError> {
        let arm = view_index(&set, "arm")?;
        let bg = set.load_background(arm)?.ok_or(ReachError::NoBackground)?;
        let model = BodyModel::learn::<ReachError>(
            &bg,
            set.len(),
            |i| Ok(set.load_image(arm, i)?),
            options.self_contact,
        )?;
        let contacts: Vec<(u64, RleMask)> = (0..set.len())
            .into_par_iter()
            .map(|i| -> Result<(u64, RleMask), ReachError> {
                let c = model.contact(&set.load_image(arm, i)?)?;
                let contact = model.is_contact(&c);
                let arm_mask = if contact {
                    c.arm
                } else {
                    c.arm.difference(model.body())
                };
                Ok((c.changed, arm_mask))
            })
            .collect::<Result<_, _>>()?;
        let (changed, arm_masks): (Vec<u64>, Vec<RleMask>) = contacts.into_iter().unzip();
        let masks = Arc::new(NodeMasks::from_flat(vec![bg.dimensions()], arm_masks)?);
        let lts = Lts::new(Arc::new(roadmap.graph().clone()), masks.clone())?;
        let mut rows = Vec::new();
        for v in 0..set.views().len() {
            let r = set.load_pixels_of(&[v], &options.pixels, &|_| {})?;
            let bg = set
                .load_background(v)?
                .unwrap_or_else(|| model.reference().clone());
            let b = options.pixels.pixel_row(&[&bg]);
            rows.push((TargetIndex::new(r), b));
        }
        Ok(BodySchema {
            roadmap,
            graph: roadmap.graph().clone(),
            set,
            model,
            changed,
            masks,
            lts,
            rows,
            options,
        })
    }

    /// What was learned of the body.
    pub fn model(&self) -> &BodyModel {
        &self.model
    }

    /// Whether node `u` was found in self-contact (its arm over the body).
    pub fn in_self_contact(&self, u: NodeId) -> bool {
        self.changed[u as usize] >= self.model.options().min_pixels
    }

    /// Per node, the body pixels its arm changes.
    pub fn changed_pixels(&self) -> &[u64] {
        &self.changed
    }

    /// The arm masks (one view, `arm`) the planner tests.
    pub fn arm_masks(&self) -> &Arc<NodeMasks> {
        &self.masks
    }

    /// Index of view `name` in the set.
    ///
    /// # Errors
    /// [`ReachError::NoView`].
    pub fn view(&self, name: &str) -> Result<usize, ReachError> {
        view_index(&self.set, name)
    }

    /// The body, plus `obstacle` (its `arm`-view mask, e.g. from
    /// [`crate::collision::scene::obstacle_mask`]) when given, and the free nodes.
    ///
    /// # Errors
    /// [`CollisionError::ViewSize`] for an obstacle of another size.
    pub fn scene(&self, obstacle: Option<&RleMask>) -> Result<ReachScene, ReachError> {
        let m = self.model.body().clone();
        if let Some(o) = obstacle
            && (o.width(), o.height()) != (m.width(), m.height())
        {
            return Err(CollisionError::ViewSize {
                view: 0,
                want_w: m.width(),
                want_h: m.height(),
                got_w: o.width(),
                got_h: o.height(),
            }
            .into());
        }
        let grown = crate::collision::scene::dilate(&m, self.options.edge_margin_px);
        let (m, grown) = match obstacle {
            Some(o) => (m.union(o), grown.union(o)),
            None => (m, grown),
        };
        let obstacle = ObstacleMasks::new(vec![m]);
        let free = free_space(&self.masks, std::slice::from_ref(&obstacle))?;
        Ok(ReachScene {
            obstacle,
            edge_obstacle: ObstacleMasks::new(vec![grown]),
            free,
        })
    }

    /// [`BodySchema::scene`] with the obstacle of the scene folder `folder` (holding
    /// `obstacle_scene/arm.png`, e.g. `<set>/scenes/window`), loaded as `roadmap plan` loads
    /// it ([`crate::export::obstacles`]: the roadmap's mask threshold, its set's backgrounds,
    /// cast shadows taken out, the obstacle rule over the views that have an image). Reach
    /// checks the `arm` view, so that view must have one.
    ///
    /// # Errors
    /// [`ReachError::Obstacles`] for a folder that cannot be read or has no image for any
    /// view, [`ReachError::ArmUnseen`] when the `arm` view has none, else as
    /// [`BodySchema::scene`].
    pub fn scene_in(&self, folder: &std::path::Path) -> Result<ReachScene, ReachError> {
        let backgrounds = crate::export::backgrounds(self.roadmap)?;
        let (obstacle, _) = crate::export::obstacles(folder, self.roadmap, &backgrounds)?;
        let arm = self
            .roadmap
            .views()
            .iter()
            .position(|v| v.name == "arm")
            .filter(|&v| obstacle.sees(v))
            .ok_or_else(|| ReachError::ArmUnseen {
                folder: folder.to_path_buf(),
            })?;
        self.scene(Some(&obstacle.views[arm]))
    }

    /// Distances from `target` (an image of view `view`) to every node's image of that view,
    /// and to the bare floor.
    ///
    /// # Errors
    /// [`ReachError::TargetSize`].
    pub fn target_distances(
        &self,
        target: &RgbImage,
        view: usize,
    ) -> Result<(Vec<f32>, f32), ReachError> {
        let v = &self.set.views()[view];
        if target.dimensions() != (v.width, v.height) {
            return Err(ReachError::TargetSize {
                view: v.name.clone(),
                got_w: target.width(),
                got_h: target.height(),
                want_w: v.width,
                want_h: v.height,
            });
        }
        let q = self.options.pixels.pixel_row(&[target]);
        let (index, bg) = &self.rows[view];
        let d = index.distances(&q);
        let floor = (crate::kernels::simd_u8::sq_l2_scalar(bg, &q) as f64).sqrt() as f32;
        Ok((d, floor))
    }

    /// The graph reaches plan on: the roadmap's, less the edges removed.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// Takes edges out of the graph reaches plan on (an agent that met them colliding:
    /// thesis ch. 5, "Growing Body"); edges not in the graph are ignored. Returns how many
    /// were removed.
    ///
    /// # Complexity
    /// O(m + r log r) for m edges, r given.
    pub fn remove_edges(&mut self, edges: &[(NodeId, NodeId)]) -> usize {
        let mut gone: Vec<(NodeId, NodeId)> =
            edges.iter().map(|&(a, b)| (a.min(b), a.max(b))).collect();
        gone.sort_unstable();
        gone.dedup();
        let before = self.graph.edge_count();
        let kept: Vec<(NodeId, NodeId, f32)> = self
            .graph
            .edges()
            .filter(|&(a, b, _)| gone.binary_search(&(a.min(b), a.max(b))).is_err())
            .collect();
        self.graph = Graph::from_edges(self.graph.node_count(), &kept)
            .expect("a subset of a valid graph's edges is valid");
        before - self.graph.edge_count()
    }

    /// Whether the local planner (LTS on the arm masks, `arm` view) judges the motion along
    /// roadmap edge `u -- v` safe in `scene` (against the body grown by the edge margin and
    /// the obstacle).
    pub fn edge_is_safe(&self, scene: &ReachScene, u: NodeId, v: NodeId) -> bool {
        use crate::collision::LocalPlanner as _;
        self.lts.edge_is_safe(u, v, &scene.edge_obstacle)
    }

    /// A planner for many reaches in `scene`: the edge checks of one reach are kept for the
    /// next (an edge found unsafe stays out of later searches).
    pub fn planner<'s>(&'s self, scene: &'s ReachScene) -> ReachPlanner<'s> {
        let mut planner = Planner::new(&self.graph)
            .with_node_masks(&self.masks)
            .expect("the arm masks cover every node")
            .with_local_planner(&self.lts);
        if let Some(p) = self.roadmap.poses() {
            planner = planner.with_poses(self.roadmap.pose_params(), p);
        }
        planner.link_k = self.options.k;
        planner.shortcut.enabled = false;
        planner.set_free_mask(scene.free.clone(), vec![scene.edge_obstacle.clone()]);
        ReachPlanner {
            schema: self,
            scene,
            planner,
        }
    }

    /// Reaches from `from` to the pose whose image in view `view` resembles `target`, in
    /// `scene` (a one-off [`BodySchema::planner`]).
    ///
    /// # Errors
    /// [`ReachError::TargetSize`], [`ReachError::NoResemblance`], [`ReachError::Unreachable`],
    /// or the start's [`PlanError`].
    ///
    /// # Complexity
    /// O(n d) for the target's distances (d bytes per row), then the planner's lazy search:
    /// O((n' + m') log n') for the nodes settled, one LTS check per path edge.
    pub fn reach(
        &self,
        scene: &ReachScene,
        from: &Endpoint,
        target: &RgbImage,
        view: usize,
    ) -> Result<Reach, ReachError> {
        self.planner(scene).reach(from, target, view)
    }
}

/// Exact pixel L2 from a query row to every row of a view, fast when the rows are sparse
/// around a base image: the base is the per-pixel median of the rows (for the `hand` view,
/// the bare floor; for the `arm` view, the body on the floor), each row is kept as its
/// pixels that differ from the base (an inverted index: per pixel, the rows that differ
/// there and by how much), and
/// `||r - q||^2 = ||r - b||^2 + ||q - b||^2 - 2 (r - b).(q - b)`, the dot product summed
/// only over the pixels where both differ from the base. All in integers: the same
/// distances as the dense sum. Rows that differ from the base in more than a quarter of
/// their values (a noisy renderer) are kept dense instead.
struct TargetIndex {
    n: usize,
    base: Vec<u8>,
    /// `||r - b||^2` per row.
    norms: Vec<u64>,
    /// Per value index: `offsets[p]..offsets[p + 1]` into `entries`.
    offsets: Vec<u32>,
    /// (row, r[p] - b[p]) for every value that differs from the base.
    entries: Vec<(u32, i16)>,
    /// The rows themselves when they are not sparse.
    dense: Option<U8Rows>,
}

impl TargetIndex {
    fn new(rows: U8Rows) -> TargetIndex {
        let (n, dim) = (rows.len(), rows.dim());
        // The per-value median over the rows, by histogram.
        // One histogram per thread's share of the rows, not per split.
        let share = n.div_ceil(rayon::current_num_threads().max(1)).max(1);
        let hist = (0..n)
            .into_par_iter()
            .with_min_len(share)
            .fold(
                || vec![0u32; dim * 256],
                |mut h, i| {
                    for (p, &v) in rows.row(i).iter().enumerate() {
                        h[p * 256 + v as usize] += 1;
                    }
                    h
                },
            )
            .reduce(
                || vec![0u32; dim * 256],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(b) {
                        *x += y;
                    }
                    a
                },
            );
        let half = n.div_ceil(2) as u32;
        let base: Vec<u8> = (0..dim)
            .map(|p| {
                let mut acc = 0;
                for v in 0..256 {
                    acc += hist[p * 256 + v];
                    if acc >= half.max(1) {
                        return v as u8;
                    }
                }
                255
            })
            .collect();
        let differ = |i: usize| {
            rows.row(i)
                .iter()
                .zip(&base)
                .filter(|(a, b)| a != b)
                .count()
        };
        let total: usize = (0..n).into_par_iter().map(differ).sum();
        let norms: Vec<u64> = (0..n)
            .into_par_iter()
            .map(|i| crate::kernels::simd_u8::sq_l2_scalar(rows.row(i), &base))
            .collect();
        if total > n * dim / 4 {
            return TargetIndex {
                n,
                base,
                norms,
                offsets: Vec::new(),
                entries: Vec::new(),
                dense: Some(rows),
            };
        }
        let mut counts = vec![0u32; dim + 1];
        for i in 0..n {
            for (p, (&a, &b)) in rows.row(i).iter().zip(&base).enumerate() {
                counts[p + 1] += (a != b) as u32;
            }
        }
        for p in 0..dim {
            counts[p + 1] += counts[p];
        }
        let mut fill = counts.clone();
        let mut entries = vec![(0u32, 0i16); total];
        for i in 0..n {
            for (p, (&a, &b)) in rows.row(i).iter().zip(&base).enumerate() {
                if a != b {
                    entries[fill[p] as usize] = (i as u32, a as i16 - b as i16);
                    fill[p] += 1;
                }
            }
        }
        TargetIndex {
            n,
            base,
            norms,
            offsets: counts,
            entries,
            dense: None,
        }
    }

    /// Distances from `q` (a row of the same length) to every row.
    fn distances(&self, q: &[u8]) -> Vec<f32> {
        if let Some(rows) = &self.dense {
            return (0..rows.len())
                .into_par_iter()
                .with_min_len(1024)
                .map(|i| {
                    (crate::kernels::simd_u8::sq_l2_scalar(rows.row(i), q) as f64).sqrt() as f32
                })
                .collect();
        }
        let qn = crate::kernels::simd_u8::sq_l2_scalar(q, &self.base) as i64;
        let mut dots = vec![0i64; self.n];
        for (p, (&a, &b)) in q.iter().zip(&self.base).enumerate() {
            if a == b {
                continue;
            }
            let dq = a as i64 - b as i64;
            let (s, e) = (self.offsets[p] as usize, self.offsets[p + 1] as usize);
            for &(row, dr) in &self.entries[s..e] {
                dots[row as usize] += dq * dr as i64;
            }
        }
        self.norms
            .iter()
            .zip(&dots)
            .map(|(&rn, &dot)| ((rn as i64 + qn - 2 * dot).max(0) as f64).sqrt() as f32)
            .collect()
    }
}

/// Reaches in one scene with the edge checks kept from one reach to the next
/// ([`BodySchema::planner`]).
pub struct ReachPlanner<'s> {
    schema: &'s BodySchema<'s>,
    scene: &'s ReachScene,
    planner: Planner<'s>,
}

impl std::fmt::Debug for ReachPlanner<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReachPlanner")
            .field("edges_known", &self.planner.edge_cache().known())
            .finish_non_exhaustive()
    }
}

impl ReachPlanner<'_> {
    /// Reaches from `from` to the pose whose image in view `view` resembles `target`.
    ///
    /// # Errors
    /// [`ReachError::TargetSize`], [`ReachError::NoResemblance`], [`ReachError::Unreachable`],
    /// or the start's [`PlanError`].
    ///
    /// # Complexity
    /// O(n d) for the target's distances (d bytes per row), then the planner's lazy search:
    /// O((n' + m') log n') for the nodes settled, one LTS check per unchecked path edge.
    pub fn reach(
        &mut self,
        from: &Endpoint,
        target: &RgbImage,
        view: usize,
    ) -> Result<Reach, ReachError> {
        let (d, floor) = self.schema.target_distances(target, view)?;
        self.reach_with_distances(from, &d, floor)
    }

    /// [`ReachPlanner::reach`] with the target's distances to every node and to the bare
    /// floor already computed ([`BodySchema::target_distances`]).
    ///
    /// # Errors
    /// As [`ReachPlanner::reach`]; [`ReachError::SetChanged`] for distances of another length.
    pub fn reach_with_distances(
        &mut self,
        from: &Endpoint,
        d: &[f32],
        floor: f32,
    ) -> Result<Reach, ReachError> {
        let roadmap = self.schema.roadmap;
        if d.len() != roadmap.len() {
            return Err(ReachError::SetChanged {
                roadmap: roadmap.len(),
                set: d.len(),
            });
        }
        let scene = self.scene;
        let name = |u: NodeId| roadmap.name(u).to_string();
        let nearest = (0..d.len())
            .min_by(|&a, &b| d[a].total_cmp(&d[b]))
            .map(|u| u as NodeId)
            .unwrap_or(0);
        let nd = d.get(nearest as usize).copied().unwrap_or(f32::INFINITY);
        if nd >= floor {
            return Err(ReachError::NoResemblance {
                node: nearest,
                nearest: name(nearest),
                distance: nd,
                floor,
            });
        }
        let unreachable = |why: String| ReachError::Unreachable {
            node: nearest,
            nearest: name(nearest),
            distance: nd,
            floor,
            why,
        };
        // The target is placed by its k nearest free images; the reach ends on the nearest
        // one a free path leads to (each tried in turn, nearest first).
        let candidates =
            crate::planning::endpoint::k_nearest(d, self.schema.options.k.max(1), |u| {
                d[u as usize] < floor && scene.free.is_free(u)
            });
        if candidates.is_empty() {
            return Err(unreachable(
                "every image that resembles it is over the body or touches an obstacle".into(),
            ));
        }
        let mut last_err = None;
        let mut found = None;
        // From a free start node, the candidates no path of free nodes and edges not known
        // to be unsafe leads to cannot be reached: the lazy search would only exhaust the
        // start's component to learn it (the slow queries: the nearest images of a target in
        // a pocket the start cannot reach are usually all there). They are skipped; the
        // component is found again after each failure, as that failure's edge checks may
        // have cut it. The candidate reached is the same.
        let start_node = match *from {
            Endpoint::Node(u) if (u as usize) < d.len() && scene.free.is_free(u) => Some(u),
            _ => None,
        };
        let mut component: Option<Vec<bool>> = None;
        for &(g, _) in &candidates {
            if let Some(u) = start_node {
                let c = component.get_or_insert_with(|| self.component_of(u));
                if !c[g as usize] {
                    last_err = Some(PlanError::NoFreePath { from: u, to: g });
                    continue;
                }
            }
            match self.planner.plan(from, &Endpoint::Node(g)) {
                Ok(p) => {
                    found = Some(p);
                    break;
                }
                Err(
                    e @ (PlanError::NoFreePath { .. }
                    | PlanError::NotConnected { .. }
                    | PlanError::GoalInCollision { .. }),
                ) => {
                    last_err = Some(e);
                    component = None;
                }
                Err(e) => return Err(e.into()),
            }
        }
        let Some(path) = found else {
            let why = match last_err {
                Some(PlanError::NotConnected { which: "start", .. }) => {
                    "the start cannot be linked to the roadmap by a safe edge".to_string()
                }
                _ => format!(
                    "no free path from the start leads to any of the {} free images that resemble it most",
                    candidates.len()
                ),
            };
            return Err(unreachable(why));
        };
        let last = *path.nodes.last().expect("a plan has at least the start");
        Ok(Reach {
            end_pose: roadmap.pose(last).to_vec(),
            end_distance: d[last as usize],
            nearest_distance: nd,
            floor_distance: floor,
            edges_checked: path.edges_checked,
            path: path.nodes,
        })
    }

    /// The nodes a path of free nodes over edges not found unsafe so far leads to from the
    /// free node `u` (a depth-first walk of the graph).
    ///
    /// # Complexity
    /// O(n + m).
    fn component_of(&self, u: NodeId) -> Vec<bool> {
        let graph = &self.schema.graph;
        let (offsets, targets, _) = graph.as_csr();
        let cache = self.planner.edge_cache();
        let free = &self.scene.free;
        let mut seen = vec![false; graph.node_count()];
        seen[u as usize] = true;
        let mut stack = vec![u];
        while let Some(a) = stack.pop() {
            let (lo, hi) = (
                offsets[a as usize] as usize,
                offsets[a as usize + 1] as usize,
            );
            for (slot, &b) in targets[lo..hi].iter().enumerate() {
                if !seen[b as usize] && free.is_free(b) && !cache.slot_is_unsafe(lo + slot) {
                    seen[b as usize] = true;
                    stack.push(b);
                }
            }
        }
        seen
    }

    /// Edges the local planner has found unsafe so far (each once, `(a, b)` with `a < b`).
    pub fn unsafe_edges(&self) -> Vec<(NodeId, NodeId)> {
        let graph = &self.schema.graph;
        let (offsets, targets, _) = graph.as_csr();
        let cache = self.planner.edge_cache();
        let mut out = Vec::new();
        for u in 0..graph.node_count() {
            let start = offsets[u] as usize;
            let ends = &targets[start..offsets[u + 1] as usize];
            for (i, &v) in ends.iter().enumerate() {
                if (u as NodeId) < v && cache.slot_is_unsafe(start + i) {
                    out.push((u as NodeId, v));
                }
            }
        }
        out
    }
}

/// The boundary poses of a body set (thesis ch. 5: the poses touching the body, "hand to
/// mouth"), labelled by the body mark they touch: what [`boundary_poses`] finds.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryPoses {
    /// The marks found on the body ([`BodyModel::marks`]), top to bottom.
    pub marks: Vec<crate::collision::BodyMark>,
    /// Per image: the index of the mark its hand touches, `None` when it touches none (or
    /// is in self-contact).
    pub touched: Vec<Option<usize>>,
}

impl BoundaryPoses {
    /// The boundary poses as exemplars of one category per mark (the input of
    /// [`crate::semantics::learn_labels`] and the shape of `exemplars.ron`): `names[i]`
    /// names mark `i` (`mark<i+1>` where `names` is short); marks no pose touches are left
    /// out.
    pub fn exemplars(&self, names: &[String]) -> Vec<(String, Vec<usize>)> {
        (0..self.marks.len())
            .map(|m| {
                let name = names
                    .get(m)
                    .cloned()
                    .unwrap_or_else(|| format!("mark{}", m + 1));
                let nodes = (0..self.touched.len())
                    .filter(|&i| self.touched[i] == Some(m))
                    .collect();
                (name, nodes)
            })
            .filter(|(_, nodes): &(String, Vec<usize>)| !nodes.is_empty())
            .collect()
    }
}

/// Finds the boundary poses of a body set from its images alone: the body and its marks from
/// the `arm` view ([`BodyModel`]), each image's verdict, and the hand as the foreground of
/// its `hand` view (against `background/hand.png`); a pose free of self-contact whose hand
/// comes within `radius_px` of the body touches the mark nearest the touching pixels.
///
/// # Errors
/// [`ReachError::NoView`] / [`ReachError::NoBackground`] (also for a missing
/// `background/hand.png`), image errors.
///
/// # Complexity
/// O(n P) for n images of P pixels, parallel.
pub fn boundary_poses(
    set: &ImageSet,
    options: SelfContactOptions,
    radius_px: u32,
) -> Result<BoundaryPoses, ReachError> {
    let arm = view_index(set, "arm")?;
    let hand = view_index(set, "hand")?;
    let bg = set.load_background(arm)?.ok_or(ReachError::NoBackground)?;
    let hand_bg = set.load_background(hand)?.ok_or(ReachError::NoBackground)?;
    let model =
        BodyModel::learn::<ReachError>(&bg, set.len(), |i| Ok(set.load_image(arm, i)?), options)?;
    let marks = model.marks();
    let touched = (0..set.len())
        .into_par_iter()
        .map(|i| -> Result<Option<usize>, ReachError> {
            let c = model.contact(&set.load_image(arm, i)?)?;
            if model.is_contact(&c) {
                return Ok(None);
            }
            let h = crate::collision::foreground_mask(
                &set.load_image(hand, i)?,
                &hand_bg,
                options.threshold,
            )?;
            Ok(model.touched_mark(&c, &h, &marks, radius_px))
        })
        .collect::<Result<_, _>>()?;
    Ok(BoundaryPoses { marks, touched })
}

fn view_index(set: &ImageSet, name: &str) -> Result<usize, ReachError> {
    set.view_index(name).ok_or_else(|| ReachError::NoView {
        view: name.to_string(),
        available: set.views().iter().map(|v| v.name.clone()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(rows: &U8Rows, q: &[u8]) -> Vec<f32> {
        (0..rows.len())
            .map(|i| {
                let s: u64 = rows
                    .row(i)
                    .iter()
                    .zip(q)
                    .map(|(&a, &b)| (a as i64 - b as i64).pow(2) as u64)
                    .sum();
                (s as f64).sqrt() as f32
            })
            .collect()
    }

    #[test]
    fn target_index_gives_the_dense_distances_sparse_or_not() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (n, dim) = (300, 200);
        // Sparse: a floor of 90 with a few bright values per row; noisy: every value random.
        for share in [0.03, 1.0] {
            let data: Vec<u8> = (0..n * dim)
                .map(|_| {
                    if rng.random_bool(share) {
                        rng.random()
                    } else {
                        90
                    }
                })
                .collect();
            let rows = U8Rows::new(n, dim, data);
            let index = TargetIndex::new(rows.clone());
            assert_eq!(index.dense.is_some(), share > 0.5);
            for t in 0..20 {
                let q: Vec<u8> = if t < 10 {
                    rows.row(t * 7).to_vec()
                } else {
                    (0..dim)
                        .map(|_| {
                            if rng.random_bool(0.1) {
                                rng.random()
                            } else {
                                90
                            }
                        })
                        .collect()
                };
                assert_eq!(
                    index.distances(&q),
                    brute(&rows, &q),
                    "share {share}, query {t}"
                );
            }
        }
    }
}
