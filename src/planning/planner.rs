//! The static planner: free nodes from obstacles, endpoints resolved to seeds, shortest path
//! with lazy edge checking (Lazy PRM: plan on the free nodes, check only the edges of the path
//! found, drop the unsafe ones and plan again), edge results cached.

use super::PlanError;
pub use super::edge_cache::EdgeCache;
use super::endpoint::{Endpoint, ImageEndpoint, k_nearest};
use super::search::{SearchSpace, Strategy};
use super::shortcut::{ShortcutContext, ShortcutOptions, ShortcutReport, can_connect, shortcut};
use crate::collision::RleMask;
use crate::collision::{LocalPlanner, NodeMasks, ObstacleMasks, free_space};
use crate::graph::MinEntry;
use crate::graph::{Graph, NodeId, NodeMask};
use crate::imageset::pose::{PoseParam, nearest_pose, pose_distance};
use crate::knn::pose_index::PoseIndex;
use rayon::prelude::*;
use std::collections::BinaryHeap;

/// How many nearest free nodes a rejected goal is offered (and, under
/// [`GoalPolicy::NearestFree`], tried in order until one is reachable).
const GOAL_CANDIDATES: usize = 16;

/// How a start whose image the obstacle test rejects is treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StartPolicy {
    /// The start is where the robot is: the image test never removes it. When its own image
    /// overlaps an obstacle the path carries a [`PlanNote::StartOverlaps`] warning, and the
    /// start is linked to the nearest free nodes it can reach (its free roadmap neighbours
    /// first, then the nearest free nodes by graph distance), each link checked by the local
    /// planner against the obstacles less the start's own pixels grown by
    /// [`Planner::start_slack_px`] (where the robot is, the overlap is the images' error).
    /// Default.
    #[default]
    RobotIsHere,
    /// A start whose image collides is an error ([`PlanError::StartInCollision`]).
    Reject,
}

/// The default of [`Planner::start_slack_px`] for `width` x `height` images: 1/16 of the
/// smaller side, at least 1 (4 px at 64 x 64).
pub fn default_start_slack_px(width: u32, height: u32) -> u32 {
    (width.min(height) / 16).max(1)
}

/// A start slack setting resolved: `slack`, or [`default_start_slack_px`] of the first view
/// of `masks` (1 without masks).
pub(crate) fn start_slack(slack: Option<u32>, masks: Option<&NodeMasks>) -> u32 {
    slack.unwrap_or_else(|| {
        masks
            .and_then(|m| m.sizes().first().copied())
            .map_or(1, |(w, h)| default_start_slack_px(w, h))
    })
}

/// How a goal whose image the obstacle test rejects is treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GoalPolicy {
    /// [`PlanError::GoalInCollision`], saying by how much it overlaps and which free node is
    /// nearest. Default.
    #[default]
    Reject,
    /// Plan to the nearest free node instead (the nearest reachable of the
    /// 16 nearest free nodes); the path carries a [`PlanNote::GoalReplaced`].
    NearestFree,
}

/// Something the caller should know about a path that was found.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum PlanNote {
    /// The start's own image overlaps the obstacles in every view (the image test would have
    /// removed it); the path starts there anyway (the robot is there).
    StartOverlaps {
        /// The start node, when the start is a node (or a pose's nearest node).
        node: Option<NodeId>,
        /// Overlapping pixels per view.
        overlap_px: Vec<u64>,
    },
    /// The goal collided; the path ends at the nearest free node reachable instead.
    GoalReplaced {
        /// The goal asked for, when a node.
        requested: Option<NodeId>,
        /// Overlapping pixels per view of the goal asked for.
        overlap_px: Vec<u64>,
        /// The node the path ends at.
        goal: NodeId,
    },
}

impl std::fmt::Display for PlanNote {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let px = |v: &[u64]| v.iter().map(u64::to_string).collect::<Vec<_>>().join(", ");
        match self {
            PlanNote::StartOverlaps { node, overlap_px } => write!(
                f,
                "the start{}'s image overlaps an obstacle in every view ({} px per view); planned from it anyway (the robot is there), its links checked against the obstacles less its own pixels",
                node.map_or(String::new(), |u| format!(" (node {u})")),
                px(overlap_px)
            ),
            PlanNote::GoalReplaced {
                requested,
                overlap_px,
                goal,
            } => write!(
                f,
                "the goal{} is in collision ({} px per view); planned to the nearest free node {goal} instead",
                requested.map_or(String::new(), |u| format!(" (node {u})")),
                px(overlap_px)
            ),
        }
    }
}

