//! The static planner: free nodes from obstacles, endpoints resolved to seeds, shortest path
//! with lazy edge checking (Lazy PRM: plan on the free nodes, check only the edges of the path
//! found, drop the unsafe ones and plan again), edge results cached.

use super::PlanError;
use super::endpoint::{Endpoint, ImageEndpoint, k_nearest};
use super::search::{SearchSpace, Strategy};
use crate::collision::{LocalPlanner, NodeMasks, ObstacleMasks, free_space};
use crate::graph::{Graph, NodeId, NodeMask};
use crate::imageset::pose::{PoseParam, nearest_pose};
use rayon::prelude::*;

const UNKNOWN: u8 = 0;
const SAFE: u8 = 1;
const UNSAFE: u8 = 2;

/// Local-planner results per undirected edge `(u, v)` (`u < v` and `v < u` are the same
/// entry), valid for one obstacle configuration: clear it when obstacles change.
///
/// Stored densely, one byte per CSR slot (both directions of an edge), so the search tests
/// "known unsafe" in O(1) per relaxation instead of a hash lookup.
#[derive(Debug, Clone)]
pub struct EdgeCache {
    state: Vec<u8>,
    known: usize,
}

impl EdgeCache {
    /// An empty cache for `graph`.
    pub fn new(graph: &Graph) -> EdgeCache {
        EdgeCache {
            state: vec![UNKNOWN; graph.as_csr().1.len()],
            known: 0,
        }
    }

    fn slot(graph: &Graph, u: NodeId, v: NodeId) -> Option<usize> {
        let (offsets, _, _) = graph.as_csr();
        let i = graph.neighbor_ids(u).binary_search(&v).ok()?;
        Some(offsets[u as usize] as usize + i)
    }

    /// The cached result for edge `u -- v`: `Some(safe)`, or `None` when unchecked or not an
    /// edge. O(log degree).
    pub fn get(&self, graph: &Graph, u: NodeId, v: NodeId) -> Option<bool> {
        match self.state[Self::slot(graph, u, v)?] {
            SAFE => Some(true),
            UNSAFE => Some(false),
            _ => None,
        }
    }

    /// Records the result for edge `u -- v` (both directions); ignored when not an edge.
    pub fn set(&mut self, graph: &Graph, u: NodeId, v: NodeId, safe: bool) {
        let (Some(a), Some(b)) = (Self::slot(graph, u, v), Self::slot(graph, v, u)) else {
            return;
        };
        if self.state[a] == UNKNOWN {
            self.known += 1;
        }
        let s = if safe { SAFE } else { UNSAFE };
        self.state[a] = s;
        self.state[b] = s;
    }

    /// Whether CSR slot `slot` is known to be unsafe.
    #[inline]
    pub fn slot_is_unsafe(&self, slot: usize) -> bool {
        self.state[slot] == UNSAFE
    }

    /// Number of edges with a cached result.
    pub fn known(&self) -> usize {
        self.known
    }

