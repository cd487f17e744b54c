//! The twelve-day deployment in silico: the simulated participant goes through the paper's
//! days with the real program — sessions, training, Motion Tests and task trials run through
//! the same runners as the CLI and the TUI (simulated EMG → filters → CNN → decoder → robot),
//! and everything lands in the store as a real user's data would.
//!
//! A day ([`day_plan`]): the sleeves are donned ([`Wear`]) and their contacts checked at rest
//! ([`contacts`], stored as the day's donning check); MVC; two daily collection
//! sessions (effort bands alternating); the day's per-arm CNNs trained on them (the paper's
//! "today" scope) and a Motion Test; then the day's task trials. After the training and after
//! each trial the researcher checks online control with a Motion Test (decoded through live
//! control's contact gate, so an arm whose electrodes went bad since the day's last contact
//! check scores as rest, as it would drive); when its mean real-time
//! accuracy is below [`StudyConfig::recalibrate_below`], or an arm held rest in less than that
//! share of its decisions while the other arm was tested, or the participant could not complete
//! the trial, they recalibrate — re-check the contacts, log the reason (sleeve shift if
//! the sleeve moved since the last calibration, else impedance if the re-check's rest RMS rose
//! or electrodes went faulty, else fatigue), run a targeted
//! re-collection of the gestures the test found weakest, retrain on the whole day, accept each
//! retrained model unless its held-out accuracy fell far below the one it replaces
//! ([`REJECT_RETRAINED_BELOW`]), and check again. A test whose contact gate held an arm
//! ([`RECALIBRATE_AFTER_HOLD_S`]) makes them recalibrate too, retraining that arm: its
//! contacts are not the ones its model was trained on. On day 6 the right hand's vocabulary is reduced to three gestures: the cosine
//! similarity analysis of day 5's data is stored as the decision (overridden, with the reason,
//! where it differs from the standardized configuration the mode mapping is built for).
//! Between days the participant practises ([`Skill`]) and fatigue resets.

use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, mpsc};
use std::time::Instant;

use chrono::NaiveDate;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use super::contacts::{self, ContactCheck, Contacts};
use super::outcome::{DayOutcome, DayTiming, StudyOutcome, Summary, TaskOutcome};
use super::practice::Skill;
use super::schedule::{DayPlan, PlannedTask, day_plan};
use super::usual::{Slower, UsualTimes};
use super::wear::Wear;
use super::workload::{Experience, Load, answer};
use crate::autonomy::navigate::home_map_dir;
use crate::clock::{ManualClock, ScaledClock};
use crate::control::{ContactReference, MotionSpeeds};
use crate::gesture::Gesture;
use crate::learn::dataset::{is_training_session, training_trials};
use crate::learn::job::{ArmReport, DayReport, TrainRequest, run_training};
use crate::learn::motion_test::describe_contact_rest;
use crate::learn::training::{FINE_TUNE_EPOCHS, TrainConfig, TrainEvent};
use crate::learn::vocabulary::{Analysis, DecisionContext, evaluate_override};
use crate::learn::{ClassifierChoice, MotionTestConfig, build_classifiers};
use crate::live::{LiveRunner, LiveSetup, LiveUpdate, TimeBase};
use crate::paths::DataPaths;
use crate::profile::ProfileTemplate;
use crate::protocol::Protocol;
use crate::protocol::builtin;
use crate::protocol::motion_runner::{MotionRunner, MotionSetup, MotionUpdate};
use crate::protocol::plan::cued_gestures;
use crate::protocol::runner::{RunnerSetup, RunnerUpdate, SessionRunner};
use crate::robot::tasks::{Task, TaskId};
use crate::signal::acquisition::AcquisitionConfig;
use crate::signal::rest_check::check_at_rest;
use crate::signal::sim::{
    SimControl, SimulatedSleeves, SleevesConfig, day_config, prefetched_sleeves,
};
use crate::signal::{Arm, SignalSource};
use crate::store::{
    Day, MotionTestRecord, Phase, QuestionnaireRecord, RecalibrationEvent, RecalibrationReason,
    Respondent, ScreeningWindows, SessionStatus, Store, StoreError, TaskTrialRecord, TrainingScope,
    User,
};

/// How the simulated study runs.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyConfig {
    /// The participant's id in the store.
    pub user: String,
    /// The last study day (1-based).
    pub days: u32,
    /// The first study day run (1 for the whole study; tests start later to reach a phase
    /// change quickly — the days before are not simulated).
    pub first_day: u32,
    /// The participant (anatomy, sleeves) and every random draw of the study.
    pub seed: u64,
    /// Study day 1.
    pub start: NaiveDate,
    /// Daily collection sessions before the first training of a day (the paper: 2–6 a day,
    /// counting re-collections).
    pub collection_sessions: u32,
    /// A Motion Test below this mean real-time accuracy (0–1), or whose resting arm held rest in
    /// less than this share of its decisions, makes the researcher recalibrate.
    pub recalibrate_below: f64,
    /// At most this many recalibrations a day (the day's time is limited).
    pub max_recalibrations: u32,
    /// A task trial the participant could not complete also makes the researcher recalibrate
    /// (the paper: "when online performance degraded"; a Motion Test of a few seconds per
    /// gesture misses a decoder that misreads one window in ten, which a failed task shows).
    pub recalibrate_after_failed_trial: bool,
    /// A completed task trial that took more than this many times the participant's usual time
    /// for it (`study::usual`: the median of at least two earlier completed trials of the task,
    /// condition and phase) also makes the researcher recalibrate; `None`: never.
    pub recalibrate_slower_than: Option<f64>,
    /// A recalibration fine-tunes the arm's active model for this many epochs on the whole day
    /// (`None`: trains it from scratch for the paper's three).
    pub recalibration_fine_tune_epochs: Option<u32>,
    /// Task trials end unfinished after this long, s (the paper's longest task took 754 s).
    pub task_time_limit_s: f64,
    /// Cores for training (1 or 2).
    pub train_threads: usize,
    /// The calibration protocols (the shipped ones; tests shorten them).
    pub protocols: StudyProtocols,
}

