//! Acquisition thread (being written).