/// A planned path.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPath {
    /// Roadmap nodes from start to goal (for image endpoints: from the image's linked node
    /// to the goal's linked node).
    pub nodes: Vec<NodeId>,
    /// Total length, including the edges from query images to their linked nodes.
    pub length: f32,
    /// Searches run (1 + the replans after unsafe edges were found).
    pub searches: usize,
    /// Edges checked by the local planner during this query (cache misses).
    pub edges_checked: usize,
    /// Warnings (start overlapping an obstacle, goal replaced by the nearest free node).
    pub notes: Vec<PlanNote>,
    /// Lengths before and after shortcutting, when the path was shortcut
    /// ([`Planner::shortcut`]).
    pub shortcut: Option<ShortcutReport>,
}

/// Lazy-PRM loop shared by [`Planner`] and the dynamic planner: search, check the unknown
/// edges of the path (in parallel), stop when all are safe, else search again without the
/// unsafe ones.
#[allow(clippy::too_many_arguments)]
pub(crate) fn plan_lazy(
    graph: &Graph,
    free: &NodeMask,
    space: &mut SearchSpace,
    cache: &mut EdgeCache,
    start: &[(NodeId, f32)],
    goal: &[(NodeId, f32)],
    check: Option<(&dyn LocalPlanner, &ObstacleMasks)>,
    strategy: Strategy,
) -> Option<PlannedPath> {
    let (mut searches, mut edges_checked) = (0, 0);
    loop {
        searches += 1;
        let found = space.search(
            graph,
            free,
            start,
            goal,
            |s| cache.slot_is_unsafe(s),
            strategy,
        )?;
        let Some((lp, obstacle)) = check else {
            return Some(PlannedPath {
                nodes: found.nodes,
                length: found.length,
                searches,
                edges_checked,
                notes: Vec::new(),
                shortcut: None,
            });
        };
        let unknown: Vec<(NodeId, NodeId)> = found
            .nodes
            .windows(2)
            .map(|e| (e[0].min(e[1]), e[0].max(e[1])))
            .filter(|&(u, v)| cache.get(graph, u, v).is_none())
            .collect();
        let results: Vec<bool> = unknown
            .par_iter()
            .map(|&(u, v)| lp.edge_is_safe(u, v, obstacle))
            .collect();
        edges_checked += unknown.len();
        let mut all_safe = true;
        for (&(u, v), &safe) in unknown.iter().zip(&results) {
            cache.set(graph, u, v, safe);
            all_safe &= safe;
        }
        if all_safe {
            return Some(PlannedPath {
                nodes: found.nodes,
                length: found.length,
                searches,
                edges_checked,
                notes: Vec::new(),
                shortcut: None,
            });
        }
    }
}

