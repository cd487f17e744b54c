//! Simulated demonstrators: two users with different teleoperation strategies performing two
//! grasps on the simulated Stretch 3, recorded like live demonstrations (paper 000 §III-B, on
//! our robot instead of the MICO).
//!
//! # The model
//!
//! - **Robot.** The base drives along its x axis from the origin (heading 0); translation-type
//!   modes move base, lift and arm, the wrist mode wrist yaw, pitch and roll. The end effector
//!   is the grasp centre with the gripper frame's orientation from
//!   [`crate::robot::kinematics::forward`]. The joints move kinematically
//!   (no rapier): the demonstrator, not the physics, is what is being modelled.
//! - **Tasks.** Both start from the same configuration (gripper pointing forward, arm
//!   retracted). `side-grasp`: the gripper horizontal, pointing out to the robot's right at a
//!   box beside it (yaw 0). `top-grasp`: the gripper pointing down onto the box from above,
//!   turned about its axis (pitch −1.45, roll 1.2 rad) — more wrist work and more switches, as
//!   target T was in the paper.
//! - **Strategies.** User 1 (`translate-first`) drives near the goal, switches to the wrist to
//!   align, then translates again (on the top grasp: approach above, align yaw/pitch, descend
//!   part-way, align roll, descend). User 2 (`align-first`) does the reverse: aligns the wrist
//!   first, then translates (on the top grasp: yaw/pitch, approach above, roll, descend).
//! - **Per demo.** Start joints jittered (±3 cm, ±0.1 rad), the object (goal) by ±2 cm and
//!   ±0.05 rad; speeds per demo (translation 0.04–0.09 m/s, wrist 0.25–0.5 rad/s), slowing
//!   near each target; one DOF at a time in a shuffled order; pauses between moves
//!   (0.2–1 s, sometimes 1–3 s); overshoots corrected back (30 % of moves); wrist targets
//!   reached only within N(0, 0.05 rad), corrected at the end in 40 % of demos (a switch to
//!   wrist and back); a premature switch to the other mode and back in 20 % of phases; a mode
//!   switch costs 0.5–1.3 s (the chord) with the label changing when it completes; measurement
//!   noise 1 mm and 0.005 rad on the recorded pose.
//! - **Sampling.** A fixed rate (default 30 Hz), so a demonstration has about a thousand
//!   samples and a 6-demo set several thousand, the paper's order.
//!
//! Everything is deterministic from the seed.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::demo::{DemoSample, DemoSource, Demonstration, ModeClass};
use super::features::wxyz;
use crate::robot::kinematics::{self, BasePose, JointState};

/// The simulated users and their strategies.
pub const SIM_USERS: [(&str, Strategy); 2] = [
    ("sim-user1", Strategy::TranslateFirst),
    ("sim-user2", Strategy::AlignFirst),
];

/// The two tasks.
pub const SIM_TASKS: [SimTask; 2] = [SimTask::SideGrasp, SimTask::TopGrasp];

/// Default sample rate of simulated demonstrations (Hz).
pub const DEFAULT_RATE_HZ: f64 = 30.0;

/// A demonstrator's teleoperation strategy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// Translate near the goal, align the wrist, translate again (paper 000's first user).
    TranslateFirst,
    /// Align the wrist first, then translate (the second user's reverse strategy).
    AlignFirst,
}

impl Strategy {
    pub fn name(self) -> &'static str {
        match self {
            Strategy::TranslateFirst => "translate-first",
            Strategy::AlignFirst => "align-first",
        }
    }
}

/// A simulated task: a grasp pose on a box.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimTask {
    SideGrasp,
    TopGrasp,
}

impl SimTask {
    pub fn name(self) -> &'static str {
        match self {
            SimTask::SideGrasp => "side-grasp",
            SimTask::TopGrasp => "top-grasp",
        }
    }

    /// Goal joints: base x, lift, arm, yaw, pitch, roll.
    fn goal(self) -> [f64; 6] {
        match self {
            SimTask::SideGrasp => [0.20, 0.72, 0.32, 0.0, 0.0, 0.0],
            SimTask::TopGrasp => [0.10, 0.70, 0.28, 0.0, -1.45, 1.2],
        }
    }
}

