//! The simulated participant's questionnaire answers after a task trial, from the workload it
//! experienced (the paper's Fig. 10: SUS and a 7-point NASA-TLX after the cup task).
//!
//! A linear appraisal model, stated here so the answers can be read critically. From the trial:
//! time load `T` = time / 600 s (the paper's longest tasks took about that), switching load
//! `S` = mode switches / 30, failure `φ` (not completed), safety events `E` = (collisions +
//! collision-monitor stops) / 5, each capped at 1; from the person: fatigue `F` (capped at 1,
//! [`super::practice`]) and familiarity `Φ` = 1 − (1 + n)^−½ after n task trials. Each TLX
//! subscale is a weighted sum of these (weights below: mental work comes from time and
//! switching, physical demand from fatigue, performance from failure and safety events, …),
//! plus Gaussian noise (σ 0.08), mapped to 1–7. Perceived usability `u` = 0.55 + 0.3 Φ − 0.4 ×
//! mean workload − 0.15 φ; each positive SUS item is answered 1 + 4u and each negative one
//! 5 − 4u (noise σ 0.1), rounded to the 1–5 scale. Shared autonomy only enters through what it
//! changes in the trial (time, switches), never as a bonus of its own.

use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::review::questionnaire::{SusAnswers, TlxAnswers};
use crate::store::TaskTrialRecord;

/// What the appraisal reads besides the trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Experience {
    pub fatigue: f64,
    /// Task trials done before this one.
    pub practice_trials: u32,
}

/// The workload terms of a trial (module docs), each 0–1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Load {
    pub time: f64,
    pub switching: f64,
    pub failure: f64,
    pub safety: f64,
    pub fatigue: f64,
    pub familiarity: f64,
}

impl Load {
    pub fn of(t: &TaskTrialRecord, e: Experience) -> Load {
        let cap = |v: f64| v.clamp(0.0, 1.0);
        Load {
            time: cap(t.time_s / 600.0),
            switching: cap(t.mode_switches as f64 / 30.0),
            failure: if t.completed { 0.0 } else { 1.0 },
            safety: cap((t.collisions + t.assist.monitor_stops) as f64 / 5.0),
            fatigue: cap(e.fatigue),
            familiarity: 1.0 - (1.0 + e.practice_trials as f64).powf(-0.5),
        }
    }

    /// The six TLX subscales' latent workload, 0–1 (before noise), in `TLX_ITEMS` order.
    pub fn tlx_latent(&self) -> [f64; 6] {
        let l = self;
        [
            0.3 + 0.45 * l.time + 0.35 * l.switching + 0.2 * l.failure - 0.25 * l.familiarity,
            0.1 + 0.6 * l.fatigue + 0.2 * l.time,
            0.1 + 0.5 * l.time + 0.2 * l.failure,
            0.05 + 0.7 * l.failure + 0.3 * l.safety + 0.1 * l.time,
            0.1 + 0.4 * l.time + 0.3 * l.fatigue + 0.2 * l.switching,
            0.1 + 0.4 * l.failure + 0.3 * l.safety + 0.3 * l.switching - 0.2 * l.familiarity,
        ]
        .map(|v| v.clamp(0.0, 1.0))
    }

    /// Perceived usability, 0–1 (before noise).
    pub fn usability(&self) -> f64 {
        let w = self.tlx_latent().iter().sum::<f64>() / 6.0;
        (0.55 + 0.3 * self.familiarity - 0.4 * w - 0.15 * self.failure).clamp(0.0, 1.0)
    }
}

/// The answers (module docs).
pub fn answer(load: &Load, rng: &mut impl Rng) -> (SusAnswers, TlxAnswers) {
    let tlx_noise = Normal::new(0.0, 0.08).expect("finite sigma");
    let tlx = load.tlx_latent().map(|v| {
        (1.0 + 6.0 * (v + tlx_noise.sample(rng)))
            .round()
            .clamp(1.0, 7.0) as u8
    });
    let u = load.usability();
    let sus_noise = Normal::new(0.0, 0.1).expect("finite sigma");
    let mut sus = [3u8; 10];
    for (i, a) in sus.iter_mut().enumerate() {
        let v = u + sus_noise.sample(rng);
        let raw = if i % 2 == 0 {
            1.0 + 4.0 * v
        } else {
            5.0 - 4.0 * v
        };
        *a = raw.round().clamp(1.0, 5.0) as u8;
    }
    // both arrays are clamped to their scales above
    (
        SusAnswers(sus),
        TlxAnswers::new(tlx).unwrap_or(TlxAnswers::new([4; 6]).expect("in range")),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn load(time: f64, switching: f64, failure: f64, familiarity: f64) -> Load {
        Load {
            time,
            switching,
            failure,
            safety: 0.0,
            fatigue: 0.2,
            familiarity,
        }
    }

    #[test]
    fn a_long_failed_trial_weighs_more_and_scores_lower_than_a_quick_one() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        let mut hard = (0.0, 0.0);
        let mut easy = (0.0, 0.0);
        for _ in 0..200 {
            let (s, t) = answer(&load(0.9, 0.8, 1.0, 0.2), &mut rng);
            hard.0 += s.score();
            hard.1 += t.median();
            let (s, t) = answer(&load(0.2, 0.2, 0.0, 0.8), &mut rng);
            easy.0 += s.score();
            easy.1 += t.median();
        }
        assert!(easy.0 > hard.0 + 200.0 * 20.0, "SUS {easy:?} vs {hard:?}");
        assert!(hard.1 > easy.1 + 200.0 * 1.5, "TLX {easy:?} vs {hard:?}");
        // every answer is on its scale
        let (s, t) = answer(&load(1.0, 1.0, 1.0, 0.0), &mut rng);
        assert!(SusAnswers::new(s.0).is_ok() && TlxAnswers::new(t.values()).is_ok());
    }
}
