//! `roadmap plan`: a collision-free path on a baked roadmap around obstacle scenes.

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};
use visual_roadmap::collision::scene::ObstacleShadows;
use visual_roadmap::export::{LocalPlannerKind, backgrounds, local_planner, obstacles_with};
use visual_roadmap::graph::NodeId;
use visual_roadmap::io::write_png_atomic;
use visual_roadmap::planning::{
    Endpoint, GoalPolicy, PlanError, PlannedPath, Planner, render_path,
};
use visual_roadmap::reach::{BodySchema, ReachOptions};
use visual_roadmap::roadmap::Roadmap;

/// Plan a collision-free path on a baked roadmap of robot images.
///
/// Endpoints (`--from`, `--to`): an image name of the roadmap (`00012.png`), a node number
/// (`12`), pose values (`pose:10,-35.5,90` in poses.csv column order and units: the nearest
/// node by pose), or image files not in the roadmap (one per view, comma-separated, in view
/// order: linked to their nearest roadmap images, thesis "Start and Goal States").
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The baked roadmap (baked with masks, e.g. from a robot set).
    pub roadmap: PathBuf,
    /// Obstacle folders, each holding `obstacle_scene/<view>.png` (an image set or a named
    /// scene such as `<set>/scenes/narrow`); repeat for several obstacles. Required unless
    /// --self-contact says what to plan around.
    #[arg(long, required_unless_present = "self_contact")]
    pub obstacles: Vec<PathBuf>,
    /// Cast shadows in the obstacle scenes: remove (a pixel darker than the background by
    /// one ratio in every channel, its texture kept, is a shadow, not obstacle) or keep
    /// (every pixel that differs from the background is obstacle).
    #[arg(long, value_enum, default_value = "remove")]
    pub obstacle_shadows: ObstacleShadowsArg,
    /// Start (where the robot is: never removed by the obstacle test; a warning says when its
    /// image overlaps an obstacle).
    #[arg(long, required_unless_present = "queries", conflicts_with = "queries")]
    pub from: Option<String>,
    /// Goal.
    #[arg(long, required_unless_present = "queries", conflicts_with = "queries")]
    pub to: Option<String>,
    /// Many queries on one load: a CSV file with a header naming the columns `from` and `to`
    /// (endpoints as for --from/--to; quote those holding commas, e.g. "pose:10,20,30").
    /// Prints one JSON object per line and query. Exits 0 when every query found a path, 2
    /// when some did not (their lines say why), 1 on unreadable input (before any query).
    #[arg(long)]
    pub queries: Option<PathBuf>,
    /// When the goal's image collides, plan to the nearest free node instead (the path's
    /// notes say so); without it such a goal fails, naming the nearest free node.
    #[arg(long)]
    pub nearest_free_goal: bool,
    /// A start whose image overlaps an obstacle in every view (the robot is there, so the
    /// obstacle hides it or it hides the obstacle) leaves by links checked against the
    /// obstacles less its own pixels grown by this many pixels. Default: 1/16 of the
    /// smaller image side (4 at 64 x 64); 0 takes out its own pixels only.
    #[arg(long, value_name = "PX")]
    pub start_slack_px: Option<u32>,
    /// Body-schema sets (`roadmap generate body`): remove the poses whose arm lies over the
    /// agent's own body, found from the set's `arm` images (docs/body-schema.md), as
    /// obstacle poses are removed.
    #[arg(long)]
    pub self_contact: bool,
    /// Local planner checking the path's edges against the obstacles (thesis "Local Planner
    /// in VRM"): lts (superimposed common neighbourhood, needs only the roadmap), itp
    /// (segments between tracked points, needs the set's points/), jnst (joined Shi-Tomasi
    /// corners per link, needs links.ron and the images), or none (node checks only).
    #[arg(long, value_enum, default_value = "lts")]
    pub local_planner: LocalPlannerArg,
    /// Keep the roadmap path as found: no shortcutting. By default a found path is shortened
    /// by direct connections the local planner accepts (straight joint-space segments when
    /// the roadmap has poses and joint-space edge weights, roadmap edges otherwise).
    #[arg(long)]
    pub no_shortcut: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Draw the path (robot outlines along it over the obstacle scene, views side by side).
    #[arg(long)]
    pub render: Option<PathBuf>,
    /// Integer magnification of the rendered image (nearest neighbour).
    #[arg(long, default_value_t = 4)]
    pub render_scale: u32,
}

