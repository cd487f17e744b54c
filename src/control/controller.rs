//! From stable gestures to robot commands: the control mode, the "next mode" chord, the 10 Hz
//! rate limit and the safety rules. A pure state machine fed the time of each input (ms of
//! session time), so every rule is tested without sleeping.
//!
//! Rules (paper §4.1, Fig. 3; issue "live control"):
//! - **Rate limit**: time is cut into slots of `1000 / command_rate_hz` ms. The first decision in
//!   a slot that maps to motion issues one [`CommandSlot`], valid only until the slot ends; the
//!   robot stops by itself when it expires, so a command is never repeated past its slot.
//! - **Modes**: a gesture moves the robot only through the current mode's binding. Holding wrist
//!   extension on both hands (both decisions) for `mode_switch_hold_ms` cycles to the next mode;
//!   while the chord is held nothing moves, and it must be released before it switches again.
//!   The operator's "next mode" (the clinician's key, the voice stand-in) switches at once.
//! - **Safety** (on doubt, stop): no decision for `decision_timeout_ms` stops all motion
//!   (watchdog); the clinician's stop halts until resumed; gesture control off stops and ignores
//!   gestures; Rest on every arm while a command is still running stops at once, and so does a
//!   decision that no longer asks for the running command's motions (a gesture the mode does not
//!   bind, a changed motion: the new one waits for the next slot); two arms driving one axis in
//!   opposite directions drive neither. After any stop, and after any mode switch
//!   (the chord, the operator's, automatic switching), motion resumes only once every arm has
//!   decided Rest, so a gesture still held does not lurch the robot — after a switch it would
//!   mean another motion (driving the base forward becomes lowering the lift).
//! - **Release guard**: a gripper-open starts only once its gesture has been decided for the
//!   chord's hold (`mode_switch_hold_ms`) without the chord forming. The chord's two wrist
//!   extensions are seldom decided in the same stride, and in a mode where one of them opens the
//!   gripper the arm that comes first (or lets go last) would open the fingers for a slot — 5 mm,
//!   enough to drop the lid; in replayed simulated trials about half the dropped objects fell
//!   that way. The other motions start at once: only letting go cannot be undone.
//! - **Switching time** is the time from the last motion command before a switch to the first
//!   motion command after it (the whole cost of changing mode, chord and re-aiming included);
//!   consecutive switches with no command between count once.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::gesture::Gesture;
use crate::signal::Arm;

use super::decoder::ArmDecision;
use super::modes::{Mode, ModeMapping, Motion};
use super::stability::StabilityParams;

/// What the clinician (or the voice stand-in) can do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Operator {
    NextMode,
    GestureControlOn,
    GestureControlOff,
    /// Halt everything at once, until [`Operator::Resume`].
    Stop,
    Resume,
}

/// Whether gestures may move the robot, and if not why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SafetyState {
    /// Gestures move the robot.
    Live,
    /// Stopped; waiting for Rest on every arm before moving again.
    WaitingForRest,
    /// No decision within the timeout: stopped until decisions return (then Rest is needed).
    Watchdog,
    /// The clinician stopped everything.
    Halted,
    /// Gesture control is off.
    GestureControlOff,
}

impl SafetyState {
    pub fn name(self) -> &'static str {
        match self {
            SafetyState::Live => "live",
            SafetyState::WaitingForRest => "waiting for rest",
            SafetyState::Watchdog => "watchdog: no decisions",
            SafetyState::Halted => "halted by clinician",
            SafetyState::GestureControlOff => "gesture control off",
        }
    }
}

/// Why motion stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    Rest,
    ModeChord,
    Watchdog,
    Clinician,
    GestureControlOff,
    ModeChanged,
    /// The decided gestures no longer ask for the running command's motions.
    IntentChanged,
}

/// Who switched the mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SwitchSource {
    Chord,
    Operator,
    /// Learned automatic mode switching (announced first; `autonomy::modeswitch`).
    Auto,
}

