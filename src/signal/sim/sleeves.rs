//! The simulated sleeves: a [`SignalSource`] that synthesises 256 channels of monopolar HD-EMG
//! at 4 kHz from the anatomy, the participant and today's donning.
//!
//! Per arm, every muscle is a set of motor-unit pools scattered over its belly. Each pool emits
//! independent band-limited (20–450 Hz, median near 120 Hz) Gaussian noise — the interference pattern of many motor
//! units — scaled by the muscle's activation, which follows the commanded gesture and effort
//! through first-order activation dynamics (τ 40 ms rising, 80 ms falling) with a slow effort
//! fluctuation (Ornstein–Uhlenbeck, 5 %, τ 0.5 s). A volume-conduction matrix maps pools to the
//! 128 electrodes at today's placement. Each channel then adds amplifier and electrode noise,
//! mains hum, electrode drift and motion artefact set by its contact impedance, and is clipped
//! and quantised like the Intan RHD2164 ADC. Everything is deterministic from the seed.

use std::sync::{Arc, Mutex, mpsc};

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use sci_rs::signal::filter::design::FilterBandType;

use super::anatomy::{MUSCLES, attenuation};
use super::donning::{BadKind, Donning, Placement};
use super::participant::{AttemptVariability, INTACT_MVC_AMPLITUDE_UV, Participant};
use crate::gesture::Gesture;
use crate::signal::amplifier::{INPUT_NOISE_UV_RMS, RAIL_UV, quantise_uv, quantise_uv_branchless};
use crate::signal::filter::{FilterBank, butterworth};
use crate::signal::layout::{ELECTRODE_PITCH_MM, GRID_COLS, GRID_ROWS, grid_position};
use crate::signal::{Arm, CHANNELS_PER_ARM, SignalError, SignalSource, StreamInfo};

/// Sample rate of the sleeves' headstages.
pub const SLEEVE_RATE_HZ: f64 = 4000.0;
/// Motor-unit pools per muscle.
pub const POOLS_PER_MUSCLE: usize = 6;
/// Frames synthesised per internal block.
const BLOCK_FRAMES: usize = 800;
/// EMG band of the pool sources, Hz (surface EMG carries its power between about 20 and 450 Hz):
/// an order-4 Butterworth band-pass.
pub const EMG_BAND_HZ: [f64; 2] = [20.0, 450.0];
/// Corner of the first-order low-pass with which the tissue between muscle and skin shapes the
/// spectrum, Hz; with the band-pass it puts the median frequency near 120 Hz, as in forearm sEMG.
pub const TISSUE_LOWPASS_HZ: f64 = 150.0;
/// Activation and deactivation time constants, s (Zajac 1989 order of magnitude).
pub const TAU_ACTIVATION_S: f64 = 0.040;
pub const TAU_DEACTIVATION_S: f64 = 0.080;
/// Resting muscle tone, fraction of activation.
pub const REST_TONE: f64 = 0.01;
/// Sleeve creep: a donned fabric sleeve slowly slides and rotates on the forearm (skin
/// stretch with small arm movements, sweat); a Brownian walk whose RMS displacement after one
/// hour is this many mm around / along the forearm — a sizeable fraction of the 15 mm pitch, so
/// that a few hours' creep degrades a model, as the paper's sleeve-shift recalibrations show.
pub const CREEP_AROUND_MM_PER_SQRT_H: f64 = 6.0;
pub const CREEP_ALONG_MM_PER_SQRT_H: f64 = 4.0;
/// Signal time between creep steps (the mixing matrix is recomputed at each).
pub const CREEP_STEP_S: f64 = 2.0;
/// Discharge rate of an active motor unit: from recruitment to full activation (rate coding).
pub const FIRING_RATE_MIN_HZ: f64 = 8.0;
pub const FIRING_RATE_MAX_HZ: f64 = 25.0;
/// Time constant over which a step's discharges spread (a surface MUAP lasts a few ms).
pub const MUAP_SMOOTH_S: f64 = 0.003;
/// Below this many expected discharges per pool per step the pool is treated as smooth.
const SPARSE_MIN_EXPECTED: f64 = 0.05;
/// Samples between updates of each muscle's drive wander.
const WANDER_STEP: u64 = 16;
/// Relative size and time constant of the slow effort fluctuation.
pub const EFFORT_FLUCTUATION: f64 = 0.05;
pub const EFFORT_FLUCTUATION_TAU_S: f64 = 0.5;
/// Electrode (skin–electrode interface) noise per kΩ of contact impedance, µV RMS.
pub const ELECTRODE_NOISE_UV_PER_KOHM: f64 = 0.04;
/// Mains pickup: a floor plus a share proportional to contact impedance, µV amplitude.
pub const MAINS_FLOOR_UV: f64 = 1.5;
pub const MAINS_UV_PER_KOHM: f64 = 0.06;
/// Electrode drift (half-cell potential wander): RMS at median impedance, µV, and its time scale.
pub const DRIFT_UV_AT_MEDIAN: f64 = 15.0;
pub const DRIFT_TAU_S: f64 = 2.0;
/// Motion artefact per unit change of summed activation, µV, and its ring frequency, Hz.
pub const ARTEFACT_UV_PER_ACTIVATION: f64 = 120.0;
pub const ARTEFACT_HZ: f64 = 3.0;
/// Broadband noise of a lifted electrode, µV RMS, and hum on a very-high-impedance one, µV.
pub const LIFTED_NOISE_UV: f64 = 80.0;
pub const BAD_MAINS_UV: f64 = 150.0;

