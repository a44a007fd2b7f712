//! Reaching with a body schema (thesis ch. 5, "Learning to Reach"): an arm whose roadmap is
//! made of images of itself (`roadmap generate body`, baked as `docs/body-schema.md` bakes it
//! for reach) reaches a target there and back.
//!
//! The plan comes from the visual roadmap alone, through the core's
//! [`BodySchema`] / [`ReachPlanner`](visual_roadmap::reach::ReachPlanner): the body is learned
//! from the `arm` images, poses over the body are removed, the target image is linked by its
//! nearest free images, and every path edge is checked by the LTS local planner against the
//! body. No inverse kinematics: the joint path is the path's own `poses.csv` rows.
//!
//! A worker thread per body (one per roadmap, image set and `k`, shared by every [`Reach`]
//! entity on them, as a crowd of avatars with one arm model is) learns the body once
//! (seconds for a few thousand images) and then plans each arm's requests off the main
//! thread, one at a time (a query takes about a millisecond on the bundled 3,000-pose arm);
//! the main thread only plays the joint paths.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::sync::{Arc, Mutex};

use bevy::asset::LoadState;
use bevy::asset::io::file::FileAssetReader;
use bevy::prelude::*;
use image::RgbImage;
use rayon::prelude::*;
use visual_roadmap::NodeId;
use visual_roadmap::collision::{DEFAULT_THRESHOLD, foreground_mask};
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::planning::Endpoint;
use visual_roadmap::reach::{BodySchema, ReachOptions};
use visual_roadmap::roadmap::Roadmap;

use crate::loader::RoadmapAsset;
use crate::{VisualRoadmapSettings, VisualRoadmapSystems};

/// An arm that reaches with a body-schema roadmap: a [`RoadmapAsset`] baked from a
/// `roadmap generate body` set (views `arm` and `hand`, pose columns shoulder, elbow, wrist
/// in degrees), whose image set lies on disk.
///
/// Send a [`ReachRequest`]: the arm plans on its worker thread, moves along the planned
/// joint path with eased (minimum-jerk) motion, holds at the target for `hold_secs`, and
/// comes back along the same path to its rest node. The joint angles of every frame are in
/// [`ReachPose`]; [`ReachState`] has the rest.
#[derive(Component, Debug, Clone)]
#[require(ReachPose, ReachState)]
pub struct Reach {
    /// The body-schema roadmap.
    pub roadmap: Handle<RoadmapAsset>,
    /// The roadmap's image set. Default `None`: the roadmap's own `image_set` path, under the
    /// `AssetPlugin`'s folder when the roadmap was loaded by the asset server.
    pub image_set: Option<PathBuf>,
    /// The node the arm rests at, starts from and returns to. Default `None`: the free node
    /// nearest (pose metric) the middle of the joint limits.
    pub rest: Option<NodeId>,
    /// Mean speed of the joint that moves most, in degrees per second (the eased motion
    /// peaks at 1.875 times it). Default `90.0`.
    pub joint_speed_deg_per_s: f64,
    /// Shortest time one way, in seconds (short paths are not snapped). Default `0.3`.
    pub min_move_secs: f64,
    /// How long the hand stays at the target before returning, in seconds. Default `0.5`.
    pub hold_secs: f64,
    /// Nearest free images the target is linked to. Default `10`.
    pub k: usize,
    /// Up to three joint entities (shoulder, elbow, wrist) whose `Transform.rotation` is set
    /// to `Quat::from_axis_angle(axis, angle)` every frame. Default: none.
    pub joints: Vec<Entity>,
    /// The joints' axis in their parents' frames. Default `Vec3::Z` (the arm is seen from
    /// above, angles counter-clockwise).
    pub axis: Vec3,
}

impl Reach {
    /// An arm on `roadmap` with the defaults above.
    pub fn new(roadmap: Handle<RoadmapAsset>) -> Self {
        Reach {
            roadmap,
            image_set: None,
            rest: None,
            joint_speed_deg_per_s: 90.0,
            min_move_secs: 0.3,
            hold_secs: 0.5,
            k: 10,
            joints: Vec::new(),
            axis: Vec3::Z,
        }
    }

    /// The roadmap's image set folder, given explicitly.
    pub fn with_image_set(mut self, dir: impl Into<PathBuf>) -> Self {
        self.image_set = Some(dir.into());
        self
    }

    /// The rest node.
    pub fn with_rest(mut self, node: NodeId) -> Self {
        self.rest = Some(node);
        self
    }

    /// The mean speed of the joint that moves most, degrees per second.
    pub fn with_speed(mut self, deg_per_s: f64) -> Self {
        self.joint_speed_deg_per_s = deg_per_s;
        self
    }

    /// The hold at the target, seconds.
    pub fn with_hold(mut self, secs: f64) -> Self {
        self.hold_secs = secs;
        self
    }

