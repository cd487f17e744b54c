//! Reusable pieces of screens. Widgets draw what they are given and know nothing of the app's
//! state or of signal processing.

pub mod depth_view;
pub mod effort_bar;
pub mod floor_map;
pub mod heatmap;
pub mod help;
pub mod live_panels;
pub mod side_view;
pub mod status_bar;
pub mod task_picker;
pub mod text_input;

pub use depth_view::DepthView;
pub use effort_bar::EffortBar;
pub use floor_map::FloorMap;
pub use heatmap::{Heatmap, HeatmapGeometry, MARK_LEGEND, verdict_mark};
pub use help::{HelpOverlay, KeySection};
pub use side_view::SideView;
pub use status_bar::StatusBar;
pub use task_picker::TaskPicker;
pub use text_input::TextInput;
