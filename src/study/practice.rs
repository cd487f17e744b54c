//! How the simulated participant changes over the study: practice across days and fatigue
//! within a day.
//!
//! **Practice** follows the power law of practice (Newell & Rosenbloom 1981): a skill parameter
//! after `n` earlier trials is `p∞ + (p₀ − p∞)·(1 + n)^−α` with α = 0.5, a typical exponent for
//! perceptual-motor skills. Three parameters of the pilot learn this way:
//! - decision/reaction time (median 0.9 s for a first-time user choosing among the gestures of
//!   two arms, Hick's law; 0.35 s practised, the cue follower's value), over all task trials;
//! - the chance of attempting a wrong gesture (15 % → 4 %), over all task trials;
//! - how well the user knows how far each motion moves the robot: each trial the pilot's belief
//!   of every axis's speed is the true speed × exp(N(0, σ)), σ from 0.35 (new task) to 0.05,
//!   over trials of that task — so a novice's pulses over- and undershoot and need corrections.
//!
//! **Fatigue**: residual muscle after a cervical injury tires quickly under repeated submaximal
//! contraction. Fatigue `F` = today's contraction time / 30 min; it widens effort variation
//! (×(1 + 0.5 F)), the attempt-to-attempt gain variation of the recruitment (×(1 + 0.3 F)) and
//! slows reactions (×(1 + 0.15 F)). It resets overnight.

use std::collections::BTreeMap;

use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::control::MotionSpeeds;
use crate::robot::tasks::TaskId;
use crate::signal::sim::Participant;
use crate::study::{FollowerConfig, PilotConfig};

/// The power law of practice.
pub fn power_law(p0: f64, p_inf: f64, n: u32, alpha: f64) -> f64 {
    p_inf + (p0 - p_inf) * (1.0 + n as f64).powf(-alpha)
}

const ALPHA: f64 = 0.5;
/// Contraction time that makes `F` = 1, s.
pub const FATIGUE_SCALE_S: f64 = 1800.0;

/// What the participant has practised and how tired they are today.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Skill {
    /// Task trials done before, all tasks.
    pub task_trials: u32,
    /// Task trials done before, per task.
    pub per_task: BTreeMap<TaskId, u32>,
    /// Contraction time today, s.
    pub contraction_today_s: f64,
}

impl Skill {
    /// Fatigue `F` (module docs).
    pub fn fatigue(&self) -> f64 {
        self.contraction_today_s / FATIGUE_SCALE_S
    }

    /// A new day: rested.
    pub fn new_day(&mut self) {
        self.contraction_today_s = 0.0;
    }

    /// Adds contraction time (holds of a session, the active part of a trial).
    pub fn contract(&mut self, seconds: f64) {
        if seconds.is_finite() && seconds > 0.0 {
            self.contraction_today_s += seconds;
        }
    }

    /// Counts a task trial as practice.
    pub fn practised(&mut self, task: TaskId) {
        self.task_trials += 1;
        *self.per_task.entry(task).or_default() += 1;
    }

    /// The pilot for the next trial of `task`, with this trial's belief of the robot's speeds.
    pub fn pilot(&self, task: TaskId, seed: u64, rng: &mut impl Rng) -> PilotConfig {
        let base = PilotConfig::default();
        let f = self.fatigue();
        let n = self.task_trials;
        let m = self.per_task.get(&task).copied().unwrap_or(0);
        let sigma = power_law(0.35, 0.05, m, ALPHA);
        let belief = Normal::new(0.0, sigma).map_or(MotionSpeeds::default(), |d| {
            let mut s = MotionSpeeds::default();
            for v in &mut s.per_dof {
                *v *= d.sample(rng).exp();
            }
            s
        });
        PilotConfig {
            reaction_median_s: power_law(0.9, base.reaction_median_s, n, ALPHA) * (1.0 + 0.15 * f),
            effort_sd_frac: base.effort_sd_frac * (1.0 + 0.5 * f),
            mistake_probability: power_law(0.15, 0.04, n, ALPHA),
            speeds: belief,
            seed,
            ..base
        }
    }

    /// The cue follower of a collection session or Motion Test now.
    pub fn follower(&self, seed: u64) -> FollowerConfig {
        let base = FollowerConfig::default();
        let f = self.fatigue();
        FollowerConfig {
            reaction_median_s: base.reaction_median_s * (1.0 + 0.15 * f),
            effort_sd_frac: base.effort_sd_frac * (1.0 + 0.5 * f),
            seed,
            ..base
        }
    }

    /// The participant's recruitment variability now (fatigue widens it).
    pub fn tire(&self, p: &mut Participant) {
        let f = self.fatigue();
        for v in &mut p.variability {
            v.gain_sigma_ln *= 1.0 + 0.3 * f;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn practice_follows_the_power_law_and_fatigue_slows() {
        assert_eq!(power_law(0.9, 0.35, 0, 0.5), 0.9);
        // after 3 trials: 0.35 + 0.55 / 2
        assert!((power_law(0.9, 0.35, 3, 0.5) - 0.625).abs() < 1e-12);
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
        let mut s = Skill::default();
        let novice = s.pilot(TaskId::DrinkFromCup, 1, &mut rng);
        for _ in 0..24 {
            s.practised(TaskId::DrinkFromCup);
        }
        let practised = s.pilot(TaskId::DrinkFromCup, 1, &mut rng);
        assert!(practised.reaction_median_s < 0.5 && novice.reaction_median_s == 0.9);
        assert!(practised.mistake_probability < novice.mistake_probability);
        s.contract(FATIGUE_SCALE_S);
        let tired = s.pilot(TaskId::DrinkFromCup, 1, &mut rng);
        assert!((tired.reaction_median_s / practised.reaction_median_s - 1.15).abs() < 1e-9);
        s.new_day();
        assert_eq!(s.fatigue(), 0.0);
    }
}