    /// The joint entities written every frame (shoulder, elbow, wrist).
    pub fn with_joints(mut self, joints: Vec<Entity>) -> Self {
        self.joints = joints;
        self
    }
}

/// What an arm is doing.
#[derive(Reflect, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReachPhase {
    /// At rest (or not ready yet).
    #[default]
    Idle,
    /// A request is being planned on the worker thread; the arm stays at rest.
    Planning,
    /// Moving along the planned path towards the target.
    Reaching,
    /// At the target, for [`Reach::hold_secs`].
    Holding,
    /// Moving back along the same path to the rest node.
    Returning,
}

/// The arm's joint angles this frame, in radians (the roadmap's shoulder, elbow and wrist
/// columns, counter-clockwise positive, each relative to the previous link), and its phase.
/// Always within the roadmap's joint limits.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq, Default)]
#[reflect(Component, Debug)]
pub struct ReachPose {
    /// Shoulder angle, radians.
    pub shoulder: f32,
    /// Elbow angle, radians.
    pub elbow: f32,
    /// Wrist angle, radians.
    pub wrist: f32,
    /// What the arm is doing.
    pub phase: ReachPhase,
}

/// What to reach.
#[derive(Debug, Clone)]
pub enum ReachTarget {
    /// A desired image of the hand (the `hand` view: the hand alone on the bare floor),
    /// rendered like the set's images.
    Hand(Arc<RgbImage>),
    /// A desired image of the whole arm (the `arm` view).
    Arm(Arc<RgbImage>),
    /// A node's hand image: reach where the hand looks as it does in that image.
    Node(NodeId),
    /// A point of the `hand` view in pixels from its top-left corner (x right, y down; pixel
    /// (i, j) has its centre at (i + 0.5, j + 0.5)): mapped through the set's own images to
    /// the node whose hand (its foreground against `background/hand.png`) is centred nearest
    /// it, within 3 pixels, whose hand image is then the target.
    Point(Vec2),
}

/// Asks an arm to reach `target` and come back. A request while the arm is busy (or before
/// it is ready) waits until it is at rest; a later request replaces a waiting one.
#[derive(Message, Debug, Clone)]
pub struct ReachRequest {
    /// The arm (the entity with [`Reach`]).
    pub entity: Entity,
    /// What to reach.
    pub target: ReachTarget,
}

/// An arm's body is learned and it rests at `rest`. A message, and an entity event on the
/// arm for observers.
#[derive(Message, EntityEvent, Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReachReady {
    /// The arm.
    pub entity: Entity,
    /// Its rest node.
    pub rest: NodeId,
}

/// A reach was planned and the arm starts moving. A message, and an entity event on the arm.
#[derive(Message, EntityEvent, Debug, Clone, PartialEq)]
pub struct ReachStarted {
    /// The arm.
    pub entity: Entity,
    /// The node the reach ends at.
    pub goal: NodeId,
    /// Nodes of the path, rest and goal included.
    pub nodes: usize,
    /// Planning time on the worker thread, milliseconds (target distances, search, edge
    /// checks).
    pub query_ms: f64,
}

/// A reach is over: the arm went to `goal`, held there and is back at rest. A message, and
/// an entity event on the arm.
#[derive(Message, EntityEvent, Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReachDone {
    /// The arm.
    pub entity: Entity,
    /// The node the reach went to.
    pub goal: NodeId,
}

/// A reach could not be planned (the core's error text: a target of another size, one no
/// image resembles, an unreachable one), or the arm's roadmap or image set could not be
/// used. The arm does not move. A message, and an entity event on the arm.
#[derive(Message, EntityEvent, Debug, Clone, PartialEq, Eq)]
pub struct ReachFailed {
    /// The arm.
    pub entity: Entity,
    /// Why.
    pub reason: String,
}

/// An arm's playback state (added with [`Reach`]).
#[derive(Component, Debug, Default)]
pub struct ReachState {
    worker: Option<Worker>,
    broken: Option<String>,
    rest: Option<NodeId>,
    rest_pose: [f64; 3],
    limits: [[f64; 2]; 3],
    pending: Option<ReachTarget>,
    phase: ReachPhase,
    pose_deg: [f64; 3],
    motion: Option<Motion>,
    hold_left: f64,
    goal: Option<NodeId>,
    path: Vec<NodeId>,
    query_ms: f64,
}

impl ReachState {
    /// What the arm is doing.
    pub fn phase(&self) -> ReachPhase {
        self.phase
    }

    /// Whether the body is learned and the arm can reach.
    pub fn is_ready(&self) -> bool {
        self.rest.is_some()
    }

    /// Why the arm cannot reach at all (its roadmap or image set), if so.
    pub fn error(&self) -> Option<&str> {
        self.broken.as_deref()
    }

