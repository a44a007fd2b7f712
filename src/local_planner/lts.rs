//! LTS, interpolation on the local tangent space (thesis "Interpolation on the Local Tangent
//! Space (LTS)"): a linear interpolation on the PCA tangent space of the common neighbourhood
//! of an edge is a weighted sum of its images, so for collision it suffices to superimpose
//! them.
//!
//! Swept image of edge (u, v), per view:
//!
//! ```text
//!   C = N(u) ∩ N(v)            (graph neighbours, u and v themselves excluded)
//!   S = C ∪ {u, v}             when C is not empty
//!   S = N(u) ∪ N(v) ∪ {u, v}   otherwise (the thesis's union fallback, more conservative)
//!   swept = ∪_{q ∈ S} foreground(q)
//! ```
//!
//! N is the graph the planner is given. The thesis removes colliding nodes before local
//! planning, so its neighbourhoods hold free nodes only; with a roadmap graph that still holds
//! colliding nodes, their images are superimposed too (more conservative, never less safe).
//!
//! **Support restricted in joint space** ([`Lts::with_poses`], used whenever the roadmap has
//! poses): a neighbour `w` joins the support of (u, v) only if it lies in the joint-space
//! ellipse with foci u and v,
//!
//! ```text
//!   d(u, w) + d(w, v) <= 2 d(u, v)      (d: the pose metric, wrap and limits respected)
//! ```
//!
//! both for the common neighbours and for the union fallback. A neighbourhood chosen by
//! images (or by the pose metric over a spread-out set) reaches poses far off the motion
//! from u to v; their images, superimposed, cover pixels the robot never sweeps, and a
//! colliding one among them rejects a good edge. The ellipse keeps the neighbours that lie
//! round the segment the robot moves along. Without poses (images only) the support is the
//! thesis's, unchanged.

use std::sync::Arc;

use super::LocalPlannerError;
use crate::collision::{LocalPlanner, NodeMasks, ObstacleMasks, RleMask};
use crate::graph::{Graph, NodeId};
use crate::imageset::pose::{PoseParam, pose_distance};

/// Relative slack of the ellipse test (rounding of the pose metric only).
const ELLIPSE_SLACK: f64 = 1e-9;

/// Every node's pose, for the joint-space restriction of the support.
#[derive(Debug, Clone, PartialEq)]
struct JointSpace {
    params: Vec<PoseParam>,
    /// Row-major, `params.len()` values per node.
    poses: Vec<f64>,
}

impl JointSpace {
    fn pose(&self, u: NodeId) -> &[f64] {
        let d = self.params.len();
        &self.poses[u as usize * d..(u as usize + 1) * d]
    }

    fn distance(&self, a: NodeId, b: NodeId) -> f64 {
        pose_distance(&self.params, self.pose(a), self.pose(b))
    }
}

/// The LTS local planner over a graph and its nodes' foreground masks.
#[derive(Debug, Clone)]
pub struct Lts {
    graph: Arc<Graph>,
    masks: Arc<NodeMasks>,
    joints: Option<Arc<JointSpace>>,
}

impl Lts {
    /// LTS over `graph` (neighbourhoods) and `masks` (the foreground of every node per view).
    pub fn new(graph: Arc<Graph>, masks: Arc<NodeMasks>) -> Result<Lts, LocalPlannerError> {
        if graph.node_count() != masks.node_count() {
            return Err(LocalPlannerError::GraphSize {
                got: graph.node_count(),
                expected: masks.node_count(),
            });
        }
        Ok(Lts {
            graph,
            masks,
            joints: None,
        })
    }

    /// Restricts every support to the joint-space ellipse of its edge (module docs):
    /// `params` are the pose parameters, `poses` every node's pose, row-major.
    ///
    /// # Errors
    /// [`LocalPlannerError::NodeCount`] when `poses` does not hold `params.len()` values for
    /// every node (or `params` is empty).
    pub fn with_poses(
        mut self,
        params: &[PoseParam],
        poses: &[f64],
    ) -> Result<Lts, LocalPlannerError> {
        let n = self.masks.node_count();
        let d = params.len();
        if d == 0 || poses.len() != n * d {
            return Err(LocalPlannerError::NodeCount {
                what: "poses",
                got: poses.len().checked_div(d).unwrap_or(0),
                expected: n,
            });
        }
        self.joints = Some(Arc::new(JointSpace {
            params: params.to_vec(),
            poses: poses.to_vec(),
        }));
        Ok(self)
    }

    /// Whether the support is restricted in joint space ([`Lts::with_poses`]).
    pub fn restricted_in_joint_space(&self) -> bool {
        self.joints.is_some()
    }

