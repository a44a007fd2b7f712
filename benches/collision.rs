//! Collision benchmarks: one new obstacle against 20,000 nodes x 2 views of 100x100 (bar:
//! under 20 ms), RLE merge walk versus pixel AND, incremental update after a small move
//! versus full recomputation. Also prints the size of the node masks as RON and as bytes.
//!
//! `cargo bench --bench collision`

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::sync::Arc;
use visual_roadmap::collision::{FreeSpaceTracker, NodeMasks, ObstacleMasks, RleMask, free_space};

const N: usize = 20_000;
const S: u32 = 100;

/// Fills the capsule of half-width `r` around segment a-b into `bits` (`S x S`).
fn capsule(bits: &mut [bool], a: (f32, f32), b: (f32, f32), r: f32) {
    let (x0, x1) = (
        (a.0.min(b.0) - r).floor().max(0.0) as u32,
        ((a.0.max(b.0) + r).ceil() as u32).min(S - 1),
    );
    let (y0, y1) = (
        (a.1.min(b.1) - r).floor().max(0.0) as u32,
        ((a.1.max(b.1) + r).ceil() as u32).min(S - 1),
    );
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let l2 = (dx * dx + dy * dy).max(1e-9);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
            let t = (((px - a.0) * dx + (py - a.1) * dy) / l2).clamp(0.0, 1.0);
            let (qx, qy) = (a.0 + t * dx - px, a.1 + t * dy - py);
            if qx * qx + qy * qy <= r * r {
                bits[(y * S + x) as usize] = true;
            }
        }
    }
}

/// A planar 3-link arm (links 20, 16, 12 px, 3 px thick) at joint angles `q`, seen by a
/// camera with the given scale and base position.
fn arm(q: [f32; 3], scale: f32, base: (f32, f32)) -> RleMask {
    let mut bits = vec![false; (S * S) as usize];
    let (mut p, mut a) = (base, 0.0f32);
    for (len, qi) in [20.0, 16.0, 12.0].into_iter().zip(q) {
        a += qi;
        let next = (p.0 + scale * len * a.cos(), p.1 + scale * len * a.sin());
        capsule(&mut bits, p, next, 1.5 * scale);
        p = next;
    }
    RleMask::from_bits(S, S, &bits)
}

fn arm_set(n: usize) -> NodeMasks {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let per_node = (0..n)
        .map(|_| {
            let q: [f32; 3] = std::array::from_fn(|_| rng.random_range(0.0..std::f32::consts::TAU));
            vec![
                arm(q, 1.0, (50.0, 50.0)),
                arm([q[0] + 0.5, q[1], q[2]], 0.8, (45.0, 55.0)),
            ]
        })
        .collect();
    NodeMasks::new(vec![(S, S); 2], per_node).unwrap()
}

fn block(x0: u32, y0: u32, side: u32) -> RleMask {
    RleMask::from_predicate(S, S, |i| {
        let (x, y) = (i as u32 % S, i as u32 / S);
        (x0..x0 + side).contains(&x) && (y0..y0 + side).contains(&y)
    })
}

fn obstacle() -> ObstacleMasks {
    ObstacleMasks::new(vec![block(70, 35, 12), block(62, 40, 10)])
}

fn benches(c: &mut Criterion) {
    let nodes = arm_set(N);
    let ob = obstacle();
    let free = free_space(&nodes, std::slice::from_ref(&ob)).unwrap();
    let ron = ron::to_string(&nodes).unwrap();
    let bytes = nodes.to_bytes();
    eprintln!(
        "node masks: {N} nodes x 2 views of {S}x{S}: {} runs, {:.1} runs/mask; RON {:.1} MB, bytes {:.2} MB ({:.2} B/run); free {}/{N}",
        nodes.run_count(),
        nodes.run_count() as f64 / (2 * N) as f64,
        ron.len() as f64 / 1e6,
        bytes.len() as f64 / 1e6,
        bytes.len() as f64 / nodes.run_count() as f64,
        free.free_count()
    );

    let mut g = c.benchmark_group("free_space");
    g.throughput(Throughput::Elements(N as u64));
    g.bench_function(BenchmarkId::new("new_obstacle", "20000x2x100x100"), |b| {
        b.iter(|| free_space(black_box(&nodes), std::slice::from_ref(&ob)).unwrap())
    });
    g.finish();

    // Per-pair: merge walk vs pixel AND on the decoded images (the thesis's baseline).
    let bits: Vec<Vec<bool>> = (0..2000u32).map(|u| nodes.get(u, 0).to_bits()).collect();
    let ob_bits = ob.views[0].to_bits();
    let mut g = c.benchmark_group("overlap_2000_pairs");
    g.throughput(Throughput::Elements(2000));
    g.bench_function("rle_merge_walk", |b| {
        b.iter(|| {
            (0..2000u32)
                .filter(|&u| nodes.get(u, 0).overlaps(black_box(&ob.views[0])))
                .count()
        })
    });
    g.bench_function("rle_penetration", |b| {
        b.iter(|| {
            (0..2000u32)
                .map(|u| nodes.get(u, 0).penetration(black_box(&ob.views[0])))
                .sum::<u64>()
        })
    });
    g.bench_function("pixel_and", |b| {
        b.iter(|| {
            bits.iter()
                .filter(|m| m.iter().zip(black_box(&ob_bits)).any(|(x, y)| *x && *y))
                .count()
        })
    });
    g.finish();

    // Incremental: the obstacle moves 2 px; full recomputation vs the tracker.
    let shared = Arc::new(nodes.clone());
    let mut tracker = FreeSpaceTracker::new(Arc::clone(&shared));
    tracker.set_obstacle(0, ob.clone()).unwrap();
    let moves: Vec<ObstacleMasks> = (0..8)
        .map(|k| {
            let d = if k % 2 == 0 { 2 } else { 0 };
            ObstacleMasks::new(ob.views.iter().map(|m| m.translated(d, d / 2)).collect())
        })
        .collect();
    let mut g = c.benchmark_group("obstacle_move_2px");
    g.throughput(Throughput::Elements(N as u64));
    let mut k = 0;
    g.bench_function("incremental_tracker", |b| {
        b.iter(|| {
            k = (k + 1) % moves.len();
            tracker.set_obstacle(0, moves[k].clone()).unwrap().retested
        })
    });
    g.bench_function("full_recompute", |b| {
        b.iter(|| {
            k = (k + 1) % moves.len();
            free_space(&shared, std::slice::from_ref(&moves[k])).unwrap()
        })
    });
    g.finish();
    tracker.set_obstacle(0, moves[1].clone()).unwrap();
    let up = tracker.set_obstacle(0, moves[0].clone()).unwrap();
    eprintln!(
        "a 2 px move re-tests {} of {N} nodes ({} changed)",
        up.retested,
        up.changed.len()
    );
}

criterion_group! {
    name = collision;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(collision);
