//! Throughput of the gold-standard edge checker (geometric and image tests) on the planar
//! 3-link arm at 100x100, for k-NN-like edges (each joint moves up to 15 degrees).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use visual_roadmap_worlds::robots::{CheckMode, Renderer, RobotKind, World};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("edge_check_arm3_100px");
    let world = World::standard(RobotKind::Arm3, 100, 1, 0);
    let r = Renderer::new(&world);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let edges: Vec<(Vec<f64>, Vec<f64>)> = (0..200)
        .map(|_| {
            let a: Vec<f64> = (0..3).map(|_| rng.random_range(-180.0..180.0)).collect();
            let b = a
                .iter()
                .map(|x| x + rng.random_range(-15.0..15.0))
                .collect();
            (a, b)
        })
        .collect();
    g.throughput(Throughput::Elements(edges.len() as u64));
    for mode in [CheckMode::Geometric, CheckMode::Image] {
        g.bench_with_input(
            BenchmarkId::new("mode", format!("{mode:?}")),
            &mode,
            |bch, &m| {
                bch.iter(|| {
                    edges
                        .iter()
                        .filter(|(a, b)| {
                            world.interpolate(a, b).iter().all(|q| match m {
                                CheckMode::Geometric => !r.collides_geometric(q, 0),
                                CheckMode::Image => !r.collides_image(q, 0),
                            })
                        })
                        .count()
                })
            },
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