/// What one arm is attempting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmCommand {
    pub gesture: Gesture,
    /// Effort as % of this gesture's maximum voluntary contraction.
    pub effort_pct: f64,
}

impl ArmCommand {
    pub const REST: ArmCommand = ArmCommand {
        gesture: Gesture::Rest,
        effort_pct: 0.0,
    };
}

#[derive(Debug)]
struct ControlState {
    commands: [ArmCommand; 2],
    redon: Option<Donning>,
    /// Commands that take effect at the first block starting at or after their sample
    /// (`SimControl::set_at`), applied in sample order.
    scheduled: Vec<(u64, Arm, ArmCommand)>,
}

/// A handle that steers the simulated participant while the source runs on another thread
/// (the live monitor's keys, or the simulated study participant following cues).
#[derive(Debug, Clone)]
pub struct SimControl(Arc<Mutex<ControlState>>);

impl SimControl {
    /// A control not attached to any sleeves (tests of what steers them).
    pub fn detached() -> SimControl {
        SimControl(Arc::new(Mutex::new(ControlState {
            commands: [ArmCommand::REST; 2],
            redon: None,
            scheduled: Vec::new(),
        })))
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, ControlState> {
        // A poisoned lock only means another thread panicked mid-update of plain data.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
    /// Sets what `arm` attempts from the next block on.
    pub fn set(&self, arm: Arm, cmd: ArmCommand) {
        self.lock().commands[arm.index()] = cmd;
    }
    /// Sets what `arm` attempts from the first block that starts at or after stream sample
    /// `at_sample`: the same stream gives the same samples however far the generator runs ahead
    /// (deterministic closed-loop runs). A sample already passed applies at the next block.
    pub fn set_at(&self, arm: Arm, cmd: ArmCommand, at_sample: u64) {
        self.lock().scheduled.push((at_sample, arm, cmd));
    }
    /// `arm` attempts `cmd` from stream sample `from_sample` on, instead of whatever was
    /// scheduled for it from then (a cue withdrawn): commands before it stand, so a run stays
    /// deterministic when `from_sample` is beyond how far the generator can have run ahead.
    pub fn set_from(&self, arm: Arm, cmd: ArmCommand, from_sample: u64) {
        let mut st = self.lock();
        st.scheduled
            .retain(|(at, a, _)| *a != arm || *at < from_sample);
        st.scheduled.push((from_sample, arm, cmd));
    }
    /// Sets both arms.
    pub fn set_both(&self, cmd: ArmCommand) {
        self.lock().commands = [cmd, cmd];
    }
    /// What `arm` is attempting now.
    pub fn get(&self, arm: Arm) -> ArmCommand {
        self.lock().commands[arm.index()]
    }
    /// Takes the sleeves off and puts them on again with `donning`.
    pub fn redon(&self, donning: Donning) {
        self.lock().redon = Some(donning);
    }
}

/// Everything that defines a simulated recording.
#[derive(Debug, Clone)]
pub struct SleevesConfig {
    pub sample_rate_hz: f64,
    pub mains_hz: f64,
    /// Seed of the stochastic signals (noise, drift, fluctuation).
    pub seed: u64,
    pub participant: Participant,
    pub donning: Donning,
}

impl SleevesConfig {
    /// The built-in demo: default participant, a random donning, 60 Hz mains.
    pub fn demo(seed: u64) -> Self {
        SleevesConfig {
            sample_rate_hz: SLEEVE_RATE_HZ,
            mains_hz: 60.0,
            seed,
            participant: Participant::study_default(seed),
            donning: Donning::random(seed),
        }
    }
}

/// Per-channel electrical terms that depend on the contact.
#[derive(Debug, Clone)]
struct Contact {
    gain: f32,
    noise_uv: f32,
    mains_sin: f32,
    mains_cos: f32,
    drift_uv: f64,
    artefact_weight: f32,
    fault: Option<BadKind>,
}

/// The same terms as arrays over channels, so the per-sample loop vectorises.
#[derive(Debug, Clone, Default)]
struct ContactArrays {
    gain: Vec<f32>,
    noise_uv: Vec<f32>,
    mains_sin: Vec<f32>,
    mains_cos: Vec<f32>,
    artefact_weight: Vec<f32>,
    faults: Vec<(usize, BadKind)>,
}

impl ContactArrays {
    fn of(contacts: &[Contact]) -> Self {
        ContactArrays {
            gain: contacts.iter().map(|c| c.gain).collect(),
            noise_uv: contacts.iter().map(|c| c.noise_uv).collect(),
            mains_sin: contacts.iter().map(|c| c.mains_sin).collect(),
            mains_cos: contacts.iter().map(|c| c.mains_cos).collect(),
            artefact_weight: contacts.iter().map(|c| c.artefact_weight).collect(),
            faults: contacts
                .iter()
                .enumerate()
                .filter_map(|(i, c)| c.fault.map(|f| (i, f)))
                .collect(),
        }
    }
}

#[derive(Debug)]
struct ArmModel {
    arm: Arm,
    mixing: DMatrix<f32>,
    pool_muscle: Vec<usize>,
    pool_gain: Vec<f64>,
    bandpass: FilterBank,
    band_norm: f64,
    contacts: Vec<Contact>,
    arrays: ContactArrays,
    noise: Vec<f32>,
    drift_now: Vec<f32>,
    activation: [f64; MUSCLES.len()],
    fluctuation: f64,
    /// This attempt's gain per muscle (synergy muscles) or spurious activation (others).
    attempt_gain: [f64; MUSCLES.len()],
    attempt_spurious: [f64; MUSCLES.len()],
    /// Gesture of the current attempt; a change starts a new attempt.
    attempt_gesture: Gesture,
    /// Each muscle's own drive wander (relative).
    wander: [f64; MUSCLES.len()],
    /// Each pool's relative power from its discharges in this step (sparse motor units, mean 1),
    /// and that power smoothed over a motor-unit action potential's duration.
    pool_power_step: Vec<f64>,
    pool_power: Vec<f64>,
    drift: Vec<[f64; 2]>,
    artefact: [f64; 2],
    last_total_target: f64,
    white: Vec<f32>,
    band: Vec<f64>,
    sources: DMatrix<f32>,
    mixed: DMatrix<f32>,
    // Separate streams per purpose, each drawn in time order: output does not depend on how
    // reads are chunked.
    rng_pool: Xoshiro256PlusPlus,
    rng_fluct: Xoshiro256PlusPlus,
    rng_channel: Xoshiro256PlusPlus,
    rng_drift: Xoshiro256PlusPlus,
    rng_attempt: Xoshiro256PlusPlus,
    rng_creep: Xoshiro256PlusPlus,
    /// Today's placement (creep moves it) and the person's pools, for recomputing the mixing.
    placement: Placement,
    pool_sites: Vec<(usize, f64, f64, f64)>,
    /// Creep since donning, mm (around, along), and the sample of the next step.
    creep_mm: [f64; 2],
    next_creep_sample: u64,
    donnings: u64,
    seed: u64,
}

/// Pool positions on the unrolled forearm (mm) and depths, fixed for a person.
fn pools(participant: &Participant, arm: Arm) -> Vec<(usize, f64, f64, f64)> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(
        participant.anatomy_seed ^ ((arm.index() as u64 + 1) * 0x9e37_79b9),
    );
    let mut out = Vec::new();
    for (m, site) in MUSCLES.iter().enumerate() {
        for _ in 0..POOLS_PER_MUSCLE {
            let x =
                site.col * ELECTRODE_PITCH_MM + rng.random_range(-1.0..1.0) * site.half_width_mm;
            let y =
                site.row * ELECTRODE_PITCH_MM + rng.random_range(-1.0..1.0) * site.half_length_mm;
            let depth = (site.depth_mm + rng.random_range(-2.0..2.0)).max(1.0);
            out.push((m, x, y, depth));
        }
    }
    out
}

/// Electrode `ch` at today's placement, mm on the unrolled forearm.
fn electrode_position(p: &Placement, ch: usize) -> (f64, f64) {
    let (r, c) = grid_position(ch);
    let cx = (GRID_COLS as f64 - 1.0) / 2.0 * ELECTRODE_PITCH_MM;
    let cy = (GRID_ROWS as f64 - 1.0) / 2.0 * ELECTRODE_PITCH_MM;
    let (dx, dy) = (
        c as f64 * ELECTRODE_PITCH_MM - cx,
        r as f64 * ELECTRODE_PITCH_MM - cy,
    );
    let (s, co) = p.twist_rad.sin_cos();
    (
        cx + dx * co - dy * s + p.around_mm,
        cy + dx * s + dy * co + p.along_mm,
    )
}

impl ArmModel {
    fn new(cfg: &SleevesConfig, arm: Arm) -> Result<Self, SignalError> {
        let stream = |k: u64| {
            Xoshiro256PlusPlus::seed_from_u64(
                cfg.seed ^ (k << 8 | arm.index() as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15),
            )
        };
        let pools = pools(&cfg.participant, arm);
        let mut band = butterworth(
            4,
            FilterBandType::Bandpass,
            &EMG_BAND_HZ,
            cfg.sample_rate_hz,
        )?;
        band.extend(butterworth(
            1,
            FilterBandType::Lowpass,
            &[TISSUE_LOWPASS_HZ],
            cfg.sample_rate_hz,
        )?);
        // Noise gain of the band-pass, from its impulse response, so each pool has unit RMS.
        let mut probe = FilterBank::new(band.clone(), 1);
        let mut impulse = vec![0.0f32; 16384];
        impulse[0] = 1.0;
        let mut h = vec![0.0; impulse.len()];
        probe.process(&impulse, &mut h);
        let energy: f64 = h.iter().map(|x| x * x).sum();
        let capacity = cfg.participant.capacity(arm);
        let mut model = ArmModel {
            arm,
            mixing: DMatrix::zeros(CHANNELS_PER_ARM, pools.len()),
            pool_muscle: pools.iter().map(|p| p.0).collect(),
            pool_gain: pools
                .iter()
                .map(|p| INTACT_MVC_AMPLITUDE_UV * capacity[p.0] / (POOLS_PER_MUSCLE as f64).sqrt())
                .collect(),
            bandpass: FilterBank::new(band, pools.len()),
            band_norm: 1.0 / energy.sqrt(),
            contacts: Vec::new(),
            arrays: ContactArrays::default(),
            noise: Vec::new(),
            drift_now: vec![0.0; CHANNELS_PER_ARM],
            activation: [REST_TONE; MUSCLES.len()],
            fluctuation: 0.0,
            attempt_gain: [1.0; MUSCLES.len()],
            attempt_spurious: [0.0; MUSCLES.len()],
            attempt_gesture: Gesture::Rest,
            wander: [0.0; MUSCLES.len()],
            pool_power_step: vec![1.0; pools.len()],
            pool_power: vec![1.0; pools.len()],
            drift: vec![[0.0; 2]; CHANNELS_PER_ARM],
            artefact: [0.0; 2],
            last_total_target: 0.0,
            white: Vec::new(),
            band: Vec::new(),
            sources: DMatrix::zeros(pools.len(), 0),
            mixed: DMatrix::zeros(CHANNELS_PER_ARM, 0),
            rng_pool: stream(1),
            rng_fluct: stream(2),
            rng_channel: stream(3),
            rng_drift: stream(4),
            rng_attempt: stream(5),
            rng_creep: stream(6),
            placement: cfg.donning.placement[arm.index()].clone(),
            pool_sites: pools.clone(),
            creep_mm: [0.0; 2],
            next_creep_sample: 0,
            donnings: 0,
            seed: cfg.seed,
        };
        model.don(&cfg.donning, &pools, model.donning_seed());
        Ok(model)
    }

