//! Learned automatic mode switching (paper 000): demonstrations, features, RBF SVM.

pub mod demo;

pub use demo::{DemoSample, DemoSource, Demonstration, ModeClass};
