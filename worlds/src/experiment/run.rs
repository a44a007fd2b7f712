//! `roadmap experiment local-planners` on a generated set: options, their validation, and the
//! run that wires [`evaluate`] to the set's ground truth.

use std::path::PathBuf;
use std::time::Instant;

use visual_roadmap::graph::NodeId;
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::repr::MetricSpec;

use super::metrics::all_columns;
use super::{EvalConfig, ExperimentError, KnnOn, Report, evaluate, load_inputs};
use crate::robots::{CheckMode, TruthSet};

/// Options of [`run_local_planners`] (the command line's `roadmap experiment local-planners`).
#[derive(Debug, Clone, PartialEq)]
pub struct LocalPlannersOptions {
    /// The arm image set (from `roadmap generate robot`; needs world.ron for the gold
    /// standard).
    pub set: PathBuf,
    /// Obstacle scene `scenes/<scene>/`; `None` = the set's own `obstacle_scene/`.
    pub scene: Option<String>,
    /// Neighbours per node (thesis: 10).
    pub k: usize,
    /// Set sizes for the sweep; empty = 1000, 2000, 5000, 10000, 20000 cut at the set's size.
    pub sizes: Vec<usize>,
    /// Metric columns; empty = all five ([`all_columns`] with `rp_dims` and `seed`).
    pub metrics: Vec<MetricSpec>,
    /// Random-projection dimensions of the default RP column (thesis: 2000).
    pub rp_dims: usize,
    /// Seed of the default RP column.
    pub seed: u64,
    /// Half-width in pixels of the segments ITP and JNST draw.
    pub segment_radius: f32,
    /// Where the k-NN graph is built.
    pub knn_on: KnnOn,
    /// Collision test of the gold standard.
    pub gold: CheckMode,
    /// Obstacle foreground threshold.
    pub obstacle_threshold: u8,
    /// Also write the report as JSON here.
    pub json: Option<PathBuf>,
}

impl LocalPlannersOptions {
    /// The validated [`EvalConfig`] for a set of `n` images.
    ///
    /// # Errors
    /// [`ExperimentError`] naming the option out of range.
    pub fn config(&self, n: usize) -> Result<EvalConfig, ExperimentError> {
        if self.k == 0 {
            return Err(ExperimentError::ZeroK);
        }
        if !(self.segment_radius.is_finite() && self.segment_radius >= 0.0) {
            return Err(ExperimentError::BadSegmentRadius(self.segment_radius));
        }
        if self.rp_dims == 0 {
            return Err(ExperimentError::ZeroRpDims);
        }
        let mut sizes = if self.sizes.is_empty() {
            let mut s: Vec<usize> = [1000, 2000, 5000, 10000, 20000]
                .into_iter()
                .filter(|&s| s < n)
                .collect();
            s.push(n.min(20000));
            s
        } else {
            self.sizes.clone()
        };
        sizes.sort_unstable();
        sizes.dedup();
        if let Some(&big) = sizes.last()
            && big > n
        {
            return Err(ExperimentError::SizesAboveSet {
                size: big,
                images: n,
            });
        }
        if sizes.first().is_some_and(|&s| s <= self.k) {
            return Err(ExperimentError::SizeNotAboveK { k: self.k });
        }
        let metrics = if self.metrics.is_empty() {
            all_columns(self.rp_dims, self.seed)
        } else {
            self.metrics.clone()
        };
        Ok(EvalConfig {
            k: self.k,
            metrics,
            sizes,
            segment_radius_px: self.segment_radius,
            knn_on: self.knn_on,
        })
    }
}

/// Runs `roadmap experiment local-planners`: loads the set, evaluates, returns the report
/// (also written as JSON when asked). Progress lines go to `log` (stderr in the CLI).
///
/// # Errors
/// [`ExperimentError`] from the options, the set, its ground truth or the output file.
pub fn run_local_planners(
    args: &LocalPlannersOptions,
    log: &(dyn Fn(&str) + Sync),
) -> Result<Report, ExperimentError> {
    let t0 = Instant::now();
    let set = ImageSet::open(&args.set)?;
    let truth = TruthSet::open(&args.set)?;
    let scene = truth.scene(args.scene.as_deref())?;
    let cfg = args.config(set.len())?;
    let n = *cfg.sizes.last().expect("config has sizes");
    log(&format!(
        "loading {} of {} images of {} ...",
        n,
        set.len(),
        args.set.display()
    ));
    let need_pixels = cfg
        .metrics
        .iter()
        .any(|m| matches!(m, MetricSpec::Pixels(_) | MetricSpec::Projection { .. }));
    let inputs = load_inputs(
        &set,
        args.scene.as_deref(),
        n,
        need_pixels,
        args.obstacle_threshold,
    )?;
    let load_secs = t0.elapsed().as_secs_f64();
    let poses: Vec<Vec<f64>> = set.names()[..n]
        .iter()
        .map(|name| truth.pose(name).map(<[f64]>::to_vec))
        .collect::<Result<_, _>>()?;
    let mode = args.gold;
    let gold = |u: NodeId, v: NodeId| {
        truth
            .edge_check(&poses[u as usize], &poses[v as usize], scene, mode)
            .safe()
    };
    let mut report = evaluate(&inputs, &cfg, &gold, log)?;
    report
        .timings
        .insert(0, ("load images, masks, features".to_string(), load_secs));
    report
        .timings
        .push(("total".to_string(), t0.elapsed().as_secs_f64()));
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report).expect("report serialises");
        visual_roadmap::io::write_atomic(path, text.as_bytes()).map_err(|source| {
            ExperimentError::Write {
                path: path.clone(),
                source,
            }
        })?;
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> LocalPlannersOptions {
        LocalPlannersOptions {
            set: PathBuf::from("set"),
            scene: None,
            k: 10,
            sizes: Vec::new(),
            metrics: Vec::new(),
            rp_dims: 2000,
            seed: 0,
            segment_radius: 1.5,
            knn_on: KnnOn::All,
            gold: CheckMode::Image,
            obstacle_threshold: 24,
            json: None,
        }
    }

    #[test]
    fn default_sizes_are_the_thesis_steps_cut_at_the_set() {
        let cfg = options().config(3000).unwrap();
        assert_eq!(cfg.sizes, [1000, 2000, 3000]);
        assert_eq!(cfg.metrics, all_columns(2000, 0));
        assert_eq!(
            options().config(50_000).unwrap().sizes,
            [1000, 2000, 5000, 10000, 20000]
        );
    }

    #[test]
    fn out_of_range_options_are_typed_errors() {
        let with = |f: fn(&mut LocalPlannersOptions)| {
            let mut o = options();
            f(&mut o);
            o.config(3000).unwrap_err()
        };
        assert!(matches!(with(|o| o.k = 0), ExperimentError::ZeroK));
        assert!(matches!(
            with(|o| o.rp_dims = 0),
            ExperimentError::ZeroRpDims
        ));
        assert!(matches!(
            with(|o| o.segment_radius = f32::NAN),
            ExperimentError::BadSegmentRadius(r) if r.is_nan()
        ));
        assert!(matches!(
            with(|o| o.sizes = vec![500, 4000]),
            ExperimentError::SizesAboveSet {
                size: 4000,
                images: 3000
            }
        ));
        assert!(matches!(
            with(|o| o.sizes = vec![10, 100]),
            ExperimentError::SizeNotAboveK { k: 10 }
        ));
    }
}