/// Joint indices: base x, lift, arm (translation), yaw, pitch, roll (wrist).
const BASE: usize = 0;
const LIFT: usize = 1;
const ARM: usize = 2;
const YAW: usize = 3;
const PITCH: usize = 4;
const ROLL: usize = 5;
const START: [f64; 6] = [0.0, 0.45, 0.05, std::f64::consts::FRAC_PI_2, 0.0, 0.0];

fn class_of(dof: usize) -> ModeClass {
    if dof <= ARM {
        ModeClass::Translation
    } else {
        ModeClass::Wrist
    }
}

/// The end effector's pose (grasp centre, gripper orientation) for the joints.
pub fn ee_pose(q: &[f64; 6]) -> Isometry3<f64> {
    let joints = JointState {
        lift_m: q[LIFT],
        arm_m: q[ARM],
        wrist_yaw_rad: q[YAW],
        wrist_pitch_rad: q[PITCH],
        wrist_roll_rad: q[ROLL],
        ..JointState::default()
    };
    super::features::ee_pose(&kinematics::forward(
        &BasePose::new(q[BASE], 0.0, 0.0),
        &joints,
    ))
}

#[derive(Debug, Clone, Copy)]
enum Action {
    Move {
        dof: usize,
        to: f64,
    },
    Pause {
        s: f64,
    },
    /// Switch to the class (a chord: the label changes when it completes).
    Switch(ModeClass),
}

/// A phase of a plan: work in one mode class on some DOFs toward targets.
struct Phase {
    class: ModeClass,
    targets: Vec<(usize, f64)>,
}

fn plan(strategy: Strategy, task: SimTask, goal: &[f64; 6], wrist_goal: &[f64; 6]) -> Vec<Phase> {
    use ModeClass::{Translation as T, Wrist as W};
    let g = goal;
    let w = wrist_goal;
    let ph = |class, targets: &[(usize, f64)]| Phase {
        class,
        targets: targets.to_vec(),
    };
    match (task, strategy) {
        (SimTask::SideGrasp, Strategy::TranslateFirst) => vec![
            ph(T, &[(BASE, g[BASE]), (LIFT, g[LIFT]), (ARM, g[ARM] - 0.12)]),
            ph(W, &[(YAW, w[YAW]), (PITCH, w[PITCH]), (ROLL, w[ROLL])]),
            ph(T, &[(ARM, g[ARM])]),
        ],
        (SimTask::SideGrasp, Strategy::AlignFirst) => vec![
            ph(W, &[(YAW, w[YAW]), (PITCH, w[PITCH]), (ROLL, w[ROLL])]),
            ph(T, &[(BASE, g[BASE]), (LIFT, g[LIFT]), (ARM, g[ARM])]),
        ],
        (SimTask::TopGrasp, Strategy::TranslateFirst) => vec![
            ph(T, &[(BASE, g[BASE]), (ARM, g[ARM]), (LIFT, g[LIFT] + 0.15)]),
            ph(W, &[(YAW, w[YAW]), (PITCH, w[PITCH])]),
            ph(T, &[(LIFT, g[LIFT] + 0.06)]),
            ph(W, &[(ROLL, w[ROLL])]),
            ph(T, &[(LIFT, g[LIFT])]),
        ],
        (SimTask::TopGrasp, Strategy::AlignFirst) => vec![
            ph(W, &[(PITCH, w[PITCH]), (YAW, w[YAW])]),
            ph(T, &[(BASE, g[BASE]), (ARM, g[ARM]), (LIFT, g[LIFT] + 0.15)]),
            ph(W, &[(ROLL, w[ROLL])]),
            ph(T, &[(LIFT, g[LIFT])]),
        ],
    }
}

