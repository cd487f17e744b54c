//! The Motion Test runner: the background thread that runs the live loop — stream → pipeline →
//! per arm the classifier's probabilities for its 128 RMS values →
//! [`StabilityFilter`](crate::control::stability::StabilityFilter) → live control's
//! [`ContactGate`] → [`MotionTestEngine`] — lets the simulated participant attempt each cued
//! gesture, and stores the result when the test finishes. A cancelled test stores nothing
//! (partial results must not pick the gestures of targeted re-collection). The gate holds an
//! arm whose contacts went bad at Rest as live control does, so the test scores what would
//! drive the robot, and the record keeps how long it held each arm.
//!
//! Session time is the stream's sample clock (a decision is made at the end of its window), so
//! the metrics do not depend on how fast the machine runs a simulation (`--speed`).

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver};

use chrono::NaiveDate;

use crate::clock::Clock;
use crate::control::{ArmDecoder, ContactGate, ContactReference, RestHold};
use crate::gesture::Gesture;
use crate::learn::classifier_choice::BuiltClassifiers;
use crate::learn::motion_test::{
    MotionEvent, MotionItem, MotionPhase, MotionTestConfig, MotionTestEngine, Tally, motion_items,
};
use crate::signal::acquisition::{
    Acquisition, AcquisitionConfig, AcquisitionEvent, queue_capacity,
};
use crate::signal::sim::SimControl;
use crate::signal::window::WindowSpec;
use crate::signal::{Arm, SignalSource};
use crate::store::{
    ContactRest, GestureMotionResult, MotionTestRecord, MotionTestTotals, Store, User,
};
use crate::study::{FollowerConfig, MotionFollower, StreamTime};
use crate::worker::Worker;

/// Everything a Motion Test needs.
pub struct MotionSetup {
    pub store: Store,
    pub user: String,
    pub date: NaiveDate,
    pub source: Box<dyn SignalSource>,
    /// With simulated sleeves: the simulated participant attempts the cued gestures.
    pub sim: Option<(SimControl, FollowerConfig)>,
    pub clock: Arc<dyn Clock>,
    pub acquisition: AcquisitionConfig,
    /// One classifier per tested arm.
    pub classifiers: BuiltClassifiers,
    /// `window_ms` is taken from the stream.
    pub config: MotionTestConfig,
}

/// What the clinician can do during a test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionCommand {
    Cancel,
}

/// One arm's live output.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmLive {
    pub arm: Arm,
    pub decision: Gesture,
    /// Electrodes bad since the day's donning check (any bad, with no check: `Started`'s
    /// `contact_reference`); over the contact gate's limit the arm's decisions are held at Rest
    /// ([`ContactGate::over_limit`]).
    pub new_bad: usize,
    pub classes: Vec<Gesture>,
    /// The filter's smoothed probabilities, one per class.
    pub smoothed: Vec<f32>,
}

/// What the runner reports.
#[derive(Debug, Clone, PartialEq)]
pub enum MotionUpdate {
    Started {
        items: Vec<MotionItem>,
        config: MotionTestConfig,
        classifier: BTreeMap<Arm, String>,
        /// What the test's contact gate compares the contacts with.
        contact_reference: ContactReference,
    },
    Engine {
        event: MotionEvent,
        now_ms: f64,
    },
    /// Every stride: each arm's decision and smoothed probabilities, the motion's count.
    Live {
        now_ms: f64,
        arms: Vec<ArmLive>,
        phase: MotionPhase,
        tally: Tally,
    },
    /// The test finished and is stored.
    Ended {
        record: MotionTestRecord,
    },
    /// Cancelled; the motions done so far (not stored).
    Cancelled {
        results: Vec<GestureMotionResult>,
    },
    Failed(String),
}