/// The protocols a study day runs.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyProtocols {
    pub mvc: Protocol,
    pub collection: Protocol,
    pub targeted: Protocol,
}

impl Default for StudyProtocols {
    /// The shipped `sessions/` files.
    fn default() -> Self {
        StudyProtocols {
            mvc: builtin::mvc(),
            collection: builtin::collection(),
            targeted: builtin::targeted(),
        }
    }
}

impl StudyConfig {
    /// The paper's deployment for participant `seed`.
    pub fn paper(user: &str, seed: u64, start: NaiveDate) -> Self {
        StudyConfig {
            user: user.to_string(),
            days: super::schedule::PAPER_DAYS,
            first_day: 1,
            seed,
            start,
            collection_sessions: 2,
            recalibrate_below: 0.85,
            max_recalibrations: 4,
            recalibrate_after_failed_trial: true,
            recalibrate_slower_than: Some(SLOWER_THAN_USUAL),
            recalibration_fine_tune_epochs: Some(FINE_TUNE_EPOCHS),
            task_time_limit_s: 600.0,
            train_threads: 2,
            protocols: StudyProtocols::default(),
        }
    }
}

/// Why a study stopped.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(
        "user '{0}' already exists in this database: a simulated study needs a new user id or a fresh --db"
    )]
    UserExists(String),
    #[error("invalid study setting: {0}")]
    Config(String),
    #[error("day {day}, {what}: {reason}")]
    Step {
        day: u32,
        what: String,
        reason: String,
    },
}

/// Progress of a study, for a progress line.
#[derive(Debug, Clone, PartialEq)]
pub enum StudyEvent {
    /// Day `day` of `days` begins.
    Day {
        day: u32,
        days: u32,
        date: NaiveDate,
    },
    /// A step of the day begins (`"collection session 2"`, `"task drink-from-cup (align)"`).
    Step { day: u32, what: String },
    /// Training progress of one arm.
    Training { day: u32, arm: Arm, fraction: f64 },
    /// The day is done.
    DayDone(Box<DayOutcome>),
}

/// Mains frequency of the simulated home.
const MAINS_HZ: f64 = 60.0;
/// Setting up a task between trials, s of wear.
const TASK_SETUP_S: f64 = 120.0;
/// Share of a task trial spent contracting (the rest is rest between attempts), for fatigue.
const TRIAL_CONTRACTION_SHARE: f64 = 0.5;

/// The `n`th noise seed of the stream that `base` names.
fn seed_of(base: u64, n: u64) -> u64 {
    base.wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(n)
}

/// Runs the study (module docs), storing everything; `on` hears progress.
pub fn run_study(
    store: &Store,
    paths: &DataPaths,
    cfg: &StudyConfig,
    on: &mut dyn FnMut(StudyEvent),
) -> Result<StudyOutcome, StudyError> {
    if cfg.days == 0 || cfg.days > 60 {
        return Err(StudyError::Config(format!(
            "days = {}: must be 1 to 60",
            cfg.days
        )));
    }
    if cfg.first_day == 0 || cfg.first_day > cfg.days {
        return Err(StudyError::Config(format!(
            "first day = {}: must be 1 to the last day ({})",
            cfg.first_day, cfg.days
        )));
    }
    if !(1..=2).contains(&cfg.train_threads) {
        return Err(StudyError::Config(format!(
            "train threads = {}: must be 1 or 2",
            cfg.train_threads
        )));
    }
    if store.user(&cfg.user)?.is_some() {
        return Err(StudyError::UserExists(cfg.user.clone()));
    }
    let template = builtin_template("exploratory")?;
    let user = User::from_template(&cfg.user, "simulated participant", &template, now_utc())?;
    store.create_user(&user)?;
    let mut study = Study {
        store,
        paths,
        cfg,
        skill: Skill::default(),
        rng: Xoshiro256PlusPlus::seed_from_u64(cfg.seed ^ 0x57_0d1e),
        seeds: 0,
        contact_checks: 0,
        wear: Wear::don(crate::signal::sim::Donning::nominal(), cfg.seed),
        contacts: Contacts::default(),
        day: 0,
        usual: UsualTimes::default(),
    };
    let mut days = Vec::new();
    for day in cfg.first_day..=cfg.days {
        let date = cfg.start + chrono::Days::new(day as u64 - 1);
        on(StudyEvent::Day {
            day,
            days: cfg.days,
            date,
        });
        let outcome = study.run_day(day_plan(day), date, on)?;
        on(StudyEvent::DayDone(Box::new(outcome.clone())));
        days.push(outcome);
    }
    let summary = Summary::of(&days);
    Ok(StudyOutcome {
        user: cfg.user.clone(),
        seed: cfg.seed,
        start: cfg.start,
        days,
        summary,
    })
}

/// A trial half again as long as usual makes the researcher recalibrate. The cup task's
/// trial-to-trial spread under teleoperation was about a quarter of its mean (204 ± 48 s in
/// the 44cce79 run), so one and a half times the median is about two spreads above it: a
/// trial anyone watching would call slow, not one of the usual ups and downs.
pub const SLOWER_THAN_USUAL: f64 = 1.5;

