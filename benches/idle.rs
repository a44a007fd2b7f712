//! Idle-motion speed and memory: 10,000 avatars advanced at 60 Hz on one 4,500-node
//! roadmap (single thread and rayon over avatars), model build time and memory at 4,500 and
//! 20,000 nodes, and the realism report of the synthetic office.
//!
//! Run: `cargo bench -p visual_roadmap --bench idle`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Instant;
use visual_roadmap::graph::{Graph, NodeId};
use visual_roadmap::idle::{BehaviourConfig, IdleCursor, IdleModel, Personality, evaluate_idle};
use visual_roadmap::imageset::pose::{PoseParam, pose_distance};
use visual_roadmap::kernels::Metric;
use visual_roadmap::semantics::{Labels, learn_labels};

const AVATARS: usize = 10_000;
const DT: f64 = 1.0 / 60.0;

/// A synthetic head-pose roadmap: `n` random (yaw, pitch) poses, a mutual k = 10 nearest
/// neighbour graph under the pose metric (brute force), labelled by gaze region with the
/// thesis's seven office categories.
fn roadmap(n: usize, seed: u64) -> (Graph, Vec<PoseParam>, Vec<f64>, Labels) {
    let params = vec![
        PoseParam::from_name("yaw_deg"),
        PoseParam::from_name("pitch_deg"),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let poses: Vec<f64> = (0..n)
        .flat_map(|_| [rng.random_range(-70.0..70.0), rng.random_range(-35.0..35.0)])
        .collect();
    let k = 10;
    let rows: Vec<Vec<(f32, NodeId)>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut d: Vec<(f32, NodeId)> = (0..n)
                .filter(|&j| j != i)
                .map(|j| {
                    (
                        pose_distance(&params, &poses[2 * i..2 * i + 2], &poses[2 * j..2 * j + 2])
                            as f32,
                        j as NodeId,
                    )
                })
                .collect();
            d.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            d.truncate(k);
            d
        })
        .collect();
    let edges: Vec<(NodeId, NodeId, f32)> = rows
        .iter()
        .enumerate()
        .flat_map(|(i, r)| r.iter().map(move |&(w, j)| (i as NodeId, j, w)))
        .collect();
    let graph = Graph::from_edges(n, &edges).unwrap();
    let names = [
        "mouse", "keyboard", "screen", "pen", "wall", "floor", "space",
    ]
    .map(String::from)
    .to_vec();
    let cats: Vec<u16> = poses
        .chunks_exact(2)
        .map(|p| {
            let (y, t) = (p[0], p[1]);
            if t > 25.0 {
                6
            } else if t < -28.0 {
                5
            } else if y.abs() > 40.0 {
                4
            } else if y.abs() <= 25.0 {
                if t > -5.0 { 2 } else { 1 }
            } else if t <= -5.0 {
                if y > 0.0 { 0 } else { 3 }
            } else {
                4
            }
        })
        .collect();
    (
        graph,
        params,
        poses,
        Labels::from_assignment(names, cats).unwrap(),
    )
}

