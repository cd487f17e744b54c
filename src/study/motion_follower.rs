//! The simulated participant in a Motion Test: when a motion is cued it starts the gesture on the
//! tested arm a reaction time later (the same log-normal reaction time as [`super::CueFollower`])
//! at an effort around the middle of the collection bands (25 % MVC, σ 12 % of it — the level
//! the classifier was trained at), holds it until the motion ends, and relaxes a reaction time
//! after (no sooner than [`super::STREAM_LEAD_S`]: the end is not announced). The other arm
//! rests throughout. The start is scheduled when the prepare period announces the motion, at its
//! exact stream sample, so the same seed gives the same test.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::cue_follower::FollowerConfig;
use crate::learn::motion_test::MotionEvent;
use crate::signal::Arm;
use crate::signal::sim::{ArmCommand, SimControl};

use super::stream_time::StreamTime;

/// Effort the simulated participant aims at during a motion, % MVC.
pub const MOTION_EFFORT_PCT: f64 = 25.0;

/// Follows Motion Test events by steering the simulated sleeves at exact stream samples (see
/// [`super::stream_time`]).
#[derive(Debug)]
pub struct MotionFollower {
    control: SimControl,
    config: FollowerConfig,
    rng: Xoshiro256PlusPlus,
    stream: StreamTime,
}

impl MotionFollower {
    /// `stream`: where test time falls in the sleeves' stream (its `offset_s` in seconds).
    pub fn new(control: SimControl, config: FollowerConfig, stream: StreamTime) -> Self {
        control.set_both(ArmCommand::REST);
        MotionFollower {
            control,
            config,
            rng: Xoshiro256PlusPlus::seed_from_u64(config.seed ^ 0x6d07_1011),
            stream,
        }
    }

    fn reaction_s(&mut self) -> f64 {
        self.config.reaction_s(&mut self.rng)
    }

    /// Reacts to what the engine did at `now_ms`.
    pub fn on_event(&mut self, e: &MotionEvent, now_ms: f64) {
        match e {
            MotionEvent::Prepare {
                item, motion_at_ms, ..
            } => {
                // the prepare period announces the motion: its start is scheduled now
                let go_s = motion_at_ms / 1000.0 + self.reaction_s();
                let z: f64 = Normal::new(0.0, 1.0).map_or(0.0, |d| d.sample(&mut self.rng));
                let effort_pct =
                    (MOTION_EFFORT_PCT * (1.0 + self.config.effort_sd_frac * z)).max(1.0);
                self.control.set_at(
                    item.arm,
                    ArmCommand {
                        gesture: item.gesture,
                        effort_pct,
                    },
                    self.stream.sample(go_s),
                );
            }
            MotionEvent::GestureDone { result, .. } => {
                let reaction = self.reaction_s();
                let at = self.stream.reaction_sample(now_ms / 1000.0, reaction);
                // a start still pending belongs to the motion that just ended
                self.control.set_from(result.arm, ArmCommand::REST, at);
            }
            MotionEvent::Cancelled => {
                let at = self.stream.reaction_sample(now_ms / 1000.0, 0.0);
                for arm in Arm::BOTH {
                    self.control.set_from(arm, ArmCommand::REST, at);
                }
            }
            MotionEvent::MotionStarted { .. } | MotionEvent::Finished { .. } => {}
        }
    }
}
