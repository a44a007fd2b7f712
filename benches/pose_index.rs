//! The pose index (kiddo periodic candidates, exact re-ranking) vs the linear scan, side by
//! side on 20,000 random 3-joint arm poses (joint ranges of `assets/robots/arm3`) and the
//! 4,500 poses of `assets/office/set`:
//!
//! - `nearest/*`: one nearest-node query (look-at targets, `pose:` endpoints, robot restarts):
//!   `PoseIndex::nearest` vs `imageset::pose::nearest_pose`;
//! - `build/*`: building the index (paid once per roadmap load, or per hot reload);
//! - `knn_graph/*`: the k = 10 pose-metric k-NN lists of all nodes (`bake --metric pose`):
//!   `PoseIndex::knn_lists` (build included) vs `knn::exact` over `PoseMetric`.
//!
//! `cargo bench -p visual_roadmap --bench pose_index`

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Duration;
use visual_roadmap::imageset::PoseParam;
use visual_roadmap::imageset::pose::nearest_pose;
use visual_roadmap::knn::{self, pose_index::PoseIndex};
use visual_roadmap::repr::PoseMetric;

fn arm_poses(n: usize) -> (Vec<PoseParam>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let params = ["q1_deg", "q2_deg", "q3_deg"]
        .iter()
        .map(|n| PoseParam::from_name(n))
        .collect();
    let poses = (0..n * 3)
        .map(|_| rng.random_range(-180.0..180.0))
        .collect();
    (params, poses)
}

fn office_poses() -> (Vec<PoseParam>, Vec<f64>) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/office/set/poses.csv");
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let params = lines
        .next()
        .unwrap()
        .split(',')
        .skip(1)
        .map(PoseParam::from_name)
        .collect();
    let poses = lines
        .flat_map(|l| l.split(',').skip(1).map(|v| v.parse::<f64>().unwrap()))
        .collect();
    (params, poses)
}

/// Query poses: anywhere in the columns' ranges (angles over a full turn).
fn queries(params: &[PoseParam], count: usize) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    (0..count)
        .map(|_| {
            params
                .iter()
                .map(|_| rng.random_range(-180.0..180.0))
                .collect()
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    for (name, (params, poses)) in [
        ("arm3_20000", arm_poses(20_000)),
        ("office_4500", office_poses()),
    ] {
        let qs = queries(&params, 256);
        let index = PoseIndex::with_default_wrap(&params, &poses).unwrap();
        for q in &qs {
            assert_eq!(index.nearest(q), nearest_pose(&params, &poses, q));
        }
        let mut g = c.benchmark_group(format!("pose_index_{name}"));
        g.sample_size(20)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(3));
        let mut i = 0;
        g.bench_function("nearest/kiddo", |b| {
            b.iter(|| {
                i = (i + 1) % qs.len();
                index.nearest(&qs[i])
            })
        });
        g.bench_function("nearest/scan", |b| {
            b.iter(|| {
                i = (i + 1) % qs.len();
                nearest_pose(&params, &poses, &qs[i])
            })
        });
        g.bench_function("build/kiddo", |b| {
            b.iter(|| PoseIndex::with_default_wrap(&params, &poses).unwrap().len())
        });
        g.bench_function("build_and_nearest/kiddo", |b| {
            b.iter(|| {
                i = (i + 1) % qs.len();
                PoseIndex::with_default_wrap(&params, &poses)
                    .unwrap()
                    .nearest(&qs[i])
            })
        });
        g.finish();

        let metric = PoseMetric::new(params.clone(), poses.clone());
        assert_eq!(
            index.knn_lists(10).unwrap(),
            knn::exact(&metric, 10, &|_| {}).unwrap()
        );
        let mut g = c.benchmark_group(format!("pose_knn_graph_{name}"));
        g.sample_size(10)
            .warm_up_time(Duration::from_millis(200))
            .measurement_time(Duration::from_secs(3));
        g.bench_function("kiddo", |b| {
            b.iter(|| {
                PoseIndex::with_default_wrap(&params, &poses)
                    .unwrap()
                    .knn_lists(10)
                    .unwrap()
                    .len()
            })
        });
        g.bench_function("exact", |b| {
            b.iter(|| knn::exact(&metric, 10, &|_| {}).unwrap().len())
        });
        g.finish();
    }
}

criterion_group!(pose_index, benches);
criterion_main!(pose_index);
