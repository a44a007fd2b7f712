//! Moving obstacles (thesis "Dynamic Obstacle Avoidance"): a stepping planner that the game
//! drives. Before each step it applies the obstacle changes since the last one (free space
//! updated incrementally by [`FreeSpaceTracker`]), replans from the current node, waits while
//! the goal is blocked and resumes when it frees.
//!
//! ```text
//!  set_obstacle / remove_obstacle (any time) ──> free space updated, plan marked stale
//!  step():  stale?  ── path ahead still free and safe ──> keep it (moves on)
//!             │     ── current blocked, no safe link ──> Blocked(StartInCollision)
//!             │     ── goal blocked    ──> Waiting(GoalInCollision)   (until it frees)
//!             │     ── no free path    ──> Blocked(NoFreePath)        (until a change)
//!             │     ── path found      ──> Replanned                  (call step again)
//!           fresh:  at goal ──> Arrived,  else ──> Moved { from, to } (one connection)
//! ```
//!
//! Every path it plans is shortcut as the static planner's are (module
//! [`super::shortcut`]; [`DynamicPlanner::shortcut`]): sub-paths are replaced by roadmap
//! edges, or, with [`DynamicPlanner::with_poses`] on a roadmap whose weights are joint-space
//! motion, by straight joint-space segments, each checked by the local planner. A move is
//! then one such connection: a roadmap edge or a checked segment between two nodes' poses.

use super::PlanError;
use super::edge_cache::EdgeCache;
use super::planner::{link_blocked_node, nearest_by_graph, plan_lazy, start_slack};
use super::search::{SearchSpace, Strategy};
use super::shortcut::{
    ShortcutContext, ShortcutOptions, ShortcutReport, can_connect, median_edge_weight, shortcut,
};
use crate::collision::tracker::Update;
use crate::collision::{FreeSpaceTracker, LocalPlanner, NodeMasks, ObstacleId, ObstacleMasks};
use crate::graph::{Graph, NodeId, NodeMask};
use crate::imageset::pose::PoseParam;
use crate::knn::pose_index::PoseIndex;
use std::sync::Arc;

/// What one [`DynamicPlanner::step`] did.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum StepEvent {
    /// The robot moved along one connection of its path (a roadmap edge, or a joint-space
    /// segment a shortcut put in its place).
    Moved {
        /// The node it left.
        from: NodeId,
        /// The node it is at now.
        to: NodeId,
    },
    /// The obstacles (or the goal) changed and a new path was planned from the current node;
    /// the robot did not move. Call `step` again to move.
    Replanned,
    /// The robot waits in place (the goal is in collision); it resumes when it frees.
    Waiting(PlanError),
    /// The robot is at the goal.
    Arrived,
    /// No move is possible now (no free path, or the robot's own node is in collision); the
    /// planner tries again after the next obstacle change.
    Blocked(PlanError),
}

/// A robot on a roadmap among moving obstacles, stepped one edge at a time.
///
/// Owns its data through `Arc`s so a game engine can keep it in a resource.
pub struct DynamicPlanner {
    graph: Arc<Graph>,
    tracker: FreeSpaceTracker,
    masks: Arc<NodeMasks>,
    local: Option<Arc<dyn LocalPlanner + Send>>,
    union: Option<ObstacleMasks>,
    cache: EdgeCache,
    space: SearchSpace,
    current: NodeId,
    goal: NodeId,
    /// Remaining path, `path[0] == current` while it is valid.
    path: Vec<NodeId>,
    stale: bool,
    last_failure: Option<StepEvent>,
    replans: usize,
    /// Every node's pose, when joint-space shortcuts are allowed ([`DynamicPlanner::with_poses`]).
    poses: Option<PoseIndex>,
    /// Median edge weight (the default shortcut step and gap).
    median_weight: f64,
    last_shortcut: Option<ShortcutReport>,
    /// Search used when replanning. Default [`Strategy::Bidirectional`].
    pub strategy: Strategy,
    /// After an obstacle change, keep following the current path when it is still free and
    /// its edges safe (the change did not touch the way ahead) instead of planning a new
    /// route; a path the change blocks is always replanned. Default `true`: the robot does
    /// not switch between equally short routes every time a far-away obstacle moves.
    pub keep_valid_path: bool,
    /// Path shortcutting after each replan (as [`super::Planner::shortcut`]): on by default,
    /// applied only with a local planner.
    pub shortcut: ShortcutOptions,
    /// Slack around the robot's own pixels when an obstacle came onto its node (as
    /// [`super::Planner::start_slack_px`]; `None`: [`super::default_start_slack_px`]).
    pub start_slack_px: Option<u32>,
}

