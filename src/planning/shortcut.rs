//! Path shortcutting: after a path is found, replace sub-paths by direct connections the local
//! planner accepts (greedy, farthest reachable first; deterministic), so a robot does not
//! follow the roadmap's zig-zag when it can move straight.
//!
//! Two kinds of connection, chosen by what the roadmap knows:
//!
//! - **Roadmap edges** (every roadmap): path nodes `a` and `b` joined by an edge of the
//!   roadmap, checked by the local planner's edge test (cached in the [`EdgeCache`]).
//! - **Joint-space segments** (a roadmap with poses whose edge weights are joint-space motion,
//!   [`ShortcutMode::Poses`]): the straight segment between the two nodes' poses, joints
//!   interpolated by [`PoseParam::interpolate`] (never through a limit). It is sampled every
//!   `step`; every sample must have a roadmap node within `max_gap` (a pose no image shows
//!   nearby, e.g. through the floor or into the arm itself, is never trusted), each such
//!   nearest node must be free, and consecutive nearest nodes must be joined safely by the
//!   local planner's edge test; the local planner's edge test of the two ends must pass too.
//!
//! A sub-path is replaced only when the connection is no longer than it (lengths in the
//! roadmap's units: the pose metric in pose mode, edge weights otherwise), so the length never
//! increases.

use super::edge_cache::EdgeCache;
use crate::collision::{LocalPlanner, ObstacleMasks};
use crate::graph::{Graph, NodeId, NodeMask};
use crate::imageset::pose::{PoseParam, pose_distance};
use crate::knn::pose_index::PoseIndex;
use std::collections::HashMap;

/// Which connections a shortcut may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShortcutMode {
    /// Only roadmap edges.
    Edges,
    /// Roadmap edges and joint-space segments between path nodes (needs poses; lengths are the
    /// pose metric, so the roadmap's edge weights should be joint-space motion).
    Poses,
}

/// Shortcutting settings of a [`Planner`](super::Planner).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShortcutOptions {
    /// Whether found paths are shortened (needs a local planner). Default `true`.
    pub enabled: bool,
    /// Sampling step along a joint-space segment, in pose-metric units; `None` = half the
    /// median edge weight of the roadmap.
    pub step: Option<f64>,
    /// Largest pose distance from a sample to its nearest roadmap node; `None` = the median
    /// edge weight.
    pub max_gap: Option<f64>,
    /// Greedy passes over the path (each keeps the farthest reachable node from every node).
    /// Default 2.
    pub passes: usize,
}

impl Default for ShortcutOptions {
    fn default() -> Self {
        ShortcutOptions {
            enabled: true,
            step: None,
            max_gap: None,
            passes: 2,
        }
    }
}

/// Lengths of a path before and after shortcutting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShortcutReport {
    /// Which connections were allowed.
    pub mode: ShortcutMode,
    /// Length of the path found on the roadmap (the measure of `mode`: pose metric or edge
    /// weights), image links excluded.
    pub length_before: f32,
    /// Length after shortcutting, same measure; never more than `length_before`.
    pub length_after: f32,
    /// Nodes before.
    pub nodes_before: usize,
    /// Nodes after.
    pub nodes_after: usize,
}

/// The data a shortcut is checked against.
pub struct ShortcutContext<'a> {
    /// The roadmap.
    pub graph: &'a Graph,
    /// Free nodes under the current obstacles.
    pub free: &'a NodeMask,
    /// The local planner deciding every connection.
    pub local: &'a dyn LocalPlanner,
    /// The obstacles (their union), `None` without obstacles.
    pub obstacle: Option<&'a ObstacleMasks>,
    /// Poses for joint-space segments: the index over every node's pose.
    pub poses: Option<&'a PoseIndex>,
    /// Settings.
    pub options: ShortcutOptions,
}

/// The median edge weight of `graph` (0 without edges).
pub fn median_edge_weight(graph: &Graph) -> f64 {
    let (_, _, w) = graph.as_csr();
    if w.is_empty() {
        return 0.0;
    }
    let mut w: Vec<f32> = w.to_vec();
    let mid = w.len() / 2;
    let (_, m, _) = w.select_nth_unstable_by(mid, f32::total_cmp);
    f64::from(*m)
}

struct Checker<'c, 'a> {
    ctx: &'c ShortcutContext<'a>,
    cache: &'c mut EdgeCache,
    pairs: HashMap<(NodeId, NodeId), bool>,
    step: f64,
    max_gap: f64,
    checked: usize,
}

impl Checker<'_, '_> {
    fn cost(&self, a: NodeId, b: NodeId) -> f64 {
        match self.ctx.poses {
            Some(idx) => pose_distance(idx.params(), idx.pose(a), idx.pose(b)),
            None => self
                .ctx
                .graph
                .edge_weight(a, b)
                .map_or(f64::INFINITY, f64::from),
        }
    }