/// One rate-limited command: these motions from `at_ms` until `until_ms`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandSlot {
    pub at_ms: f64,
    pub until_ms: f64,
    pub mode: Mode,
    /// The commanding arm of each motion; never two motions on one axis.
    pub motions: Vec<(Arm, Motion)>,
}

/// What the controller asks of the robot and reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum ControlOutput {
    Command(CommandSlot),
    Stop {
        at_ms: f64,
        reason: StopReason,
    },
    ModeChanged {
        at_ms: f64,
        from: Mode,
        to: Mode,
        by: SwitchSource,
    },
}

/// Mode switches and time spent switching.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SwitchStats {
    pub mode_switches: u32,
    pub switching_time_ms: f64,
}

/// Why a controller cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    #[error("stability parameter {field} = {value}: {problem}")]
    Param {
        field: &'static str,
        value: String,
        problem: &'static str,
    },
    #[error("the mode mapping is inconsistent: {0}")]
    Mapping(String),
}

/// The state machine (module docs).
#[derive(Debug, Clone)]
pub struct Controller {
    mapping: ModeMapping,
    slot_ms: f64,
    timeout_ms: f64,
    hold_ms: f64,
    arms: Vec<Arm>,
    mode: Mode,
    safety: SafetyState,
    started_ms: f64,
    last_decision_ms: Option<f64>,
    last_slot: Option<i64>,
    /// End of the running command, if one is running.
    running_until_ms: Option<f64>,
    /// The running command's motions (meaningful while `running_until_ms` is in the future).
    running_motions: Vec<(Arm, Motion)>,
    chord_since_ms: Option<f64>,
    chord_latched: bool,
    /// Since when a gesture that opens the gripper has been decided, without the chord.
    open_since_ms: Option<f64>,
    last_command_ms: Option<f64>,
    switch_pending_since_ms: Option<f64>,
    stats: SwitchStats,
}