    /// The rest node, once ready.
    pub fn rest(&self) -> Option<NodeId> {
        self.rest
    }

    /// The joint angles this frame in degrees, exactly as interpolated between the path's
    /// poses (the roadmap's columns: shoulder, elbow, wrist).
    pub fn pose_deg(&self) -> [f64; 3] {
        self.pose_deg
    }

    /// The current (or last) reach's goal node.
    pub fn goal(&self) -> Option<NodeId> {
        self.goal
    }

    /// The current (or last) reach's path, rest node first.
    pub fn path(&self) -> &[NodeId] {
        &self.path
    }

    /// The last plan's time on the worker thread, milliseconds.
    pub fn query_ms(&self) -> f64 {
        self.query_ms
    }
}

/// Eased motion along a polyline of joint poses (degrees): the arc length (the joint that
/// moves most per segment) follows a minimum-jerk profile, so the arm starts and stops at
/// rest and every frame lies on a straight joint-space segment between two path poses.
#[derive(Debug, Clone)]
struct Motion {
    poses: Vec<[f64; 3]>,
    /// Cumulative arc length at each pose.
    cum: Vec<f64>,
    duration: f64,
    t: f64,
}

impl Motion {
    fn new(poses: Vec<[f64; 3]>, speed: f64, min_secs: f64) -> Motion {
        let mut cum = vec![0.0];
        for w in poses.windows(2) {
            let d = (0..3)
                .map(|j| (w[1][j] - w[0][j]).abs())
                .fold(0.0, f64::max);
            cum.push(cum.last().copied().unwrap_or(0.0) + d);
        }
        let length = cum.last().copied().unwrap_or(0.0);
        let speed = if speed.is_finite() && speed > 0.0 {
            speed
        } else {
            90.0
        };
        let min_secs = if min_secs.is_finite() {
            min_secs.max(0.0)
        } else {
            0.0
        };
        Motion {
            poses,
            cum,
            duration: (length / speed).max(min_secs),
            t: 0.0,
        }
    }

    fn advance(&mut self, dt: f64) -> bool {
        self.t = (self.t + dt).min(self.duration);
        self.t >= self.duration
    }

    fn pose(&self) -> [f64; 3] {
        let last = *self.poses.last().expect("a motion has poses");
        if self.poses.len() < 2 || self.duration <= 0.0 || self.t >= self.duration {
            return last;
        }
        let x = self.t / self.duration;
        let ease = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
        let s = ease * self.cum.last().copied().unwrap_or(0.0);
        let i = self
            .cum
            .partition_point(|&c| c <= s)
            .clamp(1, self.poses.len() - 1);
        let (c0, c1) = (self.cum[i - 1], self.cum[i]);
        let f = if c1 > c0 { (s - c0) / (c1 - c0) } else { 1.0 };
        let (a, b) = (self.poses[i - 1], self.poses[i]);
        [0, 1, 2].map(|j| a[j] + f * (b[j] - a[j]))
    }
}

/// What a body's worker does for one arm; its one reply goes to `reply`, a channel of that
/// job's own (so that a worker that stops mid-job disconnects it).
enum Job {
    /// A new arm on the body: pick and check its rest node, answer [`Reply::Ready`].
    Bind {
        rest: Option<NodeId>,
        reply: Sender<Reply>,
    },
    /// Plan a reach from `from`.
    Plan {
        from: NodeId,
        target: ReachTarget,
        reply: Sender<Reply>,
    },
}

struct Planned {
    path: Vec<NodeId>,
    poses: Vec<[f64; 3]>,
    query_ms: f64,
}

enum Reply {
    Ready {
        rest: NodeId,
        rest_pose: [f64; 3],
        limits: [[f64; 2]; 3],
    },
    Broken(String),
    Planned(Result<Planned, String>),
}

/// An arm's link to its body's worker: the worker's job queue and the reply channel of the
/// arm's job in flight.
struct Worker {
    body: BodyKey,
    jobs: Sender<Job>,
    replies: Mutex<Receiver<Reply>>,
}

impl Worker {
    /// An arm on the body whose worker takes `jobs`, its bind job (rest node `rest`) sent;
    /// `None` when that worker has stopped.
    fn bind(body: BodyKey, jobs: Sender<Job>, rest: Option<NodeId>) -> Option<Worker> {
        let (reply, rx) = mpsc::channel();
        jobs.send(Job::Bind { rest, reply }).ok()?;
        Some(Worker {
            body,
            jobs,
            replies: Mutex::new(rx),
        })
    }

    /// Sends `job` (made with a fresh reply channel), which becomes the arm's job in flight;
    /// false when the body's worker has stopped.
    fn send(&mut self, job: impl FnOnce(Sender<Reply>) -> Job) -> bool {
        let (tx, rx) = mpsc::channel();
        self.replies = Mutex::new(rx);
        self.jobs.send(job(tx)).is_ok()
    }
}

