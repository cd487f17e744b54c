//! Object alignment (paper 001 §5.1): the user names a target object (text entry stands in for
//! speech); a simulated open-vocabulary detector finds it in the head camera's depth view and
//! estimates its 3-D centroid; an IK step gives the alignment configuration (base heading and
//! lift height); each control tick the assist's command `u_a` is blended with the user's,
//! `u = u_h + α·u_a`, α ∈ [0, 1] from the detector's confidence. Only base rotation and lift
//! are assisted: approach (base translation, arm) and grasp (wrist, gripper) stay the user's.
//!
//! Why: with three gestures and one DOF at a time, lining the arm up with a cup (turning the
//! base a few degrees, nudging the lift) is the slow, fiddly part; the paper's alignment made
//! the cup task faster and far less variable, while keeping the user in charge.
//!
//! | file | holds | library |
//! |---|---|---|
//! | [`detector`] | the detector model: object attributes, text match, seeded appearance noise, visibility, confidence, masks → 2-D boxes and 3-D centroids; `detect_in_head_view` renders and detects through the `Robot` trait | nalgebra (back-projection), rand / rand_distr / rand_xoshiro (seeded noise) |
//! | [`ik`] | the alignment configuration: heading that puts the target on the arm's line (−y of the base), lift for the grasp centre at the target's height | nalgebra, `robot::kinematics` |
//! | [`blend`](mod@blend) | α from confidence, `u = u_h + α·u_a` on base rotation and lift | — |
//! | [`aligner`] | [`Aligner`]: target, α, per-tick saturated proportional `u_a`, done within 2° / 1 cm | — |
//!
//! **The detector model** (details in [`detector`]): each object has weighted descriptive
//! attributes; a query's text match is the mean, over its terms, of the object's weight for
//! each term (a CLIP-score stand-in); seeded Gaussian appearance noise (σ = 0.2) is added;
//! confidence = logistic(8·(score − 0.5)) × visibility (angular area) × range × truncation.
//! Objects out of view (or under 6 pixels) are never detected. The two-tone cup and its lid
//! match each other's generic names ("cup" 0.75 on the lid, "lid" 0.7 on the cup), so the
//! wrong one ranks first in ≈ Φ(−Δ/(σ√2)) of seeds: ≈ 19 % for "cup", 14 % for "lid"; the
//! specific "cup with straw" brings that to ≈ 1.4 %.
//!
//! Frames: world x east, y north, z up (m); headings in rad, counter-clockwise from east.
//! See `docs/autonomy-align.md`.

pub mod aligner;
pub mod blend;
pub mod detector;
pub mod ik;

pub use aligner::{AlignParams, Aligner, AssistStep};
pub use blend::{ASSISTED, AlphaMap, AssistCommand, blend};
pub use detector::{Detection, DetectorParams, PixelBox, detect, detect_in_head_view};
pub use ik::{AlignConfig, align_config};

/// Errors of the alignment assist; each names the value that was wrong.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum AlignError {
    #[error("camera: {0}")]
    Camera(#[from] crate::robot::RobotError),
    #[error("{field} must be a finite number, got {value}")]
    NotFinite { field: &'static str, value: f64 },
    #[error("the query {0:?} names nothing (only stop words)")]
    EmptyQuery(String),
    #[error("depth image {width}×{height} does not match its pixel data")]
    BadImage { width: usize, height: usize },
    #[error(
        "target is {distance_m:.2} m from the base centre, closer than the retracted gripper \
         ({min_m:.2} m): move the base away"
    )]
    TooClose { distance_m: f64, min_m: f64 },
    #[error(
        "target at {target_z_m:.2} m needs the lift at {lift_m:.2} m, outside {min_m}…{max_m} m"
    )]
    LiftOutOfRange {
        lift_m: f64,
        target_z_m: f64,
        min_m: f64,
        max_m: f64,
    },
}
