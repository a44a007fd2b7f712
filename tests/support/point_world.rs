//! A toy roadmap of disc robots at random points, shared by `tests/planning.rs` and
//! `benches/figures.rs` (each uses a part of it).
#![allow(dead_code)]

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use visual_roadmap::collision::{LocalPlanner, NodeMasks, ObstacleMasks, RleMask};
use visual_roadmap::graph::{Graph, NodeId};
use visual_roadmap::imageset::PoseParam;

pub const W: u32 = 64;
pub const H: u32 = 48;
pub const R: f32 = 2.0;

/// A disc robot at `(x, y)` (the image of a point robot).
pub fn disc(x: f32, y: f32) -> RleMask {
    RleMask::from_predicate(W, H, |i| {
        let (px, py) = ((i as u32 % W) as f32 + 0.5, (i as u32 / W) as f32 + 0.5);
        (px - x).powi(2) + (py - y).powi(2) <= R * R
    })
}

/// The rectangle of pixels `[x0, x1) x [y0, y1)`.
pub fn rect(x0: u32, y0: u32, x1: u32, y1: u32) -> RleMask {
    RleMask::from_predicate(W, H, |i| {
        let (x, y) = (i as u32 % W, i as u32 / W);
        (x0..x1).contains(&x) && (y0..y1).contains(&y)
    })
}

/// A toy roadmap: `n` point robots at random places, k-NN edges with integer weights
/// (10 x distance, rounded) so path lengths compare exactly.
pub struct World {
    pub pos: Vec<(f32, f32)>,
    pub graph: Graph,
    pub masks: NodeMasks,
}

/// The toy roadmap of `n` nodes and `k` neighbours each.
pub fn world(rng: &mut ChaCha8Rng, n: usize, k: usize) -> World {
    world_weighted(rng, n, k, |_, _, d| (d * 10.0).round())
}

/// The toy roadmap with the edge between positions `a` and `b` (at distance `d`) weighted
/// `weight(a, b, d)`.
pub fn world_weighted(
    rng: &mut ChaCha8Rng,
    n: usize,
    k: usize,
    weight: impl Fn((f32, f32), (f32, f32), f32) -> f32,
) -> World {
    let pos: Vec<(f32, f32)> = (0..n)
        .map(|_| {
            (
                rng.random_range(1.0..W as f32 - 1.0),
                rng.random_range(1.0..H as f32 - 1.0),
            )
        })
        .collect();
    let mut edges = Vec::new();
    for i in 0..n {
        let mut d: Vec<(f32, usize)> = (0..n)
            .filter(|&j| j != i)
            .map(|j| (dist(pos[i], pos[j]), j))
            .collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(dd, j) in d.iter().take(k) {
            edges.push((i as NodeId, j as NodeId, weight(pos[i], pos[j], dd)));
        }
    }
    let graph = Graph::from_edges(n, &edges).unwrap();
    let masks = NodeMasks::new(
        vec![(W, H)],
        pos.iter().map(|&(x, y)| vec![disc(x, y)]).collect(),
    )
    .unwrap();
    World { pos, graph, masks }
}

/// The positions as poses: parameters `x`, `y` and one row (x, y) per node.
pub fn xy_poses(pos: &[(f32, f32)]) -> ([PoseParam; 2], Vec<f64>) {
    let params = [PoseParam::from_name("x"), PoseParam::from_name("y")];
    let poses = pos
        .iter()
        .flat_map(|&(x, y)| [f64::from(x), f64::from(y)])
        .collect();
    (params, poses)
}

/// Euclidean distance.
pub fn dist(a: (f32, f32), b: (f32, f32)) -> f32 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

/// The exact local planner of this world: the disc swept along the segment between the two
/// nodes' positions.
pub struct SweptDisc {
    pub pos: Vec<(f32, f32)>,
}

/// The disc of radius [`R`] swept from `a` to `b`.
pub fn swept(a: (f32, f32), b: (f32, f32)) -> RleMask {
    RleMask::from_predicate(W, H, |i| {
        let p = ((i as u32 % W) as f32 + 0.5, (i as u32 / W) as f32 + 0.5);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let l2 = (dx * dx + dy * dy).max(1e-9);
        let t = (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / l2).clamp(0.0, 1.0);
        dist(p, (a.0 + t * dx, a.1 + t * dy)) <= R
    })
}

impl LocalPlanner for SweptDisc {
    fn name(&self) -> &str {
        "swept-disc"
    }
    fn edge_is_safe(&self, u: NodeId, v: NodeId, obstacle: &ObstacleMasks) -> bool {
        !obstacle.collides(&[swept(self.pos[u as usize], self.pos[v as usize])])
    }
}
