//! LTS, ITP and JNST on a synthetic robot whose swept regions are known: a one-link bar
//! (a filled rectangle, corners tracked) translating in a 48x32 image, seen by two views
//! (the second view mirrors x).

use std::sync::Arc;

use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use visual_roadmap::collision::{LocalPlanner, NodeMasks, ObstacleMasks, RleMask};
use visual_roadmap::features::{
    LinkCornerSets, LinkPalette, LinkSpec, ShiTomasiParams, TrackedPoints,
};
use visual_roadmap::graph::Graph;
use visual_roadmap::local_planner::{Itp, Jnst, LocalPlannerError, Lts};

const W: u32 = 48;
const H: u32 = 32;
const COLOR: [u8; 3] = [200, 30, 30];

/// Rectangle [x0, x0 + 8) x [y0, y0 + 4) in view 0; mirrored in x in view 1.
fn rect(x0: u32, y0: u32, view: usize) -> (u32, u32, u32, u32) {
    let (w, h) = (8, 4);
    if view == 0 {
        (x0, y0, x0 + w, y0 + h)
    } else {
        (W - x0 - w, y0, W - x0, y0 + h)
    }
}

fn render(x0: u32, y0: u32, view: usize) -> RgbImage {
    let (a, b, c, d) = rect(x0, y0, view);
    let mut img = RgbImage::new(W, H);
    for y in b..d {
        for x in a..c {
            img.put_pixel(x, y, Rgb(COLOR));
        }
    }
    img
}

fn mask(x0: u32, y0: u32, view: usize) -> RleMask {
    let (a, b, c, d) = rect(x0, y0, view);
    RleMask::from_predicate(W, H, |i| {
        let (x, y) = ((i as u32) % W, (i as u32) / W);
        x >= a && x < c && y >= b && y < d
    })
}

fn square_obstacle(x: u32, y: u32, s: u32) -> RleMask {
    RleMask::from_predicate(W, H, |i| {
        let (px, py) = ((i as u32) % W, (i as u32) / W);
        px >= x && px < x + s && py >= y && py < y + s
    })
}

struct World {
    poses: Vec<(u32, u32)>,
    masks: Arc<NodeMasks>,
    points: Arc<TrackedPoints>,
    corners: Arc<LinkCornerSets>,
}

fn world(poses: Vec<(u32, u32)>) -> World {
    let views = vec!["front".to_string(), "mirror".to_string()];
    let per_node: Vec<Vec<RleMask>> = poses
        .iter()
        .map(|&(x, y)| (0..2).map(|v| mask(x, y, v)).collect())
        .collect();
    let masks = Arc::new(NodeMasks::new(vec![(W, H); 2], per_node).unwrap());
    let keys: Vec<Vec<(String, String)>> = (0..2)
        .map(|_| (0..4).map(|i| ("bar".to_string(), i.to_string())).collect())
        .collect();
    let rows = poses
        .iter()
        .map(|&(x, y)| {
            (0..2)
                .flat_map(|v| {
                    let (a, b, c, d) = rect(x, y, v);
                    let (a, b, c, d) = (a as f32, b as f32, (c - 1) as f32, (d - 1) as f32);
                    [[a, b], [c, b], [c, d], [a, d]]
                })
                .collect()
        })
        .collect();
    let points = Arc::new(TrackedPoints::new(views.clone(), keys, rows));
    let pal = LinkPalette::new(
        vec![LinkSpec {
            name: "bar".into(),
            color: (200, 30, 30),
        }],
        0,
    )
    .unwrap();
    let corners = LinkCornerSets::compute::<_, visual_roadmap::features::LinksError>(
        views,
        &pal,
        &ShiTomasiParams::default(),
        poses.len(),
        |u| Ok((0..2).map(|v| render(poses[u].0, poses[u].1, v)).collect()),
    )
    .unwrap();
    World {
        poses,
        masks,
        points,
        corners: Arc::new(corners),
    }
}

fn both_views(o: RleMask, mirrored: RleMask) -> ObstacleMasks {
    ObstacleMasks::new(vec![o, mirrored])
}

/// The obstacle square at (x, y) in view 0, and the same physical square in the mirrored view.
fn obstacle(x: u32, y: u32, s: u32) -> ObstacleMasks {
    both_views(square_obstacle(x, y, s), square_obstacle(W - x - s, y, s))
}

