//! The scripted pilot: a simulated user who knows the task's goal and drives the robot through
//! the real pipeline. It only chooses which gesture to *attempt* (steering the simulated
//! sleeves); what the robot does comes from simulated EMG → filters → CNN → decoder →
//! controller, so decoding errors, the vote's delay and mode switching cost what they cost.
//!
//! Behaviour, modelled on how people teleoperate with few inputs:
//! - One axis at a time, in the order the task's goals give; what the current mode can do comes
//!   first (people finish a mode's work before switching), the gesture from its bindings.
//! - When nothing left can be done in the current mode, the pilot holds wrist extension on both
//!   hands (the mode chord) until the mode changes — or gives up after 1.5 s and retries.
//! - Every change of intent takes a reaction time (log-normal, median 0.35 s, σ_ln 0.3, as the
//!   cue follower) and passes through Rest (a person relaxes before attempting another gesture).
//! - Each attempt is a pulse planned from the distance and the speed the user has learned the
//!   robot moves at (hold = distance ÷ speed, 0.35–6 s): the decoder's delays shift the motion's
//!   start and end alike, so the motion is about the distance; after each pulse the user looks
//!   again and corrects. While moving it also relaxes early when the remaining error is less than
//!   the distance the axis covers in `anticipation_s` (reaction + the vote's release).
//! - Mistakes: with `mistake_probability` a new attempt is another gesture of that arm, noticed
//!   and corrected after a reaction time.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, LogNormal, Normal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::control::{Mode, ModeMapping, Motion, MotionSpeeds};
use crate::gesture::Gesture;
use crate::robot::Dof;
use crate::signal::Arm;
use crate::signal::sim::{ArmCommand, SimControl};

/// One quantity the pilot brings to its target: `error` = target − current, in the axis's units
/// (m or rad), with the rate it is changing at now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisGoal {
    pub axis: Dof,
    pub error: f64,
    pub tolerance: f64,
    /// d(current)/dt, same units per second.
    pub rate: f64,
}

/// What the pilot is attempting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Intent {
    Rest,
    Gesture {
        arm: Arm,
        gesture: Gesture,
    },
    /// Wrist extension on both hands: "next mode".
    ModeChord,
}

/// How the pilot behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PilotConfig {
    pub reaction_median_s: f64,
    pub reaction_sigma_ln: f64,
    /// Effort of every attempt, % MVC (the collection bands' middle).
    pub effort_pct: f64,
    /// Trial-to-trial effort variation, fraction of `effort_pct`.
    pub effort_sd_frac: f64,
    /// Chance that a new attempt is the wrong gesture.
    pub mistake_probability: f64,
    /// How far ahead the pilot anticipates when stopping, s (reaction + the vote's release).
    pub anticipation_s: f64,
    /// How fast the user has learned each motion moves the robot (plans pulse lengths).
    pub speeds: MotionSpeeds,
    pub seed: u64,
}

impl Default for PilotConfig {
    fn default() -> Self {
        PilotConfig {
            reaction_median_s: 0.35,
            reaction_sigma_ln: 0.3,
            effort_pct: 25.0,
            effort_sd_frac: 0.12,
            mistake_probability: 0.05,
            anticipation_s: 1.0,
            speeds: MotionSpeeds::default(),
            seed: 1,
        }
    }
}

/// The pilot (module docs).
#[derive(Debug)]
pub struct ScriptedPilot {
    control: SimControl,
    config: PilotConfig,
    rng: Xoshiro256PlusPlus,
    /// What the sleeves are attempting now.
    attempting: Intent,
    /// A change of intent waiting for its reaction time: (when, what).
    pending: Option<(f64, Intent)>,
    /// A wrong attempt, corrected at this time.
    mistake_until_s: Option<f64>,
    /// Mode when the chord started, and when: the chord is held until the mode differs, or
    /// given up after [`CHORD_GIVE_UP_S`] (the switch did not register: release and retry).
    chord_from: Option<(Mode, f64)>,
    /// When the sleeves last went to rest.
    rest_since_s: f64,
    now_s: f64,
    /// The planned end of the current pulse.
    release_at_s: Option<f64>,
    /// With a stream sample rate: attempts take effect this long after they are decided, at an
    /// exact stream sample (`SimControl::set_at`), so a lockstep run is deterministic.
    motor_lead: Option<(f64, f64)>,
}

