//! The protocols shipped in `sessions/`, built into the binary so the TUI and the simulated
//! study work without the repository.

use std::path::Path;

use super::Protocol;

/// The MVC protocol.
pub const MVC_TOML: &str = include_str!("../../sessions/mvc.toml");
/// The daily collection protocol.
pub const COLLECTION_TOML: &str = include_str!("../../sessions/daily-calibration.toml");
/// The vocabulary screening protocol.
pub const SCREENING_TOML: &str = include_str!("../../sessions/screening.toml");
/// Targeted re-collection of the gestures with the lowest online accuracy.
pub const TARGETED_TOML: &str = include_str!("../../sessions/targeted-recollection.toml");

fn parse(name: &str, text: &str) -> Protocol {
    let path = format!("sessions/{name}");
    // the shipped files are validated by this module's test; a failure is a build defect
    Protocol::parse(Path::new(&path), text)
        .unwrap_or_else(|e| panic!("built-in {path} is invalid: {e}"))
}

/// The built-in screening protocol (every catalog gesture on both arms).
pub fn screening() -> Protocol {
    parse("screening.toml", SCREENING_TOML)
}

/// The built-in MVC protocol.
pub fn mvc() -> Protocol {
    parse("mvc.toml", MVC_TOML)
}

/// The built-in daily collection protocol.
pub fn collection() -> Protocol {
    parse("daily-calibration.toml", COLLECTION_TOML)
}

/// The built-in targeted re-collection protocol.
pub fn targeted() -> Protocol {
    parse("targeted-recollection.toml", TARGETED_TOML)
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_shipped_protocol_parses() {
        for p in [
            super::mvc(),
            super::collection(),
            super::screening(),
            super::targeted(),
        ] {
            assert!(!p.name.is_empty());
        }
    }
}
