//! Incremental free space under moving obstacles (thesis "Dynamic Obstacle Avoidance"): when
//! an obstacle moves, only the nodes whose masks touch the pixels that changed are re-tested.
//!
//! The thesis re-tests the nodes within h hops of the *boundary nodes* (colliding nodes with
//! a small overlap), h "determined experimentally" from the obstacle's speed. Hop counts have
//! no sound link to pixels (a sparse or torn part of the roadmap can hold a node next to the
//! obstacle that no short path reaches), so here the baked masks answer the question the hops
//! approximate: a node's status can change only if, in some view, its mask touches a pixel
//! of `old XOR new` obstacle. A tile index (per view, per 8x8-pixel tile, the nodes touching
//! it) lists those nodes in O(m): exact for any move, and cheap for small ones.
//!
//! ```text
//!  old obstacle  ####....      changed pixels  #...#...     tiles touched -> candidate
//!  new obstacle  .####...      (XOR)                         nodes -> re-test those only
//! ```

use super::{CollisionError, NodeMasks, ObstacleMasks, RleMask};
use crate::graph::{Graph, NodeId, NodeMask};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Identifies one (moving) obstacle of a [`FreeSpaceTracker`].
pub type ObstacleId = u32;

/// Tile edge length in pixels of the touch index.
const TILE: u32 = 4;

/// Per view, per tile, the nodes whose mask has a pixel in that tile (CSR).
#[derive(Debug, Clone)]
struct TouchIndex {
    views: Vec<TileLists>,
}

#[derive(Debug, Clone)]
struct TileLists {
    width: u32,
    tiles_x: u32,
    offsets: Vec<u32>,
    nodes: Vec<NodeId>,
}

/// Calls `f(tile)` once per tile that `mask` touches (tiles may repeat; callers dedup).
fn for_each_tile(mask: &RleMask, tiles_x: u32, mut f: impl FnMut(u32)) {
    let w = mask.width();
    for &(s, e) in mask.runs() {
        let mut p = s;
        while p < e {
            let y = p / w;
            let row_end = ((y + 1) * w).min(e);
            let (x0, x1) = (p - y * w, row_end - y * w);
            let ty = y / TILE;
            for tx in x0 / TILE..=(x1 - 1) / TILE {
                f(ty * tiles_x + tx);
            }
            p = row_end;
        }
    }
}

impl TouchIndex {
    fn build(nodes: &NodeMasks) -> TouchIndex {
        let views = (0..nodes.view_count())
            .map(|v| {
                let (w, h) = nodes.sizes()[v];
                let (tiles_x, tiles_y) = (w.div_ceil(TILE), h.div_ceil(TILE));
                let tiles = (tiles_x * tiles_y) as usize;
                let per_node: Vec<Vec<u32>> = (0..nodes.node_count() as NodeId)
                    .into_par_iter()
                    .with_min_len(256)
                    .map(|u| {
                        let mut ts = Vec::new();
                        for_each_tile(nodes.get(u, v), tiles_x, |t| ts.push(t));
                        ts.sort_unstable();
                        ts.dedup();
                        ts
                    })
                    .collect();
                let mut offsets = vec![0u32; tiles + 1];
                for ts in &per_node {
                    for &t in ts {
                        offsets[t as usize + 1] += 1;
                    }
                }
                for t in 0..tiles {
                    offsets[t + 1] += offsets[t];
                }
                let mut fill = offsets.clone();
                let mut list = vec![0; offsets[tiles] as usize];
                for (u, ts) in per_node.iter().enumerate() {
                    for &t in ts {
                        list[fill[t as usize] as usize] = u as NodeId;
                        fill[t as usize] += 1;
                    }
                }
                TileLists {
                    width: w,
                    tiles_x,
                    offsets,
                    nodes: list,
                }
            })
            .collect();
        TouchIndex { views }
    }

    /// Nodes touching `changed` in view `view`, each once (unsorted).
    fn candidates(&self, view: usize, changed: &RleMask, stamp: &mut [bool]) -> Vec<NodeId> {
        let lists = &self.views[view];
        debug_assert_eq!(lists.width, changed.width());
        let mut out = Vec::new();
        let mut seen_tile = vec![false; lists.offsets.len() - 1];
        for_each_tile(changed, lists.tiles_x, |t| {
            if !std::mem::replace(&mut seen_tile[t as usize], true) {
                let (a, b) = (
                    lists.offsets[t as usize] as usize,
                    lists.offsets[t as usize + 1] as usize,
                );
                for &u in &lists.nodes[a..b] {
                    if !std::mem::replace(&mut stamp[u as usize], true) {
                        out.push(u);
                    }
                }
            }
        });
        for &u in &out {
            stamp[u as usize] = false;
        }
        out
    }
}

