//! Collision by image overlap against pixel-by-pixel oracles: RLE merge walk == pixel AND,
//! penetration == overlapping pixel count, free space == per-node AND over full images under
//! the multi-view rule, incremental free space == full recomputation.

use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

#[path = "support/arm_image.rs"]
mod arm_image;
use arm_image::arm_image;
use visual_roadmap::collision::{
    CollisionError, FreeSpaceTracker, MeanBackground, NodeMasks, ObstacleMasks, RleMask,
    foreground_mask, free_space, penetration_depths,
};

/// Random bit pattern of one of several kinds (noise, blobs, full/empty rows, single pixel).
fn random_bits(rng: &mut ChaCha8Rng, w: u32, h: u32) -> Vec<bool> {
    let n = (w * h) as usize;
    match rng.random_range(0..7) {
        0 => vec![false; n],
        1 => vec![true; n],
        2 => {
            let mut b = vec![false; n];
            b[rng.random_range(0..n)] = true;
            b
        }
        3 => {
            // Whole rows: runs that touch both row ends and merge across rows.
            let mut b = vec![false; n];
            for y in 0..h {
                if rng.random_bool(0.5) {
                    b[(y * w) as usize..((y + 1) * w) as usize].fill(true);
                }
            }
            b
        }
        4 => {
            // First and last pixel of rows: runs touching row ends from either side.
            let mut b = vec![false; n];
            for y in 0..h {
                b[(y * w) as usize] = rng.random_bool(0.5);
                b[((y + 1) * w - 1) as usize] = rng.random_bool(0.5);
            }
            b
        }
        5 => {
            let p = rng.random_range(0.05..0.95);
            (0..n).map(|_| rng.random_bool(p)).collect()
        }
        _ => {
            // A few filled rectangles.
            let mut b = vec![false; n];
            for _ in 0..rng.random_range(1..4) {
                let (x0, y0) = (rng.random_range(0..w), rng.random_range(0..h));
                let (x1, y1) = (rng.random_range(x0..w) + 1, rng.random_range(y0..h) + 1);
                for y in y0..y1 {
                    b[(y * w + x0) as usize..(y * w + x1) as usize].fill(true);
                }
            }
            b
        }
    }
}

#[test]
fn rle_ops_equal_pixel_ops_on_random_masks() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let sizes = [(1, 1), (1, 9), (9, 1), (2, 2), (7, 5), (16, 16), (33, 17)];
    for _ in 0..1500 {
        let (w, h) = sizes[rng.random_range(0..sizes.len())];
        let (a, b) = (random_bits(&mut rng, w, h), random_bits(&mut rng, w, h));
        let (ra, rb) = (RleMask::from_bits(w, h, &a), RleMask::from_bits(w, h, &b));
        // Invariants survive a validating rebuild.
        assert_eq!(RleMask::from_runs(w, h, ra.runs().to_vec()).unwrap(), ra);
        assert_eq!(ra.to_bits(), a);
        let and = a.iter().zip(&b).filter(|(x, y)| **x && **y).count() as u64;
        assert_eq!(
            ra.overlaps(&rb),
            and > 0,
            "{w}x{h} {:?} {:?}",
            ra.runs(),
            rb.runs()
        );
        assert_eq!(rb.overlaps(&ra), and > 0);
        assert_eq!(ra.penetration(&rb), and);
        assert_eq!(ra.count(), a.iter().filter(|&&x| x).count() as u64);
        assert_eq!(ra.is_empty(), !a.contains(&true));
        let or: Vec<bool> = a.iter().zip(&b).map(|(x, y)| *x || *y).collect();
        let xor: Vec<bool> = a.iter().zip(&b).map(|(x, y)| x != y).collect();
        let andv: Vec<bool> = a.iter().zip(&b).map(|(x, y)| *x && *y).collect();
        assert_eq!(ra.union(&rb), RleMask::from_bits(w, h, &or));
        assert_eq!(ra.symmetric_difference(&rb), RleMask::from_bits(w, h, &xor));
        assert_eq!(ra.intersection(&rb), RleMask::from_bits(w, h, &andv));
        for _ in 0..3 {
            let (x, y) = (rng.random_range(0..w), rng.random_range(0..h));
            assert_eq!(ra.get(x, y), a[(y * w + x) as usize]);
        }
        let (dx, dy) = (
            rng.random_range(-(w as i64)..=w as i64),
            rng.random_range(-(h as i64)..=h as i64),
        );
        let mut shifted = vec![false; a.len()];
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let (sx, sy) = (x - dx, y - dy);
                if (0..w as i64).contains(&sx) && (0..h as i64).contains(&sy) {
                    shifted[(y * w as i64 + x) as usize] = a[(sy * w as i64 + sx) as usize];
                }
            }
        }
        assert_eq!(
            ra.translated(dx, dy),
            RleMask::from_bits(w, h, &shifted),
            "shift {dx},{dy}"
        );
    }
}