/// Plans collision-free paths on a baked roadmap against static obstacles.
///
/// ```text
///  Planner::new(&graph)                      every node free, no edge checks
///      .with_node_masks(&masks)?             needed for obstacles and image endpoints
///      .with_local_planner(&lts)             edges checked lazily, results cached
///      .with_poses(&params, &poses)          for Endpoint::Pose
///  planner.set_obstacles(vec![..])?          free space + union for the local planner
///  planner.plan(&from, &to)?                 -> PlannedPath or PlanError
/// ```
///
/// # Example
/// ```
/// use visual_roadmap::collision::{NodeMasks, ObstacleMasks, RleMask};
/// use visual_roadmap::graph::Graph;
/// use visual_roadmap::planning::{Endpoint, PlanError, Planner, StartPolicy};
/// // Four 1-pixel robots on a 4x1 image, in a ring 0-1-2-3-0.
/// let px = |i| RleMask::from_runs(4, 1, vec![(i, i + 1)]).unwrap();
/// let masks = NodeMasks::new(vec![(4, 1)], (0..4).map(|i| vec![px(i)]).collect()).unwrap();
/// let graph = Graph::from_edges(4, &[(0, 1, 1.0), (1, 2, 1.0), (2, 3, 1.0), (3, 0, 5.0)]).unwrap();
/// let mut planner = Planner::new(&graph).with_node_masks(&masks)?;
/// planner.set_obstacles(vec![ObstacleMasks::new(vec![px(1)])])?; // blocks node 1
/// let path = planner.plan(&Endpoint::Node(0), &Endpoint::Node(2))?;
/// assert_eq!((path.nodes, path.length), (vec![0, 3, 2], 6.0));
/// // A robot standing on a blocked node is linked to its nearest free nodes ...
/// assert_eq!(planner.plan(&Endpoint::Node(1), &Endpoint::Node(2))?.nodes, vec![1, 2]);
/// // ... unless the start policy rejects it.
/// planner.start_policy = StartPolicy::Reject;
/// assert_eq!(
///     planner.plan(&Endpoint::Node(1), &Endpoint::Node(2)),
///     Err(PlanError::StartInCollision { node: Some(1) })
/// );
/// # Ok::<(), PlanError>(())
/// ```
pub struct Planner<'a> {
    graph: &'a Graph,
    masks: Option<&'a NodeMasks>,
    local: Option<&'a dyn LocalPlanner>,
    poses: Option<(&'a [PoseParam], &'a [f64])>,
    motion_weights: bool,
    pose_index: Option<PoseIndex>,
    obstacles: Vec<ObstacleMasks>,
    union: Option<ObstacleMasks>,
    free: NodeMask,
    cache: EdgeCache,
    space: SearchSpace,
    /// Nearest free images an image endpoint is linked to (thesis: the roadmap's k). Default 10.
    pub link_k: usize,
    /// Search used by [`Planner::plan`]. Default [`Strategy::Bidirectional`].
    pub strategy: Strategy,
    /// A start the image test rejects. Default [`StartPolicy::RobotIsHere`].
    pub start_policy: StartPolicy,
    /// Under [`StartPolicy::RobotIsHere`], the links of a start the image test rejects are
    /// checked against the obstacles less the start's own pixels grown by this many pixels
    /// ([`ObstacleMasks::without_near`]): where the robot stands free although its image
    /// overlaps an obstacle in every view, the obstacle hides it (or it hides the obstacle),
    /// and moving away shifts that overlap by a few pixels before it leaves it. `None` (the
    /// default) is [`default_start_slack_px`] of the node masks' first view; `Some(0)` takes
    /// out the start's pixels only.
    pub start_slack_px: Option<u32>,
    /// A goal the image test rejects. Default [`GoalPolicy::Reject`].
    pub goal_policy: GoalPolicy,
    /// Path shortcutting after a path is found (module [`super::shortcut`]): on by default,
    /// applied only with a local planner (nothing else could check a shortcut). Joint-space
    /// segments need poses and [`Planner::with_motion_weights`]; otherwise only roadmap
    /// edges shorten a path.
    pub shortcut: ShortcutOptions,
}

