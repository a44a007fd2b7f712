//! Generation of the office image set: poses, both views, exemplars and the ground truth,
//! written atomically through [`ImageSetWriter`].

use super::render::{GazeTarget, HeadPose, OfficeRenderer};
use super::sampling::sample_poses;
use super::scene::{Category, OfficeScene};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use visual_roadmap::imageset::writer::{ImageSetWriter, WriteError};

/// The two views of an office set.
pub const VIEWS: [&str; 2] = ["gaze", "head"];

/// The thesis's exemplar count per category (ch. 6, Table "exemplars").
pub const THESIS_EXEMPLARS: usize = 7;

/// Largest set this generator makes (file names stay at most 7 digits).
pub const MAX_IMAGES: usize = 10_000_000;

/// What to generate.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OfficeConfig {
    /// Number of head poses (images per view), 1..=[`MAX_IMAGES`].
    pub n: usize,
    /// Seed of every random choice (poses, exemplars).
    pub seed: u64,
    /// Exemplars per category (the thesis used [`THESIS_EXEMPLARS`]).
    pub exemplars: usize,
    /// Replace an existing non-empty output folder.
    pub overwrite: bool,
}

/// Most extra poses drawn for one rare category before giving up
/// ([`OfficeError::TooFewExemplars`]).
pub const MAX_EXTRA_DRAWS: u64 = 2_000_000;

/// The ground truth of one generated set, in image order.
#[derive(Debug, Clone, PartialEq)]
pub struct OfficeTruth {
    /// Head pose of image `i`.
    pub poses: Vec<HeadPose>,
    /// What the centre ray of image `i` hits.
    pub targets: Vec<GazeTarget>,
    /// Whether the central 3x3 rays of image `i` all hit the same category.
    pub unambiguous: Vec<bool>,
    /// Chosen exemplars: (category, image indices, ascending), in [`Category::ALL`] order.
    pub exemplars: Vec<(Category, Vec<usize>)>,
    /// Images added beyond the `n` asked for, per category too rare among the first `n` to
    /// give it its exemplars (see [`office_truth`]); empty when none was needed.
    pub extra: Vec<(Category, usize)>,
}

impl OfficeTruth {
    /// The categories of the set: those of the scene's objects and of any label, in
    /// [`Category::ALL`] order.
    pub fn categories(&self, scene: &OfficeScene) -> Vec<Category> {
        let mut set: BTreeSet<Category> = scene.objects.iter().map(|o| o.category).collect();
        set.extend(self.targets.iter().map(|t| t.category));
        set.into_iter().collect()
    }

    /// True share of images whose centre ray hits each category (the
    /// `truth/probabilities.csv` values), in [`OfficeTruth::categories`] order.
    pub fn shares(&self, scene: &OfficeScene) -> Vec<(Category, f64)> {
        let n = self.targets.len().max(1) as f64;
        self.categories(scene)
            .into_iter()
            .map(|c| {
                (
                    c,
                    self.targets.iter().filter(|t| t.category == c).count() as f64 / n,
                )
            })
            .collect()
    }
}

/// Why generation failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OfficeError {
    /// The configuration is out of range.
    #[error("{0}")]
    Config(String),
    /// Too few images truly look at a category to pick its exemplars.
    #[error(
        "only {found} images look at `{category}` (centre ray) among the {n} asked for and the \
         extra poses drawn for it, fewer than the {wanted} exemplars asked for; to fix this, generate more images (larger -n), ask for fewer \
         exemplars (--exemplars), or give `{category}` more weight in the scene's pose_sampling"
    )]
    TooFewExemplars {
        /// The category.
        category: Category,
        /// Images whose centre ray hits it.
        found: usize,
        /// Exemplars asked for.
        wanted: usize,
        /// Images in the set.
        n: usize,
    },
    /// Writing the set failed.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Image file name of index `i` in a set of `n` (zero-padded, at least 5 digits).
pub fn image_name(i: usize, n: usize) -> String {
    let digits = (n.saturating_sub(1).max(1).ilog10() as usize + 1).max(5);
    format!("{i:0digits$}.png")
}