impl DynamicPlanner {
    /// A robot at node `start` heading for node `goal`, with no obstacle yet. Edges are
    /// checked by `local` when given.
    ///
    /// # Errors
    /// [`PlanError::UnknownNode`] for ids beyond the graph; [`PlanError::MaskCount`] when
    /// `masks` does not have one entry per graph node.
    pub fn new(
        graph: Arc<Graph>,
        masks: Arc<NodeMasks>,
        local: Option<Arc<dyn LocalPlanner + Send>>,
        start: NodeId,
        goal: NodeId,
    ) -> Result<DynamicPlanner, PlanError> {
        let n = graph.node_count();
        if masks.node_count() != n {
            return Err(PlanError::MaskCount {
                masks: masks.node_count(),
                nodes: n,
            });
        }
        for node in [start, goal] {
            if node as usize >= n {
                return Err(PlanError::UnknownNode { node, n });
            }
        }
        let median_weight = median_edge_weight(&graph);
        Ok(DynamicPlanner {
            cache: EdgeCache::new(&graph),
            space: SearchSpace::new(n),
            tracker: FreeSpaceTracker::new(Arc::clone(&masks)),
            masks,
            graph,
            local,
            union: None,
            current: start,
            goal,
            path: Vec::new(),
            stale: true,
            last_failure: None,
            replans: 0,
            poses: None,
            median_weight,
            last_shortcut: None,
            strategy: Strategy::default(),
            keep_valid_path: true,
            shortcut: ShortcutOptions::default(),
            start_slack_px: None,
        })
    }

