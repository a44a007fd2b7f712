//! `roadmap experiment body-schema` (thesis ch. 5): the two experiments of the chapter, each
//! generated from a seed and measured against the truth.
//!
//! - **Swatting** ("Swatting getting better with experience"): for 100, 1,000 and 10,000
//!   observed poses and each manifold (the actuator angles, the hand images, the full-arm
//!   images, and the joint manifold `1*pixels[arm] + 1*pixels[hand] + 1*pose`), reaches to
//!   hand images of new free poses: the share within one hand width, and the hand's path in
//!   the workspace (its length against the straight distance, and its total turning).
//! - **Growing body** ("Growing Body"): the roadmap's graph learned at age 1 used with the
//!   images of ages 1, 2 and 3 (the same joint samples). Per age: the nodes its own images
//!   remove (over the body, on the obstacle), and the **bad edges**: both ends free but the
//!   motion collides at that age (truth at 1 degree). Then the update: reaches on the age-3
//!   body, each edge met that is bad (refused by the local planner, or colliding when the
//!   path is executed) taken out of the graph, and the bad-edge rate after.

use std::path::PathBuf;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use super::eval::{EvalError, bake_body, bake_body_metric, measure_reach};
use super::render::{BodyRenderer, BodyView};
use super::truth::{BodySet, BodyTruth};
use super::world::JOINT_LIMITS;
use super::{BodyConfig, Palette, generate_body};
use visual_roadmap::graph::NodeId;
use visual_roadmap::planning::Endpoint;
use visual_roadmap::reach::{BodySchema, ReachOptions, ReachScene};
use visual_roadmap::repr::{MetricSpec, PixelSpec, WeightedMetric};
use visual_roadmap::roadmap::Roadmap;

/// The manifolds of the swatting table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Manifold {
    /// The joint angles (the pose metric, thesis "actuator manifold").
    Actuator,
    /// The hand images (pixel L2, grayscale, downscaled 4 times).
    Hand,
    /// The full-arm images (pixel L2, grayscale, downscaled 4 times).
    Arm,
    /// `1*pixels[arm] + 1*pixels[hand] + 1*pose`, each term divided by its scale (thesis
    /// alpha = beta = gamma = 1).
    Joint,
}

impl Manifold {
    /// All four, in the table's order.
    pub const ALL: [Manifold; 4] = [
        Manifold::Actuator,
        Manifold::Hand,
        Manifold::Arm,
        Manifold::Joint,
    ];

    /// Name in the table.
    pub fn name(self) -> &'static str {
        match self {
            Manifold::Actuator => "actuator",
            Manifold::Hand => "hand",
            Manifold::Arm => "arm",
            Manifold::Joint => "joint",
        }
    }

    /// The metric the roadmap is baked with.
    pub fn metric(self) -> MetricSpec {
        let pixels = |view: &str| {
            MetricSpec::Pixels(PixelSpec {
                views: vec![view.to_string()],
                grayscale: true,
                downscale: 4,
            })
        };
        let pose = MetricSpec::Pose { params: Vec::new() };
        match self {
            Manifold::Actuator => pose,
            Manifold::Hand => pixels("hand"),
            Manifold::Arm => pixels("arm"),
            Manifold::Joint => MetricSpec::Combined(
                [pixels("arm"), pixels("hand"), pose]
                    .into_iter()
                    .map(|metric| WeightedMetric {
                        weight: 1.0,
                        metric,
                    })
                    .collect(),
            ),
        }
    }
}

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyExperimentOptions {
    /// Folder the sets and roadmaps are generated in (made if missing; its `body-*`
    /// sub-folders are replaced).
    pub work: PathBuf,
    /// Seed of the joint samples, the targets and the starts.
    pub seed: u64,
    /// Set sizes of the swatting table (nested: the same seed's first poses).
    pub sizes: Vec<usize>,
    /// Manifolds of the swatting table.
    pub manifolds: Vec<Manifold>,
    /// Reach targets per swatting row.
    pub targets: usize,
    /// Poses of the growing-body table (0 skips it).
    pub growing: usize,
    /// Obstacle scene of the growing-body table (`window` or `box`).
    pub scene: String,
    /// Reach queries of the update on the age-3 body.
    pub updates: usize,
    /// Roadmap neighbours.
    pub k: usize,
    /// Image side, pixels.
    pub size: u32,
}