    /// Forgets every result (obstacles changed). O(m).
    pub fn clear(&mut self) {
        self.state.fill(UNKNOWN);
        self.known = 0;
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
/// use visual_roadmap::planning::{Endpoint, PlanError, Planner};
/// // Four 1-pixel robots on a 4x1 image, in a ring 0-1-2-3-0.
/// let px = |i| RleMask::from_runs(4, 1, vec![(i, i + 1)]).unwrap();
/// let masks = NodeMasks::new(vec![(4, 1)], (0..4).map(|i| vec![px(i)]).collect()).unwrap();
/// let graph = Graph::from_edges(4, &[(0, 1, 1.0), (1, 2, 1.0), (2, 3, 1.0), (3, 0, 5.0)]).unwrap();
/// let mut planner = Planner::new(&graph).with_node_masks(&masks)?;
/// planner.set_obstacles(vec![ObstacleMasks::new(vec![px(1)])])?; // blocks node 1
/// let path = planner.plan(&Endpoint::Node(0), &Endpoint::Node(2))?;
/// assert_eq!((path.nodes, path.length), (vec![0, 3, 2], 6.0));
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
    obstacles: Vec<ObstacleMasks>,
    union: Option<ObstacleMasks>,
    free: NodeMask,
    cache: EdgeCache,
    space: SearchSpace,
    /// Nearest free images an image endpoint is linked to (thesis: the roadmap's k). Default 10.
    pub link_k: usize,
    /// Search used by [`Planner::plan`]. Default [`Strategy::Bidirectional`].
    pub strategy: Strategy,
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
            obstacles: Vec::new(),
            union: None,
            free: NodeMask::all_free(n),
            cache: EdgeCache::new(graph),
            space: SearchSpace::new(n),
            link_k: 10,
            strategy: Strategy::default(),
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

    /// Resolves an endpoint to search seeds `(node, offset)`.
    fn seeds(&self, e: &Endpoint, is_start: bool) -> Result<Vec<(NodeId, f32)>, PlanError> {
        let n = self.graph.node_count();
        let in_collision = |node: Option<NodeId>| {
            if is_start {
                PlanError::StartInCollision { node }
            } else {
                PlanError::GoalInCollision { node }
            }
        };
        let node_seed = |u: NodeId| {
            if u as usize >= n {
                Err(PlanError::UnknownNode { node: u, n })
            } else if !self.free.is_free(u) {
                Err(in_collision(Some(u)))
            } else {
                Ok(vec![(u, 0.0)])
            }
        };
        match e {
            Endpoint::Node(u) => node_seed(*u),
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
                node_seed(u)
            }
            Endpoint::Image(img) => self.image_seeds(img, is_start),
        }
    }

    fn image_seeds(
        &self,
        img: &ImageEndpoint,
        is_start: bool,
    ) -> Result<Vec<(NodeId, f32)>, PlanError> {
        let n = self.graph.node_count();
        if img.distances.len() != n {
            return Err(PlanError::DistanceCount {
                expected: n,
                got: img.distances.len(),
            });
        }
        if !self.obstacles.is_empty() {
            let masks = self.masks.ok_or(PlanError::NoNodeMasks)?;
            let probe = ObstacleMasks::new(img.masks.clone());
            probe.check_against(masks.sizes())?;
            if self.obstacles.iter().any(|o| o.collides(&img.masks)) {
                return Err(if is_start {
                    PlanError::StartInCollision { node: None }
                } else {
                    PlanError::GoalInCollision { node: None }
                });
            }
        }
        let near = k_nearest(&img.distances, self.link_k, |u| self.free.is_free(u));
        let tried = near.len();
        let seeds: Vec<(NodeId, f32)> = match (self.union.as_ref(), self.masks) {
            (Some(obstacle), Some(masks)) => near
                .into_par_iter()
                .filter(|&(v, _)| {
                    self.local
                        .and_then(|lp| lp.image_edge_is_safe(&img.masks, v, obstacle))
                        .unwrap_or_else(|| {
                            // Fallback: the superimposed image of both ends, multi-view rule.
                            let swept: Vec<_> = img
                                .masks
                                .iter()
                                .zip(masks.node(v))
                                .map(|(a, b)| a.union(b))
                                .collect();
                            !obstacle.collides(&swept)
                        })
                })
                .collect(),
            _ => near,
        };
        if seeds.is_empty() {
            return Err(PlanError::NotConnected {
                which: if is_start { "start" } else { "goal" },
                tried,
            });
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
        let start = self.seeds(from, true)?;
        let goal = self.seeds(to, false)?;
        let check = match (self.local, self.union.as_ref()) {
            (Some(lp), Some(o)) => Some((lp, o)),
            _ => None,
        };
        plan_lazy(
            self.graph,
            &self.free,
            &mut self.space,
            &mut self.cache,
            &start,
            &goal,
            check,
            self.strategy,
        )
        .ok_or(PlanError::NoFreePath {
            from: start[0].0,
            to: goal[0].0,
        })
    }
}