    /// The nodes whose images are superimposed for edge (u, v), sorted, u and v included;
    /// with poses, only neighbours inside the edge's joint-space ellipse (module docs).
    ///
    /// # Complexity
    /// O(deg u + deg v) (merge of two sorted neighbour lists), plus as many pose distances
    /// with poses.
    pub fn support(&self, u: NodeId, v: NodeId) -> Vec<NodeId> {
        let (a, b) = (self.graph.neighbor_ids(u), self.graph.neighbor_ids(v));
        let (mut i, mut j) = (0, 0);
        let mut common = Vec::new();
        let mut union = Vec::with_capacity(a.len() + b.len() + 2);
        while i < a.len() || j < b.len() {
            let (x, y) = (a.get(i).copied(), b.get(j).copied());
            match (x, y) {
                (Some(x), Some(y)) if x == y => {
                    if x != u && x != v {
                        common.push(x);
                    }
                    union.push(x);
                    i += 1;
                    j += 1;
                }
                (Some(x), Some(y)) if x < y => {
                    union.push(x);
                    i += 1;
                }
                (Some(x), None) => {
                    union.push(x);
                    i += 1;
                }
                (_, Some(y)) => {
                    union.push(y);
                    j += 1;
                }
                (None, None) => break,
            }
        }
        if let Some(js) = &self.joints {
            // The joint-space ellipse of the edge.
            let bound = 2.0 * js.distance(u, v) * (1.0 + ELLIPSE_SLACK);
            let inside = |w: &NodeId| js.distance(u, *w) + js.distance(*w, v) <= bound;
            common.retain(inside);
            if common.is_empty() {
                union.retain(inside);
            }
        }
        let mut s = if common.is_empty() { union } else { common };
        s.push(u);
        s.push(v);
        s.sort_unstable();
        s.dedup();
        s
    }

    /// The swept image of edge (u, v), one mask per view (for rendering and inspection;
    /// [`LocalPlanner::edge_is_safe`] tests the members without building it).
    ///
    /// # Complexity
    /// O(|S| · R) for |S| superimposed images of R runs each.
    pub fn swept_region(&self, u: NodeId, v: NodeId) -> Vec<RleMask> {
        let s = self.support(u, v);
        (0..self.masks.view_count())
            .map(|view| {
                let mut acc = self.masks.get(s[0], view).clone();
                for &q in &s[1..] {
                    acc = acc.union(self.masks.get(q, view));
                }
                acc
            })
            .collect()
    }
}

impl LocalPlanner for Lts {
    fn name(&self) -> &str {
        "LTS"
    }

