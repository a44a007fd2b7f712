//! Head-pose sampling: the scene file's mixture of Gaussians around gaze targets plus a
//! uniform share, truncated to the reachable range, seeded per image.

use super::render::HeadPose;
use super::scene::{GazeComponent, OfficeScene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Draws after which a truncated Gaussian gives up and clamps into the range (only reached
/// when a component's centre lies far outside the reachable range).
const MAX_DRAWS: usize = 1000;

/// Yaw and pitch (degrees) of the direction from `from` to `to`, in the scene's convention
/// (yaw > 0 = left of -Z, pitch > 0 = up).
pub fn direction_deg(from: [f32; 3], to: [f32; 3]) -> (f64, f64) {
    let d = [0, 1, 2].map(|i| f64::from(to[i]) - f64::from(from[i]));
    let yaw = (-d[0]).atan2(-d[2]).to_degrees();
    let pitch = d[1].atan2((d[0] * d[0] + d[2] * d[2]).sqrt()).to_degrees();
    (yaw, pitch)
}

/// Rounds to the 4 decimals written in `poses.csv`, so the file states exactly the pose that
/// was rendered.
fn round4(x: f64) -> f32 {
    ((x * 1e4).round() / 1e4) as f32
}

/// The head pose of image `index` for `seed`: its own `ChaCha8Rng` stream, so poses do not
/// depend on how many threads draw them nor on `n`.
pub fn sample_pose(scene: &OfficeScene, seed: u64, index: u64) -> HeadPose {
    let s = &scene.pose_sampling;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    let total: f64 = s.components.iter().map(|c| f64::from(c.weight())).sum();
    let mut pick = rng.random::<f64>() * total;
    let mut chosen = &s.components[s.components.len() - 1];
    for c in &s.components {
        let w = f64::from(c.weight());
        if pick < w && w > 0.0 {
            chosen = c;
            break;
        }
        pick -= w;
    }
    let [y0, y1] = s.yaw_range_deg.map(f64::from);
    let [p0, p1] = s.pitch_range_deg.map(f64::from);
    let inside = |y: f64, p: f64| (y0..=y1).contains(&y) && (p0..=p1).contains(&p);
    let (yaw, pitch) = match chosen {
        GazeComponent::Uniform { .. } => (
            y0 + (y1 - y0) * rng.random::<f64>(),
            p0 + (p1 - p0) * rng.random::<f64>(),
        ),
        GazeComponent::Around {
            target, sigma_deg, ..
        } => {
            let centre = scene.object(target).map_or([0.0; 3], |o| o.shape.center());
            let (cy, cp) = direction_deg(scene.head_center, centre);
            let [sy, sp] = sigma_deg.map(f64::from);
            let mut draw = (cy, cp);
            for _ in 0..MAX_DRAWS {
                let zy: f64 = rng.sample(StandardNormal);
                let zp: f64 = rng.sample(StandardNormal);
                draw = (cy + sy * zy, cp + sp * zp);
                if inside(draw.0, draw.1) {
                    break;
                }
            }
            (draw.0.clamp(y0, y1), draw.1.clamp(p0, p1))
        }
    };
    HeadPose {
        yaw_deg: round4(yaw),
        pitch_deg: round4(pitch),
    }
}

/// `n` head poses for `seed` (image `i` gets stream `i`).
///
/// # Complexity
/// O(n * components) expected time.
pub fn sample_poses(scene: &OfficeScene, n: usize, seed: u64) -> Vec<HeadPose> {
    (0..n as u64).map(|i| sample_pose(scene, seed, i)).collect()
}
