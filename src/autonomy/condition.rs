//! Which shared autonomy a task trial ran with. The LiDAR collision monitor is always on and is
//! not a condition.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// The study's conditions (issue 7 keys its tables by these names).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
pub enum Condition {
    /// Pure teleoperation.
    #[default]
    #[serde(rename = "teleop")]
    Teleop,
    /// Object alignment (base rotation and lift blended towards a named object).
    #[serde(rename = "align")]
    Align,
    /// Gated room navigation.
    #[serde(rename = "room")]
    Room,
    /// Both.
    #[serde(rename = "align+room")]
    AlignRoom,
    /// Learned automatic mode switching.
    #[serde(rename = "auto-mode")]
    AutoMode,
}

impl Condition {
    pub const ALL: [Condition; 5] = [
        Condition::Teleop,
        Condition::Align,
        Condition::Room,
        Condition::AlignRoom,
        Condition::AutoMode,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Condition::Teleop => "teleop",
            Condition::Align => "align",
            Condition::Room => "room",
            Condition::AlignRoom => "align+room",
            Condition::AutoMode => "auto-mode",
        }
    }

    pub fn aligns(self) -> bool {
        matches!(self, Condition::Align | Condition::AlignRoom)
    }

    pub fn navigates(self) -> bool {
        matches!(self, Condition::Room | Condition::AlignRoom)
    }

    pub fn switches_modes(self) -> bool {
        self == Condition::AutoMode
    }
}

impl fmt::Display for Condition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Condition {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Condition::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Condition::ALL.iter().map(|c| c.name()).collect();
                format!(
                    "unknown autonomy '{s}'; expected one of {}",
                    names.join(", ")
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_are_refused() {
        for c in Condition::ALL {
            assert_eq!(c.name().parse::<Condition>(), Ok(c));
            assert_eq!(
                serde_json::to_string(&c).unwrap(),
                format!("\"{}\"", c.name())
            );
        }
        let e = "fly".parse::<Condition>().unwrap_err();
        assert!(e.contains("'fly'") && e.contains("align+room"), "{e}");
        assert!(Condition::AlignRoom.aligns() && Condition::AlignRoom.navigates());
        assert!(!Condition::Teleop.aligns() && !Condition::AutoMode.navigates());
    }
}
