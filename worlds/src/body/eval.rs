//! Measurements of the body schema against the truth: self-contact found from images
//! (false-free and removed-free rates) and reaching to hand images of new poses (share of
//! reaches ending within one hand width, paths through the body or an obstacle at 1 degree).

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::render::{BodyRenderer, BodyView};
use super::truth::{BodySet, BodyTruth};
use super::world::JOINT_LIMITS;
use visual_roadmap::bake::{
    BakeOptions, BuilderChoice, MaskChoice, NoProgress, WeightChoice, bake,
};
use visual_roadmap::collision::{BodyModel, CollisionError, SelfContactOptions};
use visual_roadmap::graph::NodeId;
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::planning::Endpoint;
use visual_roadmap::reach::{BodySchema, ReachError, ReachOptions};
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::Roadmap;

/// Errors of the measurements.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The set's truth.
    #[error(transparent)]
    Body(#[from] super::BodyError),
    /// The image set.
    #[error(transparent)]
    ImageSet(#[from] visual_roadmap::imageset::ImageSetError),
    /// Masks.
    #[error(transparent)]
    Collision(#[from] CollisionError),
    /// Reaching (building the schema).
    #[error(transparent)]
    Reach(Box<ReachError>),
    /// Baking.
    #[error(transparent)]
    Bake(Box<visual_roadmap::bake::BakeError>),
    /// The set lacks what the measurement needs.
    #[error("{0}")]
    Set(String),
}

impl From<ReachError> for EvalError {
    fn from(e: ReachError) -> Self {
        EvalError::Reach(Box::new(e))
    }
}

impl From<visual_roadmap::bake::BakeError> for EvalError {
    fn from(e: visual_roadmap::bake::BakeError) -> Self {
        EvalError::Bake(Box::new(e))
    }
}

/// Self-contact found from the images against the truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SelfContactFigures {
    /// Poses.
    pub poses: usize,
    /// Poses in self-contact by the truth.
    pub truth_contact: usize,
    /// Poses found in self-contact from the images.
    pub found_contact: usize,
    /// Truly in contact but found free.
    pub false_free: usize,
    /// Truly free but found in contact (removed).
    pub removed_free: usize,
    /// `false_free / truth_contact`.
    pub false_free_rate: f64,
    /// `removed_free / (poses - truth_contact)`.
    pub removed_free_rate: f64,
    /// Truly free poses whose hand touches the body (the boundary), and of them the ones kept.
    pub touching: usize,
    /// Touching poses found free (kept on the boundary).
    pub touching_kept: usize,
    /// Pixels of the static foreground found, and of the exact body mask.
    pub static_pixels: u64,
    /// Pixels of the exact body (rendered) mask.
    pub body_pixels: u64,
    /// Pixels in one of the two but not both.
    pub static_body_disagreement: u64,
}

/// Learns the body from the `arm` view of the set at `dir` and compares each pose's verdict
/// with the truth.
///
/// # Errors
/// Unreadable set, no `background/arm.png`.
pub fn measure_self_contact(
    dir: &Path,
    options: SelfContactOptions,
) -> Result<SelfContactFigures, EvalError> {
    let body = BodySet::open(dir)?;
    let set = ImageSet::open(dir)?;
    let arm = set
        .view_index("arm")
        .ok_or_else(|| EvalError::Set(format!("{} has no `arm` view", dir.display())))?;
    let bg = set
        .load_background(arm)?
        .ok_or_else(|| EvalError::Set(format!("{} has no background/arm.png", dir.display())))?;
    let model =
        BodyModel::learn::<EvalError>(&bg, set.len(), |i| Ok(set.load_image(arm, i)?), options)?;
    let renderer = BodyRenderer::new(body.world());
    let exact = visual_roadmap::collision::RleMask::from_bits(
        bg.width(),
        bg.height(),
        renderer.body_mask(),
    );
    let found: Vec<bool> = {
        use rayon::prelude::*;
        (0..set.len())
            .into_par_iter()
            .map(|i| -> Result<bool, EvalError> {
                let c = model.contact(&set.load_image(arm, i)?)?;
                Ok(model.is_contact(&c))
            })
            .collect::<Result<_, _>>()?
    };
    let names = set.names();
    let (mut tc, mut fc, mut ff, mut rf, mut touching, mut kept) = (0, 0, 0, 0, 0, 0);
    for (i, f) in found.iter().enumerate() {
        let q = body.pose(&names[i])?;
        let t = body.truth().self_contact(q);
        tc += t as usize;
        fc += *f as usize;
        ff += (t && !f) as usize;
        rf += (!t && *f) as usize;
        if body
            .truth()
            .touching(q, super::generate::TOUCH_EPS)
            .is_some()
        {
            touching += 1;
            kept += !f as usize;
        }
    }
    let n = set.len();
    Ok(SelfContactFigures {
        poses: n,
        truth_contact: tc,
        found_contact: fc,
        false_free: ff,
        removed_free: rf,
        false_free_rate: ff as f64 / tc.max(1) as f64,
        removed_free_rate: rf as f64 / (n - tc).max(1) as f64,
        touching,
        touching_kept: kept,
        static_pixels: model.static_mask().count(),
        body_pixels: exact.count(),
        static_body_disagreement: model.static_mask().symmetric_difference(&exact).count(),
    })
}

/// Bakes a body set's roadmap as the measurements use it: k-NN on the `view` images
/// (grayscale, downscaled `downscale` times), joint-space motion weights, no masks (the
/// body schema makes its own arm masks). The roadmap is saved as `out_dir/body.roadmap.ron`
/// and read back from there.
///
/// # Errors
/// Bake errors.
pub fn bake_body(
    dir: &Path,
    view: &str,
    k: usize,
    downscale: u32,
    out_dir: &Path,
) -> Result<Roadmap, EvalError> {
    let metric = MetricSpec::Pixels(PixelSpec {
        views: vec![view.to_string()],
        grayscale: true,
        downscale,
    });
    bake_body_metric(dir, metric, k, out_dir)
}

/// [`bake_body`] with any metric (the manifolds of the swatting table: the pose metric, the
/// hand or arm pixels, the joint sum of terms).
///
/// # Errors
/// Bake errors.
pub fn bake_body_metric(
    dir: &Path,
    metric: MetricSpec,
    k: usize,
    out_dir: &Path,
) -> Result<Roadmap, EvalError> {
    let set = ImageSet::open(dir)?;
    let opts = BakeOptions {
        k,
        metric,
        builder: BuilderChoice::Exact,
        allow_disconnected: true,
        labels: None,
        masks: MaskChoice::Off,
        mask_threshold: visual_roadmap::collision::DEFAULT_THRESHOLD,
        edges: visual_roadmap::knn::EdgeOptions::recommended(),
        weights: WeightChoice::Auto,
    };
    let roadmap = bake(&set, &opts, out_dir, &NoProgress)?.0;
    // Saved and read back, so that its image-set path resolves from where it lies.
    let path = out_dir.join("body.roadmap.ron");
    let io = |e: visual_roadmap::roadmap::RoadmapFileError| {
        EvalError::Set(format!("saving the baked roadmap: {e}"))
    };
    std::fs::create_dir_all(out_dir)
        .map_err(|e| EvalError::Set(format!("cannot create {}: {e}", out_dir.display())))?;
    roadmap.save(&path).map_err(io)?;
    Roadmap::load(&path).map_err(io)
}

/// Reaching measured against the truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReachFigures {
    /// Targets tried.
    pub targets: usize,
    /// Reaches found.
    pub found: usize,
    /// Reaches whose end pose puts the hand within one hand width of the target's.
    pub within_hand_width: usize,
    /// Paths with a node or an edge in contact with the body or the obstacle (truth at 1
    /// degree).
    pub bad_paths: usize,
    /// Edges of all paths, and of them the colliding ones.
    pub edges: usize,
    /// Colliding edges (truth at 1 degree).
    pub bad_edges: usize,
    /// Median distance from the end hand to the target hand, in hand widths.
    pub median_error_hand_widths: f64,
    /// The hand width, workspace units.
    pub hand_width: f64,
    /// Mean reach query time, milliseconds (target distances, search, edge checks).
    pub mean_query_ms: f64,
    /// Mean, over the reaches found, of the hand's path length in the workspace: the sum of
    /// the distances between the hand positions (truth) of consecutive path nodes, from the
    /// start to the end. Workspace units.
    pub mean_hand_path: f64,
    /// Mean, over the reaches found, of the straight distance from the start's hand to the
    /// end's hand (the shortest the hand path could be).
    pub mean_hand_straight: f64,
    /// Mean, over the reaches found, of the hand path's total turning: the sum of the angles
    /// between consecutive displacement steps of the hand, in degrees (0 for a straight
    /// path; "swatting" turns a lot).
    pub mean_turning_deg: f64,
    /// Mean, over the reaches found with at least one turn, of the turning per step: the
    /// total turning divided by the number of turns, degrees (a smooth path turns little at
    /// each node).
    pub mean_turning_per_step_deg: f64,
    /// Mean, over the reaches found, of the turning of the hand's trajectory at the hand's
    /// scale ([`turning_at_scale`]: the trajectory the agent follows, joints interpolated
    /// between the path's poses, resampled every half hand width), degrees.
    pub mean_turning_hand_scale_deg: f64,
    /// Mean, over the reaches found that move the hand, of that turning per hand width the
    /// hand travels, degrees.
    pub mean_turning_per_hand_width_deg: f64,
    /// Mean path nodes over the reaches found.
    pub mean_nodes: f64,
    /// Why reaches failed (first few).
    pub failures: Vec<String>,
    /// The paths through the body or an obstacle (truth, 1 degree), first few: the reach,
    /// its first colliding edge, where on it the truth finds the collision, and what the
    /// images showed at its ends.
    pub bad_path_records: Vec<String>,
}

