//! Reusable pieces of screens. Widgets draw what they are given and know nothing of the app's
//! state or of signal processing.

pub mod effort_bar;
pub mod heatmap;
pub mod help;
pub mod status_bar;
pub mod text_input;

pub use effort_bar::EffortBar;
pub use heatmap::{Heatmap, HeatmapGeometry, MARK_LEGEND, verdict_mark};
pub use help::{HelpOverlay, KeySection};
pub use status_bar::StatusBar;
pub use text_input::TextInput;
