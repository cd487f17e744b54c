//! Learned automatic mode switching (paper 000): demonstrations, features, RBF SVM.
//!
//! | file | holds |
//! |---|---|
//! | [`demo`] | the recorded demonstration (shared with live control and the store) |
//! | [`features`](mod@features) | x1 = distance to the goal (m), x2 = rotation angle to the goal (rad) |
//! | [`svm`] | `ModeSwitchModel`: libsvm-rs RBF C-SVC (C = 1, γ = 10), fast predict, JSON |
//! | [`auto`] | the online hysteresis: hold → announced pending switch → switch; refractory |
//! | [`demonstrator`] | simulated demonstrators (two strategies, two grasps on the Stretch) |
//! | [`tables`] | Tables I–III of the paper on a set of demonstrations |
//! | [`csv`] | researchers' `distance,alignment,mode` files |
//! | [`online`] | a live trial's switcher: the user's or the generic model, hysteresis, target mode |

pub mod auto;
pub mod bench;
pub mod csv;
pub mod demo;
pub mod demonstrator;
pub mod features;
pub mod online;
pub mod svm;
pub mod tables;

pub use auto::{AutoSwitch, AutoSwitchEvent, AutoSwitchParams};
pub use demo::{DemoSample, DemoSource, Demonstration, ModeClass};
pub use features::{demo_sample, ee_pose, features, mode_class, sample_features};
pub use online::{ModelSource, OnlineStep, OnlineSwitcher};
pub use svm::{ModeSwitchModel, ModelError, SvmParams};
pub use tables::{Tables, evaluate};