/// Shortest and longest planned hold of one attempt, s: shorter holds do not pass the vote;
/// longer moves are re-planned from what the user sees after each.
pub const MIN_PULSE_S: f64 = 0.35;
pub const MAX_PULSE_S: f64 = 6.0;

/// How long the pilot holds the mode chord without seeing the mode change before releasing.
pub const CHORD_GIVE_UP_S: f64 = 1.5;

/// Shortest rest between two attempts, s: long enough for the decoder's vote to release
/// (6 of 11 strides ≈ 0.25 s), so the next attempt starts from a decoded Rest.
pub const MIN_REST_S: f64 = 0.4;

impl ScriptedPilot {
    pub fn new(control: SimControl, config: PilotConfig) -> ScriptedPilot {
        control.set_both(ArmCommand::REST);
        ScriptedPilot {
            control,
            config,
            rng: Xoshiro256PlusPlus::seed_from_u64(config.seed ^ 0x9110_7000),
            attempting: Intent::Rest,
            pending: None,
            mistake_until_s: None,
            chord_from: None,
            rest_since_s: 0.0,
            now_s: 0.0,
            release_at_s: None,
            motor_lead: None,
        }
    }

    /// Attempts take effect `lead_s` after they are decided, at an exact sample of a stream at
    /// `sample_rate_hz` — deterministic however far the simulator runs ahead, as long as it runs
    /// less than `lead_s` ahead of what the pilot sees.
    pub fn with_motor_lead(mut self, sample_rate_hz: f64, lead_s: f64) -> ScriptedPilot {
        self.motor_lead = Some((sample_rate_hz, lead_s));
        self
    }

    fn steer(&self, arm: Arm, cmd: ArmCommand) {
        match self.motor_lead {
            Some((fs, lead_s)) => {
                let at = ((self.now_s + lead_s) * fs).round().max(0.0) as u64;
                self.control.set_at(arm, cmd, at);
            }
            None => self.control.set(arm, cmd),
        }
    }

    /// What the sleeves are attempting now.
    pub fn attempting(&self) -> Intent {
        self.attempting
    }

    /// A reaction time; with a motor lead, the part of it the lead does not already take (the
    /// attempt then lands at the reaction time, or at the lead if that is longer).
    fn reaction_s(&mut self) -> f64 {
        let r = LogNormal::new(
            self.config.reaction_median_s.ln(),
            self.config.reaction_sigma_ln,
        )
        .map(|d| d.sample(&mut self.rng))
        .unwrap_or(self.config.reaction_median_s);
        match self.motor_lead {
            Some((_, lead_s)) => (r - lead_s).max(0.0),
            None => r,
        }
    }

    fn effort(&mut self) -> f64 {
        let z: f64 = Normal::new(0.0, 1.0).map_or(0.0, |d| d.sample(&mut self.rng));
        (self.config.effort_pct * (1.0 + self.config.effort_sd_frac * z)).clamp(1.0, 100.0)
    }

    /// What the pilot wants now, given the goals, the mode it sees and the bindings.
    pub fn wanted(&self, mode: Mode, mapping: &ModeMapping, goals: &[AxisGoal]) -> Intent {
        match self.chord_from {
            Some((from, _)) if from == mode => return Intent::ModeChord,
            // the mode changed: release the chord before anything else (the controller
            // switches again only after a release)
            None if self.attempting == Intent::ModeChord => return Intent::Rest,
            _ => {}
        }
        let moving = match self.attempting {
            Intent::Gesture { arm, gesture } => mapping.motion(mode, arm, gesture),
            _ => None,
        };
        // what still needs doing, in the goals' order
        let active: Vec<Motion> = goals
            .iter()
            .filter_map(|g| {
                let motion = Motion::along(g.axis, g.error);
                let current = moving == Some(motion);
                // keep going until the anticipated stop; start only outside the tolerance
                let on = if current {
                    g.error.abs() - g.rate.abs() * self.config.anticipation_s > 0.3 * g.tolerance
                } else {
                    g.error.abs() > g.tolerance
                };
                on.then_some(motion)
            })
            .collect();
        // a person finishes what the current mode can do before switching
        for &motion in &active {
            if let Some(b) = mapping.of_mode(mode).find(|b| b.motion == motion) {
                return Intent::Gesture {
                    arm: b.arm,
                    gesture: b.gesture,
                };
            }
        }
        if active
            .iter()
            .any(|&m| mapping.bindings_for(m).next().is_some())
        {
            return Intent::ModeChord;
        }
        Intent::Rest
    }

