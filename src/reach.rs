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
use crate::graph::{NodeId, NodeMask};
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
    /// The start or another planning input is invalid.
    #[error(transparent)]
    Plan(#[from] PlanError),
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
    set: ImageSet,
    model: BodyModel,
    changed: Vec<u64>,
    masks: Arc<NodeMasks>,
    lts: Lts,
    /// Per view of the set: its pixel rows for target distances and its background row.
    rows: Vec<(U8Rows, Vec<u8>)>,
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
            rows.push((r, b));
        }
        Ok(BodySchema {
            roadmap,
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
        let (rows, bg) = &self.rows[view];
        let l2 = |r: &[u8]| -> f32 {
            let s: u64 = r
                .iter()
                .zip(&q)
                .map(|(&a, &b)| {
                    let d = a.abs_diff(b) as u32;
                    (d * d) as u64
                })
                .sum();
            (s as f64).sqrt() as f32
        };
        let d = (0..rows.len())
            .into_par_iter()
            .with_min_len(256)
            .map(|i| l2(rows.row(i)))
            .collect();
        Ok((d, l2(bg)))
    }

    /// Reaches from `from` to the pose whose image in view `view` resembles `target`, in
    /// `scene`.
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
        let (d, floor) = self.target_distances(target, view)?;
        let name = |u: NodeId| self.roadmap.name(u).to_string();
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
        let distances: Vec<f32> = d
            .iter()
            .enumerate()
            .map(|(u, &x)| {
                if x < floor && scene.free.is_free(u as NodeId) {
                    x
                } else {
                    f32::INFINITY
                }
            })
            .collect();
        if distances.iter().all(|x| !x.is_finite()) {
            return Err(unreachable(
                "every image that resembles it is over the body or touches an obstacle".into(),
            ));
        }
        let mut planner = Planner::new(self.roadmap.graph())
            .with_node_masks(&self.masks)?
            .with_local_planner(&self.lts);
        if let Some(p) = self.roadmap.poses() {
            planner = planner.with_poses(self.roadmap.pose_params(), p);
        }
        planner.link_k = self.options.k;
        planner.shortcut.enabled = false;
        planner.set_free_mask(scene.free.clone(), vec![scene.edge_obstacle.clone()]);
        // The target is placed by its k nearest free images; the reach ends on the nearest
        // one a free path leads to (each tried in turn, nearest first).
        let candidates =
            crate::planning::endpoint::k_nearest(&distances, self.options.k.max(1), |_| true);
        let mut last_err = None;
        let mut found = None;
        for &(g, _) in &candidates {
            match planner.plan(from, &Endpoint::Node(g)) {
                Ok(p) => {
                    found = Some(p);
                    break;
                }
                Err(
                    e @ (PlanError::NoFreePath { .. }
                    | PlanError::NotConnected { .. }
                    | PlanError::GoalInCollision { .. }),
                ) => last_err = Some(e),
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
            end_pose: self.roadmap.pose(last).to_vec(),
            end_distance: d[last as usize],
            nearest_distance: nd,
            floor_distance: floor,
            edges_checked: path.edges_checked,
            path: path.nodes,
        })
    }
}

fn view_index(set: &ImageSet, name: &str) -> Result<usize, ReachError> {
    set.view_index(name).ok_or_else(|| ReachError::NoView {
        view: name.to_string(),
        available: set.views().iter().map(|v| v.name.clone()).collect(),
    })
}
