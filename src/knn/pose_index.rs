//! The pose index: nearest nodes by pose (thesis "theta-G") from a k-d tree, exactly what
//! the linear scan finds, ties by the smallest node id.
//!
//! theta-G sums the wrapped angle differences in radians (L1) and adds the Euclidean norm of
//! the linear columns' differences. The index keeps each node's pose as a point of a
//! [`kiddo`] k-d tree (angles in radians, wrapping axes in `[0, 2 pi)`) and asks kiddo's
//! periodic Manhattan queries (`periodic_boundary_condition`, a `2 pi` box on wrapping axes)
//! for candidates; every candidate is then measured with the exact pose distance, so the
//! answer is the scan's answer bit for bit.
//!
//! **Why no candidate is missed.** Let `D` be the pose distance and `M` kiddo's periodic
//! Manhattan distance over the same coordinates, with `m` linear columns. Angles contribute
//! the same term `A` to both; linear columns contribute `L2` to `D` and `L1` to `M`, and
//! `L2 <= L1 <= sqrt(m) L2`, so `D <= M <= c D` with `c = max(1, sqrt(m))` (`c = 1`: angle-only
//! sets, where `M` is theta-G itself). A query first takes any `k` distinct nodes from kiddo
//! (its `k` nearest under `M`) and their largest exact distance `R`; the true `k` nearest all
//! have `D <= R`, hence `M <= c R`. A radius query `M <= c R (1 + 1e-6) + e` then holds all of
//! them; `e` (`1e-9` times the coordinates' magnitudes) covers the rounding of the two
//! distance computations, and the relative `1e-6` covers ties after rounding to `f32` (the
//! k-NN graph's weights). Exact re-ranking of those candidates gives the result.
//!
//! The tree's dimension is a const generic: pose tables of 1 to [`MAX_TREE_COLUMNS`] columns
//! get a tree, wider ones (and non-finite queries) fall back to the linear scan, which gives
//! the same answers.
//!
//! Which column wraps is data ([`PoseIndex::new`]'s flags); [`default_wrap`] takes the
//! columns' own flags ([`PoseParam::wraps`], from the set's `joints.ron` or inferred). A
//! non-wrapping angle adds its plain difference.
//!
//! ```
//! use visual_roadmap::knn::pose_index::PoseIndex;
//! use visual_roadmap::imageset::PoseParam;
//! let params = [PoseParam::from_name("yaw_deg"), PoseParam::from_name("pitch_deg")];
//! let poses = [170.0, 0.0, -175.0, 5.0, 0.0, 0.0];
//! let index = PoseIndex::with_default_wrap(&params, &poses).unwrap();
//! // 179 degrees is 4 from -175 (round the back) and 9 from 170.
//! assert_eq!(index.nearest(&[179.0, 4.0]).unwrap().0, 1);
//! let near: Vec<u32> = index.k_nearest(&[0.0, 0.0], 2).iter().map(|&(u, _)| u).collect();
//! assert_eq!(near, vec![2, 0]);
//! ```

use super::error::{KnnError, check};
use super::lists::KnnLists;
use super::topk::{key, unkey};
use crate::graph::NodeId;
use crate::imageset::pose::{ParamKind, PoseParam, circular_delta, pose_distance};
use kiddo::ImmutableKdTree;
use kiddo::dist::Manhattan;
use rayon::prelude::*;
use std::f64::consts::TAU;
use std::num::NonZeroUsize;
use std::sync::Arc;
use thiserror::Error;

/// The widest pose table that gets a k-d tree; wider tables are scanned.
pub const MAX_TREE_COLUMNS: usize = 6;

/// Side of the tiles in which [`super::exact`] measures pairs. In `f64` the pose distance is
/// symmetric up to the last bit only (`rem_euclid` of `b - a` vs `a - b`); after rounding to
/// the lists' `f32` that almost never shows, but [`PoseIndex::knn_lists`] measures each pair
/// in the orientation that builder uses (the list's owner first inside a tile, the smaller
/// id first across tiles), so the two give bit-identical lists by construction.
const EXACT_TILE: usize = 128;