/// Per node per view overlap state of one obstacle.
const UNKNOWN: u8 = 0;
const NO: u8 = 1;
const YES: u8 = 2;

/// The multi-view rule with remembered per-view results: views are evaluated in order only
/// while unknown, stopping at the first view without overlap.
fn eval(obstacle: &ObstacleMasks, robot: &[RleMask], state: &mut [u8]) -> bool {
    if obstacle.views.is_empty() {
        return false;
    }
    for (v, s) in state.iter_mut().enumerate() {
        if *s == UNKNOWN {
            *s = if robot[v].overlaps(&obstacle.views[v]) {
                YES
            } else {
                NO
            };
        }
        if *s == NO {
            return false;
        }
    }
    true
}

/// What one obstacle update did.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Update {
    /// Nodes whose collision status was re-tested.
    pub retested: usize,
    /// Nodes whose free/blocked status (against all obstacles) changed, sorted.
    pub changed: Vec<NodeId>,
}

#[derive(Debug, Clone)]
struct Tracked {
    masks: ObstacleMasks,
    colliding: Vec<bool>,
    /// `state[u * views + v]`: does node `u` overlap the obstacle in view `v` (UNKNOWN / NO /
    /// YES). A move resets only the views whose changed pixels the node touches, so a node
    /// already known clear in an untouched view is settled without a merge walk.
    state: Vec<u8>,
}

/// The free-space mask of a roadmap under several obstacles that appear, move and vanish,
/// kept up to date incrementally (see the module docs for why this is exact).
///
/// Equal to [`super::free_space()`] over the current obstacles after every call (tested).
#[derive(Debug, Clone)]
pub struct FreeSpaceTracker {
    nodes: Arc<NodeMasks>,
    index: TouchIndex,
    obstacles: BTreeMap<ObstacleId, Tracked>,
    blocked_by: Vec<u32>,
    free: NodeMask,
    stamp: Vec<bool>,
}

impl FreeSpaceTracker {
    /// A tracker with no obstacle (every node free). Builds the touch index.
    ///
    /// # Complexity
    /// O(total runs + n * V * tiles touched) time and space.
    pub fn new(nodes: Arc<NodeMasks>) -> FreeSpaceTracker {
        let n = nodes.node_count();
        FreeSpaceTracker {
            index: TouchIndex::build(&nodes),
            nodes,
            obstacles: BTreeMap::new(),
            blocked_by: vec![0; n],
            free: NodeMask::all_free(n),
            stamp: vec![false; n],
        }
    }

    /// The node masks tracked.
    pub fn node_masks(&self) -> &Arc<NodeMasks> {
        &self.nodes
    }

    /// The current free-space mask (free of every obstacle).
    pub fn free(&self) -> &NodeMask {
        &self.free
    }

    /// The current obstacles, by id.
    pub fn obstacles(&self) -> impl Iterator<Item = (ObstacleId, &ObstacleMasks)> {
        self.obstacles.iter().map(|(&id, t)| (id, &t.masks))
    }

    /// The view-wise union of the current obstacles (what a [`super::LocalPlanner`] tests
    /// swept images against), `None` when there is none.
    pub fn union(&self) -> Option<ObstacleMasks> {
        ObstacleMasks::union_all(self.obstacles.values().map(|t| &t.masks))
    }

    fn apply(
        &mut self,
        nodes: &[NodeId],
        now: &[bool],
        colliding: &mut [bool],
        changed: &mut Vec<NodeId>,
    ) {
        for (&u, &c) in nodes.iter().zip(now) {
            let was = std::mem::replace(&mut colliding[u as usize], c);
            if was == c {
                continue;
            }
            let b = &mut self.blocked_by[u as usize];
            let before = *b == 0;
            if c {
                *b += 1
            } else {
                *b -= 1
            }
            let after = *b == 0;
            if before != after {
                self.free.set(u, after);
                changed.push(u);
            }
        }
    }