    /// Gives every node's pose (`params.len()` values per node, row-major) and says whether
    /// the graph's edge weights are joint-space motion (a roadmap baked with
    /// [`crate::roadmap::EdgeWeights::Motion`]): then shortcuts may be straight joint-space
    /// segments between path nodes, as in [`super::Planner::with_motion_weights`]. Without
    /// motion weights the poses are not used (only roadmap edges shorten a path).
    ///
    /// # Errors
    /// [`PlanError::PoseLength`] when `poses` does not hold `params.len()` values per node.
    pub fn with_poses(
        mut self,
        params: &[PoseParam],
        poses: &[f64],
        motion_weights: bool,
    ) -> Result<DynamicPlanner, PlanError> {
        let n = self.graph.node_count();
        if params.is_empty() || poses.len() != n * params.len() {
            return Err(PlanError::PoseLength {
                expected: params.len(),
                got: poses.len().checked_div(n).unwrap_or(0),
                names: params
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        self.poses = if motion_weights {
            let wrap: Vec<bool> = params.iter().map(|p| p.wraps).collect();
            PoseIndex::new(params, &wrap, poses).ok()
        } else {
            None
        };
        self.stale = true;
        Ok(self)
    }

    /// Lengths before and after shortcutting of the last path planned (`None` before the
    /// first, or when it was not shortcut).
    pub fn last_shortcut(&self) -> Option<&ShortcutReport> {
        self.last_shortcut.as_ref()
    }

    /// The shortcut settings with the step and gap resolved (the median edge weight).
    fn shortcut_options(&self) -> ShortcutOptions {
        let m = self.median_weight;
        ShortcutOptions {
            step: Some(self.shortcut.step.unwrap_or(m / 2.0)),
            max_gap: Some(self.shortcut.max_gap.unwrap_or(m)),
            ..self.shortcut
        }
    }

    /// Adds or moves obstacle `id` (applied at once; the plan is refreshed on the next step).
    ///
    /// # Errors
    /// [`PlanError::Collision`] when `masks` does not fit the roadmap's views.
    pub fn set_obstacle(
        &mut self,
        id: ObstacleId,
        masks: ObstacleMasks,
    ) -> Result<Update, PlanError> {
        let up = self.tracker.set_obstacle(id, masks)?;
        self.changed();
        Ok(up)
    }

    /// Removes obstacle `id`; `false` when there was none.
    pub fn remove_obstacle(&mut self, id: ObstacleId) -> bool {
        let removed = self.tracker.remove_obstacle(id).is_some();
        if removed {
            self.changed();
        }
        removed
    }

    /// Heads for a new goal node.
    ///
    /// # Errors
    /// [`PlanError::UnknownNode`] beyond the graph.
    pub fn set_goal(&mut self, goal: NodeId) -> Result<(), PlanError> {
        let n = self.graph.node_count();
        if goal as usize >= n {
            return Err(PlanError::UnknownNode { node: goal, n });
        }
        self.goal = goal;
        self.stale = true;
        Ok(())
    }

    fn changed(&mut self) {
        self.union = self.tracker.union();
        // Swept images may meet the obstacle's new pixels even when both ends stay free.
        self.cache.clear();
        self.stale = true;
    }

    /// The node the robot is at.
    pub fn current(&self) -> NodeId {
        self.current
    }

    /// The goal node.
    pub fn goal(&self) -> NodeId {
        self.goal
    }

    /// The remaining planned path (starting at the current node), empty when there is none.
    pub fn path(&self) -> &[NodeId] {
        &self.path
    }

    /// The current free space.
    pub fn free(&self) -> &NodeMask {
        self.tracker.free()
    }

    /// The free-space tracker (obstacles, boundary nodes).
    pub fn tracker(&self) -> &FreeSpaceTracker {
        &self.tracker
    }

    /// Replans made so far.
    pub fn replans(&self) -> usize {
        self.replans
    }

    /// Whether the remaining path (from the current node to the goal) is still free and its
    /// edges safe against the current obstacles (checked by the local planner, cached).
    fn path_still_holds(&mut self) -> bool {
        if !self.keep_valid_path
            || self.path.len() < 2
            || self.path[0] != self.current
            || *self.path.last().expect("non-empty") != self.goal
        {
            return false;
        }
        let free = self.tracker.free();
        if !self.path.iter().all(|&u| free.is_free(u)) {
            return false;
        }
        let (Some(lp), Some(o)) = (&self.local, &self.union) else {
            return true;
        };
        let options = self.shortcut_options();
        for e in self.path.windows(2) {
            let (u, v) = (e[0].min(e[1]), e[0].max(e[1]));
            if self.graph.edge_weight(u, v).is_none() {
                // A shortcut's joint-space segment: the test it passed when it was made.
                let ctx = ShortcutContext {
                    graph: &self.graph,
                    free,
                    local: lp.as_ref(),
                    obstacle: Some(o),
                    poses: self.poses.as_ref(),
                    options,
                };
                if !can_connect(&ctx, &mut self.cache, u, v) {
                    return false;
                }
                continue;
            }
            let safe = match self.cache.get(&self.graph, u, v) {
                Some(s) => s,
                None => {
                    let s = lp.edge_is_safe(u, v, o);
                    self.cache.set(&self.graph, u, v, s);
                    s
                }
            };
            if !safe {
                return false;
            }
        }
        true
    }

    fn replan(&mut self) -> StepEvent {
        self.path.clear();
        let free = self.tracker.free();
        if !free.is_free(self.goal) {
            let overlap_px = self
                .union
                .as_ref()
                .map_or_else(Vec::new, |o| o.overlap_per_view(self.masks.node(self.goal)));
            let nearest_free = nearest_by_graph(&self.graph, self.goal, 1, |v| free.is_free(v))
                .first()
                .map(|c| c.0);
            return StepEvent::Waiting(PlanError::GoalInCollision {
                node: Some(self.goal),
                overlap_px,
                nearest_free,
            });
        }
        let local = self
            .local
            .as_ref()
            .map(|lp| lp.as_ref() as &dyn LocalPlanner);
        // The robot is where it is: when an obstacle came onto its node, it leaves by the
        // links to its nearest free nodes that are safe against the obstacles less its own
        // pixels (thesis: the start is never removed).
        let (start, prefix) = if free.is_free(self.current) {
            (vec![(self.current, 0.0)], None)
        } else {
            let (links, _) = link_blocked_node(
                &self.graph,
                &self.masks,
                free,
                local,
                self.union.as_ref(),
                self.current,
                10,
                start_slack(self.start_slack_px, Some(&self.masks)),
            );
            if links.is_empty() {
                return StepEvent::Blocked(PlanError::StartInCollision {
                    node: Some(self.current),
                });
            }
            (links, Some(self.current))
        };
        let check = match (local, &self.union) {
            (Some(lp), Some(o)) => Some((lp, o)),
            _ => None,
        };
        let found = plan_lazy(
            &self.graph,
            free,
            &mut self.space,
            &mut self.cache,
            &start,
            &[(self.goal, 0.0)],
            check,
            self.strategy,
        );
        self.replans += 1;
        self.last_shortcut = None;
        match found {
            Some(p) => {
                self.path = p.nodes;
                if let (Some(lp), true) = (local, self.shortcut.enabled) {
                    let ctx = ShortcutContext {
                        graph: &self.graph,
                        free,
                        local: lp,
                        obstacle: self.union.as_ref(),
                        poses: self.poses.as_ref(),
                        options: self.shortcut_options(),
                    };
                    let mut checked = 0;
                    let (nodes, report) = shortcut(&ctx, &mut self.cache, &self.path, &mut checked);
                    self.path = nodes;
                    self.last_shortcut = Some(report);
                }
                if let Some(u) = prefix {
                    self.path.insert(0, u);
                }
                StepEvent::Replanned
            }
            None => StepEvent::Blocked(PlanError::NoFreePath {
                from: self.current,
                to: self.goal,
            }),
        }
    }

    /// Advances one tick: refreshes the plan if anything changed, else moves one edge along
    /// it (see the module diagram).
    ///
    /// # Complexity
    /// A move is O(1); a refresh is one lazy search (see [`super::Planner::plan`]).
    pub fn step(&mut self) -> StepEvent {
        if self.stale && self.path_still_holds() {
            // The change did not touch the way ahead: keep going (no new route, no stall).
            self.stale = false;
            self.last_failure = None;
        }
        if self.stale {
            self.stale = false;
            let ev = self.replan();
            self.last_failure = (!matches!(ev, StepEvent::Replanned)).then(|| ev.clone());
            return ev;
        }
        if let Some(ev) = &self.last_failure {
            return ev.clone();
        }
        if self.current == self.goal {
            return StepEvent::Arrived;
        }
        // The path is fresh (no change since it was planned and checked), so path[1] is free
        // and the edge to it safe.
        let (from, to) = (self.path[0], self.path[1]);
        self.path.remove(0);
        self.current = to;
        StepEvent::Moved { from, to }
    }
}