    /// The local planner's edge test for `a -- b` (an edge or not), cached.
    fn pair_safe(&mut self, a: NodeId, b: NodeId) -> bool {
        let Some(obstacle) = self.ctx.obstacle else {
            return true;
        };
        if self.ctx.graph.edge_weight(a, b).is_some() {
            if let Some(s) = self.cache.get(self.ctx.graph, a, b) {
                return s;
            }
            self.checked += 1;
            let s = self.ctx.local.edge_is_safe(a, b, obstacle);
            self.cache.set(self.ctx.graph, a, b, s);
            return s;
        }
        let key = (a.min(b), a.max(b));
        if let Some(&s) = self.pairs.get(&key) {
            return s;
        }
        self.checked += 1;
        let s = self.ctx.local.edge_is_safe(key.0, key.1, obstacle);
        self.pairs.insert(key, s);
        s
    }

    /// Whether `a` and `b` may be joined directly.
    fn connect(&mut self, a: NodeId, b: NodeId) -> bool {
        if self.ctx.graph.edge_weight(a, b).is_some() {
            return self.pair_safe(a, b);
        }
        let Some(idx) = self.ctx.poses else {
            return false;
        };
        let params: &[PoseParam] = idx.params();
        let (pa, pb) = (idx.pose(a), idx.pose(b));
        let len = pose_distance(params, pa, pb);
        let steps = (len / self.step).ceil().max(1.0) as usize;
        // Cheap tests first: every sample near a free node.
        let mut chain = vec![a];
        let mut q = vec![0.0; params.len()];
        for s in 1..steps {
            let t = s as f64 / steps as f64;
            for (c, p) in params.iter().enumerate() {
                q[c] = p.interpolate(pa[c], pb[c], t);
            }
            let Some((u, d)) = idx.nearest(&q) else {
                return false;
            };
            if d > self.max_gap || !self.ctx.free.is_free(u) {
                return false;
            }
            if *chain.last().expect("starts with a") != u {
                chain.push(u);
            }
        }
        if *chain.last().expect("starts with a") != b {
            chain.push(b);
        }
        chain
            .windows(2)
            .all(|w| w[0] == w[1] || self.pair_safe(w[0], w[1]))
            && self.pair_safe(a, b)
    }
}

/// Whether `a` and `b` may be joined directly under `ctx` (a roadmap edge, or the joint-space
/// segment when `ctx.poses` is given): the test a shortcut passes. Used to link a blocked start
/// to free nodes that are not its roadmap neighbours.
pub(crate) fn can_connect(
    ctx: &ShortcutContext,
    cache: &mut EdgeCache,
    a: NodeId,
    b: NodeId,
) -> bool {
    let median = median_edge_weight(ctx.graph);
    let mut ck = Checker {
        ctx,
        cache,
        pairs: HashMap::new(),
        step: ctx.options.step.unwrap_or(median / 2.0).max(f64::EPSILON),
        max_gap: ctx.options.max_gap.unwrap_or(median),
        checked: 0,
    };
    ck.connect(a, b)
}

/// Shortens `nodes` (a path on the free roadmap whose edges are safe) by greedy
/// farthest-reachable shortcutting; returns the new path and the report. Local-planner calls
/// that were not cached are added to `edges_checked`.
///
/// # Complexity
/// Per pass O(L^2) connection attempts for a path of L nodes in the worst case, each
/// O(len / step) pose-index queries plus local-planner tests (cached).
pub fn shortcut(
    ctx: &ShortcutContext,
    cache: &mut EdgeCache,
    nodes: &[NodeId],
    edges_checked: &mut usize,
) -> (Vec<NodeId>, ShortcutReport) {
    let median = median_edge_weight(ctx.graph);
    let max_gap = ctx.options.max_gap.unwrap_or(median);
    let step = ctx.options.step.unwrap_or(median / 2.0).max(f64::EPSILON);
    let mut ck = Checker {
        ctx,
        cache,
        pairs: HashMap::new(),
        step,
        max_gap,
        checked: 0,
    };
    let length =
        |ck: &Checker, p: &[NodeId]| -> f64 { p.windows(2).map(|w| ck.cost(w[0], w[1])).sum() };
    let before = length(&ck, nodes);
    let mut path = nodes.to_vec();
    for _ in 0..ctx.options.passes.max(1) {
        let mut out = vec![path[0]];
        let mut i = 0;
        while i + 1 < path.len() {
            // Prefix sums of the sub-path lengths from i.
            let mut sub = vec![0.0; path.len()];
            for j in i + 1..path.len() {
                sub[j] = sub[j - 1] + ck.cost(path[j - 1], path[j]);
            }
            let mut next = i + 1;
            for j in (i + 2..path.len()).rev() {
                // Strictly shorter (an equally long connection changes nothing but the route).
                let shorter = ck.cost(path[i], path[j]) < sub[j] - 1e-6 * sub[j].max(1.0);
                if shorter && ck.connect(path[i], path[j]) {
                    next = j;
                    break;
                }
            }
            out.push(path[next]);
            i = next;
        }
        let changed = out.len() != path.len();
        path = out;
        if !changed {
            break;
        }
    }
    let after = length(&ck, &path);
    *edges_checked += ck.checked;
    let report = ShortcutReport {
        mode: if ctx.poses.is_some() {
            ShortcutMode::Poses
        } else {
            ShortcutMode::Edges
        },
        length_before: before as f32,
        length_after: after.min(before) as f32,
        nodes_before: nodes.len(),
        nodes_after: path.len(),
    };
    (path, report)
}