    /// Adds obstacle `id` or moves it to `masks`. A new obstacle tests every node (O(n)); a
    /// moved one re-tests only the nodes touching the changed pixels.
    ///
    /// # Errors
    /// [`CollisionError::ViewCount`] / [`CollisionError::ViewSize`] when `masks` does not
    /// match the roadmap's views (the tracker is unchanged).
    ///
    /// # Complexity
    /// New: O(n * V * r). Move: O(r_old + r_new) for the difference plus O(m * V * r) for the
    /// m candidate nodes.
    pub fn set_obstacle(
        &mut self,
        id: ObstacleId,
        masks: ObstacleMasks,
    ) -> Result<Update, CollisionError> {
        masks.check_against(self.nodes.sizes())?;
        let nodes = Arc::clone(&self.nodes);
        let (n, views) = (nodes.node_count(), nodes.view_count());
        let (candidates, mut colliding, mut state) = match self.obstacles.remove(&id) {
            Some(old) => {
                let mut state = old.state;
                let mut all = Vec::new();
                for (v, (a, b)) in old.masks.views.iter().zip(&masks.views).enumerate() {
                    let diff = a.symmetric_difference(b);
                    for u in self.index.candidates(v, &diff, &mut self.stamp) {
                        state[u as usize * views + v] = UNKNOWN;
                        all.push(u);
                    }
                }
                all.sort_unstable();
                all.dedup();
                (all, old.colliding, state)
            }
            None => (
                (0..n as NodeId).collect(),
                vec![false; n],
                vec![UNKNOWN; n * views],
            ),
        };
        let results: Vec<(bool, Vec<u8>)> = candidates
            .par_iter()
            .with_min_len(256)
            .map(|&u| {
                let at = u as usize * views;
                let mut st = state[at..at + views].to_vec();
                (eval(&masks, nodes.node(u), &mut st), st)
            })
            .collect();
        let mut now = Vec::with_capacity(results.len());
        for (&u, (c, st)) in candidates.iter().zip(results) {
            let at = u as usize * views;
            state[at..at + views].copy_from_slice(&st);
            now.push(c);
        }
        let mut changed = Vec::new();
        self.apply(&candidates, &now, &mut colliding, &mut changed);
        changed.sort_unstable();
        self.obstacles.insert(
            id,
            Tracked {
                masks,
                colliding,
                state,
            },
        );
        Ok(Update {
            retested: candidates.len(),
            changed,
        })
    }

    /// Removes obstacle `id`; `None` when there is no such obstacle. O(n).
    pub fn remove_obstacle(&mut self, id: ObstacleId) -> Option<Update> {
        let mut old = self.obstacles.remove(&id)?;
        let hit: Vec<NodeId> = (0..old.colliding.len() as NodeId)
            .filter(|&u| old.colliding[u as usize])
            .collect();
        let now = vec![false; hit.len()];
        let mut changed = Vec::new();
        self.apply(&hit, &now, &mut old.colliding, &mut changed);
        Some(Update {
            retested: hit.len(),
            changed,
        })
    }

    /// The thesis's re-test set for a move of obstacle `id`: the nodes within `hops` hops in
    /// `graph` of its boundary nodes (`max_overlap` as in [`FreeSpaceTracker::boundary_nodes`]),
    /// boundary nodes included. Sorted. Provided to measure the thesis's rule against the exact
    /// touch index (`docs/collision.md`); the tracker itself does not use it, because nodes
    /// that change status can lie outside it.
    ///
    /// # Complexity
    /// O(n + c * V * r) for the boundary, plus a breadth-first search over the nodes reached.
    pub fn hop_candidates(
        &self,
        graph: &Graph,
        id: ObstacleId,
        max_overlap: u64,
        hops: usize,
    ) -> Vec<NodeId> {
        let mut depth = vec![usize::MAX; graph.node_count()];
        let mut frontier = self.boundary_nodes(id, max_overlap);
        let mut out = frontier.clone();
        for &u in &frontier {
            depth[u as usize] = 0;
        }
        for d in 1..=hops {
            let mut next = Vec::new();
            for &u in &frontier {
                for &v in graph.neighbor_ids(u) {
                    if depth[v as usize] == usize::MAX {
                        depth[v as usize] = d;
                        next.push(v);
                    }
                }
            }
            out.extend_from_slice(&next);
            frontier = next;
        }
        out.sort_unstable();
        out
    }

    /// The thesis's boundary nodes of obstacle `id`: nodes colliding with it whose degree of
    /// penetration (smallest per-view overlap, pixels) is at most `max_overlap`. Sorted; empty
    /// for an unknown id.
    ///
    /// # Complexity
    /// O(n + c * V * r) for c colliding nodes.
    pub fn boundary_nodes(&self, id: ObstacleId, max_overlap: u64) -> Vec<NodeId> {
        let Some(t) = self.obstacles.get(&id) else {
            return Vec::new();
        };
        (0..t.colliding.len() as NodeId)
            .filter(|&u| {
                t.colliding[u as usize] && t.masks.penetration(self.nodes.node(u)) <= max_overlap
            })
            .collect()
    }
}