/// Pixel-by-pixel oracle of the multi-view rule on a swept region.
fn collides_pixelwise(swept: &[RleMask], obstacle: &ObstacleMasks) -> bool {
    swept
        .iter()
        .zip(&obstacle.views)
        .all(|(s, o)| s.to_bits().iter().zip(o.to_bits()).any(|(&a, b)| a && b))
}

#[test]
fn corners_of_the_bar_are_found() {
    let w = world(vec![(4, 10)]);
    let c = w.corners.set(0, 0, 0);
    assert_eq!(c.len(), 4, "{c:?}");
    for q in c {
        assert!(
            [(4.0, 10.0), (11.0, 10.0), (4.0, 13.0), (11.0, 13.0)]
                .iter()
                .any(|&(x, y): &(f32, f32)| (q[0] - x).abs() <= 1.0 && (q[1] - y).abs() <= 1.0),
            "{q:?}"
        );
    }
}

#[test]
fn a_translation_across_an_obstacle_is_unsafe_for_itp_and_jnst() {
    // u at x = 2, v at x = 30: both free; the 3x3 obstacle at x = 20 lies in between.
    let w = world(vec![(2, 10), (30, 10)]);
    let g = Arc::new(Graph::from_edges(2, &[(0, 1, 1.0)]).unwrap());
    let obs = obstacle(20, 11, 3);
    assert!(!obs.collides(w.masks.node(0)) && !obs.collides(w.masks.node(1)));
    let itp = Itp::with_default_radius(w.masks.clone(), w.points.clone()).unwrap();
    let jnst = Jnst::with_default_radius(w.masks.clone(), w.corners.clone()).unwrap();
    let lts = Lts::new(g, w.masks.clone()).unwrap();
    assert!(!itp.edge_is_safe(0, 1, &obs));
    assert!(!jnst.edge_is_safe(0, 1, &obs));
    // Two nodes only: no common neighbour, the union fallback is {u, v}: it misses the gap.
    assert!(lts.edge_is_safe(0, 1, &obs));
    // An obstacle far from the motion (below it) leaves the edge safe for all.
    let far = obstacle(20, 25, 3);
    for p in [&itp as &dyn LocalPlanner, &jnst, &lts] {
        assert!(p.edge_is_safe(0, 1, &far), "{}", p.name());
        assert!(p.edge_is_safe(1, 0, &far), "{}", p.name());
    }
    // Multi-view rule: hit in view 0 only (view 1 empty) means safe.
    let one_view = both_views(square_obstacle(20, 11, 3), RleMask::empty(W, H));
    assert!(itp.edge_is_safe(0, 1, &one_view));
    assert!(jnst.edge_is_safe(0, 1, &one_view));
}

#[test]
fn lts_superimposes_common_neighbours_and_falls_back_to_the_union() {
    // 0 -- 1 share neighbour 2 (in between); 3 hangs off 0 only.
    let w = world(vec![(2, 10), (30, 10), (16, 10), (2, 20)]);
    let g = Arc::new(
        Graph::from_edges(4, &[(0, 1, 1.0), (0, 2, 1.0), (1, 2, 1.0), (0, 3, 1.0)]).unwrap(),
    );
    let lts = Lts::new(g.clone(), w.masks.clone()).unwrap();
    assert_eq!(lts.support(0, 1), vec![0, 1, 2]);
    assert_eq!(lts.support(0, 3), vec![0, 1, 2, 3]); // no common neighbour: N(0) ∪ N(3)
    let obs = obstacle(20, 11, 3); // hits node 2's image
    assert!(!lts.edge_is_safe(0, 1, &obs));
    // Swept region = exact union of the support's masks, pixel by pixel.
    let swept = lts.swept_region(0, 1);
    for (view, swept_view) in swept.iter().enumerate() {
        let want: Vec<bool> = (0..(W * H) as usize)
            .map(|i| {
                [0u32, 1, 2]
                    .iter()
                    .any(|&q| w.masks.get(q, view).to_bits()[i])
            })
            .collect();
        assert_eq!(swept_view.to_bits(), want);
    }
    assert!(matches!(
        Lts::new(
            g,
            Arc::new(NodeMasks::new(vec![(W, H); 2], vec![]).unwrap())
        ),
        Err(LocalPlannerError::GraphSize { .. })
    ));
}