/// The columns' own wrap flags ([`PoseParam::wraps`]: from the image set's `joints.ron` or
/// inferred from its samples; every angle for [`PoseParam::from_name`]).
pub fn default_wrap(params: &[PoseParam]) -> Vec<bool> {
    params.iter().map(|p| p.wraps).collect()
}

/// A pose table the index cannot take.
#[derive(Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum PoseIndexError {
    /// No columns.
    #[error("a pose index needs at least one pose column")]
    NoColumns,
    /// The value count is not a multiple of the column count.
    #[error("the pose table has {values} values, not a multiple of its {columns} columns")]
    Shape {
        /// Values given.
        values: usize,
        /// Columns.
        columns: usize,
    },
    /// Not one wrap flag per column.
    #[error("{flags} wrap flags for {columns} pose columns; give one per column")]
    WrapFlags {
        /// Flags given.
        flags: usize,
        /// Columns.
        columns: usize,
    },
    /// A linear column is flagged to wrap (only angles have a period).
    #[error("pose column {column:?} is linear and cannot wrap; only _deg / _rad columns can")]
    LinearWraps {
        /// The column name.
        column: String,
    },
    /// A pose value is NaN or infinite.
    #[error("node {node}'s {column:?} is {value}; poses must be finite")]
    NotFinite {
        /// The node.
        node: NodeId,
        /// The column name.
        column: String,
        /// The value.
        value: f64,
    },
}

/// Nearest nodes by pose over a fixed pose table (one row per node). Clones share the tree.
///
/// Build once per roadmap (O(n log n)); each query is O(log n) for well-spread poses, the
/// all-nodes k-NN graph O(n k log n).
#[derive(Clone)]
pub struct PoseIndex {
    params: Vec<PoseParam>,
    wrap: Vec<bool>,
    default_wrap: bool,
    poses: Vec<f64>,
    n: usize,
    tree: Option<Arc<dyn Candidates>>,
}

impl std::fmt::Debug for PoseIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PoseIndex")
            .field("params", &self.params)
            .field("wrap", &self.wrap)
            .field("nodes", &self.n)
            .field("tree", &self.tree.is_some())
            .finish()
    }
}

impl PoseIndex {
    /// The index over `poses` (row-major, `params.len()` values per node, in `poses.csv`
    /// units), column `c` wrapping iff `wrap[c]`.
    ///
    /// # Errors
    /// See [`PoseIndexError`].
    pub fn new(
        params: &[PoseParam],
        wrap: &[bool],
        poses: &[f64],
    ) -> Result<PoseIndex, PoseIndexError> {
        let d = params.len();
        if d == 0 {
            return Err(PoseIndexError::NoColumns);
        }
        if !poses.len().is_multiple_of(d) {
            return Err(PoseIndexError::Shape {
                values: poses.len(),
                columns: d,
            });
        }
        if wrap.len() != d {
            return Err(PoseIndexError::WrapFlags {
                flags: wrap.len(),
                columns: d,
            });
        }
        if let Some(p) = params.iter().zip(wrap).find(|(p, w)| **w && !p.is_angle()) {
            return Err(PoseIndexError::LinearWraps {
                column: p.0.name.clone(),
            });
        }
        if let Some(i) = poses.iter().position(|v| !v.is_finite()) {
            return Err(PoseIndexError::NotFinite {
                node: (i / d) as NodeId,
                column: params[i % d].name.clone(),
                value: poses[i],
            });
        }
        let n = poses.len() / d;
        let default_wrap = wrap == default_wrap(params).as_slice();
        let axes: Vec<Axis> = params
            .iter()
            .zip(wrap)
            .map(|(p, &w)| Axis {
                kind: p.kind,
                wraps: w,
            })
            .collect();
        let tree: Option<Arc<dyn Candidates>> = if n == 0 {
            None
        } else {
            match d {
                1 => KdIndex::<1>::build(&axes, poses),
                2 => KdIndex::<2>::build(&axes, poses),
                3 => KdIndex::<3>::build(&axes, poses),
                4 => KdIndex::<4>::build(&axes, poses),
                5 => KdIndex::<5>::build(&axes, poses),
                6 => KdIndex::<6>::build(&axes, poses),
                _ => None,
            }
        };
        Ok(PoseIndex {
            params: params.to_vec(),
            wrap: wrap.to_vec(),
            default_wrap,
            poses: poses.to_vec(),
            n,
            tree,
        })
    }