/// `--obstacle-shadows` (`roadmap plan`, `roadmap export`): what the obstacle masks do with
/// cast shadows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ObstacleShadowsArg {
    /// Shadows are not obstacle.
    #[default]
    Remove,
    /// Shadows are obstacle.
    Keep,
}

impl From<ObstacleShadowsArg> for ObstacleShadows {
    fn from(a: ObstacleShadowsArg) -> ObstacleShadows {
        match a {
            ObstacleShadowsArg::Remove => ObstacleShadows::Ignore,
            ObstacleShadowsArg::Keep => ObstacleShadows::Keep,
        }
    }
}

/// `--local-planner`: which local planner checks a path's edges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LocalPlannerArg {
    /// Node checks only.
    None,
    /// Superimposed common neighbourhood (needs only the roadmap).
    Lts,
    /// Segments between tracked points (needs the set's points/).
    Itp,
    /// Joined Shi-Tomasi corners per link (needs links.ron and the images).
    Jnst,
}

// Choices without per-value help, so `--help` lists them on one line.
impl clap::ValueEnum for LocalPlannerArg {
    fn value_variants<'a>() -> &'a [Self] {
        &[
            LocalPlannerArg::None,
            LocalPlannerArg::Lts,
            LocalPlannerArg::Itp,
            LocalPlannerArg::Jnst,
        ]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(match self {
            LocalPlannerArg::None => "none",
            LocalPlannerArg::Lts => "lts",
            LocalPlannerArg::Itp => "itp",
            LocalPlannerArg::Jnst => "jnst",
        }))
    }
}

impl From<LocalPlannerArg> for LocalPlannerKind {
    fn from(a: LocalPlannerArg) -> LocalPlannerKind {
        match a {
            LocalPlannerArg::None => LocalPlannerKind::None,
            LocalPlannerArg::Lts => LocalPlannerKind::Lts,
            LocalPlannerArg::Itp => LocalPlannerKind::Itp,
            LocalPlannerArg::Jnst => LocalPlannerKind::Jnst,
        }
    }
}

/// The result as `--json` prints it.
#[derive(Debug, Serialize)]
pub struct PlanOutput {
    /// Whether a path was found.
    pub found: bool,
    /// Why not, when not found.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The path's nodes.
    pub path: Vec<PathStep>,
    /// Total length (sum of edge weights under the roadmap's metric; after shortcutting, the
    /// shortcuts' lengths in the same unit).
    pub length: f32,
    /// The length of the roadmap path before shortcutting (absent when not shortcut).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length_before_shortcut: Option<f32>,
    /// Time spent in the planner for this query (endpoints, search, edge checks,
    /// shortcutting), milliseconds; loading the roadmap and the obstacles is not included.
    pub query_ms: f64,
    /// Free nodes of the roadmap under the obstacles.
    pub free_nodes: usize,
    /// All nodes.
    pub nodes: usize,
    /// Warnings: the start's image overlaps an obstacle, the goal was replaced by the nearest
    /// free node.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// The nearest free node to a goal in collision (when it failed for that reason).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nearest_free_goal: Option<NodeId>,
}

/// One line of `--queries` output.
#[derive(Debug, Serialize)]
pub struct QueryLine {
    /// 1-based row of the query in the CSV (header = row 1).
    pub row: usize,
    /// The start as given.
    pub from: String,
    /// The goal as given.
    pub to: String,
    /// The result.
    #[serde(flatten)]
    pub result: PlanOutput,
}

