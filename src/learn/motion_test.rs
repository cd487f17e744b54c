//! The Motion Test: the clinician's check of online accuracy after training. Each non-rest
//! gesture of each tested arm's vocabulary is cued in turn while the live decoder runs; the other
//! arm rests. A pure state machine fed session time (ms) and each stride's stabilised decision
//! per arm, so whole tests run in microseconds under test.
//!
//! Per gesture: a **prepare** period (`prepare_ms`: relax, the next gesture is shown), then the
//! **motion** period, which ends at the `correct_to_complete`-th correct decision (20) or at
//! `timeout_ms` after its start. The metrics are BioPatRec's Motion Test (Ortiz-Catalan, Brånemark
//! & Håkansson, "BioPatRec", Source Code Biol. Med. 8:11, 2013; `PatRec/MotionTest.m` of
//! github.com/biopatrec/biopatrec), which follows Kuiken et al., JAMA 301(6), 2009, and its
//! Target Achievement / motion tests:
//!
//! - the clock of a motion starts at its **first decision other than rest** (the onset), not at
//!   the cue, so the user's reaction time is excluded;
//! - **selection time** = time of the first correct decision − onset + one window length
//!   (BioPatRec adds the window length `tW` — the first decision needed a full window of
//!   signal — and the first prediction's processing time, which the sample clock here does not
//!   have); `None` if no decision was correct;
//! - **completion time** = the same for the 20th correct decision; `None` when the timeout came
//!   first (BioPatRec's `nwCompTime = 20`);
//! - **completion rate** = completed motions / tested motions;
//! - **real-time accuracy** = correct decisions / all decisions from the onset through the
//!   completing one. BioPatRec leaves it undefined (NaN) for a motion that did not complete; here
//!   it is the same ratio up to the timeout (the variant BioPatRec keeps commented out), and 0
//!   when the arm never left rest, so a failed gesture ranks lowest for targeted re-collection.
//!
//! A decision missing for the tested arm counts as rest. Decisions before the motion period
//! (prepare) are not counted. The resting arm is scored too, which BioPatRec (one arm) does not
//! do: its decisions during the motion period are counted (`resting_arm_decisions`), and those
//! other than rest as `other_arm_active`. A bimanual decoder must keep it still: a model that
//! reads one arm's rest as a motion moves the robot while the user works with the other hand,
//! and the cued arm's accuracy alone does not show it (session 19: retrained models that read
//! every rest window as wrist flexion passed the cued-arm score at 90–92 %).
//! [`crate::store::MotionTestRecord::resting_accuracy`] gives each arm's rest accuracy.

use std::collections::BTreeMap;

use crate::control::ContactReference;
use crate::gesture::Gesture;
use crate::signal::Arm;
use crate::store::{ContactRest, GestureMotionResult};

/// Below this share of rest decisions a resting arm is shown as failing (the same 85 % the
/// study's researcher asks of the cued arms' mean real-time accuracy).
pub const RESTING_ARM_PASS: f64 = 0.85;

/// How long the contact gate held arms at Rest during a test, e.g. `the contact gate held at
/// rest the right arm for 12.4 s of the 96.0 s test: more of its electrodes are bad than at the
/// donning check (check the sleeve)`; `None` when it held neither arm. `reference`: what the
/// gate compared the contacts with, when known (a stored test does not keep it).
pub fn describe_contact_rest(
    c: &ContactRest,
    reference: Option<ContactReference>,
) -> Option<String> {
    let held: Vec<String> = Arm::BOTH
        .iter()
        .zip(c.held_s)
        .filter(|(_, s)| *s > 0.0)
        .map(|(arm, s)| format!("the {} arm for {s:.1} s", arm.name()))
        .collect();
    if held.is_empty() {
        return None;
    }
    let their = if held.len() == 1 { "its" } else { "their" };
    let why = match reference {
        Some(ContactReference::DonningCheck) => {
            format!("more of {their} electrodes are bad than at the donning check")
        }
        Some(ContactReference::NoCheck) => {
            format!("{their} electrodes are bad and there was no donning check that day")
        }
        None => format!("more of {their} electrodes are bad than the contact gate allows"),
    };
    let advice = reference.unwrap_or(ContactReference::DonningCheck);
    Some(format!(
        "the contact gate held at rest {} of the {:.1} s test: {why} ({})",
        held.join(" and "),
        c.test_s,
        advice.advice(held.len())
    ))
}