    /// The index with today's wrap rule ([`default_wrap`]).
    ///
    /// # Errors
    /// See [`PoseIndexError`].
    pub fn with_default_wrap(
        params: &[PoseParam],
        poses: &[f64],
    ) -> Result<PoseIndex, PoseIndexError> {
        PoseIndex::new(params, &default_wrap(params), poses)
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The pose columns.
    pub fn params(&self) -> &[PoseParam] {
        &self.params
    }

    /// The per-column wrap flags.
    pub fn wrap(&self) -> &[bool] {
        &self.wrap
    }

    /// Whether queries go through the k-d tree (1 to [`MAX_TREE_COLUMNS`] columns, at
    /// least one node) rather than the scan.
    pub fn uses_tree(&self) -> bool {
        self.tree.is_some()
    }

    /// Node `u`'s pose.
    pub fn pose(&self, u: NodeId) -> &[f64] {
        let d = self.params.len();
        &self.poses[u as usize * d..(u as usize + 1) * d]
    }

    /// The pose distance from `a` to `b` under the index's wrap flags: with the default
    /// flags exactly [`pose_distance`]; a non-wrapping angle adds `|b - a|` in radians.
    pub fn distance(&self, a: &[f64], b: &[f64]) -> f64 {
        if self.default_wrap {
            return pose_distance(&self.params, a, b);
        }
        let mut angular = 0.0;
        let mut linear_sq = 0.0;
        for ((p, &w), (&x, &y)) in self.params.iter().zip(&self.wrap).zip(a.iter().zip(b)) {
            let d = if w {
                circular_delta(p.kind, x, y)
            } else {
                y - x
            };
            match p.kind {
                ParamKind::Degrees => angular += d.abs().to_radians(),
                ParamKind::Radians => angular += d.abs(),
                ParamKind::Linear => linear_sq += d * d,
            }
        }
        angular + linear_sq.sqrt()
    }

    /// Distance from node `u` to `pose`, measured as the scan measures it (node first).
    #[inline]
    fn to_pose(&self, u: NodeId, pose: &[f64]) -> f64 {
        self.distance(self.pose(u), pose)
    }

    /// The node nearest `pose` and its distance, the smallest id on ties; `None` without
    /// nodes. Equal to [`crate::imageset::pose::nearest_pose`] under the default flags.
    ///
    /// # Panics
    /// If `pose.len()` is not the column count (a programming error).
    pub fn nearest(&self, pose: &[f64]) -> Option<(NodeId, f64)> {
        self.check_query(pose);
        let Some(tree) = self.tree_for(pose) else {
            return self.scan_nearest(pose);
        };
        let c = tree.nearest_one(pose);
        let mut best = (c, self.to_pose(c, pose));
        for u in tree.within(pose, best.1) {
            let d = self.to_pose(u, pose);
            if d < best.1 || (d == best.1 && u < best.0) {
                best = (u, d);
            }
        }
        Some(best)
    }

    /// The `k` nodes nearest `pose` with their distances, nearest first, ties by id (fewer
    /// when there are fewer nodes).
    ///
    /// # Panics
    /// If `pose.len()` is not the column count (a programming error).
    pub fn k_nearest(&self, pose: &[f64], k: usize) -> Vec<(NodeId, f64)> {
        self.check_query(pose);
        let k = k.min(self.n);
        if k == 0 {
            return Vec::new();
        }
        let Some(tree) = self.tree_for(pose) else {
            return self.scan_k_nearest(pose, k);
        };
        let first = tree.nearest_n(pose, k);
        debug_assert_eq!(first.len(), k, "kiddo returns k distinct nodes");
        let r = first
            .iter()
            .map(|&u| self.to_pose(u, pose))
            .fold(0.0, f64::max);
        let mut all: Vec<(NodeId, f64)> = tree
            .within(pose, r)
            .into_iter()
            .map(|u| (u, self.to_pose(u, pose)))
            .collect();
        all.sort_unstable_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        all.dedup_by_key(|e| e.0);
        debug_assert!(all.len() >= k, "the radius holds the first k");
        all.truncate(k);
        all
    }

    /// The scan: every node measured ([`nearest`](Self::nearest) without the tree). O(n d).
    ///
    /// # Panics
    /// If `pose.len()` is not the column count (a programming error).
    pub fn scan_nearest(&self, pose: &[f64]) -> Option<(NodeId, f64)> {
        self.check_query(pose);
        (0..self.n as NodeId)
            .into_par_iter()
            .map(|u| (u, self.to_pose(u, pose)))
            .reduce_with(|a, b| {
                if b.1 < a.1 || (b.1 == a.1 && b.0 < a.0) {
                    b
                } else {
                    a
                }
            })
    }

    /// The scan for the `k` nearest ([`k_nearest`](Self::k_nearest) without the tree).
    /// O(n d + n log k).
    ///
    /// # Panics
    /// If `pose.len()` is not the column count (a programming error).
    pub fn scan_k_nearest(&self, pose: &[f64], k: usize) -> Vec<(NodeId, f64)> {
        self.check_query(pose);
        let mut all: Vec<(NodeId, f64)> = (0..self.n as NodeId)
            .map(|u| (u, self.to_pose(u, pose)))
            .collect();
        let order = |a: &(NodeId, f64), b: &(NodeId, f64)| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0));
        let k = k.min(all.len());
        if k == 0 {
            return Vec::new();
        }
        all.select_nth_unstable_by(k - 1, order);
        all.truncate(k);
        all.sort_unstable_by(order);
        all
    }

    /// The k-NN lists of all nodes under the pose metric (the k-NN graph of `bake --metric
    /// pose`): the same lists as [`super::exact`] over a [`crate::repr::PoseMetric`] of the
    /// same table (`f32` distances, ties by id). Nodes run in parallel.
    ///
    /// # Errors
    /// [`KnnError::Empty`], [`KnnError::ZeroK`], [`KnnError::KTooLarge`] (`k >= n`).
    ///
    /// # Complexity
    /// O(n k log n) with the tree for well-spread poses; O(n^2 d) by scan.
    pub fn knn_lists(&self, k: usize) -> Result<KnnLists, KnnError> {
        check(self.n, k)?;
        let rows: Vec<Vec<u64>> = (0..self.n)
            .into_par_iter()
            .map(|i| match &self.tree {
                Some(tree) => self.node_lists_tree(tree.as_ref(), i, k),
                None => self.node_lists_scan(i, k),
            })
            .collect();
        let mut neighbors = Vec::with_capacity(self.n * k);
        let mut distances = Vec::with_capacity(self.n * k);
        for &kk in rows.iter().flatten() {
            let (d, j) = unkey(kk);
            neighbors.push(j);
            distances.push(d);
        }
        Ok(KnnLists::from_flat(self.n, k, neighbors, distances))
    }

    /// The pair `(i, j)` as an entry of `i`'s list: `key(distance as f32, j)`, the distance
    /// taken in the orientation [`super::exact`] takes it.
    #[inline]
    fn pair_key(&self, i: usize, j: usize) -> u64 {
        key(self.pair_distance(i, j) as f32, j as u32)
    }

    /// The distance between nodes `i` and `j` as `i`'s list takes it.
    #[inline]
    fn pair_distance(&self, i: usize, j: usize) -> f64 {
        let (a, b) = if i / EXACT_TILE == j / EXACT_TILE || i < j {
            (i, j)
        } else {
            (j, i)
        };
        self.distance(self.pose(a as NodeId), self.pose(b as NodeId))
    }

    fn node_lists_tree(&self, tree: &dyn Candidates, i: usize, k: usize) -> Vec<u64> {
        // k + 1 <= n distinct nodes, at least k of them others.
        let first = tree.node_nearest_n(i, k + 1);
        let r = first
            .iter()
            .filter(|&&j| j as usize != i)
            .map(|&j| self.pair_distance(i, j as usize))
            .fold(0.0, f64::max);
        let mut keys: Vec<u64> = tree
            .node_within(i, r)
            .into_iter()
            .filter(|&j| j as usize != i)
            .map(|j| self.pair_key(i, j as usize))
            .collect();
        keys.sort_unstable();
        keys.dedup();
        debug_assert!(keys.len() >= k, "the radius holds the first k");
        keys.truncate(k);
        keys
    }

    fn node_lists_scan(&self, i: usize, k: usize) -> Vec<u64> {
        let mut keys: Vec<u64> = (0..self.n)
            .filter(|&j| j != i)
            .map(|j| self.pair_key(i, j))
            .collect();
        keys.select_nth_unstable(k - 1);
        keys.truncate(k);
        keys.sort_unstable();
        keys
    }

    fn check_query(&self, pose: &[f64]) {
        assert_eq!(
            pose.len(),
            self.params.len(),
            "a pose query needs one value per pose column"
        );
    }

    /// The tree, when it can answer this query (finite values).
    fn tree_for(&self, pose: &[f64]) -> Option<&dyn Candidates> {
        self.tree
            .as_deref()
            .filter(|_| pose.iter().all(|v| v.is_finite()))
    }
}