    /// Called every stride with the session time, the mode shown on screen, the bindings and
    /// the task's goals in priority order. `live`: the screen shows gestures moving the robot;
    /// otherwise (stopped, waiting for rest, gesture control off) the user relaxes and waits.
    pub fn update(
        &mut self,
        now_s: f64,
        live: bool,
        mode: Mode,
        mapping: &ModeMapping,
        goals: &[AxisGoal],
    ) {
        self.now_s = now_s;
        if !live {
            self.chord_from = None;
            self.release_at_s = None;
            self.mistake_until_s = None;
            match self.pending {
                Some((at, Intent::Rest)) if now_s >= at => {
                    self.pending = None;
                    self.apply(Intent::Rest);
                }
                Some((_, Intent::Rest)) => {}
                _ if self.attempting != Intent::Rest => {
                    let r = self.reaction_s();
                    self.pending = Some((now_s + r, Intent::Rest));
                }
                _ => self.pending = None,
            }
            return;
        }
        if self
            .chord_from
            .is_some_and(|(m, since)| m != mode || now_s - since > CHORD_GIVE_UP_S)
        {
            self.chord_from = None;
        }
        if let Some(until) = self.mistake_until_s
            && now_s >= until
        {
            self.mistake_until_s = None;
            self.apply(Intent::Rest);
        }
        if let Some(at) = self.release_at_s
            && now_s >= at
        {
            // the planned end of a pulse: a motor plan, not a reaction to what is seen
            self.release_at_s = None;
            if matches!(self.attempting, Intent::Gesture { .. }) {
                self.apply(Intent::Rest);
            }
        }
        if let Some((at, intent)) = self.pending
            && now_s >= at
        {
            self.pending = None;
            self.start(now_s, intent, mode, mapping, goals);
        }
        if self.pending.is_some() || self.mistake_until_s.is_some() {
            return;
        }
        let wanted = self.wanted(mode, mapping, goals);
        if wanted == self.attempting {
            return;
        }
        // relaxing needs only the reaction; a new attempt starts from rest
        if self.attempting != Intent::Rest {
            let r = self.reaction_s();
            self.pending = Some((now_s + r, Intent::Rest));
        } else {
            let r = self.reaction_s();
            self.pending = Some(((now_s + r).max(self.rest_since_s + MIN_REST_S), wanted));
        }
    }

    fn start(
        &mut self,
        now_s: f64,
        intent: Intent,
        mode: Mode,
        mapping: &ModeMapping,
        goals: &[AxisGoal],
    ) {
        self.release_at_s = None;
        if let Intent::Gesture { arm, gesture } = intent
            && let Some(motion) = mapping.motion(mode, arm, gesture)
            && let Some(g) = goals.iter().find(|g| g.axis == motion.axis().0)
        {
            // hold as long as the distance takes at the speed the user knows the robot moves:
            // the decoder's delays shift the motion's start and end alike
            let speed = self.config.speeds.of(g.axis);
            if speed > 0.0 {
                let hold = (g.error.abs() / speed).clamp(MIN_PULSE_S, MAX_PULSE_S);
                self.release_at_s = Some(now_s + hold);
            }
        }
        match intent {
            Intent::Gesture { arm, gesture }
                if self.rng.random_bool(self.config.mistake_probability) =>
            {
                let others: Vec<Gesture> = mapping
                    .of_mode(mode)
                    .filter(|b| b.arm == arm && b.gesture != gesture)
                    .map(|b| b.gesture)
                    .collect();
                if !others.is_empty() {
                    let wrong = others[self.rng.random_range(0..others.len())];
                    self.apply(Intent::Gesture {
                        arm,
                        gesture: wrong,
                    });
                    let r = self.reaction_s();
                    self.mistake_until_s = Some(now_s + r);
                    return;
                }
                self.apply(intent);
            }
            Intent::ModeChord => {
                self.chord_from = Some((mode, now_s));
                self.apply(intent);
            }
            _ => self.apply(intent),
        }
    }

