//! Choosing goals for a robot that wanders (the office's arm, demos): [`GoalPicker`].

use visual_roadmap::NodeId;
use visual_roadmap::imageset::pose::pose_distance;
use visual_roadmap::planning::{Endpoint, Planner};
use visual_roadmap::roadmap::Roadmap;

use super::components::RobotState;

/// Picks goals for a wandering robot, deterministically from a seed.
#[derive(Debug, Clone)]
pub struct GoalPicker {
    state: u64,
    /// Candidates drawn per pick. Default: `64`.
    pub candidates: usize,
    /// How far the joints should move on the way to a goal: the path's length by the pose
    /// metric ([`pose_distance`]: radians summed over the angle columns, plus the linear
    /// columns' norm). Default: `3.0`.
    pub distance: f64,
}

impl GoalPicker {
    /// A picker seeded with `seed`.
    pub fn new(seed: u64) -> GoalPicker {
        GoalPicker {
            state: seed ^ 0x9e37_79b9_7f4a_7c15,
            candidates: 64,
            distance: 3.0,
        }
    }

    fn next(&mut self) -> u64 {
        // splitmix64
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A goal for `robot` on `roadmap`: of up to `candidates` free nodes drawn at random,
    /// the one whose path on the roadmap (over the free nodes now, node checks only) moves the
    /// joints by an amount nearest `distance`, summed over the path's edges by the pose
    /// metric: far enough to be seen, near enough to be reached before the obstacles have
    /// moved on. (The straight pose distance is a poor guide: a roadmap path can move the
    /// joints several times as far.) `None` when no drawn node is free and reachable.
    pub fn pick(&mut self, robot: &RobotState, roadmap: &Roadmap) -> Option<NodeId> {
        let n = roadmap.len() as u64;
        if n == 0 {
            return None;
        }
        let free = robot.planner().free();
        let mut planner = Planner::new(roadmap.graph());
        planner.set_free_mask(free.clone(), Vec::new());
        let here = robot.node();
        let params = roadmap.pose_params();
        let mut best: Option<(f64, NodeId)> = None;
        let mut planned = 0;
        for _ in 0..self.candidates {
            if planned == 12 {
                break;
            }
            let u = (self.next() % n) as NodeId;
            if !free.is_free(u) || u == here {
                continue;
            }
            planned += 1;
            let Ok(path) = planner.plan(&Endpoint::Node(here), &Endpoint::Node(u)) else {
                continue;
            };
            let moved: f64 = path
                .nodes
                .windows(2)
                .map(|e| pose_distance(params, roadmap.pose(e[0]), roadmap.pose(e[1])))
                .sum();
            let score = (moved - self.distance).abs();
            if best.is_none_or(|(b, _)| score < b) {
                best = Some((score, u));
            }
        }
        best.map(|(_, u)| u)
    }
}