/// Why a test cannot start.
#[derive(Debug, thiserror::Error)]
pub enum MotionRunnerError {
    #[error("no user '{0}' in the database; create one with `myoteleop user create`")]
    NoUser(String),
    #[error("{0}")]
    Precondition(String),
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
    #[error(transparent)]
    Signal(#[from] crate::signal::SignalError),
    #[error(transparent)]
    Test(#[from] crate::learn::motion_test::MotionTestError),
    #[error(transparent)]
    Stability(#[from] crate::control::StabilityError),
}

/// A running Motion Test.
pub struct MotionRunner {
    worker: Worker<MotionCommand>,
}

impl MotionRunner {
    /// Checks the setup and starts the thread.
    pub fn start(
        setup: MotionSetup,
        sink: impl FnMut(MotionUpdate) -> bool + Send + 'static,
    ) -> Result<MotionRunner, MotionRunnerError> {
        let prepared = prepare(setup)?;
        let worker = Worker::spawn("motion-test", MotionCommand::Cancel, move |rx| {
            run(prepared, rx, sink)
        })
        .map_err(MotionRunnerError::Precondition)?;
        Ok(MotionRunner { worker })
    }

    /// Sends a command; ignored when the test has ended.
    pub fn send(&self, c: MotionCommand) {
        self.worker.send(c);
    }

    /// Waits for the thread to end.
    pub fn join(self) {
        self.worker.join();
    }
}

struct Prepared {
    setup: MotionSetup,
    user: User,
    engine: MotionTestEngine,
    decoders: Vec<ArmDecoder>,
    /// Live control's contact gate, against the day's donning check.
    contacts: ContactGate,
    /// Time between decisions, ms (the window spec's stride).
    stride_ms: f64,
    description: BTreeMap<Arm, String>,
}

fn prepare(mut setup: MotionSetup) -> Result<Prepared, MotionRunnerError> {
    let user = setup
        .store
        .user(&setup.user)?
        .ok_or_else(|| MotionRunnerError::NoUser(setup.user.clone()))?;
    let info = setup.source.info().clone();
    if info.n_channels != 256 {
        return Err(MotionRunnerError::Precondition(format!(
            "source {} has {} channels; a motion test needs both sleeves (256)",
            info.label, info.n_channels
        )));
    }
    let spec = WindowSpec::for_rate(info.sample_rate_hz)?;
    setup.config.window_ms = spec.length as f64 * 1000.0 / info.sample_rate_hz;
    let items = motion_items(&user.vocabulary);
    let engine = MotionTestEngine::new(setup.config, items)?;
    let description = std::mem::take(&mut setup.classifiers.description);
    let mut decoders = Vec::new();
    for arm in user.vocabulary.keys() {
        let classifier = setup.classifiers.per_arm.remove(arm).ok_or_else(|| {
            MotionRunnerError::Precondition(format!(
                "no classifier for the {} arm of user {}",
                arm.name(),
                user.id
            ))
        })?;
        decoders.push(ArmDecoder::new(*arm, classifier, &user.stability)?);
    }
    let contacts = ContactGate::new(
        setup
            .store
            .contact_baseline(&user.id, setup.date)?
            .as_deref(),
    );
    Ok(Prepared {
        setup,
        user,
        engine,
        decoders,
        contacts,
        stride_ms: spec.stride as f64 * 1000.0 / info.sample_rate_hz,
        description,
    })
}

fn now_utc() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true)
}

fn run(
    mut p: Prepared,
    commands: Receiver<MotionCommand>,
    mut sink: impl FnMut(MotionUpdate) -> bool,
) {
    if let Err(e) = run_inner(&mut p, &commands, &mut sink) {
        tracing::error!(error = %e, user = %p.user.id, "motion test failed");
        sink(MotionUpdate::Failed(e));
    }
}

fn run_inner(
    p: &mut Prepared,
    commands: &Receiver<MotionCommand>,
    sink: &mut impl FnMut(MotionUpdate) -> bool,
) -> Result<(), String> {
    let fs = p.setup.source.info().sample_rate_hz;
    let window_ms = p.engine.config().window_ms;
    sink(MotionUpdate::Started {
        items: p.engine.items().to_vec(),
        config: *p.engine.config(),
        classifier: p.description.clone(),
        contact_reference: p.contacts.reference(),
    });
    let (tx, rx) = mpsc::sync_channel::<AcquisitionEvent>(queue_capacity(p.setup.sim.is_some()));
    let source = std::mem::replace(&mut p.setup.source, Box::new(crate::signal::raw::NoSource));
    let acquisition = Acquisition::spawn(
        source,
        p.setup.clock.clone(),
        p.setup.acquisition,
        move |e| tx.send(e).is_ok(),
    )
    .map_err(|e| e.to_string())?;
    let mut follower = p.setup.sim.take().map(|(c, cfg)| {
        let stream = StreamTime {
            sample_rate_hz: fs,
            offset_s: 0.0,
        };
        MotionFollower::new(c, cfg, stream)
    });
    let mut started = false;
    let mut outcome: Option<MotionUpdate> = None;
    let mut held = RestHold::default();
    for ev in rx.iter() {
        match ev {
            AcquisitionEvent::Window(f) => {
                let now_ms = f.window.start_sample as f64 * 1000.0 / fs + window_ms;
                let mut events = Vec::new();
                if !started {
                    started = true;
                    events.extend(p.engine.start(now_ms));
                }
                if commands.try_recv().is_ok() {
                    events.extend(p.engine.cancel());
                }
                let decisions: Vec<(Arm, Gesture)> = if events.contains(&MotionEvent::Cancelled) {
                    Vec::new()
                } else {
                    held.stride(p.contacts.new_bad_per_arm(), p.stride_ms);
                    let contacts = &p.contacts;
                    p.decoders
                        .iter_mut()
                        .map(|d| {
                            let mut decision = d.decide(&f.window.rms_uv);
                            // on doubt, rest, as live control does
                            contacts.apply(&mut decision);
                            (d.arm(), decision.gesture)
                        })
                        .collect()
                };
                if !decisions.is_empty() {
                    events.extend(p.engine.decisions(now_ms, &decisions));
                }
                let mut listening = true;
                for e in events {
                    if let Some(fl) = follower.as_mut() {
                        fl.on_event(&e, now_ms);
                    }
                    match &e {
                        MotionEvent::Finished { results } => {
                            let record = record(p, results, held, now_ms / 1000.0);
                            p.setup
                                .store
                                .add_motion_test(&record)
                                .map_err(|e| e.to_string())?;
                            outcome = Some(MotionUpdate::Ended { record });
                        }
                        MotionEvent::Cancelled => {
                            outcome = Some(MotionUpdate::Cancelled {
                                results: p.engine.results().to_vec(),
                            })
                        }
                        _ => {}
                    }
                    listening = listening && sink(MotionUpdate::Engine { event: e, now_ms });
                }
                if outcome.is_some() {
                    break;
                }
                let live = MotionUpdate::Live {
                    now_ms,
                    arms: p
                        .decoders
                        .iter()
                        .zip(&decisions)
                        .map(|(d, (_, g))| ArmLive {
                            arm: d.arm(),
                            decision: *g,
                            new_bad: p.contacts.new_bad(d.arm()),
                            classes: d.classes().to_vec(),
                            smoothed: d.smoothed().to_vec(),
                        })
                        .collect(),
                    phase: p.engine.phase(),
                    tally: *p.engine.tally(),
                };
                if !(listening && sink(live)) {
                    // nobody watches the test any more: stop without storing
                    p.engine.cancel();
                    outcome = Some(MotionUpdate::Cancelled {
                        results: p.engine.results().to_vec(),
                    });
                    break;
                }
            }
            AcquisitionEvent::Ended(_) => {
                acquisition.stop();
                return Err(
                    "the stream ended before the motion test finished; nothing was stored".into(),
                );
            }
            AcquisitionEvent::Failed(reason) => {
                acquisition.stop();
                return Err(format!("the stream failed: {reason}; nothing was stored"));
            }
            AcquisitionEvent::Quality(v) => p.contacts.update(&v),
            AcquisitionEvent::Started(_) | AcquisitionEvent::Frames { .. } => {}
        }
    }
    // The acquisition thread may be blocked sending into a full channel: closing it first
    // makes that send fail, so the thread ends and can be joined.
    drop(rx);
    acquisition.stop();
    if let Some(u) = outcome {
        sink(u);
    }
    Ok(())
}

/// The stored test; `test_s`: its length on the stream's clock.
fn record(
    p: &Prepared,
    results: &[GestureMotionResult],
    held: RestHold,
    test_s: f64,
) -> MotionTestRecord {
    let c = p.engine.config();
    MotionTestRecord {
        user: p.user.id.clone(),
        date: p.setup.date,
        at_utc: now_utc(),
        classifier: p.description.clone(),
        results: results.to_vec(),
        totals: MotionTestTotals::of(results),
        stability: p.user.stability,
        prepare_ms: c.prepare_ms,
        timeout_ms: c.timeout_ms,
        correct_to_complete: c.correct_to_complete,
        contact_rest: Some(ContactRest {
            held_s: held.seconds(test_s),
            test_s,
        }),
    }
}