/// Reaches to `targets` hand (or arm) images of random poses not in the roadmap whose own
/// pose is free (of the body and of `scene`), each from a random free node, and checks every
/// path with the truth.
///
/// # Errors
/// Building the schema or reading the set.
pub fn measure_reach(
    roadmap: &Roadmap,
    scene: Option<&str>,
    view: &str,
    targets: usize,
    seed: u64,
    options: ReachOptions,
) -> Result<ReachFigures, EvalError> {
    let dir = roadmap.image_set_path();
    let body = BodySet::open(&dir)?;
    let truth = body.truth();
    let schema = BodySchema::open(roadmap, options)?;
    let v = schema.view(view)?;
    let scene_idx = scene.map(|s| body.scene(s)).transpose()?;
    let rs = match scene {
        None => schema.scene(None)?,
        Some(s) => schema.scene_in(&dir.join("scenes").join(s))?,
    };
    let renderer = BodyRenderer::new(body.world());
    let hw = body.world().hand_width();
    let bview = if view == "hand" {
        BodyView::Hand
    } else {
        BodyView::Arm
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let free_nodes: Vec<NodeId> = (0..roadmap.len() as NodeId)
        .filter(|&u| rs.free.is_free(u) && !truth.collides(roadmap.pose(u), scene_idx))
        .collect();
    if free_nodes.is_empty() {
        return Err(EvalError::Set("no free node to start from".into()));
    }
    let mut fig = ReachFigures {
        targets: 0,
        found: 0,
        within_hand_width: 0,
        bad_paths: 0,
        edges: 0,
        bad_edges: 0,
        median_error_hand_widths: f64::NAN,
        hand_width: hw,
        mean_query_ms: 0.0,
        mean_hand_path: 0.0,
        mean_hand_straight: 0.0,
        mean_turning_deg: 0.0,
        mean_turning_per_step_deg: 0.0,
        mean_turning_hand_scale_deg: 0.0,
        mean_turning_per_hand_width_deg: 0.0,
        mean_nodes: 0.0,
        failures: Vec::new(),
        bad_path_records: Vec::new(),
    };
    let mut moved = 0usize;
    let mut errors = Vec::new();
    let mut total_ms = 0.0;
    let mut turned = 0usize;
    let mut k = 0u64;
    while fig.targets < targets {
        k += 1;
        let q: Vec<f64> = JOINT_LIMITS
            .iter()
            .map(|&(lo, hi)| rng.random_range(lo..hi))
            .collect();
        if truth.collides(&q, scene_idx) {
            continue;
        }
        fig.targets += 1;
        let (img, _) = renderer.render(&q, bview, (1u64 << 40) + k);
        let start = free_nodes[rng.random_range(0..free_nodes.len())];
        let t = std::time::Instant::now();
        let r = schema.reach(&rs, &Endpoint::Node(start), &img, v);
        total_ms += t.elapsed().as_secs_f64() * 1e3;
        let r = match r {
            Ok(r) => r,
            Err(e) => {
                if fig.failures.len() < 5 {
                    fig.failures.push(e.to_string());
                }
                continue;
            }
        };
        fig.found += 1;
        let hands: Vec<[f64; 2]> = r
            .path
            .iter()
            .map(|&u| truth.hand_position(roadmap.pose(u)))
            .collect();
        let shape = hand_path_shape(&hands);
        fig.mean_hand_path += shape.length;
        fig.mean_hand_straight += shape.straight;
        fig.mean_turning_deg += shape.turning_deg;
        if shape.turns > 0 {
            fig.mean_turning_per_step_deg += shape.turning_deg / shape.turns as f64;
            turned += 1;
        }
        let trajectory = hand_trajectory(truth, r.path.iter().map(|&u| roadmap.pose(u)));
        let scaled = turning_at_scale(&trajectory, hw / 2.0);
        fig.mean_turning_hand_scale_deg += scaled;
        let travelled = hand_path_shape(&trajectory).length;
        if travelled > 1e-9 {
            fig.mean_turning_per_hand_width_deg += scaled * hw / travelled;
            moved += 1;
        }
        fig.mean_nodes += r.path.len() as f64;
        let (a, b) = (truth.hand_position(&r.end_pose), truth.hand_position(&q));
        let err = (a[0] - b[0]).hypot(a[1] - b[1]);
        errors.push(err / hw);
        fig.within_hand_width += (err <= hw) as usize;
        let bad_node = r
            .path
            .iter()
            .find(|&&u| truth.collides(roadmap.pose(u), scene_idx));
        let mut bad = bad_node.is_some();
        let mut first_bad_edge = None;
        for w in r.path.windows(2) {
            fig.edges += 1;
            if let Some(at) =
                truth.edge_first_collision(roadmap.pose(w[0]), roadmap.pose(w[1]), scene_idx)
            {
                fig.bad_edges += 1;
                bad = true;
                first_bad_edge.get_or_insert((w[0], w[1], at));
            }
        }
        if bad && fig.bad_path_records.len() < 5 {
            let pose = |u: NodeId| {
                let p = roadmap.pose(u);
                format!(
                    "{} ({:.1}, {:.1}, {:.1})",
                    roadmap.name(u),
                    p[0],
                    p[1],
                    p[2]
                )
            };
            let mut rec = format!(
                "target {k}: path of {} nodes from {} to {}",
                r.path.len(),
                pose(start),
                pose(*r.path.last().expect("a path"))
            );
            if let Some(&u) = bad_node {
                rec += &format!("; node {} collides (truth)", pose(u));
            }
            if let Some((a, b, at)) = first_bad_edge {
                let steps = BodyTruth::interpolate(roadmap.pose(a), roadmap.pose(b));
                let q = &steps[at];
                let what = if truth.self_contact(q) {
                    "the body"
                } else {
                    "the obstacle"
                };
                rec += &format!(
                    "; edge {} -- {} meets {what} at step {at} of {} ({:.1}, {:.1}, {:.1}), {} steps in contact; body pixels changed in the images at its ends: {} / {}",
                    pose(a),
                    pose(b),
                    steps.len() - 1,
                    q[0],
                    q[1],
                    q[2],
                    steps
                        .iter()
                        .filter(|q| truth.collides(q, scene_idx))
                        .count(),
                    schema.changed_pixels()[a as usize],
                    schema.changed_pixels()[b as usize]
                );
            }
            fig.bad_path_records.push(rec);
        }
        fig.bad_paths += bad as usize;
    }
    errors.sort_by(f64::total_cmp);
    if !errors.is_empty() {
        fig.median_error_hand_widths = errors[errors.len() / 2];
    }
    fig.mean_query_ms = total_ms / fig.targets.max(1) as f64;
    let found = fig.found.max(1) as f64;
    fig.mean_hand_path /= found;
    fig.mean_hand_straight /= found;
    fig.mean_turning_deg /= found;
    fig.mean_turning_per_step_deg /= turned.max(1) as f64;
    fig.mean_turning_hand_scale_deg /= found;
    fig.mean_turning_per_hand_width_deg /= moved.max(1) as f64;
    fig.mean_nodes /= found;
    Ok(fig)
}

/// The hand's trajectory through `poses` as the agent follows it (thesis ch. 5, "Swatting":
/// "trajectories followed by the agent in the workspace"): the joints move linearly between
/// consecutive poses ([`BodyTruth::interpolate`], 1 degree steps), and the hand's position
/// (truth) at every step, from the first pose to the last.
pub fn hand_trajectory<'a>(
    truth: &BodyTruth,
    poses: impl IntoIterator<Item = &'a [f64]>,
) -> Vec<[f64; 2]> {
    let poses: Vec<&[f64]> = poses.into_iter().collect();
    let mut out = Vec::new();
    if let Some(first) = poses.first() {
        out.push(truth.hand_position(first));
    }
    for w in poses.windows(2) {
        for q in BodyTruth::interpolate(w[0], w[1]).iter().skip(1) {
            out.push(truth.hand_position(q));
        }
    }
    out
}

