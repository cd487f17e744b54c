//! Where myoteleop keeps its files: the database, recordings and logs live together in one data
//! directory (the platform's data dir by default, or the folder of `--db` / `MYOTELEOP_DB`).

use std::path::{Path, PathBuf};

/// Creates `dir` and its missing parents readable by the owner only (0700 on unix): the
/// database, raw recordings and logs are clinical data.
pub fn create_private_dir(dir: &Path) -> std::io::Result<()> {
    let mut b = std::fs::DirBuilder::new();
    b.recursive(true);
    #[cfg(unix)]
    std::os::unix::fs::DirBuilderExt::mode(&mut b, 0o700);
    b.create(dir)
}

/// File name of the database inside the data directory.
pub const DB_FILE_NAME: &str = "myoteleop.db";

/// The resolved locations for one run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DataPaths {
    /// The database (a sled directory).
    pub db: PathBuf,
    /// Folder that holds the database, recordings and logs.
    pub data_dir: PathBuf,
}

impl DataPaths {
    /// Uses `db` when given, else `<platform data dir>/myoteleop.db`.
    pub fn resolve(db: Option<&Path>) -> anyhow::Result<Self> {
        let db = match db {
            Some(p) => p.to_path_buf(),
            None => {
                let dirs = directories::ProjectDirs::from("org", "myoteleop", "myoteleop")
                    .ok_or_else(|| {
                        anyhow::anyhow!(
                            "cannot find a home directory for the default database; pass --db PATH or set MYOTELEOP_DB"
                        )
                    })?;
                dirs.data_dir().join(DB_FILE_NAME)
            }
        };
        let data_dir = match db.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok(DataPaths { db, data_dir })
    }

    /// Folder of the log files.
    pub fn log_dir(&self) -> PathBuf {
        self.data_dir.join("logs")
    }

    /// Folder of raw session recordings (.rhd).
    pub fn recordings_dir(&self) -> PathBuf {
        self.data_dir.join("recordings")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn explicit_db_puts_everything_beside_it() {
        let p = DataPaths::resolve(Some(Path::new("/tmp/x/clinic.db"))).unwrap();
        assert_eq!(p.data_dir, PathBuf::from("/tmp/x"));
        assert_eq!(p.log_dir(), PathBuf::from("/tmp/x/logs"));
        let bare = DataPaths::resolve(Some(Path::new("clinic.db"))).unwrap();
        assert_eq!(bare.data_dir, PathBuf::from("."));
    }
}