    /// Recomputes the volume-conduction matrix and contact terms for a (new) donning.
    /// Volume conduction from every pool to every electrode at the current placement + creep.
    fn update_mixing(&mut self) {
        let mut place = self.placement.clone();
        place.around_mm += self.creep_mm[0];
        place.along_mm += self.creep_mm[1];
        let circumference = GRID_COLS as f64 * ELECTRODE_PITCH_MM;
        for ch in 0..CHANNELS_PER_ARM {
            let (ex, ey) = electrode_position(&place, ch);
            for (p, &(_, px, py, depth)) in self.pool_sites.iter().enumerate() {
                let dx = (ex - px).rem_euclid(circumference);
                let dx = dx.min(circumference - dx);
                let dy = ey - py;
                self.mixing[(ch, p)] = attenuation(depth, (dx * dx + dy * dy).sqrt()) as f32;
            }
        }
    }

    /// Advances the sleeve's creep to sample `t` (steps of [`CREEP_STEP_S`]).
    fn creep_to(&mut self, t: u64, fs: f64) {
        let step = (CREEP_STEP_S * fs) as u64;
        let mut moved = false;
        while self.next_creep_sample <= t {
            let k = (CREEP_STEP_S / 3600.0).sqrt();
            let za: f64 = StandardNormal.sample(&mut self.rng_creep);
            let zl: f64 = StandardNormal.sample(&mut self.rng_creep);
            self.creep_mm[0] += CREEP_AROUND_MM_PER_SQRT_H * k * za;
            self.creep_mm[1] += CREEP_ALONG_MM_PER_SQRT_H * k * zl;
            self.next_creep_sample += step.max(1);
            moved = true;
        }
        if moved {
            self.update_mixing();
        }
    }

