//! Occupancy map, room goals, path planning and gated path following (filled in by the navigation work).