impl Controller {
    /// A controller for the arms in `vocabulary`, starting in Arm+Drive at `now_ms` with gesture
    /// control on. The mapping is checked against the vocabulary.
    pub fn new(
        mapping: ModeMapping,
        params: &StabilityParams,
        vocabulary: &BTreeMap<Arm, Vec<Gesture>>,
        now_ms: f64,
    ) -> Result<Controller, ControllerError> {
        if let Some((field, value, problem)) = params.problems().into_iter().find(|(f, _, _)| {
            matches!(
                *f,
                "command_rate_hz" | "decision_timeout_ms" | "mode_switch_hold_ms"
            )
        }) {
            return Err(ControllerError::Param {
                field,
                value,
                problem,
            });
        }
        let problems = mapping.problems(vocabulary);
        if !problems.is_empty() {
            return Err(ControllerError::Mapping(problems.join("; ")));
        }
        Ok(Controller {
            mapping,
            slot_ms: 1000.0 / params.command_rate_hz,
            timeout_ms: params.decision_timeout_ms,
            hold_ms: params.mode_switch_hold_ms,
            arms: vocabulary.keys().copied().collect(),
            mode: Mode::ArmDrive,
            safety: SafetyState::Live,
            started_ms: now_ms,
            last_decision_ms: None,
            last_slot: None,
            running_until_ms: None,
            running_motions: Vec::new(),
            chord_since_ms: None,
            chord_latched: false,
            open_since_ms: None,
            last_command_ms: None,
            switch_pending_since_ms: None,
            stats: SwitchStats::default(),
        })
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// How long without a decision stops the robot (the watchdog), ms.
    pub fn decision_timeout_ms(&self) -> f64 {
        self.timeout_ms
    }

    pub fn safety(&self) -> SafetyState {
        self.safety
    }

    pub fn stats(&self) -> SwitchStats {
        self.stats
    }

    pub fn mapping(&self) -> &ModeMapping {
        &self.mapping
    }

    /// How long the mode chord has been held at `now_ms`, if it is.
    pub fn chord_held_ms(&self, now_ms: f64) -> Option<f64> {
        self.chord_since_ms.map(|t| now_ms - t)
    }

    fn stop(&mut self, now_ms: f64, reason: StopReason, out: &mut Vec<ControlOutput>) {
        self.running_until_ms = None;
        out.push(ControlOutput::Stop {
            at_ms: now_ms,
            reason,
        });
    }

    fn switch(&mut self, now_ms: f64, by: SwitchSource, out: &mut Vec<ControlOutput>) {
        let to = self.mode.next();
        self.switch_to_inner(now_ms, to, by, out);
    }

    /// Switches to `to` (automatic mode switching); nothing when already there. Like any
    /// switch it ends a running command slot.
    pub fn switch_to(&mut self, now_ms: f64, to: Mode, by: SwitchSource) -> Vec<ControlOutput> {
        let mut out = Vec::new();
        if to != self.mode {
            self.switch_to_inner(now_ms, to, by, &mut out);
        }
        out
    }

    fn switch_to_inner(
        &mut self,
        now_ms: f64,
        to: Mode,
        by: SwitchSource,
        out: &mut Vec<ControlOutput>,
    ) {
        let from = self.mode;
        self.mode = to;
        self.open_since_ms = None;
        self.stats.mode_switches += 1;
        if self.switch_pending_since_ms.is_none() {
            self.switch_pending_since_ms =
                Some(self.last_command_ms.unwrap_or(self.started_ms).min(now_ms));
        }
        if self.running_until_ms.is_some_and(|u| u > now_ms) {
            self.stop(now_ms, StopReason::ModeChanged, out);
        }
        // a gesture still held means something else in the new mode: nothing moves until
        // every arm has rested
        if self.safety == SafetyState::Live {
            self.safety = SafetyState::WaitingForRest;
        }
        out.push(ControlOutput::ModeChanged {
            at_ms: now_ms,
            from,
            to: self.mode,
            by,
        });
    }

    /// The clinician's or the voice stand-in's input.
    pub fn on_operator(&mut self, now_ms: f64, op: Operator) -> Vec<ControlOutput> {
        let mut out = Vec::new();
        match op {
            Operator::NextMode => self.switch(now_ms, SwitchSource::Operator, &mut out),
            Operator::Stop => {
                self.safety = SafetyState::Halted;
                self.stop(now_ms, StopReason::Clinician, &mut out);
            }
            Operator::Resume => {
                if self.safety == SafetyState::Halted {
                    self.safety = SafetyState::WaitingForRest;
                }
            }
            Operator::GestureControlOff => {
                if self.safety != SafetyState::Halted {
                    self.safety = SafetyState::GestureControlOff;
                }
                self.chord_since_ms = None;
                self.stop(now_ms, StopReason::GestureControlOff, &mut out);
            }
            Operator::GestureControlOn => {
                if self.safety == SafetyState::GestureControlOff {
                    self.safety = SafetyState::WaitingForRest;
                }
            }
        }
        out
    }

    /// The watchdog: call often (every tick of the control loop). Stops all motion when no
    /// decision has arrived for the timeout.
    pub fn on_tick(&mut self, now_ms: f64) -> Vec<ControlOutput> {
        let mut out = Vec::new();
        let last = self.last_decision_ms.unwrap_or(self.started_ms);
        if now_ms - last > self.timeout_ms
            && matches!(self.safety, SafetyState::Live | SafetyState::WaitingForRest)
        {
            self.safety = SafetyState::Watchdog;
            self.chord_since_ms = None;
            self.stop(now_ms, StopReason::Watchdog, &mut out);
        }
        if self.running_until_ms.is_some_and(|u| u <= now_ms) {
            self.running_until_ms = None;
        }
        out
    }

    /// One stride's decisions, arriving at `now_ms`.
    pub fn on_decision(&mut self, now_ms: f64, decisions: &[ArmDecision]) -> Vec<ControlOutput> {
        let mut out = Vec::new();
        self.last_decision_ms = Some(now_ms);
        let gesture = |arm: Arm| {
            decisions
                .iter()
                .find(|d| d.arm == arm)
                .map_or(Gesture::Rest, |d| d.gesture)
        };
        let all_rest = self.arms.iter().all(|&a| gesture(a) == Gesture::Rest);
        if self.safety != SafetyState::Live {
            self.open_since_ms = None;
        }
        match self.safety {
            SafetyState::Halted | SafetyState::GestureControlOff => return out,
            SafetyState::Watchdog | SafetyState::WaitingForRest => {
                if all_rest {
                    self.safety = SafetyState::Live;
                    // every hand at rest: a chord held before is released
                    self.chord_since_ms = None;
                    self.chord_latched = false;
                } else {
                    self.safety = SafetyState::WaitingForRest;
                }
                return out;
            }
            SafetyState::Live => {}
        }
        // the "next mode" chord: wrist extension on both hands
        let chord = self.arms.len() == 2
            && self
                .arms
                .iter()
                .all(|&a| gesture(a) == Gesture::WristExtension);
        if chord {
            self.open_since_ms = None;
            if self.running_until_ms.is_some_and(|u| u > now_ms) {
                self.stop(now_ms, StopReason::ModeChord, &mut out);
            }
            let since = *self.chord_since_ms.get_or_insert(now_ms);
            if !self.chord_latched && now_ms - since >= self.hold_ms - 1e-9 {
                self.chord_latched = true;
                self.switch(now_ms, SwitchSource::Chord, &mut out);
            }
            return out;
        }
        self.chord_since_ms = None;
        self.chord_latched = false;
        let opens = self
            .arms
            .iter()
            .any(|&a| self.mapping.motion(self.mode, a, gesture(a)) == Some(Motion::GripperOpen));
        if opens {
            self.open_since_ms.get_or_insert(now_ms);
        } else {
            self.open_since_ms = None;
        }
        if all_rest {
            if self.running_until_ms.is_some_and(|u| u > now_ms) {
                self.stop(now_ms, StopReason::Rest, &mut out);
            }
            return out;
        }
        let open_ok = self
            .open_since_ms
            .is_some_and(|t| now_ms - t >= self.hold_ms - 1e-9);
        let motions = self.motions(&gesture, open_ok);
        // the running command no longer says what the user asks: stop it now, not at its
        // slot's end (a changed motion waits for the next slot, as the rate limit says)
        if self.running_until_ms.is_some_and(|u| u > now_ms) && motions != self.running_motions {
            self.stop(now_ms, StopReason::IntentChanged, &mut out);
        }
        let slot = (now_ms / self.slot_ms).floor() as i64;
        if motions.is_empty() || self.last_slot.is_some_and(|s| s >= slot) {
            return out;
        }
        self.last_slot = Some(slot);
        let until_ms = (slot + 1) as f64 * self.slot_ms;
        self.running_until_ms = Some(until_ms);
        self.running_motions.clone_from(&motions);
        self.last_command_ms = Some(now_ms);
        if let Some(since) = self.switch_pending_since_ms.take() {
            self.stats.switching_time_ms += now_ms - since;
        }
        out.push(ControlOutput::Command(CommandSlot {
            at_ms: now_ms,
            until_ms,
            mode: self.mode,
            motions,
        }));
        out
    }

    /// The current mode's motions for these gestures; opposite motions on one axis cancel. A
    /// gripper-open only when `open_ok` (the release guard).
    fn motions(&self, gesture: &impl Fn(Arm) -> Gesture, open_ok: bool) -> Vec<(Arm, Motion)> {
        let mut by_axis: [Vec<(Arm, Motion)>; 8] = Default::default();
        for &arm in &self.arms {
            if let Some(m) = self.mapping.motion(self.mode, arm, gesture(arm))
                && (m != Motion::GripperOpen || open_ok)
            {
                by_axis[m.axis().0.index()].push((arm, m));
            }
        }
        by_axis
            .into_iter()
            .filter_map(|v| {
                let first = *v.first()?;
                v.iter().all(|(_, m)| *m == first.1).then_some(first)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::modes::Binding;

    fn vocab() -> BTreeMap<Arm, Vec<Gesture>> {
        let g = vec![
            Gesture::Rest,
            Gesture::WristFlexion,
            Gesture::WristExtension,
        ];
        BTreeMap::from([(Arm::Left, g.clone()), (Arm::Right, g)])
    }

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
                    Mode::ArmDrive,
                    Arm::Right,
                    Gesture::WristFlexion,
                    Motion::ArmRetract,
                ),
                b(
                    Mode::ArmDrive,
                    Arm::Right,
                    Gesture::WristExtension,
                    Motion::ArmExtend,
                ),
                b(
                    Mode::ArmGripper,
                    Arm::Left,
                    Gesture::WristFlexion,
                    Motion::ArmRetract,
                ),
                b(
                    Mode::ArmGripper,
                    Arm::Right,
                    Gesture::WristExtension,
                    Motion::ArmExtend,
                ),
                b(
                    Mode::ArmGripper,
                    Arm::Right,
                    Gesture::WristFlexion,
                    Motion::GripperClose,
                ),
            ],
        }
    }