/// The total turning (degrees) of the path through `points` seen at the scale `step`: the
/// path is resampled every `step` of its arc length (the first point, then one point each
/// `step` along it, then the last), and the angles between consecutive chords are summed
/// ([`hand_path_shape`]). Wiggles much smaller than `step` hardly count; turns at that
/// scale or larger count in full, however finely the path is sampled. A `step` of 0 or
/// less gives the turning of the points as they are.
pub fn turning_at_scale(points: &[[f64; 2]], step: f64) -> f64 {
    if step <= 0.0 || points.len() < 3 {
        return hand_path_shape(points).turning_deg;
    }
    let mut out = vec![points[0]];
    // Arc length still to go to the next sample.
    let mut to_go = step;
    for w in points.windows(2) {
        let d = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
        let l = d[0].hypot(d[1]);
        let mut at = 0.0;
        while l - at >= to_go {
            at += to_go;
            let t = at / l;
            out.push([w[0][0] + t * d[0], w[0][1] + t * d[1]]);
            to_go = step;
        }
        to_go -= l - at;
    }
    let last = *points.last().expect("at least 3 points");
    if out.last() != Some(&last) {
        out.push(last);
    }
    hand_path_shape(&out).turning_deg
}

/// Length, straight distance and total turning of a hand path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandPathShape {
    /// Sum of the step lengths.
    pub length: f64,
    /// Distance from the first point to the last.
    pub straight: f64,
    /// Sum of the angles between consecutive non-zero steps, degrees.
    pub turning_deg: f64,
    /// Angles summed (consecutive non-zero step pairs).
    pub turns: usize,
}