/// Which body a worker learned: the roadmap (by its allocation: every arm of one loaded
/// asset shares it), the image-set folder and the target links `k`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct BodyKey {
    roadmap: usize,
    dir: PathBuf,
    k: usize,
}

/// The bodies' workers, one per [`BodyKey`]; the roadmap is held so that its address is not
/// reused while the entry lives. Entries no arm uses any more are dropped when an arm binds.
#[derive(Resource, Default)]
pub(crate) struct ReachBodies(HashMap<BodyKey, (Arc<Roadmap>, Sender<Job>)>);

impl std::fmt::Debug for Worker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Worker").finish_non_exhaustive()
    }
}

/// The `AssetPlugin` folder (absolute or under Bevy's base path) an asset-loaded roadmap's
/// image set is resolved under.
#[derive(Resource, Debug, Clone)]
pub(crate) struct ReachAssetRoot(PathBuf);

fn pose3(p: &[f64]) -> [f64; 3] {
    [0, 1, 2].map(|j| p.get(j).copied().unwrap_or(0.0))
}

/// A body's worker: learns the body, then serves its arms' jobs until every arm is gone.
fn run_worker(roadmap: Arc<Roadmap>, dir: PathBuf, k: usize, jobs: Receiver<Job>) {
    let body = match learn(&roadmap, &dir, k) {
        Ok(b) => b,
        Err(e) => {
            // Every arm of this body hears why, now and later.
            while let Ok(job) = jobs.recv() {
                let (Job::Bind { reply, .. } | Job::Plan { reply, .. }) = job;
                let _ = reply.send(Reply::Broken(e.clone()));
            }
            return;
        }
    };
    let mut planner = body.schema.planner(&body.scene);
    while let Ok(job) = jobs.recv() {
        match job {
            Job::Bind { rest, reply } => {
                let _ = reply.send(body.bind(&roadmap, rest));
            }
            Job::Plan {
                from,
                target,
                reply,
            } => {
                let t0 = std::time::Instant::now();
                let (set, hand, arm) = (&body.set, body.hand, body.arm);
                let target = match target {
                    ReachTarget::Hand(img) => Ok((img, hand)),
                    ReachTarget::Arm(img) => Ok((img, arm)),
                    ReachTarget::Node(u) if (u as usize) < set.len() => set
                        .load_image(hand, u as usize)
                        .map(|i| (Arc::new(i), hand))
                        .map_err(|e| e.to_string()),
                    ReachTarget::Node(u) => Err(format!(
                        "node {u} is not in the roadmap (it has {} nodes)",
                        set.len()
                    )),
                    ReachTarget::Point(p) => nearest_hand(&body.centroids, p).and_then(|u| {
                        set.load_image(hand, u as usize)
                            .map(|i| (Arc::new(i), hand))
                            .map_err(|e| e.to_string())
                    }),
                };
                let result = target.and_then(|(img, view)| {
                    planner
                        .reach(&Endpoint::Node(from), &img, view)
                        .map_err(|e| e.to_string())
                });
                let query_ms = t0.elapsed().as_secs_f64() * 1e3;
                let planned = result.map(|r| Planned {
                    poses: r.path.iter().map(|&u| pose3(roadmap.pose(u))).collect(),
                    path: r.path,
                    query_ms,
                });
                let _ = reply.send(Reply::Planned(planned));
            }
        }
    }
}

/// A body learned once for all its arms.
struct Body<'r> {
    schema: BodySchema<'r>,
    scene: visual_roadmap::reach::ReachScene,
    set: ImageSet,
    hand: usize,
    arm: usize,
    limits: [[f64; 2]; 3],
    /// Where each node's hand is in the `hand` view, for point targets.
    centroids: Vec<Option<[f32; 2]>>,
}