/// A column as the tree sees it.
#[derive(Debug, Clone, Copy)]
struct Axis {
    kind: ParamKind,
    wraps: bool,
}

impl Axis {
    /// The value in radians for angles, unchanged otherwise.
    #[inline]
    fn radians(self, v: f64) -> f64 {
        match self.kind {
            ParamKind::Degrees => v.to_radians(),
            _ => v,
        }
    }
}

/// A pose in tree coordinates: radians, wrapping axes in `[0, 2 pi]`, the others shifted by
/// `origin`.
#[inline]
fn to_coords<const K: usize>(axes: &[Axis; K], origin: &[f64; K], pose: &[f64]) -> [f64; K] {
    let mut q = [0.0; K];
    for c in 0..K {
        let v = axes[c].radians(pose[c]);
        q[c] = if axes[c].wraps {
            v.rem_euclid(TAU)
        } else {
            v - origin[c]
        };
    }
    q
}

/// What the index asks of its tree: candidate node ids (distinct), measured under kiddo's
/// periodic Manhattan distance.
trait Candidates: Send + Sync {
    /// Some node (kiddo's nearest).
    fn nearest_one(&self, pose: &[f64]) -> NodeId;
    /// `k` distinct nodes (kiddo's `k` nearest).
    fn nearest_n(&self, pose: &[f64], k: usize) -> Vec<NodeId>;
    /// Every node whose pose distance to `pose` may be `<= r` (and maybe more).
    fn within(&self, pose: &[f64], r: f64) -> Vec<NodeId>;
    /// [`Candidates::nearest_n`] from node `i`'s pose.
    fn node_nearest_n(&self, i: usize, k: usize) -> Vec<NodeId>;
    /// [`Candidates::within`] from node `i`'s pose.
    fn node_within(&self, i: usize, r: f64) -> Vec<NodeId>;
}