/// One waypoint.
#[derive(Debug, Serialize)]
pub struct PathStep {
    /// Node id.
    pub node: NodeId,
    /// Image name.
    pub image: String,
    /// Pose (empty without poses).
    pub pose: Vec<f64>,
}

/// Reads a `--queries` CSV: `(row, from, to)` per query.
///
/// # Errors
/// Unreadable file, no `from` / `to` column, a row without them: naming the file and row.
pub fn read_queries(path: &Path) -> Result<Vec<(usize, String, String)>> {
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("reading {}", path.display()))?;
    let headers = rd
        .headers()
        .with_context(|| format!("{}: reading the header", path.display()))?
        .clone();
    let col = |name: &str| {
        headers.iter().position(|h| h == name).with_context(|| {
            format!(
                "{}: the header has no `{name}` column (found: {}); write a header line `from,to`",
                path.display(),
                headers.iter().collect::<Vec<_>>().join(",")
            )
        })
    };
    let (cf, ct) = (col("from")?, col("to")?);
    let mut out = Vec::new();
    for (i, rec) in rd.records().enumerate() {
        let row = i + 2;
        let rec = rec.with_context(|| format!("{}: row {row}", path.display()))?;
        let get = |c: usize, name: &str| {
            rec.get(c)
                .filter(|v| !v.is_empty())
                .map(str::to_string)
                .with_context(|| format!("{}: row {row} has no `{name}` value", path.display()))
        };
        out.push((row, get(cf, "from")?, get(ct, "to")?));
    }
    Ok(out)
}