    fn d(left: Gesture, right: Gesture) -> Vec<ArmDecision> {
        [(Arm::Left, left), (Arm::Right, right)]
            .into_iter()
            .map(|(arm, gesture)| ArmDecision {
                arm,
                gesture,
                confidence: 0.9,
                votes: 11,
            })
            .collect()
    }

    fn controller() -> Controller {
        Controller::new(mapping(), &StabilityParams::default(), &vocab(), 0.0).expect("valid")
    }

    fn commands(out: &[ControlOutput]) -> Vec<&CommandSlot> {
        out.iter()
            .filter_map(|o| match o {
                ControlOutput::Command(c) => Some(c),
                _ => None,
            })
            .collect()
    }

    use Gesture::{Rest, WristExtension as Ext, WristFlexion as Flex};

    #[test]
    fn commands_are_rate_limited_to_one_per_slot_and_expire_with_it() {
        let mut c = controller();
        let mut issued = Vec::new();
        // 40 ms strides for one second of a held gesture
        for k in 0..25 {
            let t = 40.0 * k as f64;
            for o in c.on_decision(t, &d(Flex, Rest)) {
                if let ControlOutput::Command(s) = o {
                    issued.push(s);
                }
            }
        }
        assert_eq!(issued.len(), 10, "one per 100 ms slot in 0..1000 ms");
        for s in &issued {
            assert_eq!(s.motions, vec![(Arm::Left, Motion::BaseForward)]);
            assert!(s.until_ms - s.at_ms <= 100.0 + 1e-9);
            assert_eq!((s.until_ms / 100.0).fract(), 0.0, "ends on the slot grid");
        }
        for w in issued.windows(2) {
            assert!(
                w[1].at_ms >= w[0].until_ms,
                "never two commands in one slot"
            );
        }
    }