/// A kiddo tree over `K` columns.
struct KdIndex<const K: usize> {
    tree: ImmutableKdTree<f64, K>,
    /// The nodes' tree coordinates.
    points: Vec<[f64; K]>,
    axes: [Axis; K],
    /// Subtracted on non-wrapping axes so the points lie in `[0, span]`.
    origin: [f64; K],
    span: [f64; K],
    /// `c` of the module docs: `max(1, sqrt(linear columns))`.
    factor: f64,
    /// Sum over axes of the coordinates' magnitudes (for the rounding allowance).
    magnitude: f64,
}

impl<const K: usize> KdIndex<K> {
    fn build(axes: &[Axis], poses: &[f64]) -> Option<Arc<dyn Candidates>> {
        let axes: [Axis; K] = axes.try_into().ok()?;
        let n = poses.len() / K;
        let mut origin = [0.0; K];
        let mut span = [0.0; K];
        let mut magnitude = 0.0;
        for (c, a) in axes.iter().enumerate() {
            if a.wraps {
                magnitude += TAU;
                continue;
            }
            let col = (0..n).map(|u| a.radians(poses[u * K + c]));
            let lo = col.clone().fold(f64::INFINITY, f64::min);
            let hi = col.fold(f64::NEG_INFINITY, f64::max);
            origin[c] = lo;
            span[c] = hi - lo;
            magnitude += lo.abs().max(hi.abs()) + span[c];
        }
        let linear = axes.iter().filter(|a| a.kind == ParamKind::Linear).count();
        let points: Vec<[f64; K]> = poses
            .chunks_exact(K)
            .map(|row| to_coords(&axes, &origin, row))
            .collect();
        let tree = ImmutableKdTree::new_from_slice(&points).ok()?;
        if tree.size() != n {
            return None;
        }
        Some(Arc::new(KdIndex {
            tree,
            points,
            axes,
            origin,
            span,
            factor: (linear as f64).sqrt().max(1.0),
            magnitude,
        }))
    }