/// CPU time of the calling thread, seconds (Linux `/proc/thread-self/schedstat`: ns on CPU).
fn thread_cpu_secs() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| {
            s.split_whitespace()
                .next()
                .and_then(|x| x.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

/// CPU time of the whole process (all threads), seconds (`/proc/self/stat` utime + stime,
/// 100 ticks per second).
fn process_cpu_secs() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields after the command: state is index 0, utime 11, stime 12.
    match (
        f.get(11).and_then(|x| x.parse::<f64>().ok()),
        f.get(12).and_then(|x| x.parse::<f64>().ok()),
    ) {
        (Some(u), Some(k)) => (u + k) / 100.0,
        _ => f64::NAN,
    }
}

fn build(n: usize) -> (IdleModel, f64) {
    let (g, p, poses, labels) = roadmap(n, 1);
    let t = Instant::now();
    let m = IdleModel::new(&g, &p, Some(&poses), &labels, &BehaviourConfig::default()).unwrap();
    (m, t.elapsed().as_secs_f64())
}

fn cursors(m: &IdleModel) -> Vec<IdleCursor> {
    (0..AVATARS as u64)
        .map(|s| IdleCursor::new(m, s, Personality::from_seed(s)))
        .collect()
}

/// Gaze-view stand-in for timing `learn_labels`: `n` random 256-dimensional feature rows.
struct Features(Vec<f32>, usize);
impl Metric for Features {
    fn len(&self) -> usize {
        self.0.len() / self.1
    }
    fn distance(&self, i: usize, j: usize) -> f32 {
        let (a, b) = (
            &self.0[i * self.1..][..self.1],
            &self.0[j * self.1..][..self.1],
        );
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f32>()
            .sqrt()
    }
}

fn time_labels() {
    let (n, dim) = (4_500, 256);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let m = Features((0..n * dim).map(|_| rng.random::<f32>()).collect(), dim);
    // 7 categories x 7 exemplars, as in the thesis's Table "exemplars".
    let ex: Vec<(String, Vec<usize>)> = (0..7)
        .map(|c| (format!("c{c}"), (0..7).map(|e| c * 7 + e).collect()))
        .collect();
    let (w0, c0) = (Instant::now(), process_cpu_secs());
    let labels = learn_labels(&m, &ex, 5).unwrap();
    eprintln!(
        "learn_labels: 4,500 images x 49 exemplars, 256-dim L2, k = 5: {:.1} ms wall, {:.2} s CPU ({} categories)",
        w0.elapsed().as_secs_f64() * 1000.0,
        process_cpu_secs() - c0,
        labels.categories().len()
    );
}

fn bench(c: &mut Criterion) {
    time_labels();
    let (m20, t20) = build(20_000);
    eprintln!(
        "model 20,000 nodes: build {:.2} s, {} trees, {:.1} MiB shared",
        t20,
        m20.path_trees().len(),
        m20.memory_bytes() as f64 / (1 << 20) as f64
    );
    drop(m20);
    let (m, t) = build(4_500);
    eprintln!(
        "model 4,500 nodes: build {:.2} s, {} trees, {:.1} MiB shared; cursor {} bytes/avatar",
        t,
        m.path_trees().len(),
        m.memory_bytes() as f64 / (1 << 20) as f64,
        IdleCursor::STATE_BYTES
    );

    // The full workload once: 10,000 avatars x 3,600 frames (60 simulated seconds), CPU time
    // measured (the machine is shared, so wall time overstates the cost).
    let mut cs = cursors(&m);
    let (w0, c0) = (Instant::now(), thread_cpu_secs());
    for _ in 0..3600 {
        for cur in cs.iter_mut() {
            black_box(cur.advance(&m, DT));
        }
    }
    let (wall, cpu) = (w0.elapsed().as_secs_f64(), thread_cpu_secs() - c0);
    eprintln!(
        "10,000 avatars x 3,600 frames, single thread: {:.3} ms CPU/frame ({:.3} ms wall/frame)",
        cpu * 1000.0 / 3600.0,
        wall * 1000.0 / 3600.0
    );
    let mut cs = cursors(&m);
    let (w0, c0) = (Instant::now(), process_cpu_secs());
    for _ in 0..3600 {
        cs.par_iter_mut().for_each(|cur| {
            black_box(cur.advance(&m, DT));
        });
    }
    let (wall, cpu) = (w0.elapsed().as_secs_f64(), process_cpu_secs() - c0);
    let shifts: u64 = cs.iter().map(|c| c.stats().shifts as u64).sum();
    let unreachable: u64 = cs
        .iter()
        .map(|c| c.stats().unreachable_targets as u64)
        .sum();
    eprintln!(
        "10,000 avatars x 3,600 frames, rayon ({} threads): {:.3} ms CPU/frame (all threads), {:.3} ms wall/frame; {} shifts, {} unreachable",
        rayon::current_num_threads(),
        cpu * 1000.0 / 3600.0,
        wall * 1000.0 / 3600.0,
        shifts,
        unreachable
    );

    let r = evaluate_idle(&m, 100, 10.0, 1, None);
    eprintln!("{r}");

    let mut g = c.benchmark_group("idle_frame_10k_avatars_4500_nodes");
    g.throughput(Throughput::Elements(AVATARS as u64));
    g.sample_size(10);
    let mut cs = cursors(&m);
    g.bench_function("single_thread", |b| {
        b.iter(|| {
            for cur in cs.iter_mut() {
                black_box(cur.advance(&m, DT));
            }
        })
    });
    let mut cs = cursors(&m);
    g.bench_function("rayon", |b| {
        b.iter(|| {
            cs.par_iter_mut().for_each(|cur| {
                black_box(cur.advance(&m, DT));
            })
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