    #[test]
    fn rest_stops_a_running_command_at_once() {
        let mut c = controller();
        assert_eq!(commands(&c.on_decision(0.0, &d(Flex, Rest))).len(), 1);
        let out = c.on_decision(40.0, &d(Rest, Rest));
        assert_eq!(
            out,
            vec![ControlOutput::Stop {
                at_ms: 40.0,
                reason: StopReason::Rest
            }]
        );
        // nothing running: rest says nothing
        assert!(c.on_decision(200.0, &d(Rest, Rest)).is_empty());
    }

    #[test]
    fn a_decision_that_no_longer_asks_for_the_running_motion_stops_it_within_its_slot() {
        let mut c = controller();
        assert_eq!(commands(&c.on_decision(0.0, &d(Flex, Rest))).len(), 1);
        // the same motion again in the slot: it runs on, nothing new
        assert!(c.on_decision(30.0, &d(Flex, Rest)).is_empty());
        // another motion: the running one stops now, the new one waits for the next slot
        let stop = ControlOutput::Stop {
            at_ms: 40.0,
            reason: StopReason::IntentChanged,
        };
        assert_eq!(c.on_decision(40.0, &d(Flex, Flex)), vec![stop]);
        let next = c.on_decision(100.0, &d(Flex, Flex));
        assert_eq!(
            commands(&next)[0].motions,
            vec![
                (Arm::Left, Motion::BaseForward),
                (Arm::Right, Motion::ArmRetract)
            ]
        );
        // a gesture the mode does not bind (left extension in arm-gripper) stops at once
        c.switch_to(150.0, Mode::ArmGripper, SwitchSource::Operator);
        assert!(c.on_decision(160.0, &d(Rest, Rest)).is_empty());
        assert_eq!(commands(&c.on_decision(200.0, &d(Rest, Ext))).len(), 1);
        let out = c.on_decision(240.0, &d(Ext, Rest));
        assert_eq!(
            out,
            vec![ControlOutput::Stop {
                at_ms: 240.0,
                reason: StopReason::IntentChanged
            }]
        );
        assert!(
            c.on_decision(260.0, &d(Ext, Rest)).is_empty(),
            "stopped once"
        );
    }

