//! The gesture catalog: every movement a user may be cued to attempt. Names are kebab-case and
//! are what profiles, protocols and the command line use.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A gesture the user attempts with one forearm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Gesture {
    Rest,
    WristFlexion,
    WristExtension,
    Pronation,
    Supination,
    HandOpen,
    Fist,
    Pinch,
    RadialDeviation,
    UlnarDeviation,
}

impl Gesture {
    /// The whole catalog, in display order.
    pub const ALL: [Gesture; 10] = [
        Gesture::Rest,
        Gesture::WristFlexion,
        Gesture::WristExtension,
        Gesture::Pronation,
        Gesture::Supination,
        Gesture::HandOpen,
        Gesture::Fist,
        Gesture::Pinch,
        Gesture::RadialDeviation,
        Gesture::UlnarDeviation,
    ];

    /// Kebab-case name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Gesture::Rest => "rest",
            Gesture::WristFlexion => "wrist-flexion",
            Gesture::WristExtension => "wrist-extension",
            Gesture::Pronation => "pronation",
            Gesture::Supination => "supination",
            Gesture::HandOpen => "hand-open",
            Gesture::Fist => "fist",
            Gesture::Pinch => "pinch",
            Gesture::RadialDeviation => "radial-deviation",
            Gesture::UlnarDeviation => "ulnar-deviation",
        }
    }

    /// The name in at most 6 characters that stay distinct (`wrist-flexion` → `w-flex`), for
    /// matrix headers.
    pub fn short_name(self) -> String {
        let name = self.name();
        match name.split_once('-') {
            Some((a, b)) => format!("{}-{}", &a[..1], b.chars().take(4).collect::<String>()),
            None => name.chars().take(6).collect(),
        }
    }

    /// Position in [`Gesture::ALL`].
    pub fn index(self) -> usize {
        Gesture::ALL.iter().position(|g| *g == self).unwrap_or(0)
    }

    /// `gestures` by name, comma-separated (`rest, wrist-flexion, fist`), for messages.
    pub fn list(gestures: &[Gesture]) -> String {
        gestures
            .iter()
            .map(|g| g.name())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl fmt::Display for Gesture {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A gesture name that is not in the catalog.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown gesture '{name}' (known: {known})")]
pub struct UnknownGesture {
    pub name: String,
    pub known: String,
}

impl FromStr for Gesture {
    type Err = UnknownGesture;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let wanted = s.trim().to_ascii_lowercase().replace(['_', ' '], "-");
        Gesture::ALL
            .into_iter()
            .find(|g| g.name() == wanted)
            .ok_or_else(|| UnknownGesture {
                name: s.to_string(),
                known: Gesture::ALL.map(|g| g.name()).join(", "),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_unknown_names_list_the_catalog() {
        for g in Gesture::ALL {
            assert_eq!(g.name().parse::<Gesture>().unwrap(), g);
            assert_eq!(Gesture::ALL[g.index()], g);
        }
        assert_eq!(
            "Wrist_Flexion".parse::<Gesture>().unwrap(),
            Gesture::WristFlexion
        );
        let e = "wave".parse::<Gesture>().unwrap_err();
        assert!(e.to_string().contains("unknown gesture 'wave'"));
        assert!(e.to_string().contains("pronation"));
    }
}
