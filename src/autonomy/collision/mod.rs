//! The always-on LiDAR collision monitor (filled in by the collision work).