    #[test]
    fn the_watchdog_stops_motion_and_rest_is_needed_to_move_again() {
        let mut c = controller();
        c.on_decision(0.0, &d(Flex, Rest));
        assert!(c.on_tick(100.0).is_empty(), "within 120 ms");
        let out = c.on_tick(121.0);
        assert!(out.contains(&ControlOutput::Stop {
            at_ms: 121.0,
            reason: StopReason::Watchdog
        }));
        assert_eq!(c.safety(), SafetyState::Watchdog);
        // the stream comes back with the gesture still held: no motion until Rest
        assert!(commands(&c.on_decision(200.0, &d(Flex, Rest))).is_empty());
        assert_eq!(c.safety(), SafetyState::WaitingForRest);
        assert!(commands(&c.on_decision(240.0, &d(Flex, Rest))).is_empty());
        c.on_decision(280.0, &d(Rest, Rest));
        assert_eq!(c.safety(), SafetyState::Live);
        assert_eq!(commands(&c.on_decision(320.0, &d(Flex, Rest))).len(), 1);
    }

    #[test]
    fn no_decision_at_all_trips_the_watchdog_from_the_start() {
        let mut c = controller();
        assert!(!c.on_tick(150.0).is_empty());
        assert_eq!(c.safety(), SafetyState::Watchdog);
    }

    #[test]
    fn clinician_stop_halts_until_resumed_and_rest() {
        let mut c = controller();
        c.on_decision(0.0, &d(Flex, Rest));
        let out = c.on_operator(10.0, Operator::Stop);
        assert!(matches!(
            out[0],
            ControlOutput::Stop {
                reason: StopReason::Clinician,
                ..
            }
        ));
        assert!(c.on_decision(200.0, &d(Flex, Rest)).is_empty());
        assert!(c.on_tick(1000.0).is_empty(), "halted stays halted");
        c.on_operator(1010.0, Operator::Resume);
        c.on_decision(1020.0, &d(Rest, Rest));
        assert_eq!(commands(&c.on_decision(1100.0, &d(Flex, Rest))).len(), 1);
    }

    #[test]
    fn gesture_control_off_stops_and_ignores_gestures_and_the_chord() {
        let mut c = controller();
        c.on_decision(0.0, &d(Flex, Rest));
        assert!(!c.on_operator(10.0, Operator::GestureControlOff).is_empty());
        for k in 0..20 {
            assert!(
                c.on_decision(40.0 * k as f64 + 40.0, &d(Ext, Ext))
                    .is_empty()
            );
        }
        assert_eq!(c.mode(), Mode::ArmDrive);
        c.on_operator(900.0, Operator::GestureControlOn);
        assert_eq!(c.safety(), SafetyState::WaitingForRest);
    }

    #[test]
    fn holding_the_chord_switches_once_after_the_hold_and_moves_nothing() {
        let mut c = controller();
        let mut outs = Vec::new();
        for k in 0..15 {
            outs.extend(c.on_decision(40.0 * k as f64, &d(Ext, Ext)));
        }
        let switches: Vec<_> = outs
            .iter()
            .filter(|o| matches!(o, ControlOutput::ModeChanged { .. }))
            .collect();
        assert_eq!(switches.len(), 1, "latched until released: {outs:?}");
        assert!(matches!(
            switches[0],
            ControlOutput::ModeChanged { at_ms, from: Mode::ArmDrive, to: Mode::ArmGripper, by: SwitchSource::Chord } if (*at_ms - 200.0).abs() < 1e-9
        ));
        assert!(commands(&outs).is_empty());
        // released, held again: a second switch
        c.on_decision(640.0, &d(Rest, Rest));
        for k in 0..6 {
            c.on_decision(680.0 + 40.0 * k as f64, &d(Ext, Ext));
        }
        assert_eq!(c.mode(), Mode::Wrist);
        assert_eq!(c.stats().mode_switches, 2);
    }