    #[inline]
    fn coords(&self, pose: &[f64]) -> [f64; K] {
        to_coords(&self.axes, &self.origin, pose)
    }

    /// The periodic box for query `q`: `2 pi` on wrapping axes; on the others wider than
    /// twice any coordinate difference, so kiddo's minimum image there is the plain
    /// difference and no shifted image comes nearer.
    #[inline]
    fn box_for(&self, q: &[f64; K]) -> [f64; K] {
        let mut b = [TAU; K];
        for c in 0..K {
            if !self.axes[c].wraps {
                b[c] = 2.0 * (self.span[c] + q[c].abs()) + 1.0;
            }
        }
        b
    }

    /// The kiddo radius that holds every node with pose distance `<= r` (module docs).
    #[inline]
    fn radius(&self, q: &[f64; K], r: f64) -> f64 {
        let q_mag: f64 = q.iter().map(|v| v.abs()).sum();
        self.factor * r * (1.0 + 1e-6) + 1e-9 * (1.0 + r + self.magnitude + q_mag)
    }

    fn kd_nearest_n(&self, q: &[f64; K], k: usize) -> Vec<NodeId> {
        let Some(k) = NonZeroUsize::new(k) else {
            return Vec::new();
        };
        let b = self.box_for(q);
        self.tree
            .query(q)
            .periodic_boundary_condition(&b)
            .nearest_n::<Manhattan<f64>>(k)
            .execute()
            .into_iter()
            .map(|e| e.item)
            .collect()
    }

    fn kd_within(&self, q: &[f64; K], r: f64) -> Vec<NodeId> {
        let b = self.box_for(q);
        self.tree
            .query(q)
            .periodic_boundary_condition(&b)
            .within::<Manhattan<f64>>(self.radius(q, r))
            .unsorted()
            .execute()
            .into_iter()
            .map(|e| e.item)
            .collect()
    }
}