/// How the resting arms held rest (from [`crate::store::MotionTestRecord::resting_accuracy`]),
/// e.g. `resting arms held rest: left 100.0 %, right 62.0 % of their decisions while the other
/// arm was tested; right below 85 %: it would move the robot at rest`; `None` when nothing was
/// counted.
pub fn describe_resting(resting: &BTreeMap<Arm, f64>) -> Option<String> {
    if resting.is_empty() {
        return None;
    }
    let shares: Vec<String> = resting
        .iter()
        .map(|(arm, acc)| format!("{} {:.1} %", arm.name(), 100.0 * acc))
        .collect();
    let mut s = format!(
        "resting arms held rest: {} of their decisions while the other arm was tested",
        shares.join(", ")
    );
    let failing: Vec<&str> = resting
        .iter()
        .filter(|(_, acc)| **acc < RESTING_ARM_PASS)
        .map(|(arm, _)| arm.name())
        .collect();
    if !failing.is_empty() {
        s.push_str(&format!(
            "; {} below {:.0} %: {} would move the robot at rest",
            failing.join(" and "),
            100.0 * RESTING_ARM_PASS,
            if failing.len() == 1 { "it" } else { "they" }
        ));
    }
    Some(s)
}

/// How a Motion Test runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionTestConfig {
    /// Relax with the next gesture shown, before its motion period.
    pub prepare_ms: f64,
    /// Longest motion period.
    pub timeout_ms: f64,
    /// Correct decisions that complete a motion (BioPatRec: 20).
    pub correct_to_complete: u32,
    /// Analysis window length (added to selection and completion times, as BioPatRec does).
    pub window_ms: f64,
}

impl Default for MotionTestConfig {
    fn default() -> Self {
        MotionTestConfig {
            prepare_ms: 3000.0,
            timeout_ms: 10_000.0,
            correct_to_complete: 20,
            window_ms: 80.0,
        }
    }
}

/// Why a Motion Test cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionTestError {
    #[error("motion test {field} = {value}: {problem}")]
    Config {
        field: &'static str,
        value: String,
        problem: &'static str,
    },
    #[error("the vocabularies hold no gesture other than rest to test")]
    NothingToTest,
}

impl MotionTestConfig {
    /// Checks every field; the first bad one is the error.
    pub fn validate(&self) -> Result<(), MotionTestError> {
        let bad = |field, value: f64, problem| {
            Err(MotionTestError::Config {
                field,
                value: value.to_string(),
                problem,
            })
        };
        if !(self.prepare_ms.is_finite() && (0.0..=60_000.0).contains(&self.prepare_ms)) {
            return bad("prepare_ms", self.prepare_ms, "must be 0 to 60000");
        }
        if !(self.timeout_ms.is_finite() && self.timeout_ms > 0.0 && self.timeout_ms <= 600_000.0) {
            return bad(
                "timeout_ms",
                self.timeout_ms,
                "must be more than 0, at most 600000",
            );
        }
        if self.correct_to_complete == 0 {
            return bad("correct_to_complete", 0.0, "must be at least 1 decision");
        }
        if !(self.window_ms.is_finite() && self.window_ms >= 0.0) {
            return bad("window_ms", self.window_ms, "must be 0 or more");
        }
        Ok(())
    }
}

/// One gesture of one arm to test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MotionItem {
    pub arm: Arm,
    pub gesture: Gesture,
}

/// Every arm's non-rest gestures, left arm first, each in vocabulary order.
pub fn motion_items(vocabulary: &BTreeMap<Arm, Vec<Gesture>>) -> Vec<MotionItem> {
    Arm::BOTH
        .iter()
        .filter_map(|arm| vocabulary.get(arm).map(|v| (*arm, v)))
        .flat_map(|(arm, v)| {
            v.iter()
                .filter(|g| **g != Gesture::Rest)
                .map(move |&gesture| MotionItem { arm, gesture })
        })
        .collect()
}

/// Where the test is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotionPhase {
    Ready,
    Prepare {
        index: usize,
        until_ms: f64,
    },
    Motion {
        index: usize,
        started_ms: f64,
        until_ms: f64,
    },
    Finished,
    Cancelled,
}