impl Default for BodyExperimentOptions {
    fn default() -> Self {
        BodyExperimentOptions {
            work: PathBuf::from("body-schema-experiment"),
            seed: 0,
            sizes: vec![100, 1000, 10_000],
            manifolds: Manifold::ALL.to_vec(),
            targets: 100,
            growing: 10_000,
            scene: "window".into(),
            updates: 200,
            k: 10,
            size: 128,
        }
    }
}

/// One row of the swatting table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SwattingRow {
    /// Observed poses.
    pub poses: usize,
    /// The manifold.
    pub manifold: Manifold,
    /// Targets.
    pub targets: usize,
    /// Reaches found.
    pub reached: usize,
    /// Reaches ending with the hand within one hand width of the target.
    pub within_hand_width: usize,
    /// Median end error, hand widths.
    pub median_error_hand_widths: f64,
    /// Mean hand path length (workspace units).
    pub mean_hand_path: f64,
    /// Mean straight distance from the start's hand to the end's.
    pub mean_hand_straight: f64,
    /// Mean total turning of the hand path, degrees.
    pub mean_turning_deg: f64,
    /// Mean turning per step of the hand path, degrees.
    pub mean_turning_per_step_deg: f64,
    /// Mean turning of the hand's trajectory at the hand's scale, degrees
    /// ([`super::eval::turning_at_scale`], every half hand width).
    pub mean_turning_hand_scale_deg: f64,
    /// Mean of that turning per hand width travelled, degrees.
    pub mean_turning_per_hand_width_deg: f64,
    /// Paths through the body: what the first few met ([`super::eval::ReachFigures`]).
    pub bad_path_records: Vec<String>,
    /// Mean path nodes.
    pub mean_nodes: f64,
    /// Paths through the body (truth at 1 degree).
    pub bad_paths: usize,
}

/// One age of the growing-body table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgeRow {
    /// Age (1, 2, 3).
    pub age: u32,
    /// Nodes.
    pub nodes: usize,
    /// Nodes removed by this age's own images: arm over the body (self-contact).
    pub removed_self_contact: usize,
    /// Nodes removed by this age's own images: touching the obstacle (and not over the body).
    pub removed_obstacle: usize,
    /// Poses that collide at this age by the truth (for comparison with the removal).
    pub truth_colliding: usize,
    /// Edges of the age-1 graph with both ends free (by this age's images).
    pub free_edges: usize,
    /// Of them, the bad ones: the motion collides at this age (truth at 1 degree).
    pub bad_edges: usize,
    /// `bad_edges / free_edges`.
    pub bad_rate: f64,
    /// Of the bad edges, those the local planner (LTS, this age's images) passes as safe.
    pub bad_passed_by_local_planner: usize,
    /// The thesis's figure for this age (0, 0, ~25 %).
    pub thesis_bad_rate: f64,
    /// Edges with both ends free by the age-1 images (no node removed for the grown body).
    pub t1_nodes_free_edges: usize,
    /// Of them, those that collide at this age (truth at 1 degree).
    pub t1_nodes_bad_edges: usize,
}

/// The update on the age-3 body.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UpdateFigures {
    /// Reach queries run.
    pub queries: usize,
    /// Reaches found.
    pub reached: usize,
    /// Edges the local planner refused on the way (taken out).
    pub refused_by_local_planner: usize,
    /// Edges of executed paths that collided (truth at 1 degree; taken out).
    pub collided_on_execution: usize,
    /// Of the edges taken out, the bad ones (by the truth).
    pub removed_bad: usize,
    /// Edges with both ends free after the update.
    pub free_edges_after: usize,
    /// Bad edges left.
    pub bad_edges_after: usize,
    /// `bad_edges_after / free_edges_after`.
    pub bad_rate_after: f64,
}