/// A per-demo seed from the set's seed and the demo's identity (FNV-1a).
fn demo_seed(seed: u64, user: &str, task: &str, index: u32) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325 ^ seed;
    for b in user
        .bytes()
        .chain([0])
        .chain(task.bytes())
        .chain([0])
        .chain(index.to_le_bytes())
    {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// One simulated demonstration.
pub fn simulate(
    user: &str,
    strategy: Strategy,
    task: SimTask,
    index: u32,
    seed: u64,
    rate_hz: f64,
) -> Demonstration {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(demo_seed(seed, user, task.name(), index));
    let u = |rng: &mut Xoshiro256PlusPlus, a: f64, b: f64| rng.random_range(a..b);

    // the object (goal) and the start, jittered
    let mut goal = task.goal();
    for (i, j) in [0.02, 0.02, 0.02, 0.05, 0.05, 0.05].iter().enumerate() {
        goal[i] += u(&mut rng, -j, *j);
    }
    let mut q = START;
    for (i, j) in [0.02, 0.03, 0.02, 0.1, 0.05, 0.05].iter().enumerate() {
        q[i] += u(&mut rng, -j, *j);
    }
    let goal_pose = ee_pose(&goal);
    // wrist targets are reached only approximately
    let aim = Normal::new(0.0, 0.05).expect("valid sigma");
    let mut wrist_goal = goal;
    for w in &mut wrist_goal[YAW..=ROLL] {
        *w += aim.sample(&mut rng);
    }
    let v_trans = u(&mut rng, 0.04, 0.09);
    let v_wrist = u(&mut rng, 0.25, 0.5);

    // the plan as actions
    let phases = plan(strategy, task, &goal, &wrist_goal);
    let mut actions = Vec::new();
    let start_class = phases[0].class;
    let mut mode = start_class;
    let pause = |rng: &mut Xoshiro256PlusPlus, actions: &mut Vec<Action>| {
        let s = if rng.random::<f64>() < 0.1 {
            u(rng, 1.0, 3.0)
        } else {
            u(rng, 0.2, 1.0)
        };
        actions.push(Action::Pause { s });
    };
    let switch = |rng: &mut Xoshiro256PlusPlus, actions: &mut Vec<Action>, to: ModeClass| {
        actions.push(Action::Pause {
            s: u(rng, 0.3, 0.8),
        });
        actions.push(Action::Switch(to));
        actions.push(Action::Pause {
            s: u(rng, 0.2, 0.5),
        });
    };
    let mut virtual_q = q;
    let n_phases = phases.len();
    for (pi, phase) in phases.into_iter().enumerate() {
        if phase.class != mode {
            switch(&mut rng, &mut actions, phase.class);
            mode = phase.class;
        }
        let mut targets = phase.targets;
        targets.shuffle(&mut rng);
        let premature = pi + 1 < n_phases && rng.random::<f64>() < 0.2;
        let last = targets.len() - 1;
        for (ti, (dof, to)) in targets.into_iter().enumerate() {
            pause(&mut rng, &mut actions);
            let from = virtual_q[dof];
            if premature && ti == last {
                // switches before finishing, hesitates, comes back
                let part = from + (to - from) * u(&mut rng, 0.6, 0.85);
                actions.push(Action::Move { dof, to: part });
                let other = match mode {
                    ModeClass::Translation => ModeClass::Wrist,
                    ModeClass::Wrist => ModeClass::Translation,
                };
                switch(&mut rng, &mut actions, other);
                actions.push(Action::Pause {
                    s: u(&mut rng, 0.5, 2.0),
                });
                switch(&mut rng, &mut actions, mode);
            }
            if rng.random::<f64>() < 0.3 {
                let scale = if class_of(dof) == ModeClass::Translation {
                    0.03
                } else {
                    0.12
                };
                let over = to + (to - from).signum() * u(&mut rng, 0.3, 1.0) * scale;
                actions.push(Action::Move { dof, to: over });
                actions.push(Action::Pause {
                    s: u(&mut rng, 0.2, 0.6),
                });
            }
            actions.push(Action::Move { dof, to });
            virtual_q[dof] = to;
        }
    }
    // a final wrist correction and re-approach
    if rng.random::<f64>() < 0.4 {
        if mode != ModeClass::Wrist {
            switch(&mut rng, &mut actions, ModeClass::Wrist);
        }
        for dof in [YAW, PITCH, ROLL] {
            if (virtual_q[dof] - goal[dof]).abs() > 0.02 {
                pause(&mut rng, &mut actions);
                actions.push(Action::Move { dof, to: goal[dof] });
            }
        }
        switch(&mut rng, &mut actions, ModeClass::Translation);
        pause(&mut rng, &mut actions);
    }
    actions.push(Action::Pause { s: 0.5 });

    // execute at the sample rate
    let dt = 1.0 / rate_hz;
    let pos_noise = Normal::new(0.0, 0.001).expect("valid sigma");
    let rot_noise = Normal::new(0.0, 0.005).expect("valid sigma");
    // the user starts in the first phase's mode
    let mut current = start_class;
    let mut t = 0.0;
    let mut samples = Vec::new();
    let mut record = |t: f64, q: &[f64; 6], mode: ModeClass, rng: &mut Xoshiro256PlusPlus| {
        let ee = ee_pose(q);
        let p = ee.translation.vector
            + Vector3::new(
                pos_noise.sample(rng),
                pos_noise.sample(rng),
                pos_noise.sample(rng),
            );
        let r = UnitQuaternion::from_scaled_axis(Vector3::new(
            rot_noise.sample(rng),
            rot_noise.sample(rng),
            rot_noise.sample(rng),
        )) * ee.rotation;
        samples.push(DemoSample {
            t_s: t,
            ee_position_m: [p.x, p.y, p.z],
            ee_orientation_wxyz: wxyz(&r),
            goal_position_m: [
                goal_pose.translation.x,
                goal_pose.translation.y,
                goal_pose.translation.z,
            ],
            goal_orientation_wxyz: wxyz(&goal_pose.rotation),
            mode,
        });
    };
    const MAX_S: f64 = 600.0;
    for a in actions {
        match a {
            Action::Pause { s } => {
                let end = t + s;
                while t < end && t < MAX_S {
                    record(t, &q, current, &mut rng);
                    t += dt;
                }
            }
            Action::Switch(to) => current = to,
            Action::Move { dof, to } => {
                let (v_max, slow, tol) = if class_of(dof) == ModeClass::Translation {
                    (v_trans, 0.05, 0.003)
                } else {
                    (v_wrist, 0.25, 0.01)
                };
                while (q[dof] - to).abs() > tol && t < MAX_S {
                    record(t, &q, current, &mut rng);
                    let err = to - q[dof];
                    let v = v_max * (err.abs() / slow).clamp(0.15, 1.0);
                    let step = (v * dt).min(err.abs());
                    q[dof] += step * err.signum();
                    t += dt;
                }
            }
        }
    }
    Demonstration {
        user: user.to_string(),
        task: task.name().to_string(),
        index,
        source: DemoSource::Simulated(strategy.name().to_string()),
        samples,
    }
}

#[cfg(test)]
fn plan_first_class(strategy: Strategy, task: SimTask) -> ModeClass {
    let g = task.goal();
    plan(strategy, task, &g, &g)[0].class
}

/// The simulated study: both users, both tasks, `per_task` demonstrations each.
pub fn simulated_set(seed: u64, per_task: u32, rate_hz: f64) -> Vec<Demonstration> {
    let mut out = Vec::new();
    for (user, strategy) in SIM_USERS {
        for task in SIM_TASKS {
            for i in 0..per_task {
                out.push(simulate(user, strategy, task, i, seed, rate_hz));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autonomy::modeswitch::features::sample_features;

    #[test]
    fn demonstrations_reach_the_goal_switch_modes_and_are_deterministic() {
        for (user, s) in SIM_USERS {
            for task in SIM_TASKS {
                let d = simulate(user, s, task, 3, 9, DEFAULT_RATE_HZ);
                assert_eq!(d, simulate(user, s, task, 3, 9, DEFAULT_RATE_HZ));
                assert!(d.samples.len() > 300, "{} samples", d.samples.len());
                let first = sample_features(&d.samples[0]);
                let last = sample_features(d.samples.last().unwrap());
                assert!(
                    last[0] < 0.03 && last[0] < first[0] / 5.0,
                    "{first:?} → {last:?}"
                );
                assert!(last[1] < 0.3, "{last:?}");
                let switches = d
                    .samples
                    .windows(2)
                    .filter(|w| w[0].mode != w[1].mode)
                    .count();
                assert!(switches >= 1, "{user} {}", task.name());
                let start = plan_first_class(s, task);
                assert_eq!(d.samples[0].mode, start);
                assert!(d.samples.windows(2).all(|w| w[1].t_s > w[0].t_s));
            }
        }
        // the strategies differ: user 1 starts translating, user 2 aligning
        assert_eq!(
            plan_first_class(Strategy::TranslateFirst, SimTask::SideGrasp),
            ModeClass::Translation
        );
        assert_eq!(
            plan_first_class(Strategy::AlignFirst, SimTask::SideGrasp),
            ModeClass::Wrist
        );
        assert_ne!(
            simulate("a", Strategy::AlignFirst, SimTask::TopGrasp, 0, 1, 30.0),
            simulate("a", Strategy::AlignFirst, SimTask::TopGrasp, 1, 1, 30.0)
        );
    }
}
