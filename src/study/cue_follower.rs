//! A simulated participant following cues.
//!
//! The user starts the movement a reaction time after the hold begins (log-normal, median
//! 350 ms, σ_ln 0.3: simple visual reaction times of 250–500 ms, longer after spinal cord injury)
//! and relaxes a similar delay after it ends. The effort aimed at is the middle of the session's
//! band with a trial-to-trial variation (σ 12 % of the target, as people regulating effort from a
//! feedback bar vary), and with probability 5 % a lapse — far too strong or too weak — so some
//! trials leave the band as real ones do. At MVC the user gives 100 % (σ 3 %).
//!
//! During the hold the user watches the effort bar (closed loop): from a reaction time after
//! starting, every 0.5 s, an arm whose shown effort is outside the band is corrected by half the
//! log-ratio to the band's middle — so the attempt-to-attempt variation of residual recruitment
//! (see `signal::sim::AttemptVariability`) is mostly corrected, as a user with feedback does.
//! Lapses are not corrected (the user was not attending). A correction takes effect
//! [`super::STREAM_LEAD_S`] (0.3 s) after the bar showed the error: the visuomotor delay.
//!
//! The start is planned when the cue announces the hold, so it lands on its exact stream
//! sample (see [`super::stream_time`]): the same seed gives the same session.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, LogNormal, Normal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::gesture::Gesture;
use crate::protocol::{CueEvent, PlannedTrial};
use crate::signal::Arm;
use crate::signal::sim::{ArmCommand, SimControl};

use super::stream_time::StreamTime;

/// Behaviour of the simulated participant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerConfig {
    pub reaction_median_s: f64,
    pub reaction_sigma_ln: f64,
    /// Trial-to-trial effort variation, fraction of the target.
    pub effort_sd_frac: f64,
    /// Chance that a trial's effort misses the band badly.
    pub lapse_probability: f64,
    pub seed: u64,
}

impl FollowerConfig {
    /// One reaction time (s) from the log-normal of this configuration.
    pub fn reaction_s(&self, rng: &mut Xoshiro256PlusPlus) -> f64 {
        LogNormal::new(self.reaction_median_s.ln(), self.reaction_sigma_ln)
            .map(|d| d.sample(rng))
            .unwrap_or(self.reaction_median_s)
    }
}

impl Default for FollowerConfig {
    fn default() -> Self {
        FollowerConfig {
            reaction_median_s: 0.35,
            reaction_sigma_ln: 0.3,
            effort_sd_frac: 0.12,
            lapse_probability: 0.05,
            seed: 1,
        }
    }
}

/// Follows the cue engine's events by scheduling commands on the simulated sleeves at exact
/// stream samples (see [`super::stream_time`]).
#[derive(Debug)]
pub struct CueFollower {
    control: SimControl,
    config: FollowerConfig,
    band: Option<(f32, f32)>,
    rng: Xoshiro256PlusPlus,
    stream: StreamTime,
    /// The trial being cued and what the user will do in its hold, decided when its cue shows.
    next: Option<Attempt>,
    /// Per arm, while holding with feedback: the command, when the next correction may come,
    /// and when the user relaxes.
    holding: [Option<Holding>; 2],
}

/// The user's plan for a cued trial: start a reaction time after the hold begins, aim at an
/// effort, relax a reaction time after it ends, first look at the bar a reaction time after
/// starting.
#[derive(Debug, Clone)]
struct Attempt {
    trial: PlannedTrial,
    go_s: f64,
    effort_pct: f64,
    attends: bool,
    stop_reaction_s: f64,
    check_reaction_s: f64,
}

/// An arm's hold that the user corrects from the effort bar.
#[derive(Debug, Clone, Copy)]
struct Holding {
    cmd: ArmCommand,
    next_check_s: f64,
    stop_s: f64,
}

/// Seconds between the user's corrections of effort from the bar.
pub const FEEDBACK_PERIOD_S: f64 = 0.5;

impl CueFollower {
    /// `band`: the session's target band in % MVC, or `None` for MVC calibration; `stream`:
    /// where session time falls in the sleeves' stream.
    pub fn new(
        control: SimControl,
        config: FollowerConfig,
        band: Option<(f32, f32)>,
        stream: StreamTime,
    ) -> Self {
        control.set_both(ArmCommand::REST);
        CueFollower {
            control,
            config,
            band,
            rng: Xoshiro256PlusPlus::seed_from_u64(config.seed ^ 0xf011_0e55),
            stream,
            next: None,
            holding: [None, None],
        }
    }

    fn reaction(&mut self) -> f64 {
        self.config.reaction_s(&mut self.rng)
    }