/// The growing-body table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GrowingFigures {
    /// Poses.
    pub poses: usize,
    /// Obstacle scene.
    pub scene: String,
    /// One row per age.
    pub ages: Vec<AgeRow>,
    /// The update on the age-3 body.
    pub update: UpdateFigures,
    /// Seconds the growing-body experiment took (generation included; the age-1 set is the
    /// swatting table's when it has that size).
    pub seconds: f64,
}

/// Both tables.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodyExperimentReport {
    /// Seed.
    pub seed: u64,
    /// Roadmap neighbours.
    pub k: usize,
    /// The swatting table.
    pub swatting: Vec<SwattingRow>,
    /// Seconds the swatting table took.
    pub swatting_seconds: f64,
    /// The growing-body table (none when skipped).
    pub growing: Option<GrowingFigures>,
}

fn generate(o: &BodyExperimentOptions, n: usize, age: u32) -> Result<PathBuf, EvalError> {
    let out = o.work.join(format!("body-n{n}-age{age}"));
    generate_body(&BodyConfig {
        count: n,
        age,
        size: o.size,
        seed: o.seed,
        palette: Palette::Standard,
        noise: 0.0,
        out: out.clone(),
        overwrite: true,
    })?;
    Ok(out)
}

/// Runs both experiments; `progress` gets a line per stage.
///
/// # Errors
/// Bad options, generation, bake or reach errors.
pub fn run_body_experiment(
    o: &BodyExperimentOptions,
    progress: &dyn Fn(&str),
) -> Result<BodyExperimentReport, EvalError> {
    if o.k == 0 || o.targets == 0 {
        return Err(EvalError::Set("-k and --targets must be at least 1".into()));
    }
    if let Some(&n) = o.sizes.iter().find(|&&n| n < 2) {
        return Err(EvalError::Set(format!(
            "--sizes {n}: a roadmap needs at least 2 poses"
        )));
    }
    if o.growing >= 2 {
        // The scene is checked before any set is generated.
        let world = super::world::BodyWorld::new(1, o.size, 1, o.seed, Palette::Standard, 0.0);
        if !world.scenes.iter().any(|s| s.name == o.scene) {
            return Err(super::BodyError::UnknownScene {
                name: o.scene.clone(),
                available: world.scenes.iter().map(|s| s.name.clone()).collect(),
            }
            .into());
        }
    }
    std::fs::create_dir_all(&o.work)
        .map_err(|e| EvalError::Set(format!("cannot create {}: {e}", o.work.display())))?;
    let t = Instant::now();
    let mut swatting = Vec::new();
    for &n in &o.sizes {
        if n < 2 {
            return Err(EvalError::Set(format!(
                "--sizes {n}: a roadmap needs at least 2 poses"
            )));
        }
        let dir = generate(o, n, 1)?;
        for &m in &o.manifolds {
            let roadmap = bake_body_metric(
                &dir,
                m.metric(),
                o.k.min(n - 1),
                &o.work.join(format!("roadmap-n{n}-{}", m.name())),
            )?;
            let f = measure_reach(
                &roadmap,
                None,
                "hand",
                o.targets,
                o.seed + 1,
                ReachOptions {
                    k: o.k,
                    ..ReachOptions::default()
                },
            )?;
            progress(&format!(
                "swatting: {n} poses, {}: {} of {} within one hand width",
                m.name(),
                f.within_hand_width,
                f.targets
            ));
            swatting.push(SwattingRow {
                poses: n,
                manifold: m,
                targets: f.targets,
                reached: f.found,
                within_hand_width: f.within_hand_width,
                median_error_hand_widths: f.median_error_hand_widths,
                mean_hand_path: f.mean_hand_path,
                mean_hand_straight: f.mean_hand_straight,
                mean_turning_deg: f.mean_turning_deg,
                mean_turning_per_step_deg: f.mean_turning_per_step_deg,
                mean_turning_hand_scale_deg: f.mean_turning_hand_scale_deg,
                mean_turning_per_hand_width_deg: f.mean_turning_per_hand_width_deg,
                mean_nodes: f.mean_nodes,
                bad_paths: f.bad_paths,
                bad_path_records: f.bad_path_records.clone(),
            });
            for rec in &f.bad_path_records {
                progress(&format!(
                    "swatting: {n} poses, {}: bad path: {rec}",
                    m.name()
                ));
            }
        }
    }
    let swatting_seconds = t.elapsed().as_secs_f64();
    let growing = if o.growing >= 2 {
        Some(run_growing(o, progress)?)
    } else {
        None
    };
    Ok(BodyExperimentReport {
        seed: o.seed,
        k: o.k,
        swatting,
        swatting_seconds,
        growing,
    })
}