#[test]
fn gray_threshold_and_gray_round_trip() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let g = image::GrayImage::from_fn(13, 7, |_, _| image::Luma([rng.random_range(0..4u8) * 60]));
    let m = RleMask::from_gray(&g, 60);
    let want: Vec<bool> = g.as_raw().iter().map(|&p| p > 60).collect();
    assert_eq!(m.to_bits(), want);
    assert_eq!(RleMask::from_gray(&m.to_gray(), 0), m);
}

/// A roadmap-sized toy: `n` nodes, `views` views of `w x h`, each node a random blob per view.
fn random_nodes(
    rng: &mut ChaCha8Rng,
    n: usize,
    views: usize,
    w: u32,
    h: u32,
) -> (NodeMasks, Vec<Vec<Vec<bool>>>) {
    let bits: Vec<Vec<Vec<bool>>> = (0..n)
        .map(|_| (0..views).map(|_| random_bits(rng, w, h)).collect())
        .collect();
    let masks = bits
        .iter()
        .map(|vs| vs.iter().map(|b| RleMask::from_bits(w, h, b)).collect())
        .collect();
    (NodeMasks::new(vec![(w, h); views], masks).unwrap(), bits)
}

fn pixel_and(a: &[bool], b: &[bool]) -> bool {
    a.iter().zip(b).any(|(x, y)| *x && *y)
}

#[test]
fn free_space_equals_pixel_and_in_every_view() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for round in 0..6 {
        let views = 1 + round % 3;
        let (w, h) = (12, 9);
        let (nodes, bits) = random_nodes(&mut rng, 300, views, w, h);
        let obstacles: Vec<(ObstacleMasks, Vec<Vec<bool>>)> = (0..1 + round % 2)
            .map(|_| {
                let ob: Vec<Vec<bool>> = (0..views).map(|_| random_bits(&mut rng, w, h)).collect();
                (
                    ObstacleMasks::new(ob.iter().map(|b| RleMask::from_bits(w, h, b)).collect()),
                    ob,
                )
            })
            .collect();
        let list: Vec<ObstacleMasks> = obstacles.iter().map(|o| o.0.clone()).collect();
        let free = free_space(&nodes, &list).unwrap();
        #[allow(clippy::needless_range_loop)]
        for u in 0..300 {
            // Oracle: blocked iff some obstacle overlaps in every view.
            let blocked = obstacles
                .iter()
                .any(|(_, ob)| (0..views).all(|v| pixel_and(&bits[u][v], &ob[v])));
            assert_eq!(free.is_free(u as u32), !blocked, "round {round} node {u}");
        }
        let pen = penetration_depths(&nodes, &list[0]).unwrap();
        for u in 0..300 {
            let want = (0..views)
                .map(|v| {
                    bits[u][v]
                        .iter()
                        .zip(&obstacles[0].1[v])
                        .filter(|(a, b)| **a && **b)
                        .count() as u64
                })
                .min()
                .unwrap();
            assert_eq!(pen[u], want);
        }
    }
}