/// What happened, for the driver to show, steer the participant with, and store.
#[derive(Debug, Clone, PartialEq)]
pub enum MotionEvent {
    /// Relax; `item` comes next at `motion_at_ms`.
    Prepare {
        index: usize,
        item: MotionItem,
        motion_at_ms: f64,
    },
    /// Perform `item` now, until `until_ms` at the latest.
    MotionStarted {
        index: usize,
        item: MotionItem,
        at_ms: f64,
        until_ms: f64,
    },
    /// The motion completed or timed out.
    GestureDone {
        index: usize,
        result: GestureMotionResult,
    },
    /// Every motion is done.
    Finished {
        results: Vec<GestureMotionResult>,
    },
    Cancelled,
}

/// The live count of the motion in progress.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tally {
    pub onset_ms: Option<f64>,
    pub selection_time_ms: Option<f64>,
    pub correct: u32,
    /// Decisions since the onset.
    pub decisions: u32,
    /// Decisions of the resting arm in the motion period.
    pub resting_arm_decisions: u32,
    pub other_arm_active: u32,
}

/// The Motion Test state machine (module docs).
#[derive(Debug, Clone)]
pub struct MotionTestEngine {
    config: MotionTestConfig,
    items: Vec<MotionItem>,
    phase: MotionPhase,
    tally: Tally,
    results: Vec<GestureMotionResult>,
}

impl MotionTestEngine {
    pub fn new(
        config: MotionTestConfig,
        items: Vec<MotionItem>,
    ) -> Result<MotionTestEngine, MotionTestError> {
        config.validate()?;
        if items.is_empty() {
            return Err(MotionTestError::NothingToTest);
        }
        Ok(MotionTestEngine {
            config,
            items,
            phase: MotionPhase::Ready,
            tally: Tally::default(),
            results: Vec::new(),
        })
    }

    pub fn config(&self) -> &MotionTestConfig {
        &self.config
    }

    pub fn items(&self) -> &[MotionItem] {
        &self.items
    }

    pub fn phase(&self) -> MotionPhase {
        self.phase
    }

    /// The motion in progress.
    pub fn tally(&self) -> &Tally {
        &self.tally
    }

    /// The motions done so far.
    pub fn results(&self) -> &[GestureMotionResult] {
        &self.results
    }

    /// Starts the first prepare period at `now_ms` (once; later calls do nothing).
    pub fn start(&mut self, now_ms: f64) -> Vec<MotionEvent> {
        if self.phase != MotionPhase::Ready {
            return Vec::new();
        }
        let mut out = Vec::new();
        self.prepare(0, now_ms, &mut out);
        out
    }

    /// Time has passed without a decision.
    pub fn tick(&mut self, now_ms: f64) -> Vec<MotionEvent> {
        let mut out = Vec::new();
        self.advance(now_ms, &mut out);
        out
    }

    /// One stride's decisions (per arm) made at `now_ms`.
    pub fn decisions(&mut self, now_ms: f64, decisions: &[(Arm, Gesture)]) -> Vec<MotionEvent> {
        let mut out = Vec::new();
        self.advance(now_ms, &mut out);
        let MotionPhase::Motion { index, .. } = self.phase else {
            return out;
        };
        let item = self.items[index];
        let of = |arm: Arm| {
            decisions
                .iter()
                .find(|(a, _)| *a == arm)
                .map_or(Gesture::Rest, |(_, g)| *g)
        };
        let tested = of(item.arm);
        let t = &mut self.tally;
        let resting = item.arm.other();
        if let Some((_, g)) = decisions.iter().find(|(a, _)| *a == resting) {
            t.resting_arm_decisions += 1;
            if *g != Gesture::Rest {
                t.other_arm_active += 1;
            }
        }
        if t.onset_ms.is_none() && tested != Gesture::Rest {
            t.onset_ms = Some(now_ms);
        }
        let Some(onset) = t.onset_ms else {
            return out;
        };
        t.decisions += 1;
        if tested == item.gesture {
            t.correct += 1;
            let since = now_ms - onset + self.config.window_ms;
            if t.correct == 1 {
                t.selection_time_ms = Some(since);
            }
            if t.correct == self.config.correct_to_complete {
                self.finish_motion(index, Some(since), now_ms, &mut out);
            }
        }
        out
    }

    /// Stops the test; the motions done so far stay in [`Self::results`].
    pub fn cancel(&mut self) -> Vec<MotionEvent> {
        match self.phase {
            MotionPhase::Finished | MotionPhase::Cancelled => Vec::new(),
            _ => {
                self.phase = MotionPhase::Cancelled;
                vec![MotionEvent::Cancelled]
            }
        }
    }

