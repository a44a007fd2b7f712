//! Crowd LOD: avatars far from the focus (the camera, or the player) step their idle motion
//! and their rig every few frames, the skipped frames' time accumulated into the next step.
//!
//! Both the idle cursor (event-driven: a dwell, a shift or a micro-move ends at the same
//! instant whatever the steps) and the rig's eye-head follower (exact for any step) give the
//! same motion for one step of `n` frames' time as for `n` steps, so a far avatar shows the
//! same motion at a lower rate, not a slower or a different one. Which frames an avatar
//! steps on is decided once per frame for both ([`CrowdLodFrame`]): a rigged avatar's rig
//! steps on the frames its idle motion does, and reads that frame's gaze.

use bevy::prelude::*;

use crate::VisualRoadmapSettings;

/// Crowd LOD settings: avatars far from the focus (an entity with [`CrowdLodFocus`]) update
/// their idle motion ([`crate::IdleHeadMotion`]) and their rig ([`crate::AvatarRig`]) every
/// few frames, the skipped frames' time going into the next step (the motion stays the same,
/// at a lower rate). Within `full_rate_m` every frame; beyond it the period grows by one
/// frame per `band_m`, up to `max_period`; an avatar marked [`CrowdHidden`] (out of view) at
/// `max_period`. Without a focus entity, or `enabled: false`, every avatar updates every
/// frame.
#[derive(Resource, Reflect, Debug, Clone, PartialEq)]
#[reflect(Resource)]
pub struct CrowdLod {
    /// Whether the LOD is applied. Default: `true`.
    pub enabled: bool,
    /// Distance (world units) within which avatars update every frame. Default: 10.
    pub full_rate_m: f32,
    /// Each further `band_m` adds a frame to the period. Default: 10.
    pub band_m: f32,
    /// Longest period, frames. Default: 8.
    pub max_period: u32,
}

impl Default for CrowdLod {
    fn default() -> CrowdLod {
        CrowdLod {
            enabled: true,
            full_rate_m: 10.0,
            band_m: 10.0,
            max_period: 8,
        }
    }
}

impl CrowdLod {
    /// The update period (frames) of an avatar at `distance` from the focus.
    pub fn period(&self, distance: f32) -> u32 {
        if !self.enabled || !distance.is_finite() || distance <= self.full_rate_m {
            return 1;
        }
        let band = if self.band_m > 0.0 {
            self.band_m
        } else {
            f32::INFINITY
        };
        let extra = ((distance - self.full_rate_m) / band).ceil();
        (1.0 + extra).min(self.max_period.max(1) as f32) as u32
    }
}

/// Marks the entity the crowd LOD measures distances from (the camera, or the player).
#[derive(Component, Reflect, Debug, Clone, Copy, Default, PartialEq, Eq)]
#[reflect(Component)]
pub struct CrowdLodFocus;

/// Marks an avatar the game knows is out of view (e.g. from its camera's visibility): the
/// LOD updates it at [`CrowdLod::max_period`] wherever it stands (while the LOD is enabled).
#[derive(Component, Reflect, Debug, Clone, Copy, Default, PartialEq, Eq)]
#[reflect(Component)]
pub struct CrowdHidden;

/// This frame's LOD decisions' inputs, set once per frame before the idle motion and the
/// rigs step: the frame count, the plugin's clock (the sum of its frame steps), the focus's
/// position and a copy of the settings.
#[derive(Resource, Debug, Clone, Default)]
pub(crate) struct CrowdLodFrame {
    frame: u32,
    clock: f64,
    dt: f64,
    focus: Option<Vec3>,
    lod: CrowdLod,
}

/// One avatar's LOD schedule for one member (idle motion or rig): when it steps next and
/// when it last stepped. An avatar not due is only read (the frame's pass costs a compare);
/// its distance to the focus, its period and its time step are worked out on the frames it
/// steps (a change of distance takes effect from its next step on).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LodSchedule {
    /// The frame of the next step; `None`: at once.
    next_due: Option<u32>,
    /// The plugin's clock at the last step; `None` before the first.
    last_clock: Option<f64>,
    /// The update period, frames.
    pub(crate) period: u32,
}

impl Default for LodSchedule {
    fn default() -> LodSchedule {
        LodSchedule {
            next_due: None,
            last_clock: None,
            period: 1,
        }
    }
}

impl CrowdLodFrame {
    /// Whether the avatar with `schedule` steps this frame (on or past its due frame,
    /// comparing frame numbers modulo 2^32).
    pub(crate) fn is_due(&self, schedule: &LodSchedule) -> bool {
        schedule
            .next_due
            .is_none_or(|f| (self.frame.wrapping_sub(f) as i32) >= 0)
    }

    /// On a frame `avatar` steps: its period now (from `global`, `hidden`), its next due
    /// frame, and the time step since its last step (this frame's for the first).
    pub(crate) fn take_step(
        &self,
        schedule: &mut LodSchedule,
        avatar: Entity,
        global: Option<&GlobalTransform>,
        hidden: bool,
    ) -> f64 {
        let period = self.period(global, hidden);
        schedule.period = period;
        schedule.next_due = Some(self.next_due(avatar, period));
        let step = schedule.last_clock.map_or(self.dt, |c| self.clock - c);
        schedule.last_clock = Some(self.clock);
        step.max(0.0)
    }

    /// The first frame after this one on which `avatar` is due at `period`: the frames `f`
    /// with `(f + index) % period == 0`, so a crowd at one distance spreads over the frames.
    fn next_due(&self, avatar: Entity, period: u32) -> u32 {
        if period <= 1 {
            return self.frame.wrapping_add(1);
        }
        let phase = self.frame.wrapping_add(avatar.index_u32()) % period;
        self.frame.wrapping_add(period - phase)
    }

    /// The period of an avatar at `global` (`None`: no position, every frame).
    fn period(&self, global: Option<&GlobalTransform>, hidden: bool) -> u32 {
        if !self.lod.enabled {
            return 1;
        }
        if hidden {
            return self.lod.max_period.max(1);
        }
        match (self.focus, global) {
            (Some(f), Some(g)) => self.lod.period(g.translation().distance(f)),
            _ => 1,
        }
    }
}

/// Sync: counts the frame and reads the focus's position (last frame's transform, as every
/// avatar's own) for this frame's LOD decisions. Runs on frames where the plugin steps.
pub(crate) fn tick(
    time: Res<Time>,
    settings: Res<VisualRoadmapSettings>,
    lod: Res<CrowdLod>,
    focus: Query<&GlobalTransform, With<CrowdLodFocus>>,
    mut frame: ResMut<CrowdLodFrame>,
) {
    let Some(dt) = settings.frame_dt(time.delta_secs_f64()) else {
        return;
    };
    let frame = &mut *frame;
    frame.frame = frame.frame.wrapping_add(1);
    frame.clock += dt;
    frame.dt = dt;
    frame.focus = focus.iter().next().map(|g| g.translation());
    if frame.lod != *lod {
        frame.lod = lod.clone();
    }
}