#[test]
fn multi_view_rule_cases() {
    let (w, h) = (4, 1);
    let m = |s: &str| RleMask::from_bits(w, h, &s.chars().map(|c| c == '#').collect::<Vec<_>>());
    let obstacle = ObstacleMasks::new(vec![m("##.."), m("..##")]);
    // Overlaps in view 0 only: free (view 1 proves it).
    assert!(!obstacle.collides(&[m("#..."), m("#...")]));
    // Overlaps in both views: collides.
    assert!(obstacle.collides(&[m(".#.."), m("...#")]));
    // Overlaps in neither: free.
    assert!(!obstacle.collides(&[m("..#."), m(".#..")]));
    assert_eq!(obstacle.penetration(&[m("##.."), m("..#.")]), 1);
    // Two obstacles each seen clear in one view: free of both, though their union would hit.
    let a = ObstacleMasks::new(vec![m("#..."), m("....")]);
    let b = ObstacleMasks::new(vec![m("...."), m("#...")]);
    let nodes = NodeMasks::new(vec![(w, h); 2], vec![vec![m("#..."), m("#...")]]).unwrap();
    assert!(
        free_space(&nodes, &[a.clone(), b.clone()])
            .unwrap()
            .is_free(0)
    );
    let union = ObstacleMasks::union_all([&a, &b]).unwrap();
    assert!(!free_space(&nodes, &[union]).unwrap().is_free(0));
    // Mismatched views are errors, not panics.
    assert!(matches!(
        free_space(&nodes, &[ObstacleMasks::new(vec![m("#...")])]),
        Err(CollisionError::ViewCount {
            expected: 2,
            got: 1
        })
    ));
    let wrong = ObstacleMasks::new(vec![RleMask::empty(5, 1), m("....")]);
    assert!(matches!(
        free_space(&nodes, &[wrong]),
        Err(CollisionError::ViewSize {
            view: 0,
            got_w: 5,
            ..
        })
    ));
}

#[test]
fn incremental_free_space_equals_full_recomputation() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let (w, h, views) = (40, 30, 2);
    // Nodes: discs at random places (as robot images are), so moves touch few of them.
    let disc = |cx: i64, cy: i64, r: i64| {
        RleMask::from_predicate(w, h, |i| {
            let (x, y) = ((i as u32 % w) as i64, (i as u32 / w) as i64);
            (x - cx).pow(2) + (y - cy).pow(2) <= r * r
        })
    };
    let per_node: Vec<Vec<RleMask>> = (0..800)
        .map(|_| {
            (0..views)
                .map(|_| {
                    disc(
                        rng.random_range(0..w as i64),
                        rng.random_range(0..h as i64),
                        rng.random_range(1..5),
                    )
                })
                .collect()
        })
        .collect();
    let nodes = Arc::new(NodeMasks::new(vec![(w, h); views], per_node).unwrap());
    let mut tracker = FreeSpaceTracker::new(Arc::clone(&nodes));
    let mut current: Vec<Option<ObstacleMasks>> = vec![None; 3];
    let bound = 3i64;
    let (mut retested_moves, mut moves) = (0, 0);
    for step in 0..200 {
        let id = rng.random_range(0..3u32);
        match (&current[id as usize], rng.random_range(0..10)) {
            (Some(_), 0) => {
                tracker.remove_obstacle(id).unwrap();
                current[id as usize] = None;
            }
            (Some(o), _) => {
                // A move within the bound, per view.
                let moved = ObstacleMasks::new(
                    o.views
                        .iter()
                        .map(|m| {
                            m.translated(
                                rng.random_range(-bound..=bound),
                                rng.random_range(-bound..=bound),
                            )
                        })
                        .collect(),
                );
                let up = tracker.set_obstacle(id, moved.clone()).unwrap();
                retested_moves += up.retested;
                moves += 1;
                current[id as usize] = Some(moved);
            }
            (None, _) => {
                let fresh = ObstacleMasks::new(
                    (0..views)
                        .map(|_| {
                            let (x0, y0) = (rng.random_range(0..w - 8), rng.random_range(0..h - 8));
                            RleMask::from_predicate(w, h, |i| {
                                let (x, y) = (i as u32 % w, i as u32 / w);
                                (x0..x0 + 8).contains(&x) && (y0..y0 + 6).contains(&y)
                            })
                        })
                        .collect(),
                );
                tracker.set_obstacle(id, fresh.clone()).unwrap();
                current[id as usize] = Some(fresh);
            }
        }
        let live: Vec<ObstacleMasks> = current.iter().flatten().cloned().collect();
        let full = free_space(&nodes, &live).unwrap();
        assert_eq!(tracker.free(), &full, "step {step}");
    }
    // The point of it: moves re-test a fraction of the nodes.
    assert!(
        moves > 100 && retested_moves < moves * 800 / 2,
        "re-tested {retested_moves} in {moves} moves"
    );
}