    fn don(&mut self, d: &Donning, pools: &[(usize, f64, f64, f64)], seed: u64) {
        let rng = &mut Xoshiro256PlusPlus::seed_from_u64(seed);
        let place = &d.placement[self.arm.index()];
        self.placement = place.clone();
        self.pool_sites = pools.to_vec();
        self.creep_mm = [0.0; 2];
        self.update_mixing();
        let common_phase: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        self.contacts = (0..CHANNELS_PER_ARM)
            .map(|ch| {
                let z = place.impedance_kohm[ch];
                let fault = d.fault(self.arm, ch);
                let electrode = ELECTRODE_NOISE_UV_PER_KOHM * z;
                let mut noise =
                    ((INPUT_NOISE_UV_RMS as f64).powi(2) + electrode * electrode).sqrt();
                let mut mains = MAINS_FLOOR_UV + MAINS_UV_PER_KOHM * z;
                match fault {
                    Some(BadKind::Noisy) => {
                        noise = (noise * noise + LIFTED_NOISE_UV.powi(2)).sqrt()
                    }
                    Some(BadKind::Mains) => mains = BAD_MAINS_UV,
                    _ => {}
                }
                let phase = common_phase + rng.random_range(-0.2..0.2);
                let n: f64 = StandardNormal.sample(rng);
                Contact {
                    gain: (1.0 + 0.05 * rng.random_range(-1.0..1.0f64)) as f32,
                    noise_uv: noise as f32,
                    mains_sin: (mains * phase.cos()) as f32,
                    mains_cos: (mains * phase.sin()) as f32,
                    drift_uv: DRIFT_UV_AT_MEDIAN * z / super::donning::MEDIAN_IMPEDANCE_KOHM,
                    artefact_weight: (n * z / super::donning::MEDIAN_IMPEDANCE_KOHM) as f32,
                    fault,
                }
            })
            .collect();
        self.arrays = ContactArrays::of(&self.contacts);
    }