/// Samples the poses and computes the ground truth (centre-ray targets, 3x3 ambiguity,
/// exemplars) without rendering any image.
///
/// A category that fewer than `cfg.exemplars` of the `n` images look at gets extra images:
/// further poses are drawn from the same distribution (image streams `n`, `n + 1`, ..., so
/// the result is deterministic) and those whose centre ray hits the category are appended
/// until it has its exemplars ([`OfficeTruth::extra`] says how many; the set then holds more
/// than `n` images).
///
/// # Errors
/// [`OfficeError::Config`] for `n` out of range, [`OfficeError::TooFewExemplars`] when a
/// category is still short after [`MAX_EXTRA_DRAWS`] extra draws.
///
/// # Complexity
/// O(n * objects) time (10 rays per image), O(n) space.
pub fn office_truth(scene: &OfficeScene, cfg: &OfficeConfig) -> Result<OfficeTruth, OfficeError> {
    if cfg.n == 0 || cfg.n > MAX_IMAGES {
        return Err(OfficeError::Config(format!(
            "-n {} is out of range; to fix this, ask for 1..={MAX_IMAGES} images",
            cfg.n
        )));
    }
    let renderer = OfficeRenderer::new(scene);
    let poses = sample_poses(scene, cfg.n, cfg.seed);
    let (targets, unambiguous): (Vec<GazeTarget>, Vec<bool>) = poses
        .par_iter()
        .map(|&p| (renderer.gaze_target(p), renderer.gaze_unambiguous(p)))
        .unzip();
    let mut truth = OfficeTruth {
        poses,
        targets,
        unambiguous,
        exemplars: Vec::new(),
        extra: Vec::new(),
    };
    let mut next_stream = cfg.n as u64;
    for category in truth.categories(scene) {
        let mut found = truth
            .targets
            .iter()
            .filter(|t| t.category == category)
            .count();
        if found >= cfg.exemplars {
            continue;
        }
        let (start, mut added) = (next_stream, 0);
        const BATCH: u64 = 4096;
        while found < cfg.exemplars && next_stream - start < MAX_EXTRA_DRAWS {
            let batch: Vec<(HeadPose, GazeTarget)> = (next_stream..next_stream + BATCH)
                .into_par_iter()
                .map(|i| {
                    let p = super::sampling::sample_pose(scene, cfg.seed, i);
                    (p, renderer.gaze_target(p))
                })
                .collect();
            for (p, t) in batch {
                next_stream += 1;
                if t.category == category && found < cfg.exemplars {
                    truth.unambiguous.push(renderer.gaze_unambiguous(p));
                    truth.poses.push(p);
                    truth.targets.push(t);
                    found += 1;
                    added += 1;
                }
            }
        }
        if found < cfg.exemplars || truth.poses.len() > MAX_IMAGES {
            return Err(OfficeError::TooFewExemplars {
                category,
                found,
                wanted: cfg.exemplars,
                n: cfg.n,
            });
        }
        truth.extra.push((category, added));
    }
    let n = truth.poses.len();
    for (k, category) in truth.categories(scene).into_iter().enumerate() {
        let hits = |strict: bool| -> Vec<usize> {
            (0..n)
                .filter(|&i| {
                    truth.targets[i].category == category && truth.unambiguous[i] == strict
                })
                .collect()
        };
        let (strict, loose) = (hits(true), hits(false));
        let found = strict.len() + loose.len();
        if found < cfg.exemplars {
            return Err(OfficeError::TooFewExemplars {
                category,
                found,
                wanted: cfg.exemplars,
                n: cfg.n,
            });
        }
        // Own stream per category, far from the per-image pose streams.
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        rng.set_stream(u64::MAX - k as u64);
        let mut chosen: Vec<usize> = if strict.len() >= cfg.exemplars {
            rand::seq::index::sample(&mut rng, strict.len(), cfg.exemplars)
                .into_iter()
                .map(|j| strict[j])
                .collect()
        } else {
            let extra =
                rand::seq::index::sample(&mut rng, loose.len(), cfg.exemplars - strict.len());
            strict
                .iter()
                .copied()
                .chain(extra.into_iter().map(|j| loose[j]))
                .collect()
        };
        chosen.sort_unstable();
        truth.exemplars.push((category, chosen));
    }
    Ok(truth)
}