/// A Motion Test whose contact gate held an arm this long makes the researcher recalibrate
/// even when its score passed, s: one contact span (0.5 s) judged bad can be a flicker; two in
/// a row are contacts that stay bad. The gate holds such an arm in live control too, and each
/// contraction waits for a good span before it moves the robot (session 23, seed 1: a cup trial
/// whose right arm was held 219 s of 304 s after a test that passed at 100 % with a 24 s hold;
/// re-checking the contacts without recalibrating, so that the gate accepted them, let the
/// model decode the bad contacts and the trial ran out its 600 s with 189 mode switches).
pub const RECALIBRATE_AFTER_HOLD_S: f64 = 1.0;

/// What the researcher's look at online control followed.
#[derive(Debug, Clone, Copy)]
enum Trigger<'a> {
    /// A check after this step (the day's training, a completed task trial).
    Check(&'a str),
    /// The task trial of this task ended without being completed.
    Failed(&'a str),
    /// The task trial of this task was completed but took far longer than usual.
    Slow(&'a str, Slower),
}

/// The day's calibration state: the active models, the last Motion Test and what the
/// recalibrations did.
struct Calibration {
    model: DayReport,
    check: MotionTestRecord,
    /// Every Motion Test's mean real-time accuracy, in order.
    motion_acc: Vec<f64>,
    reasons: Vec<RecalibrationReason>,
    /// Collection sessions of the day, re-collections included.
    sessions: u32,
    /// Retrained models the researcher did not accept ([`rejects`]).
    rejected: u32,
}

/// A retrained model whose held-out accuracy is this far (0–1) below the model it would
/// replace is not accepted: the day's held-out accuracy varies by about five points (the
/// paper's left hand: 90.9 ± 5.3 %), so ten is two spreads, a model that learnt something wrong.
pub const REJECT_RETRAINED_BELOW: f64 = 0.10;

/// The arms the test's contact gate held for at least [`RECALIBRATE_AFTER_HOLD_S`] (tests
/// stored before the gate was applied have none).
fn held_arms(check: &MotionTestRecord) -> Vec<Arm> {
    let Some(c) = check.contact_rest else {
        return Vec::new();
    };
    Arm::BOTH
        .into_iter()
        .filter(|arm| c.held_s[arm.index()] >= RECALIBRATE_AFTER_HOLD_S)
        .collect()
}

/// How far `new`'s held-out accuracy is below `old`'s, when it is too far to accept it: what
/// the clinician sees on the training screen before accepting a model (a recalibration's
/// targeted session holds the day's last trials of its gestures, so its rest trials can all be
/// held out and a model trained without them read the re-placed sleeve's rest as a motion).
fn rejects(new: &ArmReport, old: &ArmReport) -> Option<f64> {
    let drop = f64::from(old.metrics.test_accuracy) - f64::from(new.metrics.test_accuracy);
    (drop > REJECT_RETRAINED_BELOW).then_some(drop)
}

/// Runs `f`, adding its wall-clock time to `seconds`.
fn timed<T>(seconds: &mut f64, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let out = f();
    *seconds += t.elapsed().as_secs_f64();
    out
}

fn builtin_template(name: &str) -> Result<ProfileTemplate, StudyError> {
    ProfileTemplate::builtin(name)
        .ok_or_else(|| StudyError::Config(format!("built-in profile '{name}' is missing")))
}

fn now_utc() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true)
}

struct Study<'a> {
    store: &'a Store,
    paths: &'a DataPaths,
    cfg: &'a StudyConfig,
    skill: Skill,
    rng: Xoshiro256PlusPlus,
    /// Activities started so far: each gets its own noise seed.
    seeds: u64,
    /// Contact checks run so far: each gets its own noise seed, apart from the activities'.
    contact_checks: u64,
    wear: Wear,
    contacts: Contacts,
    day: u32,
    /// The completed trials' times, for "slower than usual".
    usual: UsualTimes,
}

