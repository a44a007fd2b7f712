//! Per-avatar playback: an [`IdleCursor`] advances through gaze shifts, dwells with
//! fixational micro-motion and look-at interruptions, yielding a [`Sample`] per frame.

use super::config::{MAX_ANTI_REPEAT, Personality};
use super::markov::draw;
use super::model::{IdleModel, Inner};
use super::{IdleError, MAX_POSE_PARAMS};
use crate::graph::NodeId;
use crate::imageset::pose::{wrap, wrapped_distance};
use rand::rand_core::impls::fill_bytes_via_next;
use rand::{Rng, RngCore, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

/// At most this many motion events (shift / dwell / micro-move boundaries) are processed by
/// one `advance`; time beyond them is skipped (a huge `dt` is a jump, not a replay).
pub const MAX_EVENTS_PER_ADVANCE: usize = 256;
/// Shortest motion or dwell, seconds (keeps every event's time positive).
const MIN_SECS: f64 = 1e-3;
/// Peak speed of the minimum-jerk profile relative to its mean speed.
const PEAK_OVER_MEAN: f64 = 1.875;

/// SplitMix64: 8 bytes of state, fully specified (outputs are identical on every platform
/// and every crate version); seeded through `ChaCha8Rng`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct SplitMix64(u64);

impl RngCore for SplitMix64 {
    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    #[inline]
    fn next_u32(&mut self) -> u32 {
        (self.next_u64() >> 32) as u32
    }
    fn fill_bytes(&mut self, dst: &mut [u8]) {
        fill_bytes_via_next(self, dst)
    }
}

/// What the avatar is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Phase {
    /// Moving the head from one gaze target to the next.
    Shifting,
    /// Looking at the target (with fixational micro-motion).
    Dwelling,
}

/// A pose of at most [`MAX_POSE_PARAMS`] values, stored inline (no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseValues {
    len: u8,
    values: [f64; MAX_POSE_PARAMS],
}

impl PoseValues {
    /// The values, in the roadmap's pose-column order; angles in [-half turn, half turn).
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len as usize]
    }
}

/// One frame of playback.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The node whose image to show (the nearest waypoint while moving).
    pub node: NodeId,
    /// The smooth pose, when the roadmap has poses.
    pub pose: Option<PoseValues>,
    /// Category index (into [`IdleModel::categories`]) being looked at, or shifted to.
    pub category: u16,
    /// Shifting or dwelling.
    pub phase: Phase,
    /// Whether this is a look-at interruption (shift to it, or hold on it).
    pub looking_at: bool,
}

/// Counters of one cursor.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct CursorStats {
    /// Gaze shifts started.
    pub shifts: u32,
    /// Micro-moves made.
    pub micro_moves: u32,
    /// Target draws skipped because the target could not be reached.
    pub unreachable_targets: u32,
    /// Rebinds to another model.
    pub rebinds: u32,
    /// Calls whose `dt` held more than [`MAX_EVENTS_PER_ADVANCE`] events (time skipped).
    pub skipped_advances: u32,
}

