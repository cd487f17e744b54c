//! The paper's splits (Supplementary A.1): "the final 10 % of trials for each gesture" of the
//! day, by time, are the held-out test set — generalisation across time and repeated attempts,
//! not across neighbouring windows of one hold; all other windows are shuffled and split 75/25
//! into training and validation.
//!
//! "Each gesture" is each **cued** gesture, not each class of the arm: a trial is an attempt at
//! the gesture its cue showed, and one arm's rest class also holds the trials that cued a
//! gesture only the other arm performs. Grouping by class made the right arm's rest the ≈100
//! trials of the standardized day whose final tenth were exactly the nine rest trials of a
//! targeted re-collection, so a model retrained after a sleeve shift never saw rest where the
//! sleeve now was (it read every held-out rest window as wrist flexion: seed 1, session 19).
//! By cue, a re-collection's last few rest trials are held out and the rest train.
//!
//! "10 %" of a cued gesture's n trials is `ceil(n / 10)` (15 trials → 2, 10 → 1), at least one
//! and never all of them. With a cumulative scope the test trials still come from the model's
//! own day, so a today-only and a cumulative model are scored on the same windows.

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_xoshiro::Xoshiro256PlusPlus;

use super::dataset::ArmDataset;
use crate::gesture::Gesture;

/// Share of the non-test windows that train (the rest validate).
pub const TRAIN_SHARE: f64 = 0.75;

/// Window references `(trial index in the dataset, window index in the trial)`.
pub type WindowRef = (u32, u32);

/// The three disjoint sets of one arm's windows.
#[derive(Debug, Clone, PartialEq)]
pub struct Splits {
    pub train: Vec<WindowRef>,
    pub val: Vec<WindowRef>,
    /// Held-out windows, in time order.
    pub test: Vec<WindowRef>,
    /// Dataset trial indices held out.
    pub test_trials: Vec<u32>,
}

/// Held-out trials of one class among `n` (time-ordered) trials of the model's day.
pub fn test_trial_count(n: usize) -> usize {
    if n < 2 { 0 } else { n.div_ceil(10).min(n - 1) }
}

