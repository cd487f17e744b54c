//! The gesture catalog, `profiles/catalog.toml`, compiled into the binary so that cues always
//! have their instruction and pictogram even without the repository at hand.

use std::path::Path;

use serde::Deserialize;

use crate::config_file::{ConfigError, parse_toml};
use crate::gesture::Gesture;

/// The catalog file's text, built in.
pub const CATALOG_TOML: &str = include_str!("../../profiles/catalog.toml");
/// Largest pictogram, lines × columns (fits a cue panel at 80x24).
pub const PICTOGRAM_MAX: (usize, usize) = (6, 20);

/// What the collection screen shows for one gesture.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CatalogEntry {
    #[serde(rename = "name")]
    pub gesture: Gesture,
    pub instruction: String,
    pub pictogram: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CatalogFile {
    gesture: Vec<CatalogEntry>,
}

/// Every gesture with its cue.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Catalog {
    entries: Vec<CatalogEntry>,
}

impl Catalog {
    /// Parses and checks a catalog: every gesture once, pictograms within [`PICTOGRAM_MAX`].
    pub fn parse(path: &Path, text: &str) -> Result<Catalog, ConfigError> {
        let file: CatalogFile = parse_toml(path, text)?;
        for (i, e) in file.gesture.iter().enumerate() {
            let lines: Vec<&str> = e.pictogram.trim_end_matches('\n').lines().collect();
            let wide = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0);
            if lines.len() > PICTOGRAM_MAX.0 || wide > PICTOGRAM_MAX.1 {
                return Err(ConfigError::general(
                    path,
                    format!("gesture[{i}].pictogram"),
                    format!(
                        "{} is {} lines x {wide} columns; at most {} x {} fit the cue panel",
                        e.gesture,
                        lines.len(),
                        PICTOGRAM_MAX.0,
                        PICTOGRAM_MAX.1
                    ),
                ));
            }
        }
        for g in Gesture::ALL {
            let n = file.gesture.iter().filter(|e| e.gesture == g).count();
            if n != 1 {
                return Err(ConfigError::general(
                    path,
                    "gesture",
                    format!("{g} appears {n} times; every catalog gesture must appear once"),
                ));
            }
        }
        Ok(Catalog {
            entries: file.gesture,
        })
    }

    /// The built-in catalog.
    /// Parsed once per process.
    pub fn builtin() -> Catalog {
        static PARSED: std::sync::LazyLock<Catalog> = std::sync::LazyLock::new(|| {
            // Checked by a unit test; a broken built-in catalog cannot ship.
            Catalog::parse(Path::new("profiles/catalog.toml"), CATALOG_TOML)
                .unwrap_or_else(|e| panic!("built-in catalog is invalid: {e}"))
        });
        PARSED.clone()
    }

    /// The cue for `g`.
    pub fn entry(&self, g: Gesture) -> &CatalogEntry {
        self.entries
            .iter()
            .find(|e| e.gesture == g)
            .unwrap_or(&self.entries[0])
    }

    pub fn entries(&self) -> &[CatalogEntry] {
        &self.entries
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_catalog_has_every_gesture_with_a_pictogram_that_fits() {
        let c = Catalog::builtin();
        assert_eq!(c.entries().len(), Gesture::ALL.len());
        assert!(c.entry(Gesture::Pinch).instruction.contains("thumb"));
        let dup = format!(
            "{CATALOG_TOML}\n[[gesture]]\nname = \"rest\"\ninstruction = \"x\"\npictogram = \"x\"\n"
        );
        let e = Catalog::parse(Path::new("c.toml"), &dup).unwrap_err();
        assert!(e.to_string().contains("rest appears 2 times"), "{e}");
    }
}