    fn prepare(&mut self, index: usize, at_ms: f64, out: &mut Vec<MotionEvent>) {
        if index >= self.items.len() {
            self.phase = MotionPhase::Finished;
            out.push(MotionEvent::Finished {
                results: self.results.clone(),
            });
            return;
        }
        let until_ms = at_ms + self.config.prepare_ms;
        self.phase = MotionPhase::Prepare { index, until_ms };
        out.push(MotionEvent::Prepare {
            index,
            item: self.items[index],
            motion_at_ms: until_ms,
        });
    }

    /// Moves through every phase boundary up to `now_ms` (each boundary at its own time).
    fn advance(&mut self, now_ms: f64, out: &mut Vec<MotionEvent>) {
        loop {
            match self.phase {
                MotionPhase::Prepare { index, until_ms } if now_ms >= until_ms => {
                    self.tally = Tally::default();
                    let end = until_ms + self.config.timeout_ms;
                    self.phase = MotionPhase::Motion {
                        index,
                        started_ms: until_ms,
                        until_ms: end,
                    };
                    out.push(MotionEvent::MotionStarted {
                        index,
                        item: self.items[index],
                        at_ms: until_ms,
                        until_ms: end,
                    });
                }
                MotionPhase::Motion {
                    index, until_ms, ..
                } if now_ms >= until_ms => self.finish_motion(index, None, until_ms, out),
                _ => return,
            }
        }
    }