/// Splits a dataset; `seed` fixes the shuffle.
pub fn split(ds: &ArmDataset, seed: u64) -> Splits {
    // the day's trials of each cued gesture, in time order
    let mut by_cue: BTreeMap<Gesture, Vec<u32>> = BTreeMap::new();
    for (i, t) in ds.trials.iter().enumerate() {
        if t.date == ds.date {
            by_cue.entry(t.cue).or_default().push(i as u32);
        }
    }
    let mut test_trials = Vec::new();
    for today in by_cue.values() {
        let k = test_trial_count(today.len());
        test_trials.extend_from_slice(&today[today.len() - k..]);
    }
    test_trials.sort_unstable();
    let mut rest = Vec::new();
    let mut test = Vec::new();
    for (i, t) in ds.trials.iter().enumerate() {
        let i = i as u32;
        let target = if test_trials.binary_search(&i).is_ok() {
            &mut test
        } else {
            &mut rest
        };
        target.extend((0..t.len() as u32).map(|w| (i, w)));
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    rest.shuffle(&mut rng);
    let n_train = (rest.len() as f64 * TRAIN_SHARE).round() as usize;
    let val = rest.split_off(n_train);
    Splits {
        train: rest,
        val,
        test,
        test_trials,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::dataset::TrialWindows;
    use crate::signal::{Arm, CHANNELS_PER_ARM};
    use chrono::NaiveDate;
    use std::collections::HashSet;

    fn ds(trials_per_class: usize, earlier: usize) -> ArmDataset {
        let d1 = NaiveDate::from_ymd_opt(2026, 3, 1).unwrap();
        let d2 = NaiveDate::from_ymd_opt(2026, 3, 2).unwrap();
        let mut trials = Vec::new();
        for (date, n) in [(d1, earlier), (d2, trials_per_class)] {
            for r in 0..n {
                for c in 0..3u32 {
                    trials.push(TrialWindows {
                        date,
                        session: 1,
                        trial: (r * 3) as u32 + c,
                        class: c,
                        cue: [Gesture::Rest, Gesture::Fist, Gesture::Pinch][c as usize],
                        windows_uv: vec![0.0; CHANNELS_PER_ARM * 4],
                    });
                }
            }
        }
        ArmDataset {
            arm: Arm::Left,
            classes: vec![Gesture::Rest, Gesture::Fist, Gesture::Pinch],
            date: d2,
            trials,
            sessions: vec![1],
            skipped_trials: 0,
        }
    }

    #[test]
    fn ten_percent_rounds_up_and_keeps_one_for_training() {
        assert_eq!(test_trial_count(0), 0);
        assert_eq!(test_trial_count(1), 0);
        assert_eq!(test_trial_count(2), 1);
        assert_eq!(test_trial_count(10), 1);
        assert_eq!(test_trial_count(15), 2);
        assert_eq!(test_trial_count(30), 3);
    }

    #[test]
    fn the_final_trials_of_each_class_of_the_day_are_held_out_and_sets_are_disjoint() {
        let d = ds(15, 5);
        let s = split(&d, 1);
        // 2 per class, and they are the last two of that class on the model's day.
        assert_eq!(s.test_trials.len(), 6);
        for c in 0..3u32 {
            let of_class: Vec<u32> = (0..d.trials.len() as u32)
                .filter(|&i| d.trials[i as usize].class == c)
                .collect();
            let held: Vec<u32> = s
                .test_trials
                .iter()
                .copied()
                .filter(|&i| d.trials[i as usize].class == c)
                .collect();
            assert_eq!(held, of_class[of_class.len() - 2..]);
        }
        let all: Vec<WindowRef> = s
            .train
            .iter()
            .chain(&s.val)
            .chain(&s.test)
            .copied()
            .collect();
        let set: HashSet<WindowRef> = all.iter().copied().collect();
        assert_eq!(set.len(), all.len(), "a window in two sets");
        assert_eq!(all.len(), d.windows());
        let non_test = s.train.len() + s.val.len();
        assert_eq!(s.train.len(), (non_test as f64 * 0.75).round() as usize);
        // The earlier day's trials never enter the test set.
        assert!(
            s.test
                .iter()
                .all(|(t, _)| d.trials[*t as usize].date == d.date)
        );
    }

    #[test]
    fn the_final_trials_of_each_cued_gesture_are_held_out_not_of_each_class() {
        // a right arm's day: 15 rest cues, 15 fist cues, then 30 cues of a left-only gesture
        // (the right arm rests: class rest) and a re-collection of 3 rest cues at the end.
        // By class, rest (48 trials) would hold out its final ceil(4.8) = 5: all three of the
        // re-collection and two left-only ones. By cue, rest cues hold out ceil(18/10) = 2 (the
        // re-collection's last two), the left-only cue ceil(30/10) = 3, fist 2.
        let day = NaiveDate::from_ymd_opt(2026, 3, 2).unwrap();
        let mut trials = Vec::new();
        let mut push = |class: u32, cue: Gesture| {
            let trial = trials.len() as u32;
            trials.push(TrialWindows {
                date: day,
                session: 1,
                trial,
                class,
                cue,
                windows_uv: vec![0.0; CHANNELS_PER_ARM * 2],
            });
        };
        for _ in 0..15 {
            push(0, Gesture::Rest);
            push(1, Gesture::Fist);
        }
        for _ in 0..30 {
            push(0, Gesture::Supination);
        }
        for _ in 0..3 {
            push(0, Gesture::Rest);
        }
        let d = ArmDataset {
            arm: Arm::Right,
            classes: vec![Gesture::Rest, Gesture::Fist],
            date: day,
            trials,
            sessions: vec![1],
            skipped_trials: 0,
        };
        let s = split(&d, 1);
        let held = |cue: Gesture| -> Vec<u32> {
            s.test_trials
                .iter()
                .copied()
                .filter(|&i| d.trials[i as usize].cue == cue)
                .collect()
        };
        // trials 0..30 alternate rest/fist, 30..60 supination, 60..63 the re-collection
        assert_eq!(held(Gesture::Rest), vec![61, 62]);
        assert_eq!(held(Gesture::Fist), vec![27, 29]);
        assert_eq!(held(Gesture::Supination), vec![57, 58, 59]);
        // the re-collection's first rest trial trains or validates
        assert!(s.train.iter().chain(&s.val).any(|(t, _)| *t == 60));
    }

    #[test]
    fn the_shuffle_depends_on_the_seed_only() {
        let d = ds(10, 0);
        assert_eq!(split(&d, 3), split(&d, 3));
        assert_ne!(split(&d, 3).train, split(&d, 4).train);
    }
}