/// Learns the body of `roadmap` from its image set `dir`: self-contact, the free nodes, and
/// each node's hand centroid.
fn learn<'r>(roadmap: &'r Roadmap, dir: &std::path::Path, k: usize) -> Result<Body<'r>, String> {
    let params = roadmap.pose_params();
    if params.len() != 3 || roadmap.poses().is_none() {
        return Err(format!(
            "the roadmap has {} pose columns; a reaching arm needs a body-schema roadmap with three (shoulder_deg, elbow_deg, wrist_deg: `roadmap generate body`)",
            params.len()
        ));
    }
    let limits: [[f64; 2]; 3] = [0, 1, 2].map(|j| {
        params[j].limits.unwrap_or_else(|| {
            let vals = (0..roadmap.len()).map(|u| roadmap.pose(u as NodeId)[j]);
            let lo = vals.clone().fold(f64::INFINITY, f64::min);
            [lo, vals.fold(f64::NEG_INFINITY, f64::max)]
        })
    });
    let options = ReachOptions {
        k: k.max(1),
        ..ReachOptions::default()
    };
    let schema = BodySchema::open_with_set(roadmap, dir, options)
        .map_err(|e| format!("{}: {e}", dir.display()))?;
    let scene = schema.scene(None).map_err(|e| e.to_string())?;
    let hand = schema.view("hand").map_err(|e| e.to_string())?;
    let arm = schema.view("arm").map_err(|e| e.to_string())?;
    let set = ImageSet::open(dir).map_err(|e| e.to_string())?;
    // Where each node's hand is in the `hand` view (the centroid of its foreground against
    // the bare floor), for point targets.
    let centroids: Vec<Option<[f32; 2]>> = match set.load_background(hand) {
        Ok(Some(bg)) => (0..set.len())
            .into_par_iter()
            .map(|i| {
                let img = set.load_image(hand, i).ok()?;
                let m = foreground_mask(&img, &bg, DEFAULT_THRESHOLD).ok()?;
                let (mut sx, mut sy, mut n) = (0.0f64, 0.0f64, 0u64);
                let w = m.width();
                // Runs are half-open `[start, end)`; a pixel's centre is at +0.5.
                for &(start, end) in m.runs() {
                    for p in start..end {
                        sx += (p % w) as f64 + 0.5;
                        sy += (p / w) as f64 + 0.5;
                        n += 1;
                    }
                }
                (n > 0).then(|| [(sx / n as f64) as f32, (sy / n as f64) as f32])
            })
            .collect(),
        _ => vec![None; set.len()],
    };
    Ok(Body {
        schema,
        scene,
        set,
        hand,
        arm,
        limits,
        centroids,
    })
}

impl Body<'_> {
    /// An arm's rest node (`rest`, or the free node nearest the middle of the joint
    /// limits), checked free: [`Reply::Ready`], or why not.
    fn bind(&self, roadmap: &Roadmap, rest: Option<NodeId>) -> Reply {
        let free = |u: NodeId| self.scene.free.is_free(u);
        let rest = match rest {
            Some(u) if (u as usize) >= roadmap.len() => {
                return Reply::Broken(format!(
                    "rest node {u} is not in the roadmap (it has {} nodes)",
                    roadmap.len()
                ));
            }
            Some(u) if !free(u) => {
                return Reply::Broken(format!(
                    "rest node {u} ({}) is over the body (self-contact, learned from its image); rest at a free node",
                    roadmap.name(u)
                ));
            }
            Some(u) => u,
            None => {
                let mid = self.limits.map(|[lo, hi]| (lo + hi) / 2.0);
                let d = |u: NodeId| {
                    let p = roadmap.pose(u);
                    (0..3).map(|j| (p[j] - mid[j]).powi(2)).sum::<f64>()
                };
                match (0..roadmap.len() as NodeId)
                    .filter(|&u| free(u))
                    .min_by(|&a, &b| d(a).total_cmp(&d(b)))
                {
                    Some(u) => u,
                    None => {
                        return Reply::Broken("every node of the roadmap is over the body".into());
                    }
                }
            }
        };
        Reply::Ready {
            rest,
            rest_pose: pose3(roadmap.pose(rest)),
            limits: self.limits,
        }
    }
}

/// The node whose hand centroid is nearest `p`, or an error naming the nearest when none is
/// within [`POINT_TOLERANCE_PX`].
fn nearest_hand(centroids: &[Option<[f32; 2]>], p: Vec2) -> Result<NodeId, String> {
    let best = centroids
        .iter()
        .enumerate()
        .filter_map(|(u, c)| c.map(|c| (u, Vec2::from(c).distance(p))))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    match best {
        Some((u, d)) if d <= POINT_TOLERANCE_PX => Ok(u as NodeId),
        Some((u, d)) => Err(format!(
            "no pose of the roadmap puts its hand near pixel ({:.1}, {:.1}) of the `hand` view: the nearest, node {u}, is centred {d:.1} pixels away (more than {POINT_TOLERANCE_PX}); give a point the arm can reach",
            p.x, p.y
        )),
        None => Err(
            "no image of the `hand` view shows a hand (or background/hand.png is missing)".into(),
        ),
    }
}

/// How far (pixels of the `hand` view) the nearest hand centroid may lie from a point target.
const POINT_TOLERANCE_PX: f32 = 3.0;

/// Where an arm's image set is.
fn image_set_dir(
    reach: &Reach,
    roadmap: &Roadmap,
    server: &AssetServer,
    root: Option<&ReachAssetRoot>,
) -> PathBuf {
    if let Some(dir) = &reach.image_set {
        return dir.clone();
    }
    match (server.get_path(reach.roadmap.id()), root) {
        (Some(_), Some(root)) => root.0.join(roadmap.image_set_path()),
        _ => roadmap.image_set_path(),
    }
}