    /// Synthesises `n` frames of this arm into `self.mixed` (128 × n, column = frame).
    fn donning_seed(&self) -> u64 {
        self.seed
            ^ (0xc0de_0000 + self.donnings * 2 + self.arm.index() as u64)
                .wrapping_mul(0xff51_afd7_ed55_8ccd)
    }

    /// Draws the gains of a new attempt at `gesture` (see [`AttemptVariability`]).
    fn new_attempt(&mut self, gesture: Gesture, var: &AttemptVariability) {
        self.attempt_gesture = gesture;
        let rng = &mut self.rng_attempt;
        for m in 0..MUSCLES.len() {
            let z: f64 = StandardNormal.sample(rng);
            self.attempt_gain[m] =
                (var.gain_sigma_ln * z - var.gain_sigma_ln * var.gain_sigma_ln / 2.0).exp();
            self.attempt_spurious[m] = if gesture != Gesture::Rest
                && rng.random_bool(var.spurious_probability.clamp(0.0, 1.0))
            {
                rng.random_range(0.0..=var.spurious_max.max(0.0))
            } else {
                0.0
            };
        }
    }

    fn synthesise(
        &mut self,
        n: usize,
        cmd: ArmCommand,
        participant: &Participant,
        t0: u64,
        fs: f64,
        mains_hz: f64,
    ) {
        let np = self.pool_muscle.len();
        let dt = 1.0 / fs;
        // Creep starts one step after donning (a fresh donning is where the check measured).
        if t0 == 0 && self.next_creep_sample == 0 {
            self.next_creep_sample = (CREEP_STEP_S * fs) as u64;
        }
        self.creep_to(t0, fs);
        let var = participant.variability[self.arm.index()];
        let units = participant.motor_units_per_pool[self.arm.index()];
        if cmd.gesture != self.attempt_gesture {
            self.new_attempt(cmd.gesture, &var);
        }
        let mut target = participant.activation(self.arm, cmd.gesture, cmd.effort_pct);
        let peak = target.iter().cloned().fold(0.0, f64::max);
        for ((t, gain), spurious) in target
            .iter_mut()
            .zip(&self.attempt_gain)
            .zip(&self.attempt_spurious)
        {
            *t = if *t > 0.0 { *t * gain } else { peak * spurious };
        }
        let total: f64 = target.iter().sum();
        let kick = total - self.last_total_target;
        self.last_total_target = total;
        self.artefact[1] +=
            ARTEFACT_UV_PER_ACTIVATION * kick * 2.0 * std::f64::consts::PI * ARTEFACT_HZ;

        self.white.clear();
        let rng = &mut self.rng_pool;
        self.white
            .extend((0..n * np).map(|_| -> f32 { StandardNormal.sample(rng) }));
        self.band.resize(n * np, 0.0);
        self.bandpass.process(&self.white, &mut self.band);

        if self.sources.ncols() != n {
            self.sources = DMatrix::zeros(np, n);
            self.mixed = DMatrix::zeros(CHANNELS_PER_ARM, n);
        }
        let a_up = dt / TAU_ACTIVATION_S;
        let a_down = dt / TAU_DEACTIVATION_S;
        let ou_keep = (-dt / EFFORT_FLUCTUATION_TAU_S).exp();
        let ou_kick = EFFORT_FLUCTUATION * (1.0 - ou_keep * ou_keep).sqrt();
        // Muscle wander is updated every WANDER_STEP samples (its τ is hundreds of ms).
        let wander_keep = (-dt * WANDER_STEP as f64 / var.wander_tau_s.max(1e-3)).exp();
        let wander_kick = var.wander * (1.0 - wander_keep * wander_keep).sqrt();
        let muap_smooth = 1.0 - (-dt / MUAP_SMOOTH_S).exp();
        let mut scale = vec![0.0f64; MUSCLES.len()];
        let src = self.sources.as_mut_slice();
        for t in 0..n {
            let z: f64 = StandardNormal.sample(&mut self.rng_fluct);
            self.fluctuation = self.fluctuation * ou_keep + ou_kick * z;
            if (t0 + t as u64).is_multiple_of(WANDER_STEP) {
                for w in self.wander.iter_mut() {
                    let z: f64 = StandardNormal.sample(&mut self.rng_attempt);
                    *w = *w * wander_keep + wander_kick * z;
                }
                // Sparse firing: the discharges of a pool's active units in this step are
                // Poisson; its power follows their count (mean preserved).
                let step_s = WANDER_STEP as f64 * dt;
                for p in 0..np {
                    let a = self.activation[self.pool_muscle[p]].clamp(0.0, 1.5);
                    let rate =
                        FIRING_RATE_MIN_HZ + (FIRING_RATE_MAX_HZ - FIRING_RATE_MIN_HZ) * a.min(1.0);
                    let expected = units * a * rate * step_s;
                    self.pool_power_step[p] = if expected < SPARSE_MIN_EXPECTED {
                        1.0
                    } else {
                        let u: f64 = self.rng_attempt.random();
                        poisson_quantile(expected, u) as f64 / expected
                    };
                }
            }
            for m in 0..MUSCLES.len() {
                let drive = 1.0 + self.fluctuation + self.wander[m];
                let goal = (REST_TONE + target[m] * drive).max(0.0);
                let a = &mut self.activation[m];
                *a += (goal - *a) * if goal > *a { a_up } else { a_down };
                scale[m] = *a * self.band_norm;
            }
            for p in 0..np {
                // a first-order smoothing (unit DC gain, so mean power is kept) spreads each
                // step's discharges over a MUAP's few milliseconds instead of a hard edge
                let pw = &mut self.pool_power[p];
                *pw += (self.pool_power_step[p] - *pw) * muap_smooth;
                src[t * np + p] = (self.band[t * np + p]
                    * scale[self.pool_muscle[p]]
                    * self.pool_gain[p]
                    * pw.sqrt()) as f32;
            }
        }
        self.mixed.gemm(1.0, &self.mixing, &self.sources, 0.0);

        self.add_electrical_terms(n, t0, fs, mains_hz);
    }

