//! Throughput of the office renderer: one gaze image, one head image and the centre-ray truth
//! per pose, over the bundled scene's sampled poses.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use visual_roadmap_worlds::office::sampling::sample_poses;
use visual_roadmap_worlds::office::{DEFAULT_SCENE_RON, OfficeRenderer, OfficeScene};

fn bench(c: &mut Criterion) {
    let scene = OfficeScene::from_ron(DEFAULT_SCENE_RON, "bundled").unwrap();
    let renderer = OfficeRenderer::new(&scene);
    let poses = sample_poses(&scene, 64, 2018);
    let mut g = c.benchmark_group("office_render");
    g.throughput(Throughput::Elements(poses.len() as u64));
    g.sample_size(10);
    g.bench_with_input(BenchmarkId::new("gaze", poses.len()), &poses, |b, p| {
        b.iter(|| {
            p.iter()
                .map(|&q| black_box(renderer.render_gaze(q)).len())
                .sum::<usize>()
        })
    });
    g.bench_with_input(BenchmarkId::new("head", poses.len()), &poses, |b, p| {
        b.iter(|| {
            p.iter()
                .map(|&q| black_box(renderer.render_head(q)).len())
                .sum::<usize>()
        })
    });
    g.bench_with_input(BenchmarkId::new("truth", poses.len()), &poses, |b, p| {
        b.iter(|| {
            p.iter()
                .map(|&q| {
                    let t = black_box(renderer.gaze_target(q));
                    usize::from(black_box(renderer.gaze_unambiguous(q))) + t.object.unwrap_or(0)
                })
                .sum::<usize>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