/// Sync: starts a worker for each arm whose roadmap has loaded.
pub(crate) fn bind_arms(
    mut commands: Commands,
    assets: Res<Assets<RoadmapAsset>>,
    server: Res<AssetServer>,
    root: Option<Res<ReachAssetRoot>>,
    mut bodies: ResMut<ReachBodies>,
    mut arms: Query<(Entity, &Reach, &mut ReachState)>,
    mut failed: MessageWriter<ReachFailed>,
) {
    let unbound = |s: &ReachState| s.worker.is_none() && s.broken.is_none();
    if !arms.iter().any(|(_, _, s)| unbound(s)) {
        return;
    }
    // The bodies the bound arms use; the others (their arms despawned, their asset
    // reloaded) are dropped when a new body is needed, which ends their workers.
    let used: std::collections::HashSet<BodyKey> = arms
        .iter()
        .filter_map(|(_, _, s)| s.worker.as_ref().map(|w| w.body.clone()))
        .collect();
    let mut pruned = false;
    for (entity, reach, mut state) in &mut arms {
        if !unbound(&state) {
            continue;
        }
        // The arm cannot reach at all: say why, once.
        let mut broken = |state: &mut ReachState, reason: String| {
            let ev = ReachFailed { entity, reason };
            state.broken = Some(ev.reason.clone());
            failed.write(ev.clone());
            commands.trigger(ev);
        };
        let Some(asset) = assets.get(&reach.roadmap) else {
            if let Some(LoadState::Failed(e)) = server.get_load_state(reach.roadmap.id()) {
                broken(&mut state, format!("the arm's roadmap did not load: {e}"));
            }
            continue;
        };
        let roadmap = Arc::clone(&asset.roadmap);
        let dir = image_set_dir(reach, &roadmap, &server, root.as_deref());
        let key = BodyKey {
            roadmap: Arc::as_ptr(&roadmap) as usize,
            dir: dir.clone(),
            k: reach.k,
        };
        let jobs = match bodies.0.get(&key) {
            Some((_, jobs)) => Ok(jobs.clone()),
            None => {
                if !pruned {
                    pruned = true;
                    bodies.0.retain(|k, _| used.contains(k));
                }
                let (jobs, job_rx) = mpsc::channel();
                let (rm, d, k) = (Arc::clone(&roadmap), dir.clone(), reach.k);
                std::thread::Builder::new()
                    .name(format!("reach body {}", dir.display()))
                    .spawn(move || run_worker(rm, d, k, job_rx))
                    .map(|_| {
                        bodies.0.insert(key.clone(), (roadmap, jobs.clone()));
                        jobs
                    })
            }
        };
        let bound = jobs
            .map_err(|e| format!("cannot start the arm's planning thread: {e}"))
            .and_then(|jobs| {
                Worker::bind(key, jobs, reach.rest)
                    .ok_or_else(|| "the arm's planning thread stopped".to_string())
            });
        match bound {
            Ok(worker) => state.worker = Some(worker),
            Err(reason) => broken(&mut state, reason),
        }
    }
}

/// What [`step_arms`] writes.
#[derive(bevy::ecs::system::SystemParam)]
pub(crate) struct ReachWriters<'w, 's> {
    commands: Commands<'w, 's>,
    ready: MessageWriter<'w, ReachReady>,
    started: MessageWriter<'w, ReachStarted>,
    done: MessageWriter<'w, ReachDone>,
    failed: MessageWriter<'w, ReachFailed>,
}

impl ReachWriters<'_, '_> {
    fn failed(&mut self, entity: Entity, reason: String) {
        let ev = ReachFailed { entity, reason };
        self.failed.write(ev.clone());
        self.commands.trigger(ev);
    }
}