#[test]
fn edge_tests_equal_the_pixelwise_and_of_the_swept_images() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let poses: Vec<(u32, u32)> = (0..12)
        .map(|_| (rng.random_range(0..40), rng.random_range(0..28)))
        .collect();
    let w = world(poses);
    let n = w.poses.len() as u32;
    let mut edges = Vec::new();
    for u in 0..n {
        for v in u + 1..n {
            if rng.random_bool(0.5) {
                edges.push((u, v, 1.0));
            }
        }
    }
    let g = Arc::new(Graph::from_edges(n as usize, &edges).unwrap());
    let lts = Lts::new(g.clone(), w.masks.clone()).unwrap();
    let itp = Itp::new(w.masks.clone(), w.points.clone(), 0.7).unwrap();
    let jnst = Jnst::new(w.masks.clone(), w.corners.clone(), 1.5).unwrap();
    let mut unsafe_seen = [0usize; 3];
    let mut safe_seen = [0usize; 3];
    for _ in 0..20 {
        let s = rng.random_range(1..6);
        let obs = both_views(
            square_obstacle(rng.random_range(0..44), rng.random_range(0..28), s),
            square_obstacle(rng.random_range(0..44), rng.random_range(0..28), s),
        );
        for (u, v, _) in g.edges() {
            let cases: [(bool, Vec<RleMask>); 3] = [
                (lts.edge_is_safe(u, v, &obs), lts.swept_region(u, v)),
                (itp.edge_is_safe(u, v, &obs), itp.swept_region(u, v)),
                (jnst.edge_is_safe(u, v, &obs), jnst.swept_region(u, v)),
            ];
            for (k, (safe, swept)) in cases.iter().enumerate() {
                assert_eq!(
                    *safe,
                    !collides_pixelwise(swept, &obs),
                    "planner {k} edge {u}-{v}"
                );
                // The swept image always holds both end images.
                for (view, swept_view) in swept.iter().enumerate() {
                    for (i, (&s, (&a, &b))) in swept_view
                        .to_bits()
                        .iter()
                        .zip(
                            w.masks
                                .get(u, view)
                                .to_bits()
                                .iter()
                                .zip(w.masks.get(v, view).to_bits().iter()),
                        )
                        .enumerate()
                    {
                        assert!(s || !(a || b), "pixel {i} of an end image missing");
                    }
                }
                if *safe {
                    safe_seen[k] += 1
                } else {
                    unsafe_seen[k] += 1
                }
            }
        }
    }
    // The random scenes exercise both outcomes of every planner.
    assert!(
        unsafe_seen.iter().all(|&c| c > 0) && safe_seen.iter().all(|&c| c > 0),
        "{unsafe_seen:?} {safe_seen:?}"
    );
}

#[test]
fn itp_segments_contain_the_tracked_points_and_the_straight_path() {
    let w = world(vec![(2, 4), (30, 20)]);
    let itp = Itp::new(w.masks.clone(), w.points.clone(), 0.0).unwrap();
    let seg = itp.segments_mask(0, 1, 0);
    for u in 0..2 {
        for p in w.points.view_points(u, 0) {
            assert!(seg.get(p[0] as u32, p[1] as u32), "{p:?}");
        }
    }
    // Midpoint of the first corner's path: (2 + 30) / 2, (4 + 20) / 2.
    assert!(seg.get(16, 12));
}

#[test]
fn mismatched_feature_data_is_an_error() {
    let w = world(vec![(2, 4), (30, 20)]);
    let w1 = world(vec![(2, 4)]);
    assert!(matches!(
        Itp::new(w.masks.clone(), w1.points.clone(), 1.0),
        Err(LocalPlannerError::NodeCount { .. })
    ));
    assert!(matches!(
        Jnst::new(w.masks.clone(), w1.corners.clone(), 1.0),
        Err(LocalPlannerError::NodeCount { .. })
    ));
    assert!(matches!(
        Itp::new(w.masks.clone(), w.points.clone(), -1.0),
        Err(LocalPlannerError::BadRadius(_))
    ));
}
