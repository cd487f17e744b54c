//! Object alignment: detector, IK, blending (filled in by the alignment work).