/// Runs `roadmap plan`.
pub fn run(args: &PlanArgs) -> Result<()> {
    let r = Roadmap::load(&args.roadmap)?;
    let Some(masks) = r.masks() else {
        bail!(
            "{} has no foreground masks: re-bake it with `roadmap bake <set> --masks on`",
            args.roadmap.display()
        );
    };
    let queries = match &args.queries {
        Some(q) => read_queries(q)?,
        None => vec![(
            0,
            args.from.clone().unwrap_or_default(),
            args.to.clone().unwrap_or_default(),
        )],
    };
    let bgs = backgrounds(&r)?;
    let mut obs = Vec::new();
    let mut scenes = None;
    for folder in &args.obstacles {
        let (o, s) = obstacles_with(folder, &r, &bgs, args.obstacle_shadows.into())?;
        obs.push(o);
        scenes.get_or_insert(s);
    }
    let local = local_planner(args.local_planner.into(), &r)?;
    let mut planner = Planner::new(r.graph()).with_node_masks(masks)?;
    if let Some(lp) = &local {
        planner = planner.with_local_planner(lp.as_ref());
    }
    if let Some(poses) = r.poses() {
        planner = planner
            .with_poses(r.pose_params(), poses)
            .with_motion_weights(
                r.bake_params().weights == visual_roadmap::roadmap::EdgeWeights::Motion,
            );
    }
    planner.shortcut.enabled = !args.no_shortcut;
    if args.nearest_free_goal {
        planner.goal_policy = GoalPolicy::NearestFree;
    }
    planner.start_slack_px = args.start_slack_px;
    let kept = args.self_contact.then(|| obs.clone());
    planner.set_obstacles(obs)?;
    if let Some(obs) = kept {
        let schema = BodySchema::open(&r, ReachOptions::default()).with_context(|| {
            format!(
                "--self-contact: learning the body from {}",
                r.image_set_path().display()
            )
        })?;
        let mut free = planner.free().clone();
        for u in 0..r.len() as NodeId {
            if schema.in_self_contact(u) {
                free.set(u, false);
            }
        }
        planner.set_free_mask(free, obs);
    }
    let free_nodes = planner.free().free_count();
    if args.queries.is_some() {
        let mut failed = 0;
        for (row, from, to) in &queries {
            let result = match (
                endpoint(from, &r, &bgs).with_context(|| format!("from {from}")),
                endpoint(to, &r, &bgs).with_context(|| format!("to {to}")),
            ) {
                (Ok(a), Ok(b)) => {
                    let t = std::time::Instant::now();
                    let res = planner.plan(&a, &b);
                    let ms = t.elapsed().as_secs_f64() * 1e3;
                    output(&r, res, free_nodes, ms)
                }
                (Err(e), _) | (_, Err(e)) => PlanOutput {
                    found: false,
                    reason: Some(format!("{e:#}")),
                    path: vec![],
                    length: 0.0,
                    length_before_shortcut: None,
                    query_ms: 0.0,
                    free_nodes,
                    nodes: r.len(),
                    notes: vec![],
                    nearest_free_goal: None,
                },
            };
            failed += usize::from(!result.found);
            let line = QueryLine {
                row: *row,
                from: from.clone(),
                to: to.clone(),
                result,
            };
            println!("{}", serde_json::to_string(&line)?);
        }
        if failed > 0 {
            eprintln!(
                "{failed} of {} queries found no path (their lines say why)",
                queries.len()
            );
            return Err(crate::exit::NotReachable(format!(
                "{failed} of {} queries found no path",
                queries.len()
            ))
            .into());
        }
        return Ok(());
    }
    let (_, from_text, to_text) = &queries[0];
    let from = endpoint(from_text, &r, &bgs).with_context(|| format!("--from {from_text}"))?;
    let to = endpoint(to_text, &r, &bgs).with_context(|| format!("--to {to_text}"))?;
    let t = std::time::Instant::now();
    let result = planner.plan(&from, &to);
    let ms = t.elapsed().as_secs_f64() * 1e3;
    // A malformed query (wrong pose length, non-finite values, ...) is bad input (exit 1),
    // not "no path" (exit 2): report it before any output.
    if let Err(e) = &result
        && !crate::exit::plan_error_is_not_reachable(e)
    {
        bail!("{}", explain(e, &r));
    }
    let out = output(&r, result, free_nodes, ms);
    for n in &out.notes {
        eprintln!("warning: {n}");
    }
    // Without a path there is nothing to draw: an existing file keeps its contents.
    if let (Some(path), Some(scenes), true) = (&args.render, &scenes, out.found) {
        let nodes: Vec<NodeId> = out.path.iter().map(|s| s.node).collect();
        let views = render_path(scenes, masks, &nodes)?;
        let img = visual_roadmap::planning::render::side_by_side(&views);
        let f = args.render_scale.max(1);
        let img = image::imageops::resize(
            &img,
            img.width() * f,
            img.height() * f,
            image::imageops::FilterType::Nearest,
        );
        write_png_atomic(path, &img).with_context(|| format!("writing {}", path.display()))?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else if out.found {
        println!(
            "path of {} nodes, length {:.3} ({} of {} nodes free)",
            out.path.len(),
            out.length,
            free_nodes,
            r.len()
        );
        let names: Vec<&str> = r.pose_params().iter().map(|p| p.name.as_str()).collect();
        for s in &out.path {
            let pose: Vec<String> = names
                .iter()
                .zip(&s.pose)
                .map(|(n, v)| format!("{n}={v}"))
                .collect();
            println!("  {:>6}  {}  {}", s.node, s.image, pose.join(" "));
        }
    } else {
        println!("no path: {}", out.reason.as_deref().unwrap_or(""));
    }
    if !out.found {
        return Err(crate::exit::NotReachable(format!(
            "no path: {}",
            out.reason.as_deref().unwrap_or("")
        ))
        .into());
    }
    Ok(())
}

/// A plan's result as printed.
pub fn output(
    r: &Roadmap,
    result: Result<PlannedPath, PlanError>,
    free_nodes: usize,
    query_ms: f64,
) -> PlanOutput {
    match result {
        Ok(p) => PlanOutput {
            found: true,
            reason: None,
            path: p
                .nodes
                .iter()
                .map(|&u| PathStep {
                    node: u,
                    image: r.name(u).to_string(),
                    pose: r.pose(u).to_vec(),
                })
                .collect(),
            length: p.length,
            length_before_shortcut: p
                .shortcut
                .map(|s| p.length + s.length_before - s.length_after),
            query_ms,
            free_nodes,
            nodes: r.len(),
            notes: p.notes.iter().map(ToString::to_string).collect(),
            nearest_free_goal: None,
        },
        Err(e) => PlanOutput {
            found: false,
            reason: Some(explain(&e, r)),
            path: vec![],
            length: 0.0,
            length_before_shortcut: None,
            query_ms,
            free_nodes,
            nodes: r.len(),
            notes: vec![],
            nearest_free_goal: match e {
                PlanError::GoalInCollision { nearest_free, .. } => nearest_free,
                _ => None,
            },
        },
    }
}

/// The error with node ids also given as image names.
fn explain(e: &PlanError, r: &Roadmap) -> String {
    let mut s = e.to_string();
    match e {
        PlanError::StartInCollision { node: Some(u) }
        | PlanError::GoalInCollision { node: Some(u), .. } => {
            s.push_str(&format!(" (node {u} is {})", r.name(*u)));
            if let PlanError::GoalInCollision {
                nearest_free: Some(v),
                ..
            } = e
            {
                s.push_str(&format!(" (node {v} is {})", r.name(*v)));
            }
        }
        PlanError::NoFreePath { from, to } => s.push_str(&format!(
            " (node {from} is {}, node {to} is {})",
            r.name(*from),
            r.name(*to)
        )),
        _ => {}
    }
    s
}

/// Parses an endpoint (see [`PlanArgs`]).
pub fn endpoint(text: &str, r: &Roadmap, backgrounds: &[image::RgbImage]) -> Result<Endpoint> {
    if let Some(values) = text.strip_prefix("pose:") {
        let v = values
            .split(',')
            .map(|x| {
                x.trim()
                    .parse::<f64>()
                    .with_context(|| format!("pose value {x:?} is not a number"))
            })
            .collect::<Result<Vec<_>>>()?;
        if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
            bail!("pose value {bad} is not a finite number");
        }
        let expected = r.pose_params().len();
        if expected > 0 && v.len() != expected {
            let names: Vec<&str> = r.pose_params().iter().map(|p| p.name.as_str()).collect();
            bail!(
                "the pose has {} value(s), the roadmap's poses have {expected} ({})",
                v.len(),
                names.join(",")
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
            "node {u} does not exist: the roadmap has {} nodes (0..{})",
            r.len(),
            r.len()
        );
    }
    let files: Vec<&Path> = text.split(',').map(Path::new).collect();
    if files.iter().all(|f| f.is_file()) {
        return image_files_endpoint(&files, r, backgrounds);
    }
    bail!(
        "{text:?} is not an image of the roadmap, a node number, `pose:v1,v2,..`, or an existing image file"
    )
}

fn image_files_endpoint(
    files: &[&Path],
    r: &Roadmap,
    backgrounds: &[image::RgbImage],
) -> Result<Endpoint> {
    let views = r.views();
    if files.len() != views.len() {
        bail!(
            "{} image file(s) given, the roadmap has {} views: give one image per view, comma-separated, in view order",
            files.len(),
            views.len()
        );
    }
    let mut imgs = Vec::new();
    for (f, v) in files.iter().zip(views) {
        let img = image::open(f)
            .with_context(|| format!("reading {}", f.display()))?
            .into_rgb8();
        if img.dimensions() != (v.width, v.height) {
            bail!(
                "{} is {}x{}, view {:?} is {}x{}",
                f.display(),
                img.width(),
                img.height(),
                v.name,
                v.width,
                v.height
            );
        }
        imgs.push(img);
    }
    Ok(Endpoint::Image(visual_roadmap::export::image_endpoint(
        r,
        &imgs,
        backgrounds,
    )?))
}