/// The shape of the hand path through `points` (workspace positions, in order): steps
/// shorter than 1e-9 are skipped for the turning.
pub fn hand_path_shape(points: &[[f64; 2]]) -> HandPathShape {
    let mut length = 0.0;
    let mut turning = 0.0;
    let mut turns = 0;
    let mut prev: Option<[f64; 2]> = None;
    for w in points.windows(2) {
        let d = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
        let l = d[0].hypot(d[1]);
        length += l;
        if l < 1e-9 {
            continue;
        }
        if let Some(p) = prev {
            let cross = p[0] * d[1] - p[1] * d[0];
            let dot = p[0] * d[0] + p[1] * d[1];
            turning += cross.abs().atan2(dot).to_degrees();
            turns += 1;
        }
        prev = Some(d);
    }
    let straight = match (points.first(), points.last()) {
        (Some(a), Some(b)) => (b[0] - a[0]).hypot(b[1] - a[1]),
        _ => 0.0,
    };
    HandPathShape {
        length,
        straight,
        turning_deg: turning,
        turns,
    }
}

/// Boundary poses found from the images ([`visual_roadmap::reach::boundary_poses`]) against
/// the truth's touching poses and the mark each touches.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MarkFigures {
    /// Poses.
    pub poses: usize,
    /// Marks found on the body, top to bottom, each named by the truth mark nearest its
    /// centroid.
    pub marks: Vec<String>,
    /// Their centroids, pixels.
    pub mark_centroids: Vec<[f64; 2]>,
    /// Poses touching the body by the truth (free, hand within about a pixel).
    pub truth_touching: usize,
    /// Poses found touching from the images.
    pub found_touching: usize,
    /// Found touching and touching by the truth.
    pub both: usize,
    /// Of `both`, labelled with the mark the truth names.
    pub labelled_right: usize,
    /// Found touching, but in self-contact by the truth.
    pub found_in_contact: usize,
    /// Per truth mark name: truth touching, found with that label.
    pub per_mark: Vec<(String, usize, usize)>,
}

