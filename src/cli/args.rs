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

/// Whether `out` may be written: never over one of the command's `inputs` (the same file by
/// another name included), never over a folder, and over an existing file only with `--force`
/// — a recording or a model already there is data a clinician may not have kept elsewhere.
pub fn check_output(
    out: &std::path::Path,
    inputs: &[&std::path::Path],
    force: bool,
) -> anyhow::Result<()> {
    let Ok(meta) = std::fs::metadata(out) else {
        if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty())
            && !parent.is_dir()
        {
            anyhow::bail!(
                "--out {}: there is no folder {} to write it in",
                out.display(),
                parent.display()
            );
        }
        return Ok(());
    };
    if meta.is_dir() {
        anyhow::bail!("--out {} is a folder; give a file name", out.display());
    }
    let same = |a: &std::path::Path| {
        matches!(
            (std::fs::canonicalize(a), std::fs::canonicalize(out)),
            (Ok(a), Ok(b)) if a == b
        )
    };
    if let Some(input) = inputs.iter().find(|i| same(i)) {
        anyhow::bail!(
            "--out {} is the input {}: write the output to another file",
            out.display(),
            input.display()
        );
    }
    if !force {
        anyhow::bail!(
            "--out {} exists; nothing was written (pass --force to replace it)",
            out.display()
        );
    }
    Ok(())
}

/// A folder a command writes into (created if missing): refused up front when a file is there,
/// before any work is done or printed.
pub fn check_out_dir(flag: &str, dir: &std::path::Path) -> anyhow::Result<()> {
    if dir.exists() && !dir.is_dir() {
        anyhow::bail!(
            "{flag} {} is a file; give a folder (created if missing)",
            dir.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_never_replaces_its_input_or_an_existing_file_unasked() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("rec.rhd");
        std::fs::write(&input, "data").unwrap();
        let fresh = dir.path().join("new.csv");
        assert!(check_output(&fresh, &[&input], false).is_ok());
        // the input, also by another spelling of its path
        let other_name = dir.path().join(".").join("rec.rhd");
        let e = check_output(&other_name, &[&input], true).unwrap_err();
        assert!(e.to_string().contains("is the input"), "{e}");
        let kept = dir.path().join("old.csv");
        std::fs::write(&kept, "kept").unwrap();
        let e = check_output(&kept, &[&input], false).unwrap_err();
        assert!(
            e.to_string()
                .contains("exists; nothing was written (pass --force"),
            "{e}"
        );
        assert!(check_output(&kept, &[&input], true).is_ok());
        let e = check_output(dir.path(), &[], true).unwrap_err();
        assert!(e.to_string().contains("is a folder"), "{e}");
        // and the other way round: a folder to write into where a file is
        let e = check_out_dir("--out", &kept).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("old.csv is a file; give a folder (created if missing)"),
            "{e}"
        );
        assert!(check_out_dir("--out", dir.path()).is_ok());
        assert!(check_out_dir("--out", &dir.path().join("new")).is_ok());
        assert_eq!(std::fs::read_to_string(&kept).unwrap(), "kept");
    }
}