#[test]
fn boundary_nodes_are_colliding_nodes_with_small_overlap() {
    let (w, h) = (10, 1);
    let m = |s: &str| RleMask::from_bits(w, h, &s.chars().map(|c| c == '#').collect::<Vec<_>>());
    let nodes = Arc::new(
        NodeMasks::new(
            vec![(w, h)],
            vec![
                vec![m("##........")],
                vec![m("...#......")],
                vec![m("..####....")],
            ],
        )
        .unwrap(),
    );
    let mut t = FreeSpaceTracker::new(nodes);
    t.set_obstacle(7, ObstacleMasks::new(vec![m(".#######..")]))
        .unwrap();
    assert_eq!(t.boundary_nodes(7, 1), vec![0, 1]);
    assert_eq!(t.boundary_nodes(7, 4), vec![0, 1, 2]);
    assert!(t.boundary_nodes(8, 4).is_empty());
}

#[test]
fn node_masks_bytes_round_trip_random() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (nodes, _) = random_nodes(&mut rng, 50, 2, 23, 11);
    let bytes = nodes.to_bytes();
    assert_eq!(NodeMasks::from_bytes(&bytes).unwrap(), nodes);
    let json = serde_json::to_string(&nodes).unwrap();
    assert_eq!(serde_json::from_str::<NodeMasks>(&json).unwrap(), nodes);
}

#[test]
fn foreground_by_background_difference_matches_exact_masks() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let (w, h) = (64, 64);
    let bg = RgbImage::from_fn(w, h, |x, y| {
        Rgb([150 + (x % 7) as u8 * 5, 140 + (y % 5) as u8 * 6, 120])
    });
    let imgs: Vec<(RgbImage, Vec<bool>)> = (0..80).map(|_| arm_image(&mut rng, &bg, 4)).collect();
    let mut acc = MeanBackground::new(w, h);
    for (img, _) in &imgs {
        acc.add(img).unwrap();
    }
    let mean = acc.mean().unwrap();
    for background in [&bg, &mean] {
        let (mut agree, mut total) = (0usize, 0usize);
        for (img, exact) in &imgs {
            let m = foreground_mask(
                img,
                background,
                visual_roadmap::collision::DEFAULT_THRESHOLD,
            )
            .unwrap();
            agree += m
                .to_bits()
                .iter()
                .zip(exact)
                .filter(|(a, b)| a == b)
                .count();
            total += exact.len();
        }
        let rate = agree as f64 / total as f64;
        eprintln!("agreement {rate}");
        assert!(rate > 0.99, "agreement {rate}");
    }
}

#[test]
fn corrupted_node_mask_bytes_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let (nodes, _) = random_nodes(&mut rng, 20, 2, 9, 7);
    let good = nodes.to_bytes();
    for _ in 0..3000 {
        let mut b = good.clone();
        for _ in 0..rng.random_range(1..4) {
            let i = rng.random_range(0..b.len());
            b[i] = rng.random();
        }
        // Either an error or a valid mask set; never a panic.
        if let Ok(m) = NodeMasks::from_bytes(&b) {
            assert_eq!(NodeMasks::from_bytes(&m.to_bytes()).unwrap(), m);
        }
    }
    let noise: Vec<u8> = (0..200).map(|_| rng.random()).collect();
    assert!(matches!(
        NodeMasks::from_bytes(&noise),
        Err(CollisionError::CorruptBytes { .. })
    ));
}