/// Step: requests in, worker replies, playback advanced by the frame time.
pub(crate) fn step_arms(
    time: Res<Time>,
    settings: Res<VisualRoadmapSettings>,
    mut requests: MessageReader<ReachRequest>,
    mut arms: Query<(Entity, &Reach, &mut ReachState, &mut ReachPose)>,
    mut out: ReachWriters,
) {
    for req in requests.read() {
        match arms.get_mut(req.entity) {
            Ok((_, _, mut state, _)) => state.pending = Some(req.target.clone()),
            Err(_) => out.failed(
                req.entity,
                format!(
                    "entity {} has no Reach component: add one before sending reach requests",
                    req.entity
                ),
            ),
        }
    }
    let dt = settings.frame_dt(time.delta_secs_f64());
    for (entity, reach, mut state, mut pose) in &mut arms {
        let state = &mut *state;
        let replies: Vec<Reply> = match &state.worker {
            Some(w) => {
                let rx = w.replies.lock().unwrap_or_else(|p| p.into_inner());
                let mut v = Vec::new();
                loop {
                    match rx.try_recv() {
                        Ok(r) => v.push(r),
                        Err(TryRecvError::Empty) => break,
                        Err(TryRecvError::Disconnected) => {
                            // The job's channel closed without its reply: the worker
                            // stopped while learning or planning (it panicked), and the arm
                            // cannot reach any more. (After its reply a job's channel is
                            // closed too, and the arm no longer waits on it.)
                            let waiting =
                                state.rest.is_none() || state.phase == ReachPhase::Planning;
                            if waiting && v.is_empty() && state.broken.is_none() {
                                v.push(Reply::Broken("the arm's planning thread stopped".into()));
                            }
                            break;
                        }
                    }
                }
                v
            }
            None => Vec::new(),
        };
        for reply in replies {
            match reply {
                Reply::Ready {
                    rest,
                    rest_pose,
                    limits,
                } => {
                    state.rest = Some(rest);
                    state.rest_pose = rest_pose;
                    state.limits = limits;
                    state.pose_deg = rest_pose;
                    let ev = ReachReady { entity, rest };
                    out.ready.write(ev);
                    out.commands.trigger(ev);
                }
                Reply::Broken(reason) => {
                    state.broken = Some(reason.clone());
                    state.pending = None;
                    state.phase = ReachPhase::Idle;
                    out.failed(entity, reason);
                }
                Reply::Planned(Ok(p)) => {
                    let goal = *p.path.last().expect("a reach has at least the start");
                    state.goal = Some(goal);
                    state.query_ms = p.query_ms;
                    let ev = ReachStarted {
                        entity,
                        goal,
                        nodes: p.path.len(),
                        query_ms: p.query_ms,
                    };
                    state.path = p.path;
                    state.motion = Some(Motion::new(
                        p.poses,
                        reach.joint_speed_deg_per_s,
                        reach.min_move_secs,
                    ));
                    state.phase = ReachPhase::Reaching;
                    out.started.write(ev.clone());
                    out.commands.trigger(ev);
                }
                Reply::Planned(Err(reason)) => {
                    state.phase = ReachPhase::Idle;
                    state.pose_deg = state.rest_pose;
                    out.failed(entity, reason);
                }
            }
        }
        if let Some(reason) = &state.broken {
            if state.pending.take().is_some() {
                let reason = reason.clone();
                out.failed(entity, reason);
            }
        } else if let (Some(rest), ReachPhase::Idle) = (state.rest, state.phase)
            && let Some(target) = state.pending.take()
            && let Some(w) = &mut state.worker
        {
            if w.send(|reply| Job::Plan {
                from: rest,
                target,
                reply,
            }) {
                state.phase = ReachPhase::Planning;
            } else {
                out.failed(entity, "the arm's planning thread stopped".into());
            }
        }
        if let Some(dt) = dt {
            advance(entity, reach, state, dt, &mut out);
        }
        let lim = state.limits;
        let q = [0, 1, 2].map(|j| {
            let [lo, hi] = lim[j];
            if lo <= hi {
                state.pose_deg[j].clamp(lo, hi)
            } else {
                state.pose_deg[j]
            }
        });
        if state.rest.is_some() {
            state.pose_deg = q;
        }
        let new = ReachPose {
            shoulder: state.pose_deg[0].to_radians() as f32,
            elbow: state.pose_deg[1].to_radians() as f32,
            wrist: state.pose_deg[2].to_radians() as f32,
            phase: state.phase,
        };
        pose.set_if_neq(new);
    }
}

/// Moves one arm on by `dt` seconds through its phases.
fn advance(entity: Entity, reach: &Reach, state: &mut ReachState, dt: f64, out: &mut ReachWriters) {
    match state.phase {
        ReachPhase::Reaching | ReachPhase::Returning => {
            let Some(m) = state.motion.as_mut() else {
                state.phase = ReachPhase::Idle;
                return;
            };
            let ended = m.advance(dt);
            state.pose_deg = m.pose();
            if !ended {
                return;
            }
            if state.phase == ReachPhase::Reaching {
                state.phase = ReachPhase::Holding;
                state.hold_left = if reach.hold_secs.is_finite() {
                    reach.hold_secs.max(0.0)
                } else {
                    0.0
                };
            } else {
                state.motion = None;
                state.pose_deg = state.rest_pose;
                state.phase = ReachPhase::Idle;
                let ev = ReachDone {
                    entity,
                    goal: state.goal.unwrap_or(0),
                };
                out.done.write(ev);
                out.commands.trigger(ev);
            }
        }
        ReachPhase::Holding => {
            state.hold_left -= dt;
            if state.hold_left > 0.0 {
                return;
            }
            let back: Vec<[f64; 3]> = match &state.motion {
                Some(m) => m.poses.iter().rev().copied().collect(),
                None => vec![state.rest_pose],
            };
            state.motion = Some(Motion::new(
                back,
                reach.joint_speed_deg_per_s,
                reach.min_move_secs,
            ));
            state.phase = ReachPhase::Returning;
        }
        ReachPhase::Idle | ReachPhase::Planning => {}
    }
}