impl<'a> Planner<'a> {
    /// A planner over `graph` with every node free and no obstacle.
    pub fn new(graph: &'a Graph) -> Planner<'a> {
        let n = graph.node_count();
        Planner {
            graph,
            masks: None,
            local: None,
            poses: None,
            motion_weights: false,
            pose_index: None,
            obstacles: Vec::new(),
            union: None,
            free: NodeMask::all_free(n),
            cache: EdgeCache::new(graph),
            space: SearchSpace::new(n),
            link_k: 10,
            strategy: Strategy::default(),
            start_policy: StartPolicy::default(),
            start_slack_px: None,
            goal_policy: GoalPolicy::default(),
            shortcut: ShortcutOptions::default(),
        }
    }

    /// Uses the roadmap's per-node masks (for obstacles and image endpoints).
    ///
    /// # Errors
    /// [`PlanError::MaskCount`] when they do not cover the graph's nodes.
    pub fn with_node_masks(mut self, masks: &'a NodeMasks) -> Result<Planner<'a>, PlanError> {
        let nodes = self.graph.node_count();
        if masks.node_count() != nodes {
            return Err(PlanError::MaskCount {
                masks: masks.node_count(),
                nodes,
            });
        }
        self.masks = Some(masks);
        Ok(self)
    }

    /// Checks edges with `local` (lazily, cached).
    pub fn with_local_planner(mut self, local: &'a dyn LocalPlanner) -> Planner<'a> {
        self.local = Some(local);
        self
    }

    /// Uses per-node poses (`params.len()` values per node, row-major) for pose endpoints.
    pub fn with_poses(mut self, params: &'a [PoseParam], poses: &'a [f64]) -> Planner<'a> {
        self.poses = Some((params, poses));
        self
    }

    /// Says the graph's edge weights are joint-space motion (the pose metric between the two
    /// nodes' poses: a roadmap baked with [`crate::roadmap::EdgeWeights::Motion`]), so
    /// shortcuts may be straight joint-space segments between path nodes (with
    /// [`Planner::with_poses`]); lengths then stay in one unit.
    pub fn with_motion_weights(mut self, motion: bool) -> Planner<'a> {
        self.motion_weights = motion;
        self.pose_index = None;
        self
    }

    /// Replaces the obstacles: recomputes the free space and clears the edge cache.
    ///
    /// # Errors
    /// [`PlanError::NoNodeMasks`] without node masks (and obstacles), or the obstacle does not
    /// fit the roadmap's views ([`PlanError::Collision`]).
    pub fn set_obstacles(&mut self, obstacles: Vec<ObstacleMasks>) -> Result<(), PlanError> {
        if obstacles.is_empty() {
            self.set_free_mask(NodeMask::all_free(self.graph.node_count()), Vec::new());
            return Ok(());
        }
        let masks = self.masks.ok_or(PlanError::NoNodeMasks)?;
        let free = free_space(masks, &obstacles)?;
        self.set_free_mask(free, obstacles);
        Ok(())
    }

    /// Uses a free mask computed elsewhere (for `obstacles`, used for endpoint tests and edge
    /// checks); clears the edge cache.
    ///
    /// # Panics
    /// If `free` does not cover exactly the graph's nodes (a programming error).
    pub fn set_free_mask(&mut self, free: NodeMask, obstacles: Vec<ObstacleMasks>) {
        assert_eq!(
            free.len(),
            self.graph.node_count(),
            "free mask must have one flag per graph node"
        );
        self.free = free;
        self.union = ObstacleMasks::union_all(&obstacles);
        self.obstacles = obstacles;
        self.cache.clear();
    }

    /// The current free-space mask.
    pub fn free(&self) -> &NodeMask {
        &self.free
    }

    /// The edge cache (for inspection).
    pub fn edge_cache(&self) -> &EdgeCache {
        &self.cache
    }

    /// Nodes settled by the last search.
    pub fn last_settled(&self) -> usize {
        self.space.settled
    }

    /// An endpoint as a node (nodes and poses) or a query image, validated.
    fn resolve<'e>(&self, e: &'e Endpoint) -> Result<Resolved<'e>, PlanError> {
        let n = self.graph.node_count();
        match e {
            Endpoint::Node(u) if *u as usize >= n => Err(PlanError::UnknownNode { node: *u, n }),
            Endpoint::Node(u) => Ok(Resolved::Node(*u)),
            Endpoint::Pose(p) => {
                let (params, poses) = self.poses.ok_or(PlanError::NoPoses)?;
                if p.len() != params.len() {
                    let names = params
                        .iter()
                        .map(|q| q.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ");
                    return Err(PlanError::PoseLength {
                        expected: params.len(),
                        got: p.len(),
                        names,
                    });
                }
                if let Some((index, &value)) = p.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                    return Err(PlanError::BadPose { index, value });
                }
                let (u, _) =
                    nearest_pose(params, poses, p).ok_or(PlanError::UnknownNode { node: 0, n })?;
                Ok(Resolved::Node(u))
            }
            Endpoint::Image(img) => {
                if img.distances.len() != n {
                    return Err(PlanError::DistanceCount {
                        expected: n,
                        got: img.distances.len(),
                    });
                }
                if !self.obstacles.is_empty() {
                    let masks = self.masks.ok_or(PlanError::NoNodeMasks)?;
                    ObstacleMasks::new(img.masks.clone()).check_against(masks.sizes())?;
                }
                Ok(Resolved::Image(img))
            }
        }
    }

    /// [`Planner::start_slack_px`], its default taken from the node masks' size.
    fn start_slack(&self) -> u32 {
        start_slack(self.start_slack_px, self.masks)
    }

    /// Pixels the obstacles share with `robot`, per view (empty without obstacles).
    fn overlap(&self, robot: &[RleMask]) -> Vec<u64> {
        self.union
            .as_ref()
            .map_or_else(Vec::new, |o| o.overlap_per_view(robot))
    }

    /// Whether `image` (per-view masks) collides with an obstacle.
    fn image_collides(&self, image: &[RleMask]) -> bool {
        self.obstacles.iter().any(|o| o.collides(image))
    }

    /// Start seeds, and the start node to put in front of the path when the seeds are its
    /// links (a start the image test rejects).
    #[allow(clippy::type_complexity)]
    fn start_seeds(
        &mut self,
        e: &Endpoint,
        notes: &mut Vec<PlanNote>,
    ) -> Result<(Vec<(NodeId, f32)>, Option<NodeId>), PlanError> {
        match self.resolve(e)? {
            Resolved::Node(u) if self.free.is_free(u) => Ok((vec![(u, 0.0)], None)),
            Resolved::Node(u) => {
                if self.start_policy == StartPolicy::Reject {
                    return Err(PlanError::StartInCollision { node: Some(u) });
                }
                let masks = self.masks.ok_or(PlanError::NoNodeMasks)?;
                notes.push(PlanNote::StartOverlaps {
                    node: Some(u),
                    overlap_px: self.overlap(masks.node(u)),
                });
                let (mut seeds, mut tried) = link_blocked_node(
                    self.graph,
                    masks,
                    &self.free,
                    self.local,
                    self.union.as_ref(),
                    u,
                    self.link_k,
                    self.start_slack(),
                );
                if seeds.is_empty() {
                    let (by_pose, pose_tried) = self.link_blocked_by_pose(masks, u);
                    seeds = by_pose;
                    if seeds.is_empty() {
                        // Every candidate of both searches, once.
                        tried.extend(pose_tried);
                        tried.sort_unstable();
                        tried.dedup();
                        return Err(PlanError::NotConnected {
                            which: "start",
                            tried: tried.len(),
                        });
                    }
                }
                Ok((seeds, Some(u)))
            }
            Resolved::Image(img) => {
                let reduced;
                let mut obstacle = self.union.as_ref();
                if self.image_collides(&img.masks) {
                    if self.start_policy == StartPolicy::Reject {
                        return Err(PlanError::StartInCollision { node: None });
                    }
                    notes.push(PlanNote::StartOverlaps {
                        node: None,
                        overlap_px: self.overlap(&img.masks),
                    });
                    let slack = self.start_slack();
                    reduced = obstacle.map(|o| o.without_near(&img.masks, slack));
                    obstacle = reduced.as_ref();
                }
                Ok((self.image_links(img, obstacle, "start")?, None))
            }
        }
    }

    /// The goal's seeds, or (a collided goal under [`GoalPolicy::NearestFree`]) the nearest
    /// free nodes to try in order, each with its note.
    #[allow(clippy::type_complexity)]
    fn goal_options(
        &self,
        e: &Endpoint,
    ) -> Result<Vec<(Vec<(NodeId, f32)>, Option<PlanNote>)>, PlanError> {
        let (requested, overlap_px, candidates) = match self.resolve(e)? {
            Resolved::Node(u) if self.free.is_free(u) => return Ok(vec![(vec![(u, 0.0)], None)]),
            Resolved::Node(u) => {
                let overlap = self
                    .masks
                    .map_or_else(Vec::new, |m| self.overlap(m.node(u)));
                let candidates = match (e, self.poses) {
                    (Endpoint::Pose(p), Some((params, poses))) => {
                        self.nearest_free_by_pose(params, poses, p)
                    }
                    (_, Some((params, poses))) if !params.is_empty() => {
                        let d = params.len();
                        let at = &poses[u as usize * d..(u as usize + 1) * d];
                        self.nearest_free_by_pose(params, poses, at)
                    }
                    _ => nearest_by_graph(self.graph, u, GOAL_CANDIDATES, |v| self.free.is_free(v)),
                };
                (Some(u), overlap, candidates)
            }
            Resolved::Image(img) => {
                if !self.image_collides(&img.masks) {
                    let seeds = self.image_links(img, self.union.as_ref(), "goal")?;
                    return Ok(vec![(seeds, None)]);
                }
                let candidates =
                    k_nearest(&img.distances, GOAL_CANDIDATES, |u| self.free.is_free(u));
                (None, self.overlap(&img.masks), candidates)
            }
        };
        if self.goal_policy == GoalPolicy::Reject || candidates.is_empty() {
            return Err(PlanError::GoalInCollision {
                node: requested,
                overlap_px,
                nearest_free: candidates.first().map(|c| c.0),
            });
        }
        Ok(candidates
            .into_iter()
            .map(|(v, _)| {
                let note = PlanNote::GoalReplaced {
                    requested,
                    overlap_px: overlap_px.clone(),
                    goal: v,
                };
                (vec![(v, 0.0)], Some(note))
            })
            .collect())
    }

    /// The free nodes nearest `pose` by the pose metric, nearest first.
    fn nearest_free_by_pose(
        &self,
        params: &[PoseParam],
        poses: &[f64],
        pose: &[f64],
    ) -> Vec<(NodeId, f32)> {
        let d = params.len().max(1);
        let dist: Vec<f32> = poses
            .par_chunks(d)
            .map(|q| pose_distance(params, q, pose) as f32)
            .collect();
        k_nearest(&dist, GOAL_CANDIDATES, |u| self.free.is_free(u))
    }

    /// A query image's links: its `link_k` nearest free nodes whose link is safe against
    /// `obstacle`.
    fn image_links(
        &self,
        img: &ImageEndpoint,
        obstacle: Option<&ObstacleMasks>,
        which: &'static str,
    ) -> Result<Vec<(NodeId, f32)>, PlanError> {
        let near = k_nearest(&img.distances, self.link_k, |u| self.free.is_free(u));
        let tried = near.len();
        let seeds: Vec<(NodeId, f32)> = match (obstacle, self.masks) {
            (Some(obstacle), Some(masks)) => near
                .into_par_iter()
                .filter(|&(v, _)| link_is_safe(self.local, masks, &img.masks, v, obstacle))
                .collect(),
            _ => near,
        };
        if seeds.is_empty() {
            return Err(PlanError::NotConnected { which, tried });
        }
        Ok(seeds)
    }

    /// Plans a path from `from` to `to` on the free roadmap.
    ///
    /// # Errors
    /// [`PlanError::StartInCollision`] / [`PlanError::GoalInCollision`], [`PlanError::NoFreePath`],
    /// [`PlanError::NotConnected`], and endpoint errors (unknown node, bad pose, ...).
    ///
    /// # Complexity
    /// Per search O((n' + m') log n') for the n' nodes settled; searches repeat once per round
    /// of unsafe edges found on the path. Local-planner calls: only the path's unchecked edges.
    pub fn plan(&mut self, from: &Endpoint, to: &Endpoint) -> Result<PlannedPath, PlanError> {
        let mut notes = Vec::new();
        let (start, prefix) = self.start_seeds(from, &mut notes)?;
        let goals = self.goal_options(to)?;
        let check = match (self.local, self.union.as_ref()) {
            (Some(lp), Some(o)) => Some((lp, o)),
            _ => None,
        };
        for (goal, note) in &goals {
            let found = plan_lazy(
                self.graph,
                &self.free,
                &mut self.space,
                &mut self.cache,
                &start,
                goal,
                check,
                self.strategy,
            );
            let Some(mut path) = found else {
                continue;
            };
            if let Some(u) = prefix {
                path.nodes.insert(0, u);
            }
            notes.extend(note.clone());
            path.notes = notes;
            self.shortcut_path(&mut path, prefix.is_some());
            return Ok(path);
        }
        Err(PlanError::NoFreePath {
            from: prefix.unwrap_or(start[0].0),
            to: goals[0].0[0].0,
        })
    }
}