    #[test]
    fn the_gripper_opens_only_after_the_chords_hold_without_the_chord() {
        // as in the study's profile: in arm-gripper the right's extension opens the gripper
        let mut m = mapping();
        for b in &mut m.bindings {
            if (b.mode, b.arm, b.gesture) == (Mode::ArmGripper, Arm::Right, Ext) {
                b.motion = Motion::GripperOpen;
            }
        }
        let new = || {
            let mut c =
                Controller::new(m.clone(), &StabilityParams::default(), &vocab(), 0.0).unwrap();
            c.on_operator(0.0, Operator::NextMode);
            // after the switch every arm rests before anything moves
            c.on_decision(0.0, &d(Rest, Rest));
            c
        };
        let opens = |out: &[ControlOutput]| {
            commands(out)
                .iter()
                .any(|c| c.motions.contains(&(Arm::Right, Motion::GripperOpen)))
        };
        // held alone: nothing for the chord's 200 ms, then the gripper opens
        let mut c = new();
        for k in 0..5 {
            assert!(
                !opens(&c.on_decision(40.0 * k as f64, &d(Rest, Ext))),
                "{k}"
            );
        }
        assert!(opens(&c.on_decision(200.0, &d(Rest, Ext))));
        // the chord, its right half decided 120 ms before the left: it switches, nothing opens
        let mut c = new();
        let mut outs = Vec::new();
        for k in 0..4 {
            outs.extend(c.on_decision(40.0 * k as f64, &d(Rest, Ext)));
        }
        for k in 4..12 {
            outs.extend(c.on_decision(40.0 * k as f64, &d(Ext, Ext)));
        }
        assert_eq!(c.mode(), Mode::Wrist);
        assert!(!opens(&outs), "{outs:?}");
        // into arm-gripper by the chord, the left let go first: the right's lingering 160 ms of
        // extension opens nothing
        let mut c = Controller::new(m.clone(), &StabilityParams::default(), &vocab(), 0.0).unwrap();
        let mut outs = Vec::new();
        for k in 0..6 {
            outs.extend(c.on_decision(40.0 * k as f64, &d(Ext, Ext)));
        }
        assert_eq!(c.mode(), Mode::ArmGripper);
        for k in 6..10 {
            outs.extend(c.on_decision(40.0 * k as f64, &d(Rest, Ext)));
        }
        outs.extend(c.on_decision(400.0, &d(Rest, Rest)));
        assert!(!opens(&outs), "{outs:?}");
        // other motions are not held back: the arm extends at once in arm-drive
        c.on_decision(400.0, &d(Rest, Rest));
        c.on_operator(410.0, Operator::NextMode);
        c.on_operator(420.0, Operator::NextMode);
        assert_eq!(c.mode(), Mode::ArmDrive);
        c.on_decision(460.0, &d(Rest, Rest));
        let out = c.on_decision(500.0, &d(Rest, Ext));
        assert_eq!(
            commands(&out)[0].motions,
            vec![(Arm::Right, Motion::ArmExtend)]
        );
    }

