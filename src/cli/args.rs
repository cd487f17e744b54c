//! Argument types several commands share.

use clap::ValueEnum;

use crate::signal::Arm;

/// How a command prints its result: a table for people, JSON for programs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ValueEnum)]
pub enum OutputFormat {
    #[default]
    Table,
    Json,
}

/// An arm on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ArmArg {
    Left,
    Right,
}

impl From<ArmArg> for Arm {
    fn from(a: ArmArg) -> Arm {
        match a {
            ArmArg::Left => Arm::Left,
            ArmArg::Right => Arm::Right,
        }
    }
}

/// `--classifier`: `cnn` or `centroid` (the error lists the names).
pub fn parse_classifier(s: &str) -> Result<crate::learn::ClassifierChoice, String> {
    s.parse()
}
