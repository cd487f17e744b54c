//! Forearm anatomy under the sleeve: the superficial and intermediate muscles whose activity an
//! 8x16 grid sees, with belly positions on the unrolled sleeve and depths below the skin.
//!
//! Coordinates are on the nominally placed sleeve, in electrode pitches: `col` around the forearm
//! (0–8 volar/flexor side, 8–16 dorsal/extensor side, wrapping), `row` along it (0 = proximal,
//! near the elbow). Positions and depths follow standard cross-sectional anatomy of the proximal
//! two-thirds of the forearm (e.g. Gray's Anatomy, forearm compartments; ultrasound depths of
//! 4–16 mm for superficial to deep flexors): flexors on the volar side, extensors dorsal, pronator
//! teres and supinator proximal, thumb muscles distal, deep muscles deeper.

/// A muscle the sleeve can see.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Muscle {
    FlexorCarpiRadialis,
    PalmarisLongus,
    FlexorCarpiUlnaris,
    FlexorDigitorumSuperficialis,
    FlexorDigitorumProfundus,
    FlexorPollicisLongus,
    PronatorTeres,
    Brachioradialis,
    ExtensorCarpiRadialis,
    ExtensorDigitorum,
    ExtensorCarpiUlnaris,
    Supinator,
    AbductorPollicisLongus,
}

/// Where a muscle's belly lies and how deep.
#[derive(Debug, Clone, Copy)]
pub struct MuscleSite {
    pub muscle: Muscle,
    /// Circumferential position of the belly centre, electrode pitches.
    pub col: f64,
    /// Longitudinal position of the belly centre, electrode pitches from the proximal row.
    pub row: f64,
    /// Depth of the belly centre below the skin, mm.
    pub depth_mm: f64,
    /// Half-length of the belly along the forearm, mm.
    pub half_length_mm: f64,
    /// Half-width of the belly around the forearm, mm.
    pub half_width_mm: f64,
}

/// Every muscle of the model, in a fixed order (the index used by synergy tables).
pub const MUSCLES: [MuscleSite; 13] = [
    site(Muscle::FlexorCarpiRadialis, 2.0, 2.5, 6.0, 30.0, 8.0),
    site(Muscle::PalmarisLongus, 3.5, 2.0, 4.0, 25.0, 5.0),
    site(Muscle::FlexorCarpiUlnaris, 6.5, 3.0, 6.0, 35.0, 8.0),
    site(
        Muscle::FlexorDigitorumSuperficialis,
        4.5,
        4.0,
        10.0,
        35.0,
        12.0,
    ),
    site(Muscle::FlexorDigitorumProfundus, 6.0, 5.0, 16.0, 35.0, 12.0),
    site(Muscle::FlexorPollicisLongus, 2.5, 5.5, 14.0, 25.0, 8.0),
    site(Muscle::PronatorTeres, 1.0, 0.5, 9.0, 20.0, 10.0),
    site(Muscle::Brachioradialis, 15.5, 1.5, 5.0, 35.0, 9.0),
    site(Muscle::ExtensorCarpiRadialis, 14.0, 2.5, 6.0, 30.0, 10.0),
    site(Muscle::ExtensorDigitorum, 11.5, 3.5, 6.0, 35.0, 10.0),
    site(Muscle::ExtensorCarpiUlnaris, 9.0, 3.5, 6.0, 35.0, 7.0),
    site(Muscle::Supinator, 13.0, 0.5, 14.0, 15.0, 10.0),
    site(Muscle::AbductorPollicisLongus, 13.0, 5.5, 9.0, 20.0, 7.0),
];

const fn site(
    muscle: Muscle,
    col: f64,
    row: f64,
    depth_mm: f64,
    half_length_mm: f64,
    half_width_mm: f64,
) -> MuscleSite {
    MuscleSite {
        muscle,
        col,
        row,
        depth_mm,
        half_length_mm,
        half_width_mm,
    }
}

/// Index of a muscle in [`MUSCLES`].
pub fn muscle_index(m: Muscle) -> usize {
    MUSCLES.iter().position(|s| s.muscle == m).unwrap_or(0)
}

/// Thickness of skin and subcutaneous fat over the forearm muscles, mm (typical adult 3–6 mm).
pub const SUBCUTANEOUS_MM: f64 = 4.0;

/// Muscle depth at which a belly's amplitude directly above it is its nominal amplitude, mm.
pub const REFERENCE_DEPTH_MM: f64 = 6.0;

/// Volume-conduction attenuation from a source at `depth_mm` under the skin to an electrode
/// `lateral_mm` away along the skin: `(h_ref / h) · (h² / (h² + d²))^¾` with `h` the total depth below
/// the electrode (muscle depth plus subcutaneous layer) and `h_ref` that of a muscle at
/// [`REFERENCE_DEPTH_MM`], raised to the power 3/4. This falloff, `∝ r^-1.5` far away, sits between a
/// monopole's `1/r` and a dipole's `1/r³` for monopolar surface recordings: a deep source spreads wide and
/// weak, a superficial one is sharp and strong (Farina & Merletti's planar volume-conductor
/// results give comparable spatial spreads of 20–40 mm for forearm motor units).
pub fn attenuation(depth_mm: f64, lateral_mm: f64) -> f64 {
    let h = depth_mm + SUBCUTANEOUS_MM;
    let h2 = h * h;
    (REFERENCE_DEPTH_MM + SUBCUTANEOUS_MM) / h * (h2 / (h2 + lateral_mm * lateral_mm)).powf(0.75)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deep_sources_are_weaker_above_and_spread_wider() {
        let shallow = |d| attenuation(4.0, d);
        let deep = |d| attenuation(16.0, d);
        assert!(shallow(0.0) > deep(0.0));
        assert!(deep(30.0) / deep(0.0) > shallow(30.0) / shallow(0.0));
        assert!((attenuation(REFERENCE_DEPTH_MM, 0.0) - 1.0).abs() < 1e-12);
        assert_eq!(
            muscle_index(Muscle::AbductorPollicisLongus),
            MUSCLES.len() - 1
        );
    }
}