    fn apply(&mut self, intent: Intent) {
        self.attempting = intent;
        if intent == Intent::Rest {
            self.rest_since_s = self.now_s;
        }
        match intent {
            Intent::Rest => {
                for arm in Arm::BOTH {
                    self.steer(arm, ArmCommand::REST);
                }
            }
            Intent::Gesture { arm, gesture } => {
                let effort_pct = self.effort();
                self.steer(
                    arm,
                    ArmCommand {
                        gesture,
                        effort_pct,
                    },
                );
                self.steer(arm.other(), ArmCommand::REST);
            }
            Intent::ModeChord => {
                for arm in Arm::BOTH {
                    let effort_pct = self.effort();
                    self.steer(
                        arm,
                        ArmCommand {
                            gesture: Gesture::WristExtension,
                            effort_pct,
                        },
                    );
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Binding;

    fn mapping() -> ModeMapping {
        let b = |mode, arm, gesture, motion| Binding {
            mode,
            arm,
            gesture,
            motion,
        };
        ModeMapping {
            bindings: vec![
                b(
                    Mode::ArmDrive,
                    Arm::Left,
                    Gesture::WristFlexion,
                    Motion::BaseForward,
                ),
                b(
                    Mode::ArmDrive,
                    Arm::Left,
                    Gesture::WristExtension,
                    Motion::BaseBackward,
                ),
                b(
                    Mode::ArmGripper,
                    Arm::Left,
                    Gesture::WristExtension,
                    Motion::LiftUp,
                ),
                b(
                    Mode::ArmGripper,
                    Arm::Left,
                    Gesture::WristFlexion,
                    Motion::LiftDown,
                ),
            ],
        }
    }

    fn goal(axis: Dof, error: f64) -> AxisGoal {
        AxisGoal {
            axis,
            error,
            tolerance: 0.02,
            rate: 0.0,
        }
    }

    fn pilot() -> (ScriptedPilot, SimControl) {
        let control = SimControl::detached();
        let p = ScriptedPilot::new(
            control.clone(),
            PilotConfig {
                mistake_probability: 0.0,
                ..PilotConfig::default()
            },
        );
        (p, control)
    }

    #[test]
    fn the_pilot_attempts_the_bound_gesture_after_a_reaction_time() {
        let (mut p, control) = pilot();
        let goals = [goal(Dof::BaseLinear, 1.0)];
        p.update(0.0, true, Mode::ArmDrive, &mapping(), &goals);
        assert_eq!(
            control.get(Arm::Left).gesture,
            Gesture::Rest,
            "not before reacting"
        );
        for k in 1..=50 {
            p.update(0.04 * k as f64, true, Mode::ArmDrive, &mapping(), &goals);
        }
        assert_eq!(control.get(Arm::Left).gesture, Gesture::WristFlexion);
        assert_eq!(control.get(Arm::Right).gesture, Gesture::Rest);
        let effort = control.get(Arm::Left).effort_pct;
        assert!((10.0..=40.0).contains(&effort), "{effort}");
    }

    #[test]
    fn an_unbound_motion_makes_the_pilot_hold_the_chord_until_the_mode_changes() {
        let (mut p, control) = pilot();
        let goals = [goal(Dof::Lift, 0.3)];
        for k in 0..50 {
            p.update(0.04 * k as f64, true, Mode::ArmDrive, &mapping(), &goals);
        }
        assert_eq!(p.attempting(), Intent::ModeChord);
        assert_eq!(control.get(Arm::Right).gesture, Gesture::WristExtension);
        // the mode changed: relax, then lift up
        for k in 50..150 {
            p.update(0.04 * k as f64, true, Mode::ArmGripper, &mapping(), &goals);
        }
        assert_eq!(
            p.attempting(),
            Intent::Gesture {
                arm: Arm::Left,
                gesture: Gesture::WristExtension
            }
        );
    }

    #[test]
    fn the_pilot_stops_ahead_of_the_target_when_moving() {
        let (mut p, _) = pilot();
        p.attempting = Intent::Gesture {
            arm: Arm::Left,
            gesture: Gesture::WristFlexion,
        };
        let m = mapping();
        // 5 cm to go at 0.2 m/s: stopping takes ~0.45 s × 0.2 = 9 cm → stop now
        let near = AxisGoal {
            rate: 0.2,
            ..goal(Dof::BaseLinear, 0.05)
        };
        assert_eq!(p.wanted(Mode::ArmDrive, &m, &[near]), Intent::Rest);
        let far = AxisGoal {
            rate: 0.2,
            ..goal(Dof::BaseLinear, 0.5)
        };
        assert!(matches!(
            p.wanted(Mode::ArmDrive, &m, &[far]),
            Intent::Gesture { .. }
        ));
        // goals within tolerance ask nothing of a resting pilot
        let (p, _) = pilot();
        assert_eq!(
            p.wanted(Mode::ArmDrive, &m, &[goal(Dof::BaseLinear, 0.01)]),
            Intent::Rest
        );
    }

    #[test]
    fn an_attempt_is_a_pulse_as_long_as_the_distance_takes_at_the_learned_speed() {
        let (mut p, control) = pilot();
        // 0.3 m at the default 0.15 m/s: a 2 s hold, whatever the robot does meanwhile
        let goals = [goal(Dof::BaseLinear, 0.3)];
        let mut held = Vec::new();
        for k in 0..400 {
            let t = 0.01 * k as f64;
            p.update(t, true, Mode::ArmDrive, &mapping(), &goals);
            held.push((t, control.get(Arm::Left).gesture == Gesture::WristFlexion));
        }
        let first = held.iter().position(|(_, h)| *h).expect("an attempt");
        let len = held[first..].iter().take_while(|(_, h)| *h).count();
        let hold_s = 0.01 * len as f64;
        assert!(
            (hold_s - 2.0).abs() < 0.02,
            "held {hold_s} s from {}",
            held[first].0
        );
    }

    #[test]
    fn when_the_robot_is_stopped_the_pilot_relaxes_and_waits() {
        let (mut p, control) = pilot();
        let goals = [goal(Dof::BaseLinear, 3.0)];
        for k in 0..50 {
            p.update(0.04 * k as f64, true, Mode::ArmDrive, &mapping(), &goals);
        }
        assert_eq!(control.get(Arm::Left).gesture, Gesture::WristFlexion);
        for k in 50..100 {
            p.update(0.04 * k as f64, false, Mode::ArmDrive, &mapping(), &goals);
        }
        assert_eq!(
            control.get(Arm::Left).gesture,
            Gesture::Rest,
            "relaxed while stopped"
        );
        for k in 100..150 {
            p.update(0.04 * k as f64, true, Mode::ArmDrive, &mapping(), &goals);
        }
        assert_eq!(
            control.get(Arm::Left).gesture,
            Gesture::WristFlexion,
            "goes on when live"
        );
    }

    #[test]
    fn mistakes_are_the_arms_other_gestures_and_are_corrected() {
        let control = SimControl::detached();
        let mut p = ScriptedPilot::new(
            control.clone(),
            PilotConfig {
                mistake_probability: 1.0,
                ..PilotConfig::default()
            },
        );
        let goals = [goal(Dof::BaseLinear, 1.0)];
        let mut seen = Vec::new();
        for k in 0..200 {
            p.update(0.04 * k as f64, true, Mode::ArmDrive, &mapping(), &goals);
            seen.push(control.get(Arm::Left).gesture);
        }
        assert!(seen.contains(&Gesture::WristExtension), "the wrong gesture");
        assert!(
            seen.windows(2)
                .any(|w| w[0] == Gesture::WristExtension && w[1] == Gesture::Rest),
            "corrected through rest"
        );
    }
}