/// How a look-at request went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LookAt {
    /// The avatar turns towards the node and holds there.
    Started {
        /// The node looked at (nearest the requested pose).
        node: NodeId,
    },
    /// The node is not reachable from where the avatar is; idling goes on (counted).
    Unreachable {
        /// The node nearest the requested pose.
        node: NodeId,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Shift,
    Micro,
    LookShift,
    Dwell,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Route {
    Tree(u32),
    Edge(NodeId),
    Explicit(u32),
}

/// One avatar's playback state. Small (see [`IdleCursor::STATE_BYTES`]) and allocation-free
/// in steady state (look-at requests may allocate their path once).
///
/// Same model + seed + personality + `dt` sequence => identical samples.
#[derive(Debug, Clone)]
pub struct IdleCursor {
    rng: SplitMix64,
    fingerprint: u64,
    origin: [f64; MAX_POSE_PARAMS],
    last_pose: [f64; MAX_POSE_PARAMS],
    seg_start: f64,
    seg_len: f64,
    total: f64,
    elapsed: f64,
    duration: f64,
    dwell_left: f64,
    next_micro: f64,
    hold_secs: f64,
    path_buf: Vec<NodeId>,
    personality: Personality,
    stats: CursorStats,
    route: Route,
    origin_node: NodeId,
    from_node: NodeId,
    to_node: NodeId,
    goal: NodeId,
    node: NodeId,
    shown: NodeId,
    anchor: NodeId,
    recent: [NodeId; MAX_ANTI_REPEAT],
    category: u16,
    state: State,
    first_segment: bool,
    holding: bool,
    looking: bool,
    recent_pos: u8,
    p: u8,
}

#[inline]
fn ease(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

impl IdleCursor {
    /// Bytes of one cursor (`size_of::<IdleCursor>()`), not counting a look-at path buffer.
    pub const STATE_BYTES: usize = std::mem::size_of::<IdleCursor>();

    /// A cursor for one avatar: starts dwelling at a random target of a category drawn from
    /// the model's sequence.
    pub fn new(model: &IdleModel, seed: u64, personality: Personality) -> IdleCursor {
        let m = &*model.inner;
        let mut rng = SplitMix64(rand_chacha::ChaCha8Rng::seed_from_u64(seed).next_u64());
        let c = draw(&m.first_cdf, rng.random::<f64>());
        let (lo, hi) = (m.pool_start[c], m.pool_start[c + 1]);
        let node = if hi > lo {
            m.trees.root(rng.random_range(lo..hi))
        } else {
            0
        };
        let mut cur = IdleCursor {
            rng,
            fingerprint: m.fingerprint,
            origin: [0.0; MAX_POSE_PARAMS],
            last_pose: [0.0; MAX_POSE_PARAMS],
            seg_start: 0.0,
            seg_len: 0.0,
            total: 0.0,
            elapsed: 0.0,
            duration: 0.0,
            dwell_left: 0.0,
            next_micro: 0.0,
            hold_secs: 0.0,
            path_buf: Vec::new(),
            personality: personality.sanitised(),
            stats: CursorStats::default(),
            route: Route::Edge(node),
            origin_node: node,
            from_node: node,
            to_node: node,
            goal: node,
            node,
            shown: node,
            anchor: node,
            recent: [NodeId::MAX; MAX_ANTI_REPEAT],
            category: m.node_cat[node as usize],
            state: State::Dwell,
            first_segment: false,
            holding: false,
            looking: false,
            recent_pos: 0,
            p: m.p as u8,
        };
        cur.category = c as u16;
        cur.set_pose_at(m, node);
        cur.start_dwell(m, None);
        // Desynchronise avatars: start somewhere inside the first dwell.
        cur.dwell_left *= cur.rng.random::<f64>();
        cur
    }

    /// The counters.
    pub fn stats(&self) -> CursorStats {
        self.stats
    }

    /// The personality in use.
    pub fn personality(&self) -> Personality {
        self.personality
    }

    fn set_pose_at(&mut self, m: &Inner, u: NodeId) {
        let pose = m.pose(u);
        self.last_pose[..pose.len()].copy_from_slice(pose);
    }

    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    fn exp_draw(&mut self, mean: f64) -> f64 {
        (-mean * (1.0 - self.rng.random::<f64>()).ln()).max(MIN_SECS)
    }

    fn start_dwell(&mut self, m: &Inner, hold: Option<f64>) {
        self.state = State::Dwell;
        self.anchor = self.node;
        self.holding = hold.is_some();
        self.looking = hold.is_some();
        self.dwell_left = match hold {
            Some(h) => h.max(MIN_SECS),
            None => {
                let z = self.normal();
                let d =
                    m.dwell[self.category as usize].sample(z) * self.personality.dwell_scale as f64;
                d.max(MIN_SECS)
            }
        };
        let mean = m.config.micro.interval_mean_secs;
        self.next_micro = self.exp_draw(mean);
    }

    /// Starts a polyline motion from the current pose along `route`, whose first waypoint is
    /// `first` and last `goal`, timed from its amplitude (`min_secs` for micro-moves).
    #[allow(clippy::too_many_arguments)] // one private constructor of a motion, all fields needed
    fn begin(
        &mut self,
        m: &Inner,
        route: Route,
        first: NodeId,
        goal: NodeId,
        state: State,
        min_secs: f64,
        speed: f64,
    ) {
        self.origin = self.last_pose;
        self.origin_node = self.shown;
        self.route = route;
        self.from_node = self.shown;
        self.to_node = first;
        self.first_segment = true;
        self.goal = goal;
        self.seg_start = 0.0;
        self.seg_len = self.origin_len(m, first);
        // Amplitude: walk the route once (O(hops)).
        let mut total = self.seg_len;
        let mut a = first;
        let mut k = 0u32;
        while let Some(b) = self.next_waypoint(m, a, &mut k) {
            total += m.hop_len(a, b);
            a = b;
        }
        self.total = total;
        let s = &m.config.shift;
        let (main, peak) = if m.poses.is_some() {
            (
                s.base_secs + s.secs_per_rad * total,
                s.peak_speed_rad_per_sec,
            )
        } else {
            (s.base_secs + s.secs_per_hop * total, s.peak_hops_per_sec)
        };
        let wanted = (if state == State::Micro {
            min_secs
        } else {
            main
        }) / speed.max(1e-6);
        self.duration = wanted.max(PEAK_OVER_MEAN * total / peak).max(MIN_SECS);
        self.elapsed = 0.0;
        self.state = state;
    }

    fn origin_len(&self, m: &Inner, first: NodeId) -> f64 {
        if m.poses.is_some() {
            wrapped_distance(&m.params, &self.origin[..m.p], m.pose(first))
        } else if first == self.origin_node {
            0.0
        } else {
            1.0
        }
    }

    /// The waypoint after `a` on the current route (`k` counts explicit-path positions).
    #[inline]
    fn next_waypoint(&self, m: &Inner, a: NodeId, k: &mut u32) -> Option<NodeId> {
        match self.route {
            Route::Tree(t) => m.trees.next_hop(&m.graph, t as usize, a),
            Route::Edge(_) => None,
            Route::Explicit(_) => {
                *k += 1;
                self.path_buf.get(*k as usize).copied()
            }
        }
    }

    fn remember(&mut self, node: NodeId) {
        let r = self.recent.len();
        self.recent[self.recent_pos as usize % r] = node;
        self.recent_pos = ((self.recent_pos as usize + 1) % r) as u8;
    }

    fn recently(&self, m: &Inner, node: NodeId) -> bool {
        let k = m.config.targets.anti_repeat;
        (1..=k).any(|i| {
            let j = (self.recent_pos as usize + MAX_ANTI_REPEAT - i) % MAX_ANTI_REPEAT;
            self.recent[j] == node
        })
    }

    /// Chooses the next category and target and starts the shift from the resting node.
    fn start_shift(&mut self, m: &Inner) -> bool {
        let u = self.node;
        let prev = self.category as usize;
        let amp = self.personality.amplitude_scale;
        for attempt in 0..6 {
            let c = draw(
                &m.next_cdf[prev.min(m.next_cdf.len() - 1)],
                self.rng.random::<f64>(),
            );
            let (lo, hi) = (m.pool_start[c], m.pool_start[c + 1]);
            if hi == lo {
                continue;
            }
            let pool = hi - lo;
            let strict = pool > m.config.targets.anti_repeat + 1;
            let mut best: Option<(usize, f64)> = None;
            let mut found = 0;
            for _ in 0..12 {
                let t = self.rng.random_range(lo..hi);
                let root = m.trees.root(t);
                if root == u || (strict && self.recently(m, root)) {
                    continue;
                }
                if !m.trees.reaches(t, u) {
                    self.stats.unreachable_targets += 1;
                    continue;
                }
                found += 1;
                if amp == 1.0 {
                    best = Some((t, 0.0));
                    break;
                }
                let d = if m.poses.is_some() {
                    wrapped_distance(&m.params, m.pose(u), m.pose(root))
                } else {
                    self.rng.random::<f64>()
                };
                let better = match best {
                    None => true,
                    Some((_, bd)) => (amp < 1.0 && d < bd) || (amp > 1.0 && d > bd),
                };
                if better {
                    best = Some((t, d));
                }
                if found == 3 {
                    break;
                }
            }
            if let Some((t, _)) = best {
                let root = m.trees.root(t);
                let speed = self.personality.speed_scale as f64
                    * m.pair_scale[prev * m.categories.len() + c];
                self.category = c as u16;
                self.looking = false;
                self.holding = false;
                self.remember(root);
                self.stats.shifts += 1;
                self.begin(m, Route::Tree(t as u32), u, root, State::Shift, 0.0, speed);
                return true;
            }
            let _ = attempt;
        }
        false
    }

    fn start_micro(&mut self, m: &Inner) {
        let u = self.node;
        let a = self.anchor;
        let ca = m.node_cat[a as usize];
        let mut pick = None;
        let mut seen = 0u32;
        for &v in m.graph.neighbor_ids(u) {
            if v == u || m.node_cat[v as usize] != ca {
                continue;
            }
            if v != a && m.graph.edge_weight(a, v).is_none() {
                continue;
            }
            seen += 1;
            if self.rng.random_range(0..seen) == 0 {
                pick = Some(v);
            }
        }
        let mean = m.config.micro.interval_mean_secs;
        match pick {
            Some(v) => {
                self.stats.micro_moves += 1;
                let secs = m.config.micro.move_secs;
                self.begin(
                    m,
                    Route::Edge(v),
                    v,
                    v,
                    State::Micro,
                    secs,
                    self.personality.speed_scale as f64,
                );
            }
            None => self.next_micro = self.exp_draw(mean),
        }
    }

    fn finish_motion(&mut self, m: &Inner) {
        let was = self.state;
        self.node = self.goal;
        self.shown = self.goal;
        self.set_pose_at(m, self.goal);
        match was {
            State::Shift => self.start_dwell(m, None),
            State::LookShift => {
                self.category = m.node_cat[self.goal as usize];
                self.start_dwell(m, Some(self.hold_secs))
            }
            State::Micro => {
                self.state = State::Dwell;
                let mean = m.config.micro.interval_mean_secs;
                self.next_micro = self.exp_draw(mean);
            }
            State::Dwell => {}
        }
    }

    fn end_dwell(&mut self, m: &Inner) {
        if !self.start_shift(m) {
            // Nowhere reachable to go: keep looking at what we look at.
            self.category = m.node_cat[self.node as usize];
            self.start_dwell(m, None);
        }
    }

    /// Advances by `dt_secs` (any value: negative or NaN count as 0, a huge one is a jump)
    /// and returns the new frame. A model other than the one the cursor was built on (a
    /// different fingerprint) triggers [`IdleCursor::rebind`] first.
    ///
    /// # Complexity
    /// O(1) amortised per call: O(path length) when a shift starts, O(degree) for a
    /// micro-move; no allocation.
    pub fn advance(&mut self, model: &IdleModel, dt_secs: f64) -> Sample {
        if model.inner.fingerprint != self.fingerprint {
            self.rebind(model);
        }
        let m = &*model.inner;
        let mut left = if dt_secs.is_finite() && dt_secs > 0.0 {
            dt_secs
        } else {
            0.0
        };
        let mut events = 0;
        loop {
            if events == MAX_EVENTS_PER_ADVANCE {
                self.stats.skipped_advances += 1;
                break;
            }
            match self.state {
                State::Shift | State::Micro | State::LookShift => {
                    let need = self.duration - self.elapsed;
                    if left < need {
                        self.elapsed += left;
                        if self.state == State::Micro {
                            self.dwell_left -= left;
                        }
                        break;
                    }
                    left -= need;
                    if self.state == State::Micro {
                        self.dwell_left -= need;
                    }
                    self.finish_motion(m);
                }
                State::Dwell => {
                    let micro = m.config.micro.enabled;
                    let until = if micro {
                        self.dwell_left.min(self.next_micro)
                    } else {
                        self.dwell_left
                    };
                    if left < until {
                        self.dwell_left -= left;
                        self.next_micro -= left;
                        break;
                    }
                    let until = until.max(0.0);
                    left -= until;
                    self.dwell_left -= until;
                    self.next_micro -= until;
                    if self.dwell_left <= 0.0 {
                        self.end_dwell(m);
                    } else {
                        self.start_micro(m);
                    }
                }
            }
            events += 1;
        }
        self.sample(m)
    }

    /// The frame at the current time, without advancing.
    fn sample(&mut self, m: &Inner) -> Sample {
        let phase = match self.state {
            State::Shift | State::LookShift => Phase::Shifting,
            State::Micro | State::Dwell => Phase::Dwelling,
        };
        let p = m.p;
        if matches!(self.state, State::Dwell) {
            // last_pose already holds the node's pose (set when the motion finished).
            self.shown = self.node;
        } else {
            let s = self.total * ease(self.elapsed / self.duration);
            let mut k = match self.route {
                Route::Explicit(k) => k,
                _ => 0,
            };
            while s > self.seg_start + self.seg_len {
                let Some(next) = self.next_waypoint(m, self.to_node, &mut k) else {
                    break;
                };
                self.seg_start += self.seg_len;
                self.seg_len = m.hop_len(self.to_node, next);
                self.from_node = self.to_node;
                self.to_node = next;
                self.first_segment = false;
            }
            if let Route::Explicit(_) = self.route {
                self.route = Route::Explicit(k);
            }
            let f = if self.seg_len > 0.0 {
                ((s - self.seg_start) / self.seg_len).clamp(0.0, 1.0)
            } else {
                1.0
            };
            self.shown = if f < 0.5 {
                self.from_node
            } else {
                self.to_node
            };
            if p > 0 {
                let to = m.pose(self.to_node);
                let from: &[f64] = if self.first_segment {
                    &self.origin[..p]
                } else {
                    m.pose(self.from_node)
                };
                let mut out = [0.0; MAX_POSE_PARAMS];
                for j in 0..p {
                    let prm = &m.params[j];
                    // The short way round only for a wrapping column: a limited one moves
                    // straight, never through its limit.
                    let v = from[j] + f * prm.wrapped_delta(from[j], to[j]);
                    out[j] = if prm.wraps { wrap(prm.kind, v) } else { v };
                }
                self.last_pose = out;
            }
        }
        let category = if self.looking && self.state == State::LookShift {
            m.node_cat[self.goal as usize]
        } else {
            self.category
        };
        Sample {
            node: self.shown,
            pose: (p > 0).then_some(PoseValues {
                len: p as u8,
                values: self.last_pose,
            }),
            category,
            phase,
            looking_at: self.looking,
        }
    }

    /// Interrupts idling: turn towards the node nearest `pose` (e.g. towards a passer-by),
    /// hold there for `hold_secs`, then resume idling.
    ///
    /// Errors when the model has no poses, the pose has the wrong length or a non-finite
    /// value, or `hold_secs` is negative / not finite.
    ///
    /// # Complexity
    /// O(n p) to find the node plus one Dijkstra, O((n + m) log n); allocates the path.
    pub fn look_at_pose(
        &mut self,
        model: &IdleModel,
        pose: &[f64],
        hold_secs: f64,
    ) -> Result<LookAt, IdleError> {
        if !model.has_poses() {
            return Err(IdleError::NoPoses);
        }
        if pose.len() != model.inner.p {
            return Err(IdleError::PoseLength {
                got: pose.len(),
                want: model.inner.p,
            });
        }
        if let Some(x) = pose.iter().find(|x| !x.is_finite()) {
            return Err(IdleError::BadLookAt { value: *x });
        }
        let node = model.nearest_node(pose).unwrap_or(0);
        self.look_at_node(model, node, hold_secs)
    }

    /// Like [`IdleCursor::look_at_pose`] with the node given (works without poses).
    pub fn look_at_node(
        &mut self,
        model: &IdleModel,
        node: NodeId,
        hold_secs: f64,
    ) -> Result<LookAt, IdleError> {
        if !(hold_secs.is_finite() && hold_secs >= 0.0) {
            return Err(IdleError::BadHold { value: hold_secs });
        }
        if node as usize >= model.node_count() {
            return Err(IdleError::NodeOutOfRange {
                node,
                n: model.node_count(),
            });
        }
        if model.inner.fingerprint != self.fingerprint {
            self.rebind(model);
        }
        let m = &*model.inner;
        let moving = self.state != State::Dwell;
        let start = if moving { self.to_node } else { self.node };
        let Some(path) = m.graph.shortest_path(start, node, None) else {
            self.stats.unreachable_targets += 1;
            return Ok(LookAt::Unreachable { node });
        };
        self.path_buf.clear();
        let skip = moving
            && !self.first_segment
            && path.nodes.len() >= 2
            && path.nodes[1] == self.from_node;
        // Route::Explicit(k): the current segment ends at path_buf[k].
        self.path_buf
            .extend_from_slice(&path.nodes[skip as usize..]);
        let first = self.path_buf[0];
        self.hold_secs = hold_secs;
        self.looking = true;
        self.holding = false;
        let speed = self.personality.speed_scale as f64;
        self.begin(
            m,
            Route::Explicit(0),
            first,
            node,
            State::LookShift,
            0.0,
            speed,
        );
        Ok(LookAt::Started { node })
    }

    /// Moves the cursor onto another model (hot reload): continues from the node nearest the
    /// current pose (both models with poses of the same length), else from the same node id
    /// if it exists, else from a random node; the settling move is a short shift, so the pose
    /// does not jump. Anti-repeat memory is cleared.
    pub fn rebind(&mut self, model: &IdleModel) {
        let m = &*model.inner;
        let n = m.graph.node_count() as NodeId;
        let same_shape = m.poses.is_some() && self.p as usize == m.p;
        let target = if same_shape {
            model.nearest_node(&self.last_pose[..m.p]).unwrap_or(0)
        } else if self.shown < n {
            self.shown
        } else {
            self.rng.random_range(0..n)
        };
        self.fingerprint = m.fingerprint;
        self.recent = [NodeId::MAX; MAX_ANTI_REPEAT];
        self.path_buf.clear();
        self.stats.rebinds += 1;
        self.looking = false;
        self.holding = false;
        self.category = m.node_cat[target as usize];
        if !same_shape {
            self.p = m.p as u8;
            self.node = target;
            self.shown = target;
            self.set_pose_at(m, target);
            self.start_dwell(m, None);
            return;
        }
        self.shown = target;
        self.node = target;
        let speed = self.personality.speed_scale as f64;
        self.begin(
            m,
            Route::Edge(target),
            target,
            target,
            State::Shift,
            0.0,
            speed,
        );
    }
}