/// Generates the office image set into `out`: `images/gaze/`, `images/head/`, `poses.csv`,
/// `exemplars.ron`, `background/head.png`, `world.ron` (the scene text) and `truth/labels.csv`,
/// `truth/probabilities.csv`. `scene_text` is the scene file the `scene` was parsed from.
/// Output is byte-identical for the same inputs whatever the number of threads.
///
/// # Returns
/// The final folder and the ground truth.
///
/// # Errors
/// See [`office_truth`]; [`OfficeError::Write`] for file-system failures or an existing
/// `out` without `cfg.overwrite`. Nothing is left at `out` on error.
///
/// # Complexity
/// O(n * (w * h * ss^2) * objects) time, parallel over images; O(n) memory besides one image
/// per thread.
pub fn generate_office(
    scene: &OfficeScene,
    scene_text: &str,
    cfg: &OfficeConfig,
    out: &Path,
) -> Result<(PathBuf, OfficeTruth), OfficeError> {
    let truth = office_truth(scene, cfg)?;
    let writer = ImageSetWriter::create(out, &VIEWS, cfg.overwrite)?;
    let renderer = OfficeRenderer::new(scene);
    let n = truth.poses.len();
    truth
        .poses
        .par_iter()
        .enumerate()
        .try_for_each(|(i, &pose)| {
            let name = image_name(i, n);
            writer.write_image("gaze", &name, &renderer.render_gaze(pose))?;
            writer.write_image("head", &name, &renderer.render_head(pose))
        })?;
    writer.write_background("head", &renderer.head_background())?;

    let mut poses = String::from("image,yaw_deg,pitch_deg\n");
    let mut labels = String::from("image,category,object\n");
    for (i, (p, t)) in truth.poses.iter().zip(&truth.targets).enumerate() {
        let name = image_name(i, n);
        let _ = writeln!(poses, "{name},{:.4},{:.4}", p.yaw_deg, p.pitch_deg);
        let object = t
            .object
            .map_or("(none)", |o| scene.objects[o].name.as_str());
        let _ = writeln!(labels, "{name},{},{object}", t.category);
    }
    let mut probabilities = String::from("category,share\n");
    for (c, share) in truth.shares(scene) {
        let _ = writeln!(probabilities, "{c},{share:.6}");
    }
    let mut exemplars = String::from("{\n");
    for (c, idx) in &truth.exemplars {
        let names: Vec<String> = idx
            .iter()
            .map(|&i| format!("\"{}\"", image_name(i, n)))
            .collect();
        let _ = writeln!(exemplars, "    \"{c}\": [{}],", names.join(", "));
    }
    exemplars.push_str("}\n");

    writer.write_text("poses.csv", &poses)?;
    writer.write_text("exemplars.ron", &exemplars)?;
    writer.write_text("world.ron", scene_text)?;
    writer.write_text("truth/labels.csv", &labels)?;
    writer.write_text("truth/probabilities.csv", &probabilities)?;
    let path = writer.finish()?;
    Ok((path, truth))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::office::DEFAULT_SCENE_RON;

    #[test]
    fn a_rare_category_gets_extra_poses_until_it_has_its_exemplars() {
        // A UTF-8 byte-order mark before the scene's `(` is accepted.
        let text = format!("\u{feff}{DEFAULT_SCENE_RON}");
        let scene = OfficeScene::from_ron(&text, "scene.ron").unwrap();
        let cfg = OfficeConfig {
            n: 3000,
            seed: 0,
            exemplars: THESIS_EXEMPLARS,
            overwrite: false,
        };
        let truth = office_truth(&scene, &cfg).unwrap();
        assert!(
            !truth.extra.is_empty(),
            "the bundled scene has a rare category at n = 3000"
        );
        let added: usize = truth.extra.iter().map(|e| e.1).sum();
        assert_eq!(truth.poses.len(), 3000 + added);
        assert_eq!(truth.targets.len(), truth.poses.len());
        assert_eq!(truth.unambiguous.len(), truth.poses.len());
        for (c, idx) in &truth.exemplars {
            assert_eq!(idx.len(), THESIS_EXEMPLARS, "{c:?}");
            assert!(idx.iter().all(|&i| truth.targets[i].category == *c));
        }
        // Each extra image looks at its category, and the first 3000 are the plain draw.
        let renderer = OfficeRenderer::new(&scene);
        let mut at = 3000;
        for &(c, k) in &truth.extra {
            for i in at..at + k {
                assert_eq!(truth.targets[i].category, c);
                assert_eq!(renderer.gaze_target(truth.poses[i]).category, c);
            }
            at += k;
        }
        let plain = super::super::sampling::sample_poses(&scene, 3000, 0);
        assert_eq!(&truth.poses[..3000], &plain[..]);
        // Deterministic.
        assert_eq!(office_truth(&scene, &cfg).unwrap(), truth);
    }
}
