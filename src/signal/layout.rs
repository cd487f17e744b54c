//! Geometry of the bimanual sleeves: two arms, each an 8x16 electrode grid stored row-major.
//!
//! Rows run along the forearm (proximal → distal), columns around its circumference, so column
//! 15 neighbours column 0 on the arm. Channel `c` of a 256-channel stream belongs to arm
//! `c / 128` (left first) at row `(c % 128) / 16`, column `c % 16`.

use serde::{Deserialize, Serialize};

/// Electrode rows per sleeve (along the forearm).
pub const GRID_ROWS: usize = 8;
/// Electrode columns per sleeve (around the forearm).
pub const GRID_COLS: usize = 16;
/// Electrodes per sleeve.
pub const CHANNELS_PER_ARM: usize = GRID_ROWS * GRID_COLS;
/// Centre-to-centre electrode spacing of the sleeve's flex PCB, millimetres.
pub const ELECTRODE_PITCH_MM: f64 = 15.0;

/// Which forearm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Arm {
    Left,
    Right,
}

impl Arm {
    /// Both arms, in stream order.
    pub const BOTH: [Arm; 2] = [Arm::Left, Arm::Right];

    /// Position of the arm's block of channels in a two-sleeve stream.
    /// The other arm.
    pub fn other(self) -> Arm {
        match self {
            Arm::Left => Arm::Right,
            Arm::Right => Arm::Left,
        }
    }

    pub fn index(self) -> usize {
        match self {
            Arm::Left => 0,
            Arm::Right => 1,
        }
    }

    /// Lower-case name, as used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Arm::Left => "left",
            Arm::Right => "right",
        }
    }

    /// The arm's channel range within a two-sleeve stream.
    pub fn channels(self) -> std::ops::Range<usize> {
        let start = self.index() * CHANNELS_PER_ARM;
        start..start + CHANNELS_PER_ARM
    }
}

/// Row and column of channel `ch` (0..128) on its sleeve.
pub fn grid_position(ch: usize) -> (usize, usize) {
    (ch / GRID_COLS, ch % GRID_COLS)
}

/// Channel index (0..128) of a grid position; columns wrap around the forearm.
pub fn channel_at(row: usize, col: usize) -> usize {
    row * GRID_COLS + (col % GRID_COLS)
}

/// The up-to-four grid neighbours of a channel: along the forearm without wrap, around it with.
pub fn neighbours(ch: usize) -> impl Iterator<Item = usize> {
    let (r, c) = grid_position(ch);
    let up = (r > 0).then(|| channel_at(r - 1, c));
    let down = (r + 1 < GRID_ROWS).then(|| channel_at(r + 1, c));
    let left = Some(channel_at(r, c + GRID_COLS - 1));
    let right = Some(channel_at(r, c + 1));
    [up, down, left, right].into_iter().flatten()
}

/// Name of channel `ch` (0..128) of `arm` in recordings: `L000`…`L127`, `R000`…`R127`
/// (row-major: row = ch / 16, column = ch % 16).
pub fn channel_name(arm: Arm, ch: usize) -> String {
    let side = match arm {
        Arm::Left => 'L',
        Arm::Right => 'R',
    };
    format!("{side}{ch:03}")
}

/// Names of the 256 channels of a two-sleeve stream, in stream order.
pub fn two_sleeve_channel_names() -> Vec<String> {
    Arm::BOTH
        .iter()
        .flat_map(|&a| (0..CHANNELS_PER_ARM).map(move |c| channel_name(a, c)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_round_trips_and_wraps_around_the_forearm() {
        for ch in 0..CHANNELS_PER_ARM {
            let (r, c) = grid_position(ch);
            assert_eq!(channel_at(r, c), ch);
        }
        let n: Vec<usize> = neighbours(0).collect();
        assert_eq!(n, vec![16, 15, 1]);
        assert_eq!(neighbours(channel_at(3, 7)).count(), 4);
        assert_eq!(Arm::Right.channels(), 128..256);
        let names = two_sleeve_channel_names();
        assert_eq!((names[0].as_str(), names[255].as_str()), ("L000", "R127"));
    }
}