impl<const K: usize> Candidates for KdIndex<K> {
    fn nearest_one(&self, pose: &[f64]) -> NodeId {
        let q = self.coords(pose);
        let b = self.box_for(&q);
        self.tree
            .query(&q)
            .periodic_boundary_condition(&b)
            .nearest_one::<Manhattan<f64>>()
            .execute()
            .item
    }

    fn nearest_n(&self, pose: &[f64], k: usize) -> Vec<NodeId> {
        self.kd_nearest_n(&self.coords(pose), k)
    }

    fn within(&self, pose: &[f64], r: f64) -> Vec<NodeId> {
        self.kd_within(&self.coords(pose), r)
    }

    fn node_nearest_n(&self, i: usize, k: usize) -> Vec<NodeId> {
        self.kd_nearest_n(&self.points[i], k)
    }

    fn node_within(&self, i: usize, r: f64) -> Vec<NodeId> {
        self.kd_within(&self.points[i], r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_tables_it_cannot_index() {
        let deg = PoseParam::from_name("a_deg");
        let x = PoseParam::from_name("x");
        assert_eq!(
            PoseIndex::new(&[], &[], &[]).unwrap_err(),
            PoseIndexError::NoColumns
        );
        assert_eq!(
            PoseIndex::new(&[deg.clone(), x.clone()], &[true, false], &[1.0, 2.0, 3.0])
                .unwrap_err(),
            PoseIndexError::Shape {
                values: 3,
                columns: 2
            }
        );
        assert_eq!(
            PoseIndex::new(std::slice::from_ref(&deg), &[true, true], &[1.0]).unwrap_err(),
            PoseIndexError::WrapFlags {
                flags: 2,
                columns: 1
            }
        );
        assert_eq!(
            PoseIndex::new(std::slice::from_ref(&x), &[true], &[1.0]).unwrap_err(),
            PoseIndexError::LinearWraps { column: "x".into() }
        );
        assert!(matches!(
            PoseIndex::new(&[deg, x], &[true, false], &[1.0, 2.0, f64::NAN, 0.0]),
            Err(PoseIndexError::NotFinite { node: 1, .. })
        ));
    }

    #[test]
    fn dispatches_on_the_column_count() {
        for d in 1..=8 {
            let params: Vec<PoseParam> = (0..d)
                .map(|c| PoseParam::from_name(&format!("q{c}_deg")))
                .collect();
            let poses: Vec<f64> = (0..d * 10).map(|i| (i * 37 % 360) as f64).collect();
            let index = PoseIndex::with_default_wrap(&params, &poses).unwrap();
            assert_eq!(index.uses_tree(), d <= MAX_TREE_COLUMNS, "{d} columns");
            let q = vec![3.0; d];
            assert_eq!(index.nearest(&q), index.scan_nearest(&q));
        }
        let empty = PoseIndex::with_default_wrap(&[PoseParam::from_name("a_deg")], &[]).unwrap();
        assert!(!empty.uses_tree() && empty.nearest(&[0.0]).is_none());
        assert!(empty.k_nearest(&[0.0], 3).is_empty());
    }

    #[test]
    fn non_wrapping_angles_take_the_long_way() {
        let p = [PoseParam::from_name("a_deg")];
        let poses = [170.0, -170.0, 100.0];
        let wrapping = PoseIndex::new(&p, &[true], &poses).unwrap();
        let flat = PoseIndex::new(&p, &[false], &poses).unwrap();
        assert_eq!(wrapping.nearest(&[-175.0]).unwrap().0, 1);
        assert_eq!(wrapping.nearest(&[179.0]).unwrap().0, 0);
        // 179 is 9 from 170 and 349 from -170 without wrapping; 100 is nearer than -170.
        assert_eq!(flat.nearest(&[179.0]).unwrap().0, 0);
        let far = flat.k_nearest(&[179.0], 3);
        assert_eq!(far.iter().map(|e| e.0).collect::<Vec<_>>(), vec![0, 2, 1]);
        assert!((far[2].1 - 349f64.to_radians()).abs() < 1e-12);
    }
}