/// Writeback: the joint entities' rotations.
pub(crate) fn write_arm_joints(
    arms: Query<(&Reach, &ReachPose), Changed<ReachPose>>,
    mut transforms: Query<&mut Transform>,
) {
    for (reach, pose) in &arms {
        let axis = reach.axis.try_normalize().unwrap_or(Vec3::Z);
        for (&joint, angle) in reach
            .joints
            .iter()
            .zip([pose.shoulder, pose.elbow, pose.wrist])
        {
            if let Ok(mut t) = transforms.get_mut(joint) {
                t.rotation = Quat::from_axis_angle(axis, angle);
            }
        }
    }
}

/// Reaching arms ([`Reach`]): a worker thread per body (roadmap, image set, `k`), shared by
/// the arms on it, learns the body from the roadmap's image set once and plans each
/// [`ReachRequest`] with the core's body schema; the arm plays the
/// joint path there and back. [`ReachReady`], [`ReachStarted`], [`ReachDone`],
/// [`ReachFailed`] out. Needs [`RoadmapAssetPlugin`](crate::RoadmapAssetPlugin) added before
/// it.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReachPlugin;

impl Plugin for ReachPlugin {
    fn build(&self, app: &mut App) {
        if !app.is_plugin_added::<crate::RoadmapAssetPlugin>() {
            panic!(
                "ReachPlugin needs RoadmapAssetPlugin: add RoadmapAssetPlugin before ReachPlugin \
                 (or add VisualRoadmapPlugins / VisualRoadmapPlugin, which add both in order)"
            );
        }
        let folder = app
            .get_added_plugins::<AssetPlugin>()
            .first()
            .map(|p| p.file_path.clone())
            .unwrap_or_else(|| "assets".into());
        app.insert_resource(ReachAssetRoot(
            FileAssetReader::get_base_path().join(folder),
        ))
        .init_resource::<ReachBodies>()
        .register_type::<ReachPose>()
        .register_type::<ReachPhase>()
        .add_message::<ReachRequest>()
        .add_message::<ReachReady>()
        .add_message::<ReachStarted>()
        .add_message::<ReachDone>()
        .add_message::<ReachFailed>()
        .add_systems(
            PostUpdate,
            (
                bind_arms.in_set(VisualRoadmapSystems::Sync),
                step_arms.in_set(VisualRoadmapSystems::Step),
                write_arm_joints.in_set(VisualRoadmapSystems::Writeback),
            ),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::Motion;

    #[test]
    fn motion_eases_along_the_path_and_ends_on_its_last_pose() {
        let poses = vec![[0.0, 0.0, 0.0], [30.0, 10.0, 0.0], [30.0, 10.0, -60.0]];
        // Arc length 30 + 60 = 90 degrees at 90 deg/s: one second.
        let mut m = Motion::new(poses.clone(), 90.0, 0.3);
        assert!((m.duration - 1.0).abs() < 1e-12);
        let (mut prev, mut steps) = (poses[0], Vec::new());
        assert_eq!(m.pose(), poses[0]);
        let mut ended = false;
        while !ended {
            ended = m.advance(0.01);
            let q = m.pose();
            // Every frame lies on one of the two segments.
            let on_first = q[2] == 0.0 && (q[1] - q[0] / 3.0).abs() < 1e-9;
            let on_second = q[0] == 30.0 && q[1] == 10.0;
            assert!(on_first || on_second, "{q:?}");
            let step = (0..3).map(|j| (q[j] - prev[j]).abs()).fold(0.0, f64::max);
            steps.push(step);
            prev = q;
        }
        assert_eq!(prev, poses[2]);
        // Minimum jerk: starts and stops slowly, peaks at 1.875 x the mean speed mid-way.
        let peak = steps.iter().copied().fold(0.0, f64::max);
        assert!(
            steps[0] < 0.05 && steps[steps.len() - 1] < 0.05,
            "{steps:?}"
        );
        assert!((peak - 1.875 * 0.9).abs() < 0.02, "peak {peak}");
    }

    #[test]
    fn a_one_pose_or_zero_length_motion_stays_put() {
        let mut m = Motion::new(vec![[5.0, 6.0, 7.0]], 90.0, 0.3);
        assert!((m.duration - 0.3).abs() < 1e-12);
        m.advance(0.1);
        assert_eq!(m.pose(), [5.0, 6.0, 7.0]);
        let mut m = Motion::new(vec![[1.0, 2.0, 3.0]; 3], f64::NAN, f64::NAN);
        assert_eq!(m.duration, 0.0);
        assert!(m.advance(0.0));
        assert_eq!(m.pose(), [1.0, 2.0, 3.0]);
    }
}