    /// Adds the electrode's own terms to the mixed EMG of every channel — gain, amplifier
    /// noise, mains pickup, drift, motion artefact — and quantises like the chip. Runs the
    /// per-channel loop compiled for AVX-512 or AVX2 when the CPU has them (chosen at run
    /// time, as the filters do): it is most of the simulator's arithmetic.
    fn add_electrical_terms(&mut self, n: usize, t0: u64, fs: f64, mains_hz: f64) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports the features the function is compiled for.
                unsafe { self.electrical_avx512(n, t0, fs, mains_hz) };
                return;
            }
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: as above.
                unsafe { self.electrical_avx2(n, t0, fs, mains_hz) };
                return;
            }
        }
        self.electrical_generic(n, t0, fs, mains_hz, quantise_uv);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    fn electrical_avx512(&mut self, n: usize, t0: u64, fs: f64, mains_hz: f64) {
        self.electrical_generic(n, t0, fs, mains_hz, quantise_uv_branchless)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn electrical_avx2(&mut self, n: usize, t0: u64, fs: f64, mains_hz: f64) {
        self.electrical_generic(n, t0, fs, mains_hz, quantise_uv_branchless)
    }

    #[inline(always)]
    fn electrical_generic(
        &mut self,
        n: usize,
        t0: u64,
        fs: f64,
        mains_hz: f64,
        quantise: impl Fn(f32) -> f32,
    ) {
        let dt = 1.0 / fs;
        let w = 2.0 * std::f64::consts::PI * mains_hz / fs;
        let drift_keep = (-dt * 16.0 / DRIFT_TAU_S).exp();
        let drift_kick = (1.0 - drift_keep * drift_keep).sqrt();
        let omega = 2.0 * std::f64::consts::PI * ARTEFACT_HZ;
        let rng = &mut self.rng_channel;
        self.noise.clear();
        self.noise
            .extend((0..n * CHANNELS_PER_ARM).map(|_| -> f32 { StandardNormal.sample(rng) }));
        let k = &self.arrays;
        let out = self.mixed.as_mut_slice();
        for t in 0..n {
            let ts = t0 + t as u64;
            let (s, c) = ((w * ts as f64).sin() as f32, (w * ts as f64).cos() as f32);
            // critically damped artefact oscillator, x'' = -2ωx' - ω²x
            let [x, v] = self.artefact;
            let acc = -2.0 * omega * v - omega * omega * x;
            self.artefact = [x + v * dt, v + acc * dt];
            let art = self.artefact[0] as f32;
            if ts.is_multiple_of(16) {
                for (d, contact) in self.drift.iter_mut().zip(&self.contacts) {
                    let z: f64 = StandardNormal.sample(&mut self.rng_drift);
                    d[0] = d[1];
                    d[1] = d[1] * drift_keep + drift_kick * contact.drift_uv * z;
                }
            }
            let frac = (ts % 16) as f64 / 16.0;
            for (now, d) in self.drift_now.iter_mut().zip(&self.drift) {
                *now = (d[0] + (d[1] - d[0]) * frac) as f32;
            }
            let frame = &mut out[t * CHANNELS_PER_ARM..(t + 1) * CHANNELS_PER_ARM];
            let noise = &self.noise[t * CHANNELS_PER_ARM..(t + 1) * CHANNELS_PER_ARM];
            let terms = frame
                .iter_mut()
                .zip(noise)
                .zip(&self.drift_now)
                .zip(&k.gain)
                .zip(&k.noise_uv)
                .zip(&k.mains_sin)
                .zip(&k.mains_cos)
                .zip(&k.artefact_weight);
            for (((((((y, z), drift), gain), noise_uv), sin_uv), cos_uv), art_w) in terms {
                let x = *y * gain + noise_uv * z + sin_uv * s + cos_uv * c + drift + art_w * art;
                *y = quantise(x);
            }
            for &(ch, kind) in &k.faults {
                match kind {
                    BadKind::Dead => frame[ch] = 0.0,
                    BadKind::Saturated => frame[ch] = RAIL_UV,
                    BadKind::Noisy | BadKind::Mains => {}
                }
            }
        }
    }
}