impl Planner<'_> {
    /// The pose index for joint-space connections (built on first use), when the planner has
    /// poses and joint-space edge weights.
    fn joint_index(&mut self) -> Option<&PoseIndex> {
        if !self.motion_weights {
            return None;
        }
        if self.pose_index.is_none()
            && let Some((params, poses)) = self.poses
            && poses.len() == params.len() * self.graph.node_count()
        {
            let wrap: Vec<bool> = params.iter().map(|p| p.wraps).collect();
            self.pose_index = PoseIndex::new(params, &wrap, poses).ok();
        }
        self.pose_index.as_ref()
    }

    /// Links for a blocked start `u` none of whose roadmap neighbours could be linked: the
    /// nearest free nodes by pose joined by a joint-space segment (the shortcut test), judged
    /// against the obstacles less the start's own pixels (nodes near the start count as free
    /// when only those pixels block them). Empty without a local planner, poses or
    /// joint-space weights. Also the candidates tried.
    fn link_blocked_by_pose(
        &mut self,
        masks: &NodeMasks,
        u: NodeId,
    ) -> (Vec<(NodeId, f32)>, Vec<NodeId>) {
        let (Some(local), Some(union)) = (self.local, self.union.clone()) else {
            return Default::default();
        };
        let options = self.shortcut;
        let link_k = self.link_k;
        let free = self.free.clone();
        let graph = self.graph;
        let slack = self.start_slack();
        let Some(index) = self.joint_index() else {
            return Default::default();
        };
        let reduced = union.without_near(masks.node(u), slack);
        let Ok(reduced_free) = free_space(masks, std::slice::from_ref(&reduced)) else {
            return Default::default();
        };
        let at = index.pose(u).to_vec();
        let dist: Vec<f32> = (0..graph.node_count() as NodeId)
            .map(|v| index.distance(&at, index.pose(v)) as f32)
            .collect();
        let candidates = k_nearest(&dist, link_k.max(GOAL_CANDIDATES), |v| free.is_free(v));
        let ctx = ShortcutContext {
            graph,
            free: &reduced_free,
            local,
            obstacle: Some(&reduced),
            poses: Some(index),
            options,
        };
        let mut cache = EdgeCache::new(graph);
        let tried = candidates.iter().map(|&(v, _)| v).collect();
        let seeds = candidates
            .into_iter()
            .filter(|&(v, _)| can_connect(&ctx, &mut cache, u, v))
            .take(link_k)
            .collect();
        (seeds, tried)
    }

    /// Shortens `path` in place (module [`super::shortcut`]) when shortcutting is on and a
    /// local planner is present; a blocked start in front of the path (`prefixed`) keeps its
    /// link.
    fn shortcut_path(&mut self, path: &mut PlannedPath, prefixed: bool) {
        let Some(local) = self.local else {
            return;
        };
        let skip = usize::from(prefixed);
        if !self.shortcut.enabled || path.nodes.len() <= skip {
            return;
        }
        self.joint_index();
        let ctx = ShortcutContext {
            graph: self.graph,
            free: &self.free,
            local,
            obstacle: self.union.as_ref(),
            poses: if self.motion_weights {
                self.pose_index.as_ref()
            } else {
                None
            },
            options: self.shortcut,
        };
        let (nodes, report) = shortcut(
            &ctx,
            &mut self.cache,
            &path.nodes[skip..],
            &mut path.edges_checked,
        );
        path.nodes.truncate(skip);
        path.nodes.extend(nodes);
        path.length -= report.length_before - report.length_after;
        path.shortcut = Some(report);
    }
}