    #[test]
    fn after_any_switch_a_held_gesture_moves_nothing_until_every_arm_has_rested() {
        // driving the base forward (left flexion in arm-drive) when automatic switching moves
        // to arm-gripper, where the same gesture retracts the arm
        let mut c = controller();
        let out = c.on_decision(0.0, &d(Flex, Rest));
        assert_eq!(
            commands(&out)[0].motions,
            vec![(Arm::Left, Motion::BaseForward)]
        );
        let out = c.switch_to(50.0, Mode::ArmGripper, SwitchSource::Auto);
        assert!(
            out.iter().any(|o| matches!(
                o,
                ControlOutput::Stop {
                    reason: StopReason::ModeChanged,
                    ..
                }
            )),
            "{out:?}"
        );
        assert_eq!(c.safety(), SafetyState::WaitingForRest);
        for k in 1..10 {
            let out = c.on_decision(40.0 * k as f64 + 20.0, &d(Flex, Rest));
            assert!(commands(&out).is_empty(), "{k}: {out:?}");
        }
        c.on_decision(420.0, &d(Rest, Rest));
        assert_eq!(c.safety(), SafetyState::Live);
        let out = c.on_decision(460.0, &d(Flex, Rest));
        assert_eq!(
            commands(&out)[0].motions,
            vec![(Arm::Left, Motion::ArmRetract)]
        );
        // the chord: the hand that lets go last moves nothing in the new mode
        let mut c = controller();
        for k in 0..6 {
            c.on_decision(40.0 * k as f64, &d(Ext, Ext));
        }
        assert_eq!(c.mode(), Mode::ArmGripper);
        for k in 6..10 {
            let out = c.on_decision(40.0 * k as f64, &d(Rest, Ext));
            assert!(commands(&out).is_empty(), "{k}: {out:?}");
        }
        // and the operator's switch with a gesture held
        let mut c = controller();
        c.on_decision(0.0, &d(Flex, Rest));
        c.on_operator(30.0, Operator::NextMode);
        assert!(commands(&c.on_decision(80.0, &d(Flex, Rest))).is_empty());
    }

    #[test]
    fn a_chord_shorter_than_the_hold_does_not_switch() {
        let mut c = controller();
        for k in 0..5 {
            c.on_decision(40.0 * k as f64, &d(Ext, Ext));
        }
        c.on_decision(200.0, &d(Rest, Rest));
        assert_eq!(c.mode(), Mode::ArmDrive);
    }

    #[test]
    fn opposite_motions_on_one_axis_cancel_and_other_axes_combine() {
        let mut c = controller();
        c.on_operator(0.0, Operator::NextMode);
        // arm-gripper: left flexion retracts, right extension extends: they cancel
        assert!(c.on_decision(10.0, &d(Flex, Ext)).is_empty());
        let mut c = controller();
        let out = c.on_decision(0.0, &d(Flex, Ext));
        assert_eq!(
            commands(&out)[0].motions,
            vec![
                (Arm::Left, Motion::BaseForward),
                (Arm::Right, Motion::ArmExtend)
            ]
        );
    }

    #[test]
    fn switching_time_runs_from_the_last_command_to_the_next() {
        let mut c = controller();
        c.on_decision(0.0, &d(Flex, Rest)); // command at 0
        c.on_operator(500.0, Operator::NextMode);
        c.on_operator(600.0, Operator::NextMode);
        c.on_decision(620.0, &d(Rest, Rest));
        c.on_decision(700.0, &d(Flex, Rest)); // wrist mode: left flexion unbound, no command
        c.on_operator(800.0, Operator::NextMode); // back to arm-drive
        c.on_decision(840.0, &d(Rest, Rest));
        let out = c.on_decision(900.0, &d(Flex, Rest));
        assert_eq!(commands(&out).len(), 1);
        let s = c.stats();
        assert_eq!(s.mode_switches, 3);
        assert!((s.switching_time_ms - 900.0).abs() < 1e-9, "{s:?}");
    }

    #[test]
    fn bad_parameters_and_mappings_are_named() {
        let p = StabilityParams {
            command_rate_hz: 0.0,
            ..StabilityParams::default()
        };
        let e = Controller::new(mapping(), &p, &vocab(), 0.0).expect_err("bad rate");
        assert!(e.to_string().contains("command_rate_hz"), "{e}");
        let mut m = mapping();
        m.bindings.push(Binding {
            mode: Mode::Wrist,
            arm: Arm::Left,
            gesture: Gesture::Fist,
            motion: Motion::GripperClose,
        });
        let e = Controller::new(m, &StabilityParams::default(), &vocab(), 0.0).expect_err("fist");
        assert!(e.to_string().contains("fist"), "{e}");
    }
}
