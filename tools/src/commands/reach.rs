//! `roadmap reach`: reach a desired hand (or arm) image on a body-schema roadmap (thesis
//! ch. 5 "Learning to Reach"), around the body and an obstacle scene.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::Serialize;

use visual_roadmap::graph::NodeId;
use visual_roadmap::planning::Endpoint;
use visual_roadmap::reach::{BodySchema, ReachError, ReachOptions};
use visual_roadmap::roadmap::Roadmap;

/// Reach a desired image of the hand (or of the whole arm) from a start pose.
///
/// The roadmap must come from a body set (views `arm` and `hand`, `background/arm.png`):
/// the body is learned from its `arm` images, poses with the arm over the body are removed,
/// the target is linked to its k nearest free images in `--view`, and every path edge is
/// checked in the `arm` view against the body and the obstacles.
#[derive(Debug, Args)]
pub struct ReachArgs {
    /// The baked roadmap of a body set.
    pub roadmap: PathBuf,
    /// Start: an image name of the roadmap (`00012.png`), a node number, or
    /// `pose:shoulder,elbow,wrist` (degrees; the nearest node by pose).
    #[arg(long)]
    pub from: String,
    /// The desired image (PNG of the view's size).
    #[arg(long)]
    pub target: PathBuf,
    /// The view the target shows: `hand` (the hand only) or `arm` (body, arm and hand).
    #[arg(long, default_value = "hand")]
    pub view: String,
    /// An obstacle folder holding `obstacle_scene/arm.png` (e.g. `<set>/scenes/window`).
    #[arg(long)]
    pub obstacles: Option<PathBuf>,
    /// Nearest free images the target is linked to.
    #[arg(short = 'k', long, default_value_t = 10)]
    pub k: usize,
    /// Pixels the body is grown by for edge checks (a margin cuts off poses beside the body).
    #[arg(long, default_value_t = 0)]
    pub edge_margin: u32,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// What `--json` prints.
#[derive(Debug, Serialize)]
pub struct ReachOutput {
    /// Image names from the start to the end.
    pub path: Vec<String>,
    /// Node ids of the path.
    pub nodes: Vec<NodeId>,
    /// The predicted end pose: the last image's pose, by `poses.csv` column.
    pub end_pose: std::collections::BTreeMap<String, f64>,
    /// The last image's distance to the target (pixel L2 in the view).
    pub end_distance: f32,
    /// The nearest image's distance to the target.
    pub nearest_distance: f32,
    /// The bare floor's distance to the target (an image no nearer resembles nothing).
    pub floor_distance: f32,
    /// Nodes removed because the arm lies over the body.
    pub self_contact_nodes: usize,
    /// Free nodes (neither over the body nor touching the obstacle).
    pub free_nodes: usize,
    /// Nodes.
    pub nodes_total: usize,
    /// Query time (target distances, search, edge checks), milliseconds.
    pub query_ms: f64,
}

/// Runs `roadmap reach`.
pub fn run(args: &ReachArgs) -> Result<()> {
    if !matches!(args.view.as_str(), "hand" | "arm") {
        bail!("--view {:?}: use `hand` or `arm`", args.view);
    }
    let r = Roadmap::load(&args.roadmap)?;
    let target = image::open(&args.target)
        .with_context(|| format!("reading the target {}", args.target.display()))?
        .into_rgb8();
    let schema = BodySchema::open(
        &r,
        ReachOptions {
            k: args.k.max(1),
            edge_margin_px: args.edge_margin.min(8),
            ..ReachOptions::default()
        },
    )
    .with_context(|| {
        format!(
            "learning the body from {}'s image set",
            args.roadmap.display()
        )
    })?;
    let view = schema.view(&args.view)?;
    let rs = match &args.obstacles {
        None => schema.scene(None)?,
        Some(dir) => schema.scene_in(dir)?,
    };
    let from = start(&args.from, &r)?;
    let t = std::time::Instant::now();
    let res = schema.reach(&rs, &from, &target, view);
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let reach = match res {
        Ok(x) => x,
        Err(e @ ReachError::Unreachable { .. }) => {
            return Err(crate::exit::NotReachable(e.to_string()).into());
        }
        Err(ReachError::Plan(e)) if crate::exit::plan_error_is_not_reachable(&e) => {
            return Err(crate::exit::NotReachable(e.to_string()).into());
        }
        Err(e) => return Err(e.into()),
    };
    let self_contact = (0..r.len() as NodeId)
        .filter(|&u| schema.in_self_contact(u))
        .count();
    let out = ReachOutput {
        path: reach.path.iter().map(|&u| r.name(u).to_string()).collect(),
        nodes: reach.path.clone(),
        end_pose: r
            .pose_params()
            .iter()
            .map(|p| p.name.clone())
            .zip(reach.end_pose.iter().copied())
            .collect(),
        end_distance: reach.end_distance,
        nearest_distance: reach.nearest_distance,
        floor_distance: reach.floor_distance,
        self_contact_nodes: self_contact,
        free_nodes: rs.free.free_count(),
        nodes_total: r.len(),
        query_ms: ms,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "reach of {} nodes ({} free of {}, {} over the body); end distance {:.1} (nearest {:.1}, floor {:.1}); {:.2} ms",
            out.path.len(),
            out.free_nodes,
            out.nodes_total,
            out.self_contact_nodes,
            out.end_distance,
            out.nearest_distance,
            out.floor_distance,
            ms
        );
        println!("  {}", out.path.join(" "));
        let pose: Vec<String> = out
            .end_pose
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        println!("  end pose: {}", pose.join(" "));
    }
    Ok(())
}

/// Parses `--from`.
fn start(text: &str, r: &Roadmap) -> Result<Endpoint> {
    if let Some(values) = text.strip_prefix("pose:") {
        let v = values
            .split(',')
            .map(|x| {
                x.trim()
                    .parse::<f64>()
                    .with_context(|| format!("--from: pose value {x:?} is not a number"))
            })
            .collect::<Result<Vec<_>>>()?;
        let want = r.pose_params().len();
        if v.len() != want || v.iter().any(|x| !x.is_finite()) {
            bail!(
                "--from {text}: give {want} finite values (shoulder_deg,elbow_deg,wrist_deg), got {}",
                v.len()
            );
        }
        return Ok(Endpoint::Pose(v));
    }
    if let Some(u) = r.node_named(text) {
        return Ok(Endpoint::Node(u));
    }
    if let Ok(u) = text.parse::<NodeId>() {
        if (u as usize) < r.len() {
            return Ok(Endpoint::Node(u));
        }
        bail!(
            "--from {u}: the roadmap has {} nodes (0..{})",
            r.len(),
            r.len()
        );
    }
    bail!("--from {text:?} is not an image of the roadmap, a node number or `pose:s,e,w`")
}