    /// Effort for the hold and whether the user attends to the bar during it.
    fn effort(&mut self) -> (f64, bool) {
        match self.band {
            None => (
                (100.0
                    * (1.0
                        + 0.03
                            * Normal::new(0.0, 1.0)
                                .map_or(0.0, |d: Normal<f64>| d.sample(&mut self.rng))))
                .min(100.0),
                false,
            ),
            Some((lo, hi)) => {
                let target = 0.5 * (lo + hi) as f64;
                if self.rng.random_bool(self.config.lapse_probability) {
                    let lapse = if self.rng.random_bool(0.5) {
                        target * 1.8
                    } else {
                        target * 0.35
                    };
                    return (lapse, false);
                }
                let z: f64 = Normal::new(0.0, 1.0).map_or(0.0, |d| d.sample(&mut self.rng));
                (
                    (target * (1.0 + self.config.effort_sd_frac * z)).max(0.0),
                    true,
                )
            }
        }
    }

    fn command(&self, g: Gesture, effort_pct: f64) -> ArmCommand {
        if g == Gesture::Rest {
            ArmCommand::REST
        } else {
            ArmCommand {
                gesture: g,
                effort_pct,
            }
        }
    }

    /// Reacts to what the engine did, seen at session time `now_s`.
    pub fn on_event(&mut self, e: &CueEvent, now_s: f64) {
        match e {
            CueEvent::CueStarted {
                trial, hold_at_s, ..
            } => {
                // the cue announces the hold: the start is scheduled now, seconds ahead
                let go_s = hold_at_s + self.reaction();
                let (effort_pct, attends) = self.effort();
                let stop_reaction_s = self.reaction();
                let check_reaction_s = self.reaction();
                for (&arm, &g) in &trial.labels {
                    let cmd = self.command(g, effort_pct);
                    self.control.set_at(arm, cmd, self.stream.sample(go_s));
                }
                self.next = Some(Attempt {
                    trial: trial.clone(),
                    go_s,
                    effort_pct,
                    attends,
                    stop_reaction_s,
                    check_reaction_s,
                });
            }
            CueEvent::HoldStarted { until_s, .. } => {
                let Some(a) = self.next.take() else {
                    return;
                };
                let stop_s = until_s + a.stop_reaction_s;
                for (&arm, &g) in &a.trial.labels {
                    self.control
                        .set_at(arm, ArmCommand::REST, self.stream.sample(stop_s));
                    self.holding[arm.index()] =
                        (a.attends && g != Gesture::Rest).then_some(Holding {
                            cmd: self.command(g, a.effort_pct),
                            next_check_s: a.go_s + a.check_reaction_s,
                            stop_s,
                        });
                }
            }
            CueEvent::TrialDiscarded { .. }
            | CueEvent::Paused
            | CueEvent::Aborted
            | CueEvent::Finished => {
                // relax as soon as the user can; what was planned after that is withdrawn
                let at = self.stream.reaction_sample(now_s, 0.0);
                for arm in Arm::BOTH {
                    self.control.set_from(arm, ArmCommand::REST, at);
                }
                self.next = None;
                self.holding = [None, None];
            }
            _ => {}
        }
    }

    /// The effort bar as the user sees it at `now_s` (% MVC per arm, left then right):
    /// corrects an arm outside the band, at most every [`FEEDBACK_PERIOD_S`], taking effect
    /// [`super::STREAM_LEAD_S`] later (the visuomotor delay of a correction).
    pub fn on_feedback(&mut self, now_s: f64, effort_pct: [Option<f32>; 2]) {
        let Some((lo, hi)) = self.band else { return };
        let middle = 0.5 * (lo + hi) as f64;
        let at = self.stream.reaction_sample(now_s, 0.0);
        for arm in Arm::BOTH {
            let Some(h) = self.holding[arm.index()].as_mut() else {
                continue;
            };
            if self.stream.sample(h.stop_s) <= at {
                // the correction would come after the user relaxes
                self.holding[arm.index()] = None;
                continue;
            }
            let Some(shown) = effort_pct[arm.index()].map(f64::from) else {
                continue;
            };
            if now_s < h.next_check_s || shown <= 0.0 {
                continue;
            }
            h.next_check_s = now_s + FEEDBACK_PERIOD_S;
            if shown < lo as f64 || shown > hi as f64 {
                let factor = (middle / shown).sqrt().clamp(0.5, 2.0);
                h.cmd.effort_pct = (h.cmd.effort_pct * factor).clamp(0.0, 100.0);
                // the scheduled release still comes; only the effort changes
                self.control.set_at(arm, h.cmd, at);
            }
        }
    }
}
