//! Live control: how decoded gestures become robot motion — the decoder (per arm: classifier →
//! EMA → confidence gate → majority vote), control modes with their gesture → motion bindings,
//! the controller (rate limit, mode chord, safety rules), the contact gate (an arm whose
//! electrodes went bad since the donning check rests) and the motion speeds.

pub mod contact;
pub mod controller;
pub mod decoder;
pub mod modes;
pub mod speeds;
pub mod stability;

pub use contact::{ContactGate, ContactReference, RestHold};
pub use controller::{
    CommandSlot, ControlOutput, Controller, ControllerError, Operator, SafetyState, StopReason,
    SwitchSource, SwitchStats,
};
pub use decoder::{ArmDecision, ArmDecoder, Decoder, DecoderError};
pub use modes::{Binding, Mode, ModeMapping, Motion};
pub use speeds::MotionSpeeds;
pub use stability::{StabilityError, StabilityFilter, StabilityParams};
