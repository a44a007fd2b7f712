//! Eye-head coordination: how one gaze direction (where the avatar looks, e.g. the idle
//! motion's pose) is carried by the eyes, the head and the chain below it.
//!
//! A roadmap's pose says where an avatar looks. A person does not turn the head for every
//! glance: small gaze shifts are made by the eyes alone, larger ones by the eyes first and
//! the head after them, and while the head catches up the eyes turn back in their orbits so
//! that the gaze stays on the target (the vestibulo-ocular reflex). The upper eyelids follow
//! the eyes' vertical position. [`EyeHead`] is that split, one small state per avatar,
//! stepped once per frame:
//!
//! - **Head-movement propensity** (Fuller 1992, "Head movement propensity", Exp. Brain Res.
//!   92; Stahl 1999, "Amplitude of human head movements associated with horizontal
//!   saccades", Exp. Brain Res. 126): within an *eye-only range* a shift is made by the eyes
//!   alone; beyond it the head's amplitude grows linearly with the part of the shift beyond
//!   that range ([`Propensity`], per axis). Fuller found people differ widely ("head
//!   movers" and "non-movers"): scale both numbers per avatar.
//! - **Eyes lead, the head follows**: the eyes take the gaze at once (the gaze's own timing,
//!   e.g. the idle motion's main-sequence shifts); the head follows its goal as a critically
//!   damped second-order system ([`EyeHeadConfig::head_response_hz`]), so it starts later,
//!   moves slower and lands without overshoot, its peak speed growing with the amplitude.
//! - **Vestibulo-ocular reflex**: every frame the eyes hold `gaze - head`, so head motion never
//!   moves the gaze.
//! - **Limits with soft zones**: eyes per direction (inner, outer, up, down; each eye its
//!   own, with vergence for a near target), the head per axis and side; near a limit the
//!   angle is compressed smoothly ([`soft_clamp`]) and never passes it. When the eyes are at
//!   their limit the head's goal is pulled along so the eyes return inside their comfortable
//!   range. What happens to a gaze beyond eyes + head is [`OutOfReach`].
//! - **Eyelids** follow the eyes' pitch (Becker & Fuchs 1988, "Lid-eye coordination during
//!   vertical gaze changes in man and monkey", J. Neurophysiol. 60).
//! - **The chain**: the head's rotation relative to the body is shared by the bones from the
//!   spine to the head with configured weights ([`EyeHeadConfig::chain`]), so the neck does
//!   not snap.
//!
//! Angles are degrees. Yaw is positive to the avatar's left (a positive turn about the up
//! axis), pitch positive upwards. The module has no engine types; the Bevy plugin turns the
//! output into bone rotations.

mod config;
mod state;

pub use config::{
    ChainLink, EyeHeadConfig, EyeHeadConfigError, EyeLimits, HeadLimits, OutOfReach, Propensity,
};
pub use state::{EyeAngles, EyeHead, EyeHeadPose, soft_clamp};