    fn finish_motion(
        &mut self,
        index: usize,
        completion_time_ms: Option<f64>,
        at_ms: f64,
        out: &mut Vec<MotionEvent>,
    ) {
        let item = self.items[index];
        let t = self.tally;
        let result = GestureMotionResult {
            arm: item.arm,
            gesture: item.gesture,
            selection_time_ms: t.selection_time_ms,
            completion_time_ms,
            completed: completion_time_ms.is_some(),
            realtime_accuracy: if t.decisions == 0 {
                0.0
            } else {
                t.correct as f64 / t.decisions as f64
            },
            decisions: t.decisions,
            correct_decisions: t.correct,
            other_arm_active: t.other_arm_active,
            resting_arm_decisions: t.resting_arm_decisions,
        };
        self.results.push(result.clone());
        out.push(MotionEvent::GestureDone { index, result });
        self.prepare(index + 1, at_ms, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Gesture::*;

    fn items() -> Vec<MotionItem> {
        vec![
            MotionItem {
                arm: Arm::Left,
                gesture: WristFlexion,
            },
            MotionItem {
                arm: Arm::Right,
                gesture: WristExtension,
            },
        ]
    }

    fn config() -> MotionTestConfig {
        MotionTestConfig {
            prepare_ms: 1000.0,
            timeout_ms: 2000.0,
            correct_to_complete: 20,
            window_ms: 80.0,
        }
    }

    /// Feeds a decision every 40 ms from `from` to `to` (exclusive), chosen by `f(t)`.
    fn run(
        e: &mut MotionTestEngine,
        from: u32,
        to: u32,
        f: impl Fn(u32) -> [(Arm, Gesture); 2],
    ) -> Vec<MotionEvent> {
        (from..to)
            .step_by(40)
            .flat_map(|t| e.decisions(t as f64, &f(t)))
            .collect()
    }

    #[test]
    fn the_resting_arms_are_described_and_a_failing_one_is_flagged() {
        assert_eq!(describe_resting(&BTreeMap::new()), None);
        let one = BTreeMap::from([(Arm::Right, 0.62)]);
        assert_eq!(
            describe_resting(&one).unwrap(),
            "resting arms held rest: right 62.0 % of their decisions while the other arm was \
             tested; right below 85 %: it would move the robot at rest"
        );
        let both = BTreeMap::from([(Arm::Left, 1.0), (Arm::Right, 0.9)]);
        assert_eq!(
            describe_resting(&both).unwrap(),
            "resting arms held rest: left 100.0 %, right 90.0 % of their decisions while the \
             other arm was tested"
        );
    }

    #[test]
    fn contact_holds_are_described_per_arm_and_none_is_silent() {
        let c = |held_s| ContactRest {
            held_s,
            test_s: 96.0,
        };
        let checked = Some(ContactReference::DonningCheck);
        assert_eq!(describe_contact_rest(&c([0.0, 0.0]), checked), None);
        assert_eq!(
            describe_contact_rest(&c([0.0, 12.4]), checked).unwrap(),
            "the contact gate held at rest the right arm for 12.4 s of the 96.0 s test: more of \
             its electrodes are bad than at the donning check (check the sleeve)"
        );
        assert_eq!(
            describe_contact_rest(&c([3.0, 12.4]), checked).unwrap(),
            "the contact gate held at rest the left arm for 3.0 s and the right arm for 12.4 s \
             of the 96.0 s test: more of their electrodes are bad than at the donning check \
             (check the sleeves)"
        );
        // with no check that day, no check is spoken of as if made
        assert_eq!(
            describe_contact_rest(&c([0.0, 12.4]), Some(ContactReference::NoCheck)).unwrap(),
            "the contact gate held at rest the right arm for 12.4 s of the 96.0 s test: its \
             electrodes are bad and there was no donning check that day (check the sleeve, or \
             run a donning check)"
        );
        assert_eq!(
            describe_contact_rest(&c([0.0, 12.4]), None).unwrap(),
            "the contact gate held at rest the right arm for 12.4 s of the 96.0 s test: more of \
             its electrodes are bad than the contact gate allows (check the sleeve)"
        );
    }

    #[test]
    fn selection_and_completion_count_from_the_first_non_rest_decision() {
        let mut e = MotionTestEngine::new(config(), items()).unwrap();
        let ev = e.start(0.0);
        assert!(
            matches!(ev[0], MotionEvent::Prepare { motion_at_ms, .. } if motion_at_ms == 1000.0)
        );
        // left: rest until 1400, then 2 wrong decisions (pronation), then correct ones
        let ev = run(&mut e, 0, 3000, |t| {
            let g = match t {
                ..1400 => Rest,
                1400..1480 => Pronation,
                _ => WristFlexion,
            };
            [(Arm::Left, g), (Arm::Right, Rest)]
        });
        assert!(
            matches!(ev[0], MotionEvent::MotionStarted { at_ms, until_ms, .. } if at_ms == 1000.0 && until_ms == 3000.0)
        );
        let MotionEvent::GestureDone { index: 0, result } = &ev[1] else {
            panic!("{ev:?}")
        };
        // onset 1400; first correct 1480 → 80 + 80; 20th correct at 1480 + 19·40 = 2240
        assert_eq!(result.selection_time_ms, Some(160.0));
        assert_eq!(result.completion_time_ms, Some(2240.0 - 1400.0 + 80.0));
        assert!(result.completed);
        assert_eq!((result.decisions, result.correct_decisions), (22, 20));
        assert!((result.realtime_accuracy - 20.0 / 22.0).abs() < 1e-12);
        assert_eq!(result.other_arm_active, 0);
        // the resting arm decided at every stride of the motion period, 1000 to 2240
        assert_eq!(result.resting_arm_decisions, (2240 - 1000) / 40 + 1);
        // the next prepare starts at the completing decision
        assert!(
            matches!(ev[2], MotionEvent::Prepare { index: 1, motion_at_ms, .. } if motion_at_ms == 3240.0)
        );
    }

    #[test]
    fn a_timeout_fails_the_motion_and_a_silent_arm_scores_zero() {
        let mut e = MotionTestEngine::new(config(), items()).unwrap();
        e.start(0.0);
        // left: from 1000 alternates wrong (onset) / correct; the right arm is active throughout
        let ev = run(&mut e, 0, 3040, |t| {
            let g = if t < 1000 {
                Rest
            } else if (t / 40) % 2 == 0 {
                WristFlexion
            } else {
                Supination
            };
            [(Arm::Left, g), (Arm::Right, WristFlexion)]
        });
        // the 20th correct decision is the 40th decision (t = 1000 + 39·40 = 2560)
        let MotionEvent::GestureDone { result, .. } = &ev[1] else {
            panic!("{ev:?}")
        };
        assert!(result.completed);
        assert_eq!(result.other_arm_active, 40);
        assert_eq!(
            result.resting_arm_decisions, 40,
            "1000 to 2560 in strides of 40 ms"
        );
        assert_eq!(result.completion_time_ms, Some(2560.0 - 1000.0 + 80.0));
        assert!((result.realtime_accuracy - 0.5).abs() < 1e-12);
        // the right arm never moves: times out at 2560 + 1000 + 2000
        let ev = e.tick(5560.0);
        let MotionEvent::GestureDone { result, .. } = &ev[1] else {
            panic!("{ev:?}")
        };
        assert!(!result.completed && result.completion_time_ms.is_none());
        assert_eq!(result.selection_time_ms, None);
        assert_eq!((result.realtime_accuracy, result.decisions), (0.0, 0));
        assert!(matches!(ev.last(), Some(MotionEvent::Finished { results }) if results.len() == 2));
        assert_eq!(e.phase(), MotionPhase::Finished);
        assert!(e.decisions(6000.0, &[]).is_empty());
    }

    #[test]
    fn a_timeout_after_some_correct_decisions_keeps_the_ratio_and_missing_arms_are_rest() {
        let mut e = MotionTestEngine::new(config(), items()).unwrap();
        e.start(0.0);
        // 10 correct decisions then nothing (missing = rest) until the timeout
        let ev = run(&mut e, 1000, 3000, |t| {
            let g = if t < 1400 { WristFlexion } else { Rest };
            [(Arm::Left, g), (Arm::Right, Rest)]
        });
        assert!(
            ev.iter()
                .all(|e| !matches!(e, MotionEvent::GestureDone { .. }))
        );
        assert!(e.decisions(3000.0, &[]).iter().any(|e| matches!(e, MotionEvent::GestureDone { result, .. } if !result.completed && result.correct_decisions == 10 && result.decisions == 50 && result.selection_time_ms == Some(80.0))));
    }

    #[test]
    fn bad_config_names_the_field_and_cancel_stops() {
        let e = MotionTestEngine::new(
            MotionTestConfig {
                timeout_ms: -1.0,
                ..config()
            },
            items(),
        );
        assert!(e.unwrap_err().to_string().contains("timeout_ms = -1"));
        assert_eq!(
            MotionTestEngine::new(config(), vec![]).unwrap_err(),
            MotionTestError::NothingToTest
        );
        let mut e = MotionTestEngine::new(config(), items()).unwrap();
        e.start(0.0);
        assert_eq!(e.cancel(), vec![MotionEvent::Cancelled]);
        assert!(e.cancel().is_empty());
        assert!(e.tick(10_000.0).is_empty());
    }

    proptest::proptest! {
        #[test]
        fn any_decision_stream_gives_consistent_results(
            stream in proptest::collection::vec((0usize..4, 0usize..4), 0..900),
            timeout_ms in 200.0f64..3000.0,
        ) {
            let g = [Rest, WristFlexion, WristExtension, Pronation];
            let c = MotionTestConfig { timeout_ms, ..config() };
            let mut e = MotionTestEngine::new(c, items()).unwrap();
            e.start(0.0);
            for (k, (l, r)) in stream.iter().enumerate() {
                e.decisions(40.0 * k as f64, &[(Arm::Left, g[*l]), (Arm::Right, g[*r])]);
            }
            e.tick(1e9);
            proptest::prop_assert_eq!(e.phase(), MotionPhase::Finished);
            proptest::prop_assert_eq!(e.results().len(), 2);
            for r in e.results() {
                proptest::prop_assert!((0.0..=1.0).contains(&r.realtime_accuracy));
                proptest::prop_assert_eq!(r.completed, r.completion_time_ms.is_some());
                proptest::prop_assert!(r.correct_decisions <= r.decisions);
                if let Some(t) = r.completion_time_ms {
                    proptest::prop_assert!(t <= timeout_ms + c.window_ms);
                    proptest::prop_assert!(r.selection_time_ms.is_some_and(|s| s <= t));
                    proptest::prop_assert_eq!(r.correct_decisions, 20);
                }
                proptest::prop_assert_eq!(r.selection_time_ms.is_some(), r.correct_decisions > 0);
            }
        }
    }

    #[test]
    fn items_are_each_arms_non_rest_gestures() {
        let v = BTreeMap::from([
            (Arm::Right, vec![Rest, WristFlexion]),
            (Arm::Left, vec![Rest, Pronation, Supination]),
        ]);
        let got: Vec<(Arm, Gesture)> = motion_items(&v)
            .iter()
            .map(|i| (i.arm, i.gesture))
            .collect();
        assert_eq!(
            got,
            vec![
                (Arm::Left, Pronation),
                (Arm::Left, Supination),
                (Arm::Right, WristFlexion)
            ]
        );
    }
}