/// Finds the boundary poses of the set at `dir` from its images and compares them with the
/// truth.
///
/// # Errors
/// Unreadable set, missing views or backgrounds.
pub fn measure_marks(
    dir: &Path,
    options: SelfContactOptions,
    radius_px: u32,
) -> Result<MarkFigures, EvalError> {
    let body = BodySet::open(dir)?;
    let set = ImageSet::open(dir)?;
    let found = visual_roadmap::reach::boundary_poses(&set, options, radius_px)?;
    let renderer = BodyRenderer::new(body.world());
    let w = body.world();
    let mouth = match w.mouth {
        crate::robots::geom2::Shape2::Box { center, .. } => center,
        crate::robots::geom2::Shape2::Capsule { a, .. } => a,
    };
    let truth_marks = [
        (super::Mark::Mouth, renderer.world_to_pixel(mouth)),
        (super::Mark::Nose, renderer.world_to_pixel(w.nose.0)),
    ];
    let named: Vec<super::Mark> = found
        .marks
        .iter()
        .map(|m| {
            let d = |p: [f64; 2]| (p[0] - m.centroid[0]).hypot(p[1] - m.centroid[1]);
            truth_marks
                .iter()
                .min_by(|a, b| d(a.1).total_cmp(&d(b.1)))
                .expect("two truth marks")
                .0
        })
        .collect();
    let names = set.names();
    let mut fig = MarkFigures {
        poses: set.len(),
        marks: named.iter().map(|m| m.name().to_string()).collect(),
        mark_centroids: found.marks.iter().map(|m| m.centroid).collect(),
        truth_touching: 0,
        found_touching: 0,
        both: 0,
        labelled_right: 0,
        found_in_contact: 0,
        per_mark: truth_marks
            .iter()
            .map(|(m, _)| (m.name().to_string(), 0, 0))
            .collect(),
    };
    for (i, t) in found.touched.iter().enumerate() {
        let q = body.pose(&names[i])?;
        let truth = body.truth().touching(q, super::generate::TOUCH_EPS);
        let label = t.map(|m| named[m]);
        fig.truth_touching += truth.is_some() as usize;
        fig.found_touching += label.is_some() as usize;
        if label.is_some() && body.truth().self_contact(q) {
            fig.found_in_contact += 1;
        }
        if let (Some(a), Some(b)) = (truth, label) {
            fig.both += 1;
            fig.labelled_right += (a == b) as usize;
        }
        for (k, (m, _)) in truth_marks.iter().enumerate() {
            fig.per_mark[k].1 += (truth == Some(*m)) as usize;
            fig.per_mark[k].2 += (label == Some(*m)) as usize;
        }
    }
    Ok(fig)
}