/// The smallest k with P(Poisson(mean) ≤ k) ≥ u (inverse CDF; one uniform per draw). Large
/// means use the normal approximation.
fn poisson_quantile(mean: f64, u: f64) -> u64 {
    if mean > 50.0 {
        // Φ⁻¹ by a rational approximation is overkill here: a continuity-corrected normal
        // via the Box–Muller-free inverse of a logistic fit is enough for a power envelope.
        let z = (u / (1.0 - u).max(1e-12)).ln() / 1.702;
        return (mean + z * mean.sqrt()).round().max(0.0) as u64;
    }
    let mut p = (-mean).exp();
    let mut cdf = p;
    let mut k = 0u64;
    while cdf < u && k < 1000 {
        k += 1;
        p *= mean / k as f64;
        cdf += p;
    }
    k
}

/// One block of one arm to synthesise on the worker thread.
struct ArmJob {
    arm: Box<ArmModel>,
    n: usize,
    cmd: ArmCommand,
    participant: Arc<Participant>,
    t0: u64,
    fs: f64,
    mains_hz: f64,
}

/// A thread that lives as long as the sleeves and synthesises the right arm while the caller
/// synthesises the left: the arm's model travels to it and back with each block (a pointer
/// move), so no state is shared. Spawning a scoped thread per 40 ms block instead cost a
/// thread creation 25 times per simulated second (about a tenth of the simulator's time in a
/// `collect --speed 100` session, much of it in the kernel).
#[derive(Debug)]
struct ArmWorker {
    jobs: Option<mpsc::SyncSender<ArmJob>>,
    done: mpsc::Receiver<Box<ArmModel>>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl std::fmt::Debug for ArmJob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmJob").field("n", &self.n).finish()
    }
}

impl ArmWorker {
    fn spawn() -> Result<ArmWorker, SignalError> {
        let (jobs, rx) = mpsc::sync_channel::<ArmJob>(1);
        let (tx, done) = mpsc::sync_channel(1);
        let handle = std::thread::Builder::new()
            .name("sim-right-arm".into())
            .spawn(move || {
                for mut job in rx {
                    job.arm.synthesise(
                        job.n,
                        job.cmd,
                        &job.participant,
                        job.t0,
                        job.fs,
                        job.mains_hz,
                    );
                    if tx.send(job.arm).is_err() {
                        return;
                    }
                }
            })
            .map_err(|e| SignalError::io("simulated right arm's thread", e))?;
        Ok(ArmWorker {
            jobs: Some(jobs),
            done,
            handle: Some(handle),
        })
    }

    /// Starts `job` on the thread; [`ArmWorker::finish`] returns its arm.
    fn start(&self, job: ArmJob) {
        // The thread only stops early when its arm's synthesis panicked: re-raise it here, as
        // a scoped thread's join would (the `jobs` sender is dropped only in `drop`).
        let sent = self.jobs.as_ref().is_some_and(|tx| tx.send(job).is_ok());
        assert!(sent, "the simulated right arm's synthesis panicked");
    }

    /// The arm of the job started last.
    fn finish(&self) -> Box<ArmModel> {
        match self.done.recv() {
            Ok(arm) => arm,
            Err(_) => panic!("the simulated right arm's synthesis panicked"),
        }
    }
}

