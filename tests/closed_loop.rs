//! A simulated participant reacts to what the consumer of the stream decided. When the consumer
//! is slower than the stream (a CNN decoder on a simulated run at high speed), the acquisition
//! must not run ahead of it: otherwise the participant's reactions land seconds late in stream
//! time and cues and attempts drift apart (seen once: a Motion Test at --speed 100 with the CNN
//! scored 0 % on gestures the CNN classified perfectly offline).

use std::sync::Arc;
use std::sync::mpsc;

use myoteleop::clock::ScaledClock;
use myoteleop::gesture::Gesture;
use myoteleop::signal::Arm;
use myoteleop::signal::acquisition::{
    Acquisition, AcquisitionConfig, AcquisitionEvent, queue_capacity,
};
use myoteleop::signal::prefetch::Prefetched;
use myoteleop::signal::sim::{ArmCommand, SimulatedSleeves, SleevesConfig};

#[test]
fn a_slow_consumer_sees_the_participants_reaction_within_a_few_windows() {
    let sleeves = SimulatedSleeves::new(SleevesConfig::demo(5)).expect("sleeves");
    let control = sleeves.control();
    let source = Prefetched::new(Box::new(sleeves), 160).expect("prefetch");
    let (tx, rx) = mpsc::sync_channel(queue_capacity(true));
    let acquisition = Acquisition::spawn(
        Box::new(source),
        // the stream is due far faster than the consumer below takes it
        Arc::new(ScaledClock::new(1000.0)),
        AcquisitionConfig {
            drop_backlog: false,
            ..AcquisitionConfig::default()
        },
        move |e| tx.send(e).is_ok(),
    )
    .expect("acquisition");
    let left = Arm::Left.channels();
    let mut set_at = None;
    let mut rest_rms = 0.0f64;
    let mut reacted_at = None;
    for ev in rx.iter() {
        let AcquisitionEvent::Window(f) = ev else {
            continue;
        };
        let k = f.window.index;
        let mean: f64 = f.window.rms_uv[left.clone()]
            .iter()
            .map(|&v| v as f64)
            .sum::<f64>()
            / left.len() as f64;
        // a consumer far slower than the stream's pace (1000×: 40 µs per window)
        std::thread::sleep(std::time::Duration::from_millis(2));
        match set_at {
            None if k == 30 => {
                rest_rms = mean;
                control.set(
                    Arm::Left,
                    ArmCommand {
                        gesture: Gesture::Fist,
                        effort_pct: 50.0,
                    },
                );
                set_at = Some(k);
            }
            Some(_) if mean > 3.0 * rest_rms => {
                reacted_at = Some(k);
                break;
            }
            Some(s) if k > s + 300 => break,
            _ => {}
        }
    }
    drop(rx);
    acquisition.stop();
    let (s, r) = (
        set_at.expect("set"),
        reacted_at.expect("the fist never showed"),
    );
    // the queue, the event in the acquisition's hand, the prefetched and the generated chunk,
    // the two windows that overlap the change and the effort's rise
    let bound = queue_capacity(true) as u64 + 6;
    assert!(
        r - s <= bound,
        "the participant's fist showed {} windows after it was commanded (at most {bound})",
        r - s
    );
}
