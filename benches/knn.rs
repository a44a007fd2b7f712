//! k-NN builder and kernel benchmarks: exact vs approximate, sweeping n, dimension and k.
//!
//! `cargo bench --bench knn` (minutes); `KNN_BENCH_FULL=1` adds n = 20,000.

use std::time::Duration;

use criterion::measurement::WallTime;
use criterion::{
    BenchmarkGroup, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use visual_roadmap::kernels::{Kernel, Metric};
use visual_roadmap::knn::{self, ApproxParams};
use visual_roadmap::matrix::{F32Rows, U8Rows};
use visual_roadmap::repr::{F32L2, GaussianProjection, PixelL2};

/// Smooth image-like rows: a soft disc at a random place on a `side x side` RGB image.
fn blobs(n: usize, side: usize, seed: u64) -> U8Rows {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Vec::with_capacity(n * side * side * 3);
    let s2 = 2.0 * (side as f32 / 8.0).powi(2);
    for _ in 0..n {
        let (cx, cy) = (
            rng.random::<f32>() * side as f32,
            rng.random::<f32>() * side as f32,
        );
        for y in 0..side {
            for x in 0..side {
                let v = (-((x as f32 - cx).powi(2) + (y as f32 - cy).powi(2)) / s2).exp();
                let noise = rng.random_range(0..3u8);
                data.extend([
                    (40.0 + 200.0 * v) as u8 + noise,
                    (40.0 + 120.0 * v) as u8,
                    (200.0 - 150.0 * v) as u8,
                ]);
            }
        }
    }
    U8Rows::new(n, side * side * 3, data)
}

fn sizes() -> Vec<usize> {
    let mut v = vec![1000, 4500];
    if std::env::var_os("KNN_BENCH_FULL").is_some() {
        v.push(20000);
    }
    v
}

fn short<'a>(c: &'a mut Criterion, name: &str) -> BenchmarkGroup<'a, WallTime> {
    let mut g = c.benchmark_group(name);
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    g
}

/// One 128 x 128 tile per kernel (pairs per second).
fn tile_kernels(c: &mut Criterion) {
    let rows = blobs(256, 64, 1);
    let mut g = short(c, "pixel_tile_128x128_d12288");
    g.throughput(Throughput::Elements(128 * 128));
    for kernel in Kernel::available() {
        let m = PixelL2::with_kernel(&rows, kernel);
        let mut out = vec![0f32; 128 * 128];
        g.bench_function(format!("{kernel:?}"), |b| {
            b.iter(|| m.block(0..128, 128..256, &mut out))
        });
    }
    g.finish();
}

/// Exact pixel k-NN (k = 10) over n and dimension (64x64x3, 100x100x3).
fn exact_pixels(c: &mut Criterion) {
    let mut g = short(c, "exact_pixels_k10");
    for side in [64, 100] {
        for &n in &sizes() {
            let rows = blobs(n, side, 2);
            let m = PixelL2::new(&rows);
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(
                BenchmarkId::new(format!("d{}", rows.dim()), n),
                &n,
                |b, _| b.iter(|| knn::exact(&m, 10, &|_| {}).unwrap()),
            );
        }
    }
    g.finish();
}

/// k sweep at n = 1,000, d = 12,288.
fn exact_k_sweep(c: &mut Criterion) {
    let rows = blobs(1000, 64, 3);
    let m = PixelL2::new(&rows);
    let mut g = short(c, "exact_pixels_n1000_d12288");
    g.throughput(Throughput::Elements(1000));
    for k in [5, 10, 20] {
        g.bench_with_input(BenchmarkId::new("k", k), &k, |b, &k| {
            b.iter(|| knn::exact(&m, k, &|_| {}).unwrap())
        });
    }
    g.finish();
}

/// Exact k-NN on projected vectors (256 / 2,000 dims).
fn exact_projected(c: &mut Criterion) {
    let mut g = short(c, "exact_projected_k10");
    for dim in [256, 2000] {
        for &n in &sizes() {
            let mut rng = ChaCha8Rng::seed_from_u64(4);
            let rows = F32Rows::new(n, dim, (0..n * dim).map(|_| rng.random::<f32>()).collect());
            let m = F32L2::new(&rows).unwrap();
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(BenchmarkId::new(format!("d{dim}"), n), &n, |b, _| {
                b.iter(|| knn::exact(&m, 10, &|_| {}).unwrap())
            });
        }
    }
    g.finish();
}

/// Approximate pixel k-NN (k = 10): 64-dim projection + coarse search + re-rank, default
/// parameters; the projection is included.
fn approximate_pixels(c: &mut Criterion) {
    let mut g = short(c, "approximate_pixels_k10");
    for side in [64, 100] {
        for &n in &sizes() {
            let rows = blobs(n, side, 5);
            let m = PixelL2::new(&rows);
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(
                BenchmarkId::new(format!("d{}", rows.dim()), n),
                &n,
                |b, _| {
                    b.iter(|| {
                        let coarse = GaussianProjection::new(rows.dim(), 64, 1)
                            .unwrap()
                            .project(&rows)
                            .unwrap();
                        knn::approximate(&m, &coarse, 10, &ApproxParams::default(), &|_| {})
                            .unwrap()
                    })
                },
            );
        }
    }
    g.finish();
}

criterion_group!(
    benches,
    tile_kernels,
    exact_k_sweep,
    exact_pixels,
    exact_projected,
    approximate_pixels
);
criterion_main!(benches);