impl Drop for ArmWorker {
    fn drop(&mut self) {
        self.jobs = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The simulated bimanual sleeves.
#[derive(Debug)]
pub struct SimulatedSleeves {
    info: StreamInfo,
    cfg: SleevesConfig,
    /// `cfg.participant`, shared with the right arm's thread.
    participant: Arc<Participant>,
    left: ArmModel,
    /// `None` only while its block runs on `worker`.
    right: Option<Box<ArmModel>>,
    worker: ArmWorker,
    pools: [Vec<(usize, f64, f64, f64)>; 2],
    control: SimControl,
    t: u64,
}

impl SimulatedSleeves {
    pub fn new(cfg: SleevesConfig) -> Result<Self, SignalError> {
        if !(cfg.sample_rate_hz.is_finite() && cfg.sample_rate_hz >= 1000.0) {
            return Err(SignalError::invalid(
                "simulated sample rate",
                cfg.sample_rate_hz,
                "must be at least 1000 Hz to carry the 20–450 Hz EMG band",
            ));
        }
        let left = ArmModel::new(&cfg, Arm::Left)?;
        let right = ArmModel::new(&cfg, Arm::Right)?;
        Ok(SimulatedSleeves {
            info: StreamInfo {
                sample_rate_hz: cfg.sample_rate_hz,
                n_channels: 2 * CHANNELS_PER_ARM,
                label: format!("sim (seed {})", cfg.seed),
            },
            pools: [
                pools(&cfg.participant, Arm::Left),
                pools(&cfg.participant, Arm::Right),
            ],
            left,
            right: Some(Box::new(right)),
            participant: Arc::new(cfg.participant.clone()),
            worker: ArmWorker::spawn()?,
            control: SimControl(Arc::new(Mutex::new(ControlState {
                commands: [ArmCommand::REST; 2],
                redon: None,
                scheduled: Vec::new(),
            }))),
            cfg,
            t: 0,
        })
    }

    /// A handle to steer the participant from another thread.
    pub fn control(&self) -> SimControl {
        self.control.clone()
    }

    /// Today's donning.
    pub fn donning(&self) -> &Donning {
        &self.cfg.donning
    }

    fn block(&mut self, n: usize, out: &mut Vec<f32>) {
        let (commands, redon) = {
            let mut st = self.control.lock();
            let t = self.t;
            let due: Vec<(u64, Arm, ArmCommand)> = {
                let (mut due, later): (Vec<_>, Vec<_>) =
                    st.scheduled.drain(..).partition(|(at, _, _)| *at <= t);
                st.scheduled = later;
                // the latest command of each arm wins, whatever order they were given in
                due.sort_by_key(|(at, _, _)| *at);
                due
            };
            for (_, arm, cmd) in due {
                st.commands[arm.index()] = cmd;
            }
            (st.commands, st.redon.take())
        };
        let right = self
            .right
            .as_mut()
            .expect("the right arm is home between blocks");
        if let Some(d) = redon {
            for (i, arm) in [&mut self.left, &mut **right].into_iter().enumerate() {
                let pools = std::mem::take(&mut self.pools[i]);
                arm.donnings += 1;
                let seed = arm.donning_seed();
                arm.don(&d, &pools, seed);
                self.pools[i] = pools;
            }
            self.cfg.donning = d;
        }
        // The arms are independent: synthesise them on two threads (each arm owns its random
        // streams, so the samples do not depend on the scheduling).
        let (t, fs, mains) = (self.t, self.cfg.sample_rate_hz, self.cfg.mains_hz);
        self.worker.start(ArmJob {
            arm: self.right.take().expect("the right arm is home"),
            n,
            cmd: commands[1],
            participant: Arc::clone(&self.participant),
            t0: t,
            fs,
            mains_hz: mains,
        });
        self.left
            .synthesise(n, commands[0], &self.participant, t, fs, mains);
        let right = self.right.insert(self.worker.finish());
        let (l, r) = (self.left.mixed.as_slice(), right.mixed.as_slice());
        out.reserve(n * 2 * CHANNELS_PER_ARM);
        for t in 0..n {
            out.extend_from_slice(&l[t * CHANNELS_PER_ARM..(t + 1) * CHANNELS_PER_ARM]);
            out.extend_from_slice(&r[t * CHANNELS_PER_ARM..(t + 1) * CHANNELS_PER_ARM]);
        }
        self.t += n as u64;
    }
}

impl SignalSource for SimulatedSleeves {
    fn info(&self) -> &StreamInfo {
        &self.info
    }

    fn read_frames(&mut self, out: &mut Vec<f32>, max_frames: usize) -> Result<usize, SignalError> {
        let mut done = 0;
        while done < max_frames {
            let n = (max_frames - done).min(BLOCK_FRAMES);
            self.block(n, out);
            done += n;
        }
        Ok(done)
    }
}