/// The free node nearest node `u` (`u` itself when free): by the pose metric when `poses`
/// (`params.len()` values per node, row-major) are given, else by graph distance over every
/// node. `None` when no node is free (or none is reachable on the graph). What
/// [`PlanError::GoalInCollision`] offers and [`GoalPolicy::NearestFree`] plans to first.
pub fn nearest_free_node(
    graph: &Graph,
    free: &NodeMask,
    poses: Option<(&[PoseParam], &[f64])>,
    u: NodeId,
) -> Option<NodeId> {
    if (u as usize) < free.len() && free.is_free(u) {
        return Some(u);
    }
    match poses {
        Some((params, poses))
            if !params.is_empty() && poses.len() == graph.node_count() * params.len() =>
        {
            let d = params.len();
            let at = &poses[u as usize * d..(u as usize + 1) * d];
            let dist: Vec<f32> = poses
                .par_chunks(d)
                .map(|q| pose_distance(params, q, at) as f32)
                .collect();
            k_nearest(&dist, 1, |v| free.is_free(v))
                .first()
                .map(|c| c.0)
        }
        _ => nearest_by_graph(graph, u, 1, |v| free.is_free(v))
            .first()
            .map(|c| c.0),
    }
}

/// An endpoint resolved to a node or a query image.
enum Resolved<'e> {
    Node(NodeId),
    Image(&'e ImageEndpoint),
}