/// Per edge of the schema's graph with both ends free: (u, v, collides at this age by the
/// truth).
fn free_edges(
    schema: &BodySchema<'_>,
    rs: &ReachScene,
    roadmap: &Roadmap,
    truth: &BodyTruth,
    scene: usize,
) -> Vec<(NodeId, NodeId, bool)> {
    let edges: Vec<(NodeId, NodeId)> = schema
        .graph()
        .edges()
        .filter(|&(a, b, _)| a < b && rs.free.is_free(a) && rs.free.is_free(b))
        .map(|(a, b, _)| (a, b))
        .collect();
    edges
        .into_par_iter()
        .map(|(a, b)| {
            let bad = truth
                .edge_first_collision(roadmap.pose(a), roadmap.pose(b), Some(scene))
                .is_some();
            (a, b, bad)
        })
        .collect()
}

const THESIS_BAD_RATE: [f64; 3] = [0.0, 0.0, 0.25];

fn run_growing(
    o: &BodyExperimentOptions,
    progress: &dyn Fn(&str),
) -> Result<GrowingFigures, EvalError> {
    let t = Instant::now();
    let n = o.growing;
    // The swatting table's set of this size is the age-1 set (same seed, same poses).
    let dirs: Vec<PathBuf> = (1..=3)
        .map(|age| {
            if age == 1 && o.sizes.contains(&n) {
                Ok(o.work.join(format!("body-n{n}-age1")))
            } else {
                generate(o, n, age)
            }
        })
        .collect::<Result<_, _>>()?;
    progress(&format!(
        "growing body: generated ages 1-3 of {n} poses in {:.1} s",
        t.elapsed().as_secs_f64()
    ));
    let roadmap = bake_body(
        &dirs[0],
        "arm",
        o.k.min(n - 1),
        4,
        &o.work.join(format!("roadmap-growing-n{n}")),
    )?;
    let mut ages = Vec::new();
    let mut update = None;
    let mut t1_free: Option<visual_roadmap::graph::NodeMask> = None;
    for (i, dir) in dirs.iter().enumerate() {
        let age = i as u32 + 1;
        let body = BodySet::open(dir)?;
        let truth = body.truth();
        let scene = body.scene(&o.scene)?;
        let mut schema = BodySchema::open_with_set(&roadmap, dir, ReachOptions::default())?;
        let rs = schema.scene_in(&dir.join("scenes").join(&o.scene))?;
        let nodes = roadmap.len();
        let sc = (0..nodes as NodeId)
            .filter(|&u| schema.in_self_contact(u))
            .count();
        let removed = nodes - rs.free.free_count();
        let truth_colliding = (0..nodes as NodeId)
            .into_par_iter()
            .filter(|&u| truth.collides(roadmap.pose(u), Some(scene)))
            .count();
        let edges = free_edges(&schema, &rs, &roadmap, truth, scene);
        let bad: Vec<(NodeId, NodeId)> = edges.iter().filter(|e| e.2).map(|e| (e.0, e.1)).collect();
        let t1 = t1_free.get_or_insert_with(|| rs.free.clone());
        let t1_edges: Vec<(NodeId, NodeId)> = schema
            .graph()
            .edges()
            .filter(|&(a, b, _)| a < b && t1.is_free(a) && t1.is_free(b))
            .map(|(a, b, _)| (a, b))
            .collect();
        let t1_bad = t1_edges
            .par_iter()
            .filter(|&&(a, b)| {
                truth
                    .edge_first_collision(roadmap.pose(a), roadmap.pose(b), Some(scene))
                    .is_some()
            })
            .count();
        let passed = bad
            .par_iter()
            .filter(|&&(a, b)| schema.edge_is_safe(&rs, a, b))
            .count();
        let row = AgeRow {
            age,
            nodes,
            removed_self_contact: sc,
            removed_obstacle: removed - sc,
            truth_colliding,
            free_edges: edges.len(),
            bad_edges: bad.len(),
            bad_rate: bad.len() as f64 / edges.len().max(1) as f64,
            bad_passed_by_local_planner: passed,
            thesis_bad_rate: THESIS_BAD_RATE[i],
            t1_nodes_free_edges: t1_edges.len(),
            t1_nodes_bad_edges: t1_bad,
        };
        progress(&format!(
            "growing body: age {age}: {} nodes removed, {} of {} free edges bad ({:.1} %)",
            removed,
            row.bad_edges,
            row.free_edges,
            100.0 * row.bad_rate
        ));
        ages.push(row);
        if age == 3 {
            update = Some(run_update(o, &body, scene, &mut schema, &rs, &roadmap)?);
        }
    }
    let update = update.expect("age 3 runs the update");
    progress(&format!(
        "growing body: after {} reaches on the age-3 body: {} of {} free edges bad ({:.1} %)",
        update.queries,
        update.bad_edges_after,
        update.free_edges_after,
        100.0 * update.bad_rate_after
    ));
    Ok(GrowingFigures {
        poses: n,
        scene: o.scene.clone(),
        ages,
        update,
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// Reaches on the grown body; each edge met that is bad (refused by the local planner, or
/// colliding when the path is executed, truth at 1 degree) is taken out of the graph.
fn run_update(
    o: &BodyExperimentOptions,
    body: &BodySet,
    scene: usize,
    schema: &mut BodySchema<'_>,
    rs: &ReachScene,
    roadmap: &Roadmap,
) -> Result<UpdateFigures, EvalError> {
    let truth = body.truth();
    let renderer = BodyRenderer::new(body.world());
    let hand = schema.view("hand")?;
    let free: Vec<NodeId> = (0..roadmap.len() as NodeId)
        .filter(|&u| rs.free.is_free(u))
        .collect();
    if free.is_empty() {
        return Err(EvalError::Set("no free node on the grown body".into()));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(o.seed + 2);
    let (mut refused, mut collided) = (Vec::new(), Vec::new());
    let mut reached = 0;
    {
        let mut planner = schema.planner(rs);
        let mut done = 0;
        let mut k = 0u64;
        while done < o.updates {
            k += 1;
            let q: Vec<f64> = JOINT_LIMITS
                .iter()
                .map(|&(lo, hi)| rng.random_range(lo..hi))
                .collect();
            if truth.collides(&q, Some(scene)) {
                continue;
            }
            done += 1;
            let (img, _) = renderer.render(&q, BodyView::Hand, (1u64 << 41) + k);
            let start = Endpoint::Node(free[rng.random_range(0..free.len())]);
            let Ok(r) = planner.reach(&start, &img, hand) else {
                continue;
            };
            reached += 1;
            for w in r.path.windows(2) {
                let (a, b) = (w[0].min(w[1]), w[0].max(w[1]));
                if truth
                    .edge_first_collision(roadmap.pose(a), roadmap.pose(b), Some(scene))
                    .is_some()
                {
                    collided.push((a, b));
                }
            }
        }
        refused.extend(planner.unsafe_edges());
    }
    collided.sort_unstable();
    collided.dedup();
    let mut gone: Vec<(NodeId, NodeId)> = refused.iter().chain(&collided).copied().collect();
    gone.sort_unstable();
    gone.dedup();
    let removed_bad = gone
        .par_iter()
        .filter(|&&(a, b)| {
            truth
                .edge_first_collision(roadmap.pose(a), roadmap.pose(b), Some(scene))
                .is_some()
        })
        .count();
    schema.remove_edges(&gone);
    let edges = free_edges(schema, rs, roadmap, truth, scene);
    let bad = edges.iter().filter(|e| e.2).count();
    Ok(UpdateFigures {
        queries: o.updates,
        reached,
        refused_by_local_planner: refused.len(),
        collided_on_execution: collided.len(),
        removed_bad,
        free_edges_after: edges.len(),
        bad_edges_after: bad,
        bad_rate_after: bad as f64 / edges.len().max(1) as f64,
    })
}

/// The columns of the swatting table [`format_report`] prints (docs/body-schema.md names the
/// same).
pub const SWATTING_HEADER: &str = "| poses | manifold | reached | within one hand width | median error (hand widths) | hand path / straight | turning per step (deg) | turning at the hand's scale: total / per hand width (deg) | path nodes | paths through the body (1 degree) |";

/// The columns of the growing-body table [`format_report`] prints.
pub const GROWING_HEADER: &str = "| age | removed: over the body | removed: obstacle | colliding (truth) | free edges | bad edges | bad rate | thesis | bad edges the local planner passes | age-1 free nodes kept: bad edges |";

/// The report as the command prints it: the two tables.
pub fn format_report(r: &BodyExperimentReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Swatting (thesis ch. 5): reaches to {} hand images of new free poses, k = {}, seed {} ({:.1} s)",
        r.swatting.first().map_or(0, |x| x.targets),
        r.k,
        r.seed,
        r.swatting_seconds
    );
    let _ = writeln!(s, "{SWATTING_HEADER}");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for x in &r.swatting {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.0} % | {:.2} | {:.3} / {:.3} | {:.1} | {:.0} / {:.1} | {:.1} | {} |",
            x.poses,
            x.manifold.name(),
            x.reached,
            100.0 * x.within_hand_width as f64 / x.targets.max(1) as f64,
            x.median_error_hand_widths,
            x.mean_hand_path,
            x.mean_hand_straight,
            x.mean_turning_per_step_deg,
            x.mean_turning_hand_scale_deg,
            x.mean_turning_per_hand_width_deg,
            x.mean_nodes,
            x.bad_paths
        );
    }
    if let Some(g) = &r.growing {
        let _ = writeln!(
            s,
            "\nGrowing body (thesis ch. 5): the age-1 roadmap's graph ({} poses) with each age's images, scene `{}` ({:.1} s)",
            g.poses, g.scene, g.seconds
        );
        let _ = writeln!(s, "{GROWING_HEADER}");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
        for a in &g.ages {
            let _ = writeln!(
                s,
                "| t{} | {} | {} | {} | {} | {} | {:.1} % | {:.0} % | {} | {} of {} ({:.1} %) |",
                a.age,
                a.removed_self_contact,
                a.removed_obstacle,
                a.truth_colliding,
                a.free_edges,
                a.bad_edges,
                100.0 * a.bad_rate,
                100.0 * a.thesis_bad_rate,
                a.bad_passed_by_local_planner,
                a.t1_nodes_bad_edges,
                a.t1_nodes_free_edges,
                100.0 * a.t1_nodes_bad_edges as f64 / a.t1_nodes_free_edges.max(1) as f64
            );
        }
        let u = &g.update;
        let _ = writeln!(
            s,
            "\nUpdate on the t3 body: {} reaches ({} found); edges taken out: {} refused by the local planner, {} collided on execution ({} of them bad); bad edges after: {} of {} ({:.1} %)",
            u.queries,
            u.reached,
            u.refused_by_local_planner,
            u.collided_on_execution,
            u.removed_bad,
            u.bad_edges_after,
            u.free_edges_after,
            100.0 * u.bad_rate_after
        );
    }
    s
}