impl Study<'_> {
    fn step_err(&self, what: &str) -> impl Fn(String) -> StudyError + '_ {
        let day = self.day;
        let what = what.to_string();
        move |reason| StudyError::Step {
            day,
            what: what.clone(),
            reason,
        }
    }

    fn next_seed(&mut self) -> u64 {
        self.seeds += 1;
        seed_of(self.cfg.seed, self.seeds)
    }

    /// Today's simulated sleeves where the day's wear has left them, with noise seed `seed`.
    fn worn_sleeves(&self, date: NaiveDate, seed: u64) -> SleevesConfig {
        let mut cfg = day_config(self.cfg.seed, date, MAINS_HZ);
        cfg.donning = self.wear.donning.clone();
        cfg.seed = seed;
        cfg
    }

    fn run_day(
        &mut self,
        plan: DayPlan,
        date: NaiveDate,
        on: &mut dyn FnMut(StudyEvent),
    ) -> Result<DayOutcome, StudyError> {
        let started = Instant::now();
        self.day = plan.day;
        let mut timing = DayTiming::default();
        self.store.put_day(
            &self.cfg.user,
            &Day {
                date,
                phase: plan.phase,
                notes: format!("simulated study day {} (seed {})", plan.day, self.cfg.seed),
            },
        )?;
        if plan.phase == Phase::Standardized && self.is_exploratory_vocabulary()? {
            on(StudyEvent::Step {
                day: plan.day,
                what: "reducing the right hand's vocabulary to three gestures".into(),
            });
            self.reduce_right_vocabulary(date)?;
        }
        self.skill.new_day();
        let day_seed = self.next_seed();
        self.wear = Wear::don(day_config(self.cfg.seed, date, MAINS_HZ).donning, day_seed);
        // the donning checklist's contact check, before anything is collected
        let donned = self.contact_check(date)?;
        self.contacts.calibrated(&Arm::BOTH, &donned);

        // morning calibration
        timed(&mut timing.collection_s, || {
            on(StudyEvent::Step {
                day: plan.day,
                what: "MVC".into(),
            });
            self.session(date, self.cfg.protocols.mvc.clone(), BTreeMap::new())?;
            for n in 1..=self.cfg.collection_sessions {
                on(StudyEvent::Step {
                    day: plan.day,
                    what: format!("collection session {n} of {}", self.cfg.collection_sessions),
                });
                self.session(date, self.cfg.protocols.collection.clone(), BTreeMap::new())?;
            }
            Ok::<_, StudyError>(())
        })?;
        let model = timed(&mut timing.training_s, || self.train(date, &[], None, on))?;
        let check = timed(&mut timing.motion_tests_s, || self.motion_test(date))?;
        let mut cal = Calibration {
            motion_acc: vec![check.totals.mean_realtime_accuracy],
            model,
            check,
            reasons: Vec::new(),
            sessions: self.cfg.collection_sessions,
            rejected: 0,
        };
        // the check after training is the researcher's first look at online control
        let after = Trigger::Check("the day's training");
        self.recalibrate_if_needed(date, after, &mut cal, &mut timing, on)?;

        let mut tasks = Vec::new();
        for planned in &plan.tasks {
            let t = Instant::now();
            self.wear.wear(TASK_SETUP_S);
            on(StudyEvent::Step {
                day: plan.day,
                what: format!("task {} ({})", planned.task.name(), planned.condition),
            });
            let (trial, seq) = self.task_trial(date, planned)?;
            let questionnaire = self.questionnaire(&plan, planned, &trial, seq)?;
            timing.tasks_s += t.elapsed().as_secs_f64();
            tasks.push(TaskOutcome {
                name: trial.task.clone(),
                condition: trial.autonomy,
                time_s: trial.time_s,
                completed: trial.completed,
                mode_switches: trial.mode_switches,
                collisions: trial.collisions,
                sus: questionnaire.map(|q| q.0),
                tlx_median: questionnaire.map(|q| q.1),
            });
            // the researcher's check of online control
            cal.check = timed(&mut timing.motion_tests_s, || self.motion_test(date))?;
            cal.motion_acc.push(cal.check.totals.mean_realtime_accuracy);
            let slower = match self.cfg.recalibrate_slower_than {
                Some(factor) if trial.completed => self.usual.compare_and_record(
                    planned.task,
                    planned.condition,
                    plan.phase,
                    trial.time_s,
                    factor,
                ),
                _ => None,
            };
            let name = planned.task.name();
            let after = match (trial.completed, slower) {
                (false, _) => Trigger::Failed(name),
                (true, Some(slower)) => Trigger::Slow(name, slower),
                (true, None) => Trigger::Check(name),
            };
            self.recalibrate_if_needed(date, after, &mut cal, &mut timing, on)?;
        }
        let Calibration {
            model,
            reasons,
            sessions,
            motion_acc,
            rejected,
            ..
        } = cal;
        let accuracy = |arm: Arm| {
            model
                .arms
                .iter()
                .find(|a| a.arm == arm)
                .map(|a| f64::from(a.metrics.test_accuracy))
        };
        let windows = model
            .arms
            .first()
            .map_or(0, |a| a.windows_per_class.iter().sum());
        let user = self.user()?;
        let size = |arm: Arm| user.vocabulary.get(&arm).map_or(0, Vec::len);
        timing.total_s = started.elapsed().as_secs_f64();
        Ok(DayOutcome {
            day: plan.day,
            date,
            phase: plan.phase,
            left_test_accuracy: accuracy(Arm::Left),
            right_test_accuracy: accuracy(Arm::Right),
            left_vocabulary_size: size(Arm::Left),
            right_vocabulary_size: size(Arm::Right),
            recalibrations: reasons.len() as u32,
            recalibration_reasons: reasons,
            rejected_retrainings: rejected,
            collection_sessions: sessions,
            windows_per_arm: windows,
            motion_test_accuracy: motion_acc,
            tasks,
            timing,
        })
    }

    /// When the last Motion Test (`cal.check`, run after `after`) is below the researcher's
    /// threshold, or the trial before it failed or took far longer than usual (if the study
    /// says so), and the day has room,
    /// recalibrates: logs the reason, re-collects the weakest gestures, retrains the arms that
    /// perform them on the whole day and checks again.
    fn recalibrate_if_needed(
        &mut self,
        date: NaiveDate,
        after: Trigger<'_>,
        cal: &mut Calibration,
        timing: &mut DayTiming,
        on: &mut dyn FnMut(StudyEvent),
    ) -> Result<(), StudyError> {
        let accuracy = cal.check.totals.mean_realtime_accuracy;
        let failed = matches!(after, Trigger::Failed(_)) && self.cfg.recalibrate_after_failed_trial;
        let slow = matches!(after, Trigger::Slow(..));
        // an arm that does not hold rest while the other is tested moves the robot at rest
        let restless: Vec<(Arm, f64)> = cal
            .check
            .resting_accuracy()
            .into_iter()
            .filter(|(_, a)| *a < self.cfg.recalibrate_below)
            .collect();
        // an arm the contact gate held: its contacts are not those its model was trained on
        let held = held_arms(&cal.check);
        if (accuracy >= self.cfg.recalibrate_below
            && restless.is_empty()
            && held.is_empty()
            && !failed
            && !slow)
            || cal.reasons.len() as u32 >= self.cfg.max_recalibrations
        {
            return Ok(());
        }
        let restless_note: String = restless
            .iter()
            .map(|(arm, a)| {
                format!(
                    "; the {} arm held rest in {:.0} % of its decisions while the other was tested",
                    arm.name(),
                    100.0 * a
                )
            })
            .collect();
        // the test decodes through live control's contact gate: a hold is why it scored low
        let checked = self.store.contact_baseline(&self.cfg.user, date)?.is_some();
        let held_note = cal
            .check
            .contact_rest
            .as_ref()
            .and_then(|c| describe_contact_rest(c, Some(ContactReference::of(checked))))
            .map_or(String::new(), |d| format!("; {d}"));
        // the researcher re-checks the contacts at rest before re-collecting
        let recheck = self.contact_check(date)?;
        let reason = self.reason(&recheck);
        cal.reasons.push(reason);
        on(StudyEvent::Step {
            day: self.day,
            what: format!("recalibration ({reason:?})"),
        });
        self.store.add_recalibration(&RecalibrationEvent {
            user: self.cfg.user.clone(),
            date,
            at_utc: now_utc(),
            reason,
            note: match after {
                Trigger::Check(what) => format!(
                    "Motion Test mean real-time accuracy {:.0} % after {what}",
                    100.0 * accuracy
                ),
                Trigger::Failed(task) => format!(
                    "the participant could not complete {task} (Motion Test after it {:.0} %)",
                    100.0 * accuracy
                ),
                Trigger::Slow(task, Slower { time_s, usual_s }) => format!(
                    "{task} took {time_s:.0} s, {:.1}× the participant's usual {usual_s:.0} s \
                     (Motion Test after it {:.0} %)",
                    time_s / usual_s,
                    100.0 * accuracy
                ),
            } + &restless_note
                + &held_note
                + &self.contacts.note(&recheck),
        })?;
        let targeted = self.cfg.protocols.targeted.clone();
        let weakest = cal.check.online_accuracy();
        let mut arms = self.arms_recollected(&targeted, &weakest)?;
        // a restless arm rests through the re-collection's other-arm gestures and its rest
        // trials: its model is retrained on that too
        // and a held arm's model is retrained on the contacts as they are now
        for arm in restless.iter().map(|(arm, _)| arm).chain(&held) {
            if !arms.contains(arm) {
                arms.push(*arm);
            }
        }
        arms.sort();
        timed(&mut timing.collection_s, || {
            self.session(date, targeted, weakest)
        })?;
        cal.sessions += 1;
        // only the arms with new gestures' data get a new model; the other keeps its own
        let fine_tune = self.cfg.recalibration_fine_tune_epochs;
        let retrained = timed(&mut timing.training_s, || {
            self.train(date, &arms, fine_tune, on)
        })?;
        let mut accepted = Vec::new();
        for new in retrained.arms {
            let old = cal.model.arms.iter().find(|a| a.arm == new.arm);
            if let Some((old, drop)) = old.and_then(|o| Some((o, rejects(&new, o)?))) {
                // the researcher keeps the model that decoded before, and says why
                let why = format!(
                    "retrained model {} rejected: {:.0} % held-out, {:.0} points below model {}",
                    new.model_id,
                    100.0 * new.metrics.test_accuracy,
                    100.0 * drop,
                    old.model_id
                );
                self.store.set_active_model(
                    &self.cfg.user,
                    old.arm,
                    old.model_id,
                    date,
                    Some(&why),
                )?;
                cal.rejected += 1;
                on(StudyEvent::Step {
                    day: self.day,
                    what: format!(
                        "rejected the {} arm's retrained model ({:.0} % held-out, {:.0} points \
                         below the one it would replace): model {} keeps decoding",
                        new.arm.name(),
                        100.0 * new.metrics.test_accuracy,
                        100.0 * drop,
                        old.model_id
                    ),
                });
                continue;
            }
            accepted.push(new.arm);
            cal.model.arms.retain(|a| a.arm != new.arm);
            cal.model.arms.push(new);
        }
        cal.model.arms.sort_by_key(|a| a.arm);
        // a sleeve whose arm kept its earlier model keeps what happened to it on record
        self.wear.calibrated(&accepted);
        self.contacts.calibrated(&accepted, &recheck);
        cal.check = timed(&mut timing.motion_tests_s, || self.motion_test(date))?;
        cal.motion_acc.push(cal.check.totals.mean_realtime_accuracy);
        Ok(())
    }

    fn user(&self) -> Result<User, StudyError> {
        self.store
            .user(&self.cfg.user)?
            .ok_or_else(|| StudyError::Config(format!("user '{}' vanished", self.cfg.user)))
    }

    fn is_exploratory_vocabulary(&self) -> Result<bool, StudyError> {
        Ok(self
            .user()?
            .vocabulary
            .get(&Arm::Right)
            .is_some_and(|v| v.len() > 3))
    }

    /// What the researcher sees as the cause of degraded control: a sleeve that moved, else
    /// contacts whose rest RMS rose or that went faulty (`recheck`), else the participant's
    /// fatigue.
    fn reason(&self, recheck: &ContactCheck) -> RecalibrationReason {
        if self.wear.sleeve_moved() {
            RecalibrationReason::SleeveShift
        } else if self.contacts.impedance_changed(recheck) {
            RecalibrationReason::Impedance
        } else if self.skill.fatigue() > 0.5 {
            RecalibrationReason::Fatigue
        } else {
            RecalibrationReason::Other
        }
    }

    /// The simulated sleeves as worn now, with a fresh noise seed, the participant as tired as
    /// they are now.
    fn sleeves(&mut self, date: NaiveDate) -> Result<(Box<dyn SignalSource>, SimControl), String> {
        let seed = self.next_seed();
        let mut cfg = self.worn_sleeves(date, seed);
        self.skill.tire(&mut cfg.participant);
        prefetched_sleeves(cfg).map_err(|e| e.to_string())
    }

    /// A contact check at rest on the sleeves as worn now, stored as a donning check of the day
    /// (the baseline of the live contact gate from then on). Its noise seed comes from its own
    /// count, so adding the checks left every activity's seed as it was; its few seconds are
    /// not counted as wear.
    fn contact_check(&mut self, date: NaiveDate) -> Result<ContactCheck, StudyError> {
        let what = "contact check";
        self.contact_checks += 1;
        let seed = seed_of(self.cfg.seed ^ 0x00c0_47ac_7c4e_c4ee, self.contact_checks);
        let mut sleeves = SimulatedSleeves::new(self.worn_sleeves(date, seed))
            .map_err(|e| self.step_err(what)(e.to_string()))?;
        let check = check_at_rest(
            &mut sleeves,
            Some(MAINS_HZ),
            contacts::SETTLE_S,
            contacts::SPANS,
            contacts::SPAN_S,
        )
        .map_err(|e| self.step_err(what)(e.to_string()))?;
        let read = contacts::judge(&self.cfg.user, date, now_utc(), &check);
        self.store.add_donning(&read.record)?;
        Ok(read)
    }

    fn acquisition() -> AcquisitionConfig {
        AcquisitionConfig {
            mains_hz: Some(MAINS_HZ),
            drop_backlog: false,
            ..AcquisitionConfig::default()
        }
    }

    /// One calibration session through the session runner, as fast as the machine allows.
    fn session(
        &mut self,
        date: NaiveDate,
        protocol: Protocol,
        online_accuracy: BTreeMap<Gesture, f64>,
    ) -> Result<(), StudyError> {
        let what = format!("{} session", protocol.name);
        let (source, control) = self.sleeves(date).map_err(self.step_err(&what))?;
        let seed = self.next_seed();
        let follower = self.skill.follower(seed);
        let (tx, rx) = mpsc::channel();
        let runner = SessionRunner::start(
            RunnerSetup {
                store: self.store.clone(),
                paths: self.paths.clone(),
                user: self.cfg.user.clone(),
                protocol: protocol.clone(),
                date,
                resume: false,
                source,
                sim: Some((control, follower)),
                clock: Arc::new(ScaledClock::new(1000.0)),
                acquisition: Self::acquisition(),
                auto_redo: true,
                online_accuracy,
                record_raw: false,
            },
            move |u| match u {
                RunnerUpdate::Ended { .. } | RunnerUpdate::Failed(_) => tx.send(u).is_ok(),
                _ => true,
            },
        )
        .map_err(|e| self.step_err(&what)(e.to_string()))?;
        let mut outcome = Err("the session ended without a result".to_string());
        for u in rx.iter() {
            match u {
                RunnerUpdate::Ended { session, trials } => {
                    outcome = if session.status == SessionStatus::Completed {
                        Ok(trials)
                    } else {
                        Err(format!("the session stopped {:?}", session.status))
                    }
                }
                RunnerUpdate::Failed(e) => outcome = Err(e),
                _ => {}
            }
        }
        runner.join();
        let trials = outcome.map_err(self.step_err(&what))?;
        // wear and contraction: every trial's cue, hold and rest; the holds contract
        self.wear.wear(trials as f64 * protocol.trial_s());
        self.skill.contract(trials as f64 * protocol.timing.hold_s);
        Ok(())
    }

    /// The arms whose vocabulary holds a gesture that `targeted` will re-collect.
    fn arms_recollected(
        &self,
        targeted: &Protocol,
        online_accuracy: &BTreeMap<Gesture, f64>,
    ) -> Result<Vec<Arm>, StudyError> {
        let user = self.user()?;
        let cued = cued_gestures(targeted, &user.vocabulary, online_accuracy)
            .map_err(|e| self.step_err("targeted re-collection")(e.to_string()))?;
        Ok(user
            .vocabulary
            .iter()
            .filter(|(_, v)| v.iter().any(|g| *g != Gesture::Rest && cued.contains(g)))
            .map(|(arm, _)| *arm)
            .collect())
    }

    /// Today's models for `arms` (every arm when empty) from all of today's collection
    /// sessions, activated: from scratch, or fine-tuning the active ones for the given epochs.
    fn train(
        &mut self,
        date: NaiveDate,
        arms: &[Arm],
        fine_tune_epochs: Option<u32>,
        on: &mut dyn FnMut(StudyEvent),
    ) -> Result<DayReport, StudyError> {
        let day = self.day;
        let defaults = TrainConfig::default();
        let req = TrainRequest {
            user: self.cfg.user.clone(),
            date,
            scopes: vec![TrainingScope::Today],
            arms: arms.to_vec(),
            config: TrainConfig {
                threads: self.cfg.train_threads,
                seed: self.next_seed(),
                epochs: fine_tune_epochs.unwrap_or(defaults.epochs),
                ..defaults
            },
            activate: true,
            warm_start: fine_tune_epochs.is_some(),
        };
        let mut last = BTreeMap::new();
        let report = run_training(
            self.store,
            &req,
            &AtomicBool::new(false),
            &mut |e: TrainEvent| {
                if let TrainEvent::Progress(progress) = e {
                    let (arm, f) = (progress.arm, progress.fraction());
                    // a tenth at a time is enough for a progress line
                    let bucket = (f * 10.0) as u32;
                    if last.insert(arm, bucket) != Some(bucket) {
                        on(StudyEvent::Training {
                            day,
                            arm,
                            fraction: f,
                        });
                    }
                }
            },
            &mut |_| {},
        )
        .map_err(|e| self.step_err("training")(e.to_string()))?;
        // training a day's models takes the clinic about a minute of the sleeves' wear
        self.wear.wear(60.0);
        Ok(report)
    }

    /// A Motion Test with the active models.
    fn motion_test(&mut self, date: NaiveDate) -> Result<MotionTestRecord, StudyError> {
        let what = "Motion Test";
        let classifiers =
            build_classifiers(ClassifierChoice::Cnn, self.store, &self.cfg.user, date)
                .map_err(|e| self.step_err(what)(e.to_string()))?;
        let (source, control) = self.sleeves(date).map_err(self.step_err(what))?;
        let seed = self.next_seed();
        let follower = self.skill.follower(seed);
        let config = MotionTestConfig::default();
        let (tx, rx) = mpsc::channel();
        let runner = MotionRunner::start(
            MotionSetup {
                store: self.store.clone(),
                user: self.cfg.user.clone(),
                date,
                source,
                sim: Some((control, follower)),
                clock: Arc::new(ScaledClock::new(1000.0)),
                acquisition: Self::acquisition(),
                classifiers,
                config,
            },
            move |u| match u {
                MotionUpdate::Live { .. } => true,
                other => tx.send(other).is_ok(),
            },
        )
        .map_err(|e| self.step_err(what)(e.to_string()))?;
        let mut outcome = Err("the Motion Test ended without a result".to_string());
        for u in rx.iter() {
            match u {
                MotionUpdate::Ended { record } => outcome = Ok(record),
                MotionUpdate::Failed(e) => outcome = Err(e),
                MotionUpdate::Cancelled { .. } => outcome = Err("cancelled".into()),
                _ => {}
            }
        }
        runner.join();
        let record = outcome.map_err(self.step_err(what))?;
        let tested_s: f64 = record
            .results
            .iter()
            .map(|r| {
                (config.prepare_ms + r.completion_time_ms.unwrap_or(config.timeout_ms)) / 1000.0
            })
            .sum();
        self.wear.wear(tested_s);
        self.skill
            .contract(tested_s - record.results.len() as f64 * config.prepare_ms / 1000.0);
        Ok(record)
    }

    /// One task trial, piloted by the participant as practised as they are now.
    fn task_trial(
        &mut self,
        date: NaiveDate,
        planned: &PlannedTask,
    ) -> Result<(TaskTrialRecord, u32), StudyError> {
        let what = format!("task {}", planned.task.name());
        let classifiers =
            build_classifiers(ClassifierChoice::Cnn, self.store, &self.cfg.user, date)
                .map_err(|e| self.step_err(&what)(e.to_string()))?;
        let (source, control) = self.sleeves(date).map_err(self.step_err(&what))?;
        let seed = self.next_seed();
        let pilot = self.skill.pilot(planned.task, seed, &mut self.rng);
        let (tx, rx) = mpsc::channel();
        let runner = LiveRunner::start(
            LiveSetup {
                store: self.store.clone(),
                user: self.cfg.user.clone(),
                date,
                source,
                pilot: Some((control, pilot)),
                clock: Arc::new(ManualClock::new()),
                time: TimeBase::Lockstep,
                acquisition: Self::acquisition(),
                classifiers,
                task: Task::new(planned.task, seed),
                time_limit_s: self.cfg.task_time_limit_s,
                speeds: MotionSpeeds::default(),
                autonomy: planned.condition,
                maps_dir: Some(home_map_dir(&self.paths.data_dir)),
                snapshot_hz: 0.0,
                cameras: None,
            },
            move |u| match u {
                LiveUpdate::Ended(..) | LiveUpdate::Failed(_) => tx.send(u).is_ok(),
                _ => true,
            },
        )
        .map_err(|e| self.step_err(&what)(e.to_string()))?;
        let mut outcome = Err("the trial ended without a record".to_string());
        for u in rx.iter() {
            match u {
                LiveUpdate::Ended(r, seq) => outcome = Ok((*r, seq)),
                LiveUpdate::Failed(e) => outcome = Err(e),
                _ => {}
            }
        }
        runner.join();
        let (trial, seq) = outcome.map_err(self.step_err(&what))?;
        self.wear.wear(trial.time_s);
        self.skill.contract(TRIAL_CONTRACTION_SHARE * trial.time_s);
        self.skill.practised(planned.task);
        Ok((trial, seq))
    }

    /// SUS and TLX after every cup trial of the standardized phase (the paper's Fig. 10):
    /// (SUS score, TLX median).
    fn questionnaire(
        &mut self,
        plan: &DayPlan,
        planned: &PlannedTask,
        trial: &TaskTrialRecord,
        seq: u32,
    ) -> Result<Option<(f64, f64)>, StudyError> {
        if plan.phase != Phase::Standardized || planned.task != TaskId::DrinkFromCup {
            return Ok(None);
        }
        let load = Load::of(
            trial,
            Experience {
                fatigue: self.skill.fatigue(),
                // this trial was already counted as practice
                practice_trials: self.skill.task_trials.saturating_sub(1),
            },
        );
        let (sus, tlx) = answer(&load, &mut self.rng);
        self.store.add_questionnaire(&QuestionnaireRecord {
            user: self.cfg.user.clone(),
            date: trial.date,
            at_utc: now_utc(),
            task_trial_seq: Some(seq),
            task: trial.task.clone(),
            autonomy: trial.autonomy,
            respondent: Respondent::Simulated,
            sus: Some(sus),
            tlx: Some(tlx),
        })?;
        Ok(Some((sus.score(), tlx.median())))
    }

    /// Day 6: three gestures on the right, from the cosine-similarity analysis of the
    /// exploratory phase's last day, and the standardized configuration's mode mapping.
    fn reduce_right_vocabulary(&mut self, date: NaiveDate) -> Result<(), StudyError> {
        let err = self.step_err("vocabulary reduction");
        let last_day = self
            .store
            .sessions(&self.cfg.user, None)?
            .iter()
            .filter(|s| is_training_session(s.kind) && s.date < date)
            .map(|s| s.date)
            .max()
            .ok_or_else(|| err("no exploratory collection data to choose from".into()))?;
        let mut data = ScreeningWindows {
            date: last_day,
            sessions: Vec::new(),
            trials: Vec::new(),
        };
        for t in training_trials(self.store, &self.cfg.user, last_day, TrainingScope::Today)? {
            if data.sessions.last() != Some(&t.session) {
                data.sessions.push(t.session);
            }
            data.trials.push((t.trial, t.windows));
        }
        let analysis = Analysis::new(data.pairs(Arm::Right), 3).map_err(|e| err(e.to_string()))?;
        let standardized = builtin_template("study-participant")?;
        let target = standardized
            .vocabulary
            .get(&Arm::Right)
            .cloned()
            .ok_or_else(|| err("the standardized profile has no right-hand vocabulary".into()))?;
        let (chosen, reason) = if analysis.choice.gestures == target {
            (analysis.choice.clone(), None)
        } else {
            let c = evaluate_override(&analysis.means.gestures, &analysis.similarity, &target)
                .map_err(|e| err(e.to_string()))?;
            (
                c,
                Some(
                    "the standardized phase's fixed configuration: its mode mapping is built on these gestures"
                        .to_string(),
                ),
            )
        };
        let decision = analysis.decision(
            DecisionContext {
                user: self.cfg.user.clone(),
                date: last_day,
                arm: Arm::Right,
                sessions: data.sessions.clone(),
                at_utc: now_utc(),
            },
            &chosen,
            reason,
        );
        self.store.add_vocab_decision(&decision)?;
        let mut user = self
            .store
            .apply_vocab_decision(&decision, Some(&standardized.mapping))?;
        user.vocabulary = standardized.vocabulary.clone();
        user.template = standardized.name.clone();
        self.store.update_user(&user)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::{ModelMetrics, Normalisation, NormalisationSource};

    fn report(model_id: u64, test_accuracy: f32) -> ArmReport {
        ArmReport {
            arm: Arm::Right,
            scope: TrainingScope::Today,
            model_id,
            classes: vec![
                Gesture::Rest,
                Gesture::WristFlexion,
                Gesture::WristExtension,
            ],
            normalisation: Normalisation {
                scale_uv: 40.0,
                source: NormalisationSource::MvcReference,
            },
            sessions: vec![1, 2],
            windows_per_class: vec![100; 3],
            metrics: ModelMetrics {
                test_accuracy,
                confusion: vec![vec![0; 3]; 3],
                train_loss: vec![0.1],
                val_loss: vec![0.1],
                best_epoch: 0,
                train_windows: 200,
                val_windows: 60,
                test_windows: 40,
                train_seconds: 1.0,
            },
            activated: true,
            previous_active: None,
            fine_tuned_from: None,
        }
    }

    #[test]
    fn a_hold_of_two_contact_spans_makes_its_arm_recalibrate() {
        let test = |contact_rest| MotionTestRecord {
            user: "sim-p01".into(),
            date: NaiveDate::from_ymd_opt(2026, 12, 15).unwrap(),
            at_utc: String::new(),
            classifier: BTreeMap::new(),
            results: Vec::new(),
            totals: crate::store::MotionTestTotals::of(&[]),
            stability: crate::control::StabilityParams::default(),
            prepare_ms: 3000.0,
            timeout_ms: 10_000.0,
            correct_to_complete: 20,
            contact_rest,
        };
        let held = |left, right| {
            Some(crate::store::ContactRest {
                held_s: [left, right],
                test_s: 28.0,
            })
        };
        assert_eq!(held_arms(&test(None)), [], "not counted");
        assert_eq!(held_arms(&test(held(0.0, 0.0))), []);
        assert_eq!(held_arms(&test(held(0.5, 0.96))), [], "a flicker");
        assert_eq!(held_arms(&test(held(0.0, 1.0))), [Arm::Right]);
        assert_eq!(held_arms(&test(held(23.9, 0.0))), [Arm::Left]);
        assert_eq!(held_arms(&test(held(2.0, 3.0))), [Arm::Left, Arm::Right]);
    }

    #[test]
    fn a_retrained_model_far_below_the_one_it_replaces_is_rejected() {
        // the seed-1 day-6 case: 57 % against 100 %
        let drop = rejects(&report(20, 0.571), &report(18, 1.0)).expect("rejected");
        assert!((drop - 0.429).abs() < 1e-6, "{drop}");
        // ten points is the limit; better or a little worse is accepted
        assert!(rejects(&report(20, 0.91), &report(18, 1.0)).is_none());
        assert!(rejects(&report(20, 0.89), &report(18, 1.0)).is_some());
        assert!(rejects(&report(20, 0.95), &report(18, 0.83)).is_none());
    }
}