/// Whether the link from an image (per-view masks, e.g. a start's own image) to node `v` is
/// safe against `obstacle`: the local planner's judgement, or the superimposed image of both
/// ends under the multi-view rule when it has none.
pub(crate) fn link_is_safe(
    local: Option<&dyn LocalPlanner>,
    masks: &NodeMasks,
    image: &[RleMask],
    v: NodeId,
    obstacle: &ObstacleMasks,
) -> bool {
    local
        .and_then(|lp| lp.image_edge_is_safe(image, v, obstacle))
        .unwrap_or_else(|| {
            let swept: Vec<RleMask> = image
                .iter()
                .zip(masks.node(v))
                .map(|(a, b)| a.union(b))
                .collect();
            !obstacle.collides(&swept)
        })
}

/// The nodes nearest `u` by graph distance over every node (obstacles ignored) that satisfy
/// `want`, nearest first, at most `k`, `u` excluded.
///
/// # Complexity
/// Dijkstra stopped after `k` hits: O((n' + m') log n') for the n' nodes settled; O(n) memory.
pub(crate) fn nearest_by_graph(
    graph: &Graph,
    u: NodeId,
    k: usize,
    want: impl Fn(NodeId) -> bool,
) -> Vec<(NodeId, f32)> {
    let n = graph.node_count();
    let mut dist = vec![f32::INFINITY; n];
    let mut done = vec![false; n];
    let mut heap = BinaryHeap::new();
    let mut out = Vec::new();
    if u as usize >= n || k == 0 {
        return out;
    }
    dist[u as usize] = 0.0;
    heap.push(MinEntry(0.0, u));
    while let Some(MinEntry(d, x)) = heap.pop() {
        if done[x as usize] {
            continue;
        }
        done[x as usize] = true;
        if x != u && want(x) {
            out.push((x, d));
            if out.len() == k {
                break;
            }
            // Links go to the nearest free nodes, not through them.
            continue;
        }
        for (y, w) in graph.neighbors(x) {
            let nd = d + w;
            if nd < dist[y as usize] {
                dist[y as usize] = nd;
                heap.push(MinEntry(nd, y));
            }
        }
    }
    out
}