    /// # Complexity
    /// O(deg u + deg v + |S| · R) for the |S| superimposed images (merge walks, early exit).
    fn edge_is_safe(&self, u: NodeId, v: NodeId, obstacle: &ObstacleMasks) -> bool {
        if obstacle.views.is_empty() {
            return true;
        }
        let s = self.support(u, v);
        // The union overlaps the obstacle iff one of its members does; unsafe only if that
        // holds in every view.
        let unsafe_all_views = obstacle
            .views
            .iter()
            .enumerate()
            .all(|(view, o)| s.iter().any(|&q| self.masks.get(q, view).overlaps(o)));
        !unsafe_all_views
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::RleMask;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// One-pixel robots on a 16x1 image: node `i` covers pixel `px[i]`.
    fn masks(px: &[u32]) -> Arc<NodeMasks> {
        let m = |i: u32| RleMask::from_runs(16, 1, vec![(i, i + 1)]).unwrap();
        Arc::new(NodeMasks::new(vec![(16, 1)], px.iter().map(|&i| vec![m(i)]).collect()).unwrap())
    }

    #[test]
    fn a_far_common_neighbour_is_left_out_a_near_one_kept() {
        // Poses on one limited joint (degrees): 0 at 0, 1 at 10, 2 at 5 (between them),
        // 3 at 90 (far off the motion from 0 to 1). Both 2 and 3 are common neighbours.
        let params = [PoseParam {
            name: "q_deg".into(),
            kind: crate::imageset::pose::ParamKind::Degrees,
            wraps: false,
            limits: Some([-170.0, 170.0]),
        }];
        let poses = [0.0, 10.0, 5.0, 90.0];
        let g = Arc::new(
            Graph::from_edges(
                4,
                &[
                    (0, 1, 1.0),
                    (0, 2, 1.0),
                    (1, 2, 1.0),
                    (0, 3, 1.0),
                    (1, 3, 1.0),
                ],
            )
            .unwrap(),
        );
        let m = masks(&[0, 1, 2, 3]);
        let plain = Lts::new(Arc::clone(&g), Arc::clone(&m)).unwrap();
        let joint = plain.clone().with_poses(&params, &poses).unwrap();
        assert!(!plain.restricted_in_joint_space() && joint.restricted_in_joint_space());
        assert_eq!(plain.support(0, 1), vec![0, 1, 2, 3]);
        assert_eq!(joint.support(0, 1), vec![0, 1, 2]);
        // An obstacle on node 3's pixel: the thesis's LTS rejects the edge, the restricted
        // one (3 lies 170 degrees of detour off a 10-degree motion) does not.
        let on3 = ObstacleMasks::new(vec![RleMask::from_runs(16, 1, vec![(3, 4)]).unwrap()]);
        assert!(!plain.edge_is_safe(0, 1, &on3));
        assert!(joint.edge_is_safe(0, 1, &on3));
        // On node 2's pixel (between the ends): both reject.
        let on2 = ObstacleMasks::new(vec![RleMask::from_runs(16, 1, vec![(2, 3)]).unwrap()]);
        assert!(!plain.edge_is_safe(0, 1, &on2) && !joint.edge_is_safe(0, 1, &on2));
        // Only 3 in common: left out, the fallback union (0, 1, 2, 3 seen from 0 and 1) is
        // restricted too.
        let g2 = Arc::new(
            Graph::from_edges(4, &[(0, 1, 1.0), (0, 3, 1.0), (1, 3, 1.0), (1, 2, 1.0)]).unwrap(),
        );
        let joint2 = Lts::new(g2, m)
            .unwrap()
            .with_poses(&params, &poses)
            .unwrap();
        assert_eq!(joint2.support(0, 1), vec![0, 1, 2]);
    }

    #[test]
    fn the_support_is_the_ellipse_of_the_thesis_support_by_brute_force() {
        // Random graphs over random two-joint poses (a wrapping and a limited angle): the
        // support equals its definition computed over every node.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let params = [
            PoseParam::from_name("a_deg"),
            PoseParam::infer("b_deg", [-90.0, 90.0]),
        ];
        for _ in 0..20 {
            let n = 30;
            let poses: Vec<f64> = (0..n)
                .flat_map(|_| {
                    [
                        rng.random_range(-180.0..180.0),
                        rng.random_range(-90.0..90.0),
                    ]
                })
                .collect();
            let mut edges = Vec::new();
            for u in 0..n as NodeId {
                for v in u + 1..n as NodeId {
                    if rng.random_bool(0.25) {
                        edges.push((u, v, 1.0));
                    }
                }
            }
            let g = Arc::new(Graph::from_edges(n, &edges).unwrap());
            let m = masks(&vec![0; n]);
            let lts = Lts::new(Arc::clone(&g), m)
                .unwrap()
                .with_poses(&params, &poses)
                .unwrap();
            let d = |a: NodeId, b: NodeId| {
                let (a, b) = (a as usize * 2, b as usize * 2);
                pose_distance(&params, &poses[a..a + 2], &poses[b..b + 2])
            };
            let adj = |a: NodeId, b: NodeId| g.edge_weight(a, b).is_some();
            for u in 0..n as NodeId {
                for v in 0..n as NodeId {
                    if u == v {
                        continue;
                    }
                    let inside = |w: NodeId| d(u, w) + d(w, v) <= 2.0 * d(u, v) * (1.0 + 1e-9);
                    let common: Vec<NodeId> = (0..n as NodeId)
                        .filter(|&w| w != u && w != v && adj(u, w) && adj(v, w) && inside(w))
                        .collect();
                    let mut want: Vec<NodeId> = if common.is_empty() {
                        (0..n as NodeId)
                            .filter(|&w| (adj(u, w) || adj(v, w)) && inside(w))
                            .collect()
                    } else {
                        common
                    };
                    want.extend([u, v]);
                    want.sort_unstable();
                    want.dedup();
                    assert_eq!(lts.support(u, v), want, "edge {u} -- {v}");
                    assert_eq!(lts.support(u, v), lts.support(v, u));
                }
            }
        }
    }

    #[test]
    fn poses_that_do_not_cover_the_nodes_are_refused() {
        let g = Arc::new(Graph::from_edges(2, &[(0, 1, 1.0)]).unwrap());
        let lts = Lts::new(g, masks(&[0, 1])).unwrap();
        let params = [PoseParam::from_name("q_deg")];
        assert_eq!(
            lts.clone().with_poses(&params, &[0.0]).unwrap_err(),
            LocalPlannerError::NodeCount {
                what: "poses",
                got: 1,
                expected: 2
            }
        );
        assert!(lts.with_poses(&[], &[]).is_err());
    }
}