/// Links for a node the image test rejects (a robot standing there): of its `k` nearest free
/// nodes by graph distance, those whose link is safe against `obstacle` less the node's own
/// pixels grown by `slack_px` ([`ObstacleMasks::without_near`]): roadmap edges by the local planner's edge test, farther nodes only when the local
/// planner judges the image (without a local planner, node checks only: the superimposed
/// image). Also the candidates tried.
#[allow(clippy::too_many_arguments)]
pub(crate) fn link_blocked_node(
    graph: &Graph,
    masks: &NodeMasks,
    free: &NodeMask,
    local: Option<&dyn LocalPlanner>,
    obstacle: Option<&ObstacleMasks>,
    u: NodeId,
    k: usize,
    slack_px: u32,
) -> (Vec<(NodeId, f32)>, Vec<NodeId>) {
    let candidates = nearest_by_graph(graph, u, k, |v| free.is_free(v));
    let tried = candidates.iter().map(|&(v, _)| v).collect();
    let Some(obstacle) = obstacle else {
        return (candidates, tried);
    };
    let own = masks.node(u);
    let reduced = obstacle.without_near(own, slack_px);
    let seeds = candidates
        .into_par_iter()
        .filter(|&(v, _)| match local {
            // A roadmap edge: the local planner's edge test.
            Some(lp) if graph.edge_weight(u, v).is_some() => lp.edge_is_safe(u, v, &reduced),
            // Farther: only a local planner that can judge the image; the superimposed image
            // of two far-apart poses misses what lies between them.
            Some(lp) => lp.image_edge_is_safe(own, v, &reduced) == Some(true),
            None => link_is_safe(None, masks, own, v, &reduced),
        })
        .collect();
    (seeds, tried)
}
