//! Opening the database: directories and permissions, the single-process lock, the schema
//! check, and the handle the rest of the store works through.

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use super::error::StoreError;
use super::schema::{self, tree};

/// The database handle. Cheap to clone (all clones share one sled instance); every write is
/// on disk when the call returns.
#[derive(Clone)]
pub struct Store {
    pub(super) inner: Arc<Inner>,
}

pub(super) struct Inner {
    pub path: PathBuf,
    pub db: sled::Db,
    pub meta: sled::Tree,
    pub users: sled::Tree,
    pub days: sled::Tree,
    pub sessions: sled::Tree,
    pub sessions_by_user_day: sled::Tree,
    pub trials: sled::Tree,
    pub windows: sled::Tree,
    pub recalibrations: sled::Tree,
    pub donnings: sled::Tree,
    pub vocab_decisions: sled::Tree,
    pub models: sled::Tree,
    pub motion_tests: sled::Tree,
    pub task_trials: sled::Tree,
    pub demonstrations: sled::Tree,
    pub questionnaires: sled::Tree,
    pub model_activations: sled::Tree,
    /// Serialises writes that read before they write (next ids, duplicate checks). Other
    /// processes are kept out by sled's file lock, so an in-process lock is enough.
    write_lock: Mutex<()>,
}

impl fmt::Debug for Store {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Store")
            .field("path", &self.inner.path)
            .finish_non_exhaustive()
    }
}

impl Drop for Inner {
    fn drop(&mut self) {
        // Last handle: persist anything still buffered and tighten files sled created since.
        let _ = self.db.flush();
        let _ = secure(&self.path);
    }
}

/// How long [`Store::open`] retries a held lock before reporting [`StoreError::InUse`].
pub const LOCK_RETRY_BUDGET: Duration = Duration::from_millis(500);

/// sled 0.34 reports a held lock as `Io(Other, "could not acquire lock on …")` (config.rs,
/// `try_lock`); fs2's `try_lock_exclusive` fails at once, so this never waits.
fn is_lock_error(e: &sled::Error) -> bool {
    match e {
        sled::Error::Io(io) => {
            io.kind() == io::ErrorKind::WouldBlock
                || io.to_string().starts_with("could not acquire lock")
        }
        _ => false,
    }
}

impl Store {
    /// Opens (creating if needed) the database at `db_path`, a sled directory.
    ///
    /// Missing parent folders are created; on unix the database folder is 0700 and its files
    /// 0600 (clinical data). Fails with [`StoreError::InUse`] within [`LOCK_RETRY_BUDGET`] if
    /// another process — or another open `Store` in this one — has it, and with
    /// [`StoreError::NewerSchema`] if a newer myoteleop wrote it. An empty database is
    /// initialised to the current schema.
    pub fn open(db_path: &Path) -> Result<Store, StoreError> {
        let path = db_path.to_path_buf();
        refuse_foreign(&path)?;
        create_private_dir(&path)?;
        let config = sled::Config::new()
            .path(&path)
            .cache_capacity(256 * 1024 * 1024);
        let started = Instant::now();
        let mut pause = Duration::from_millis(5);
        let db = loop {
            match config.open() {
                Ok(db) => break db,
                // sled releases its lock from background threads shortly after the last
                // handle drops (sled#1234), so a reopen in this process can collide with our
                // own closing handle for a few ms. A live holder keeps the lock far longer
                // than this budget, so real contention still fails within half a second.
                Err(e) if is_lock_error(&e) => {
                    let waited = started.elapsed();
                    if waited >= LOCK_RETRY_BUDGET {
                        return Err(StoreError::InUse { path });
                    }
                    std::thread::sleep(pause.min(LOCK_RETRY_BUDGET - waited));
                    pause = (pause * 2).min(Duration::from_millis(100));
                }
                Err(source) => return Err(StoreError::Open { path, source }),
            }
        };
        schema::upgrade(&db, &path)?;
        let open = |name: &str| {
            db.open_tree(name).map_err(|source| StoreError::Db {
                path: path.clone(),
                source,
            })
        };
        let inner = Inner {
            meta: open(tree::META)?,
            users: open(tree::USERS)?,
            days: open(tree::DAYS)?,
            sessions: open(tree::SESSIONS)?,
            sessions_by_user_day: open(tree::SESSIONS_BY_USER_DAY)?,
            trials: open(tree::TRIALS)?,
            windows: open(tree::WINDOWS)?,
            recalibrations: open(tree::RECALIBRATIONS)?,
            donnings: open(tree::DONNINGS)?,
            vocab_decisions: open(tree::VOCAB_DECISIONS)?,
            models: open(tree::MODELS)?,
            motion_tests: open(tree::MOTION_TESTS)?,
            task_trials: open(tree::TASK_TRIALS)?,
            demonstrations: open(tree::DEMONSTRATIONS)?,
            questionnaires: open(tree::QUESTIONNAIRES)?,
            model_activations: open(tree::MODEL_ACTIVATIONS)?,
            write_lock: Mutex::new(()),
            db,
            path,
        };
        secure(&inner.path).map_err(|source| StoreError::Io {
            path: inner.path.clone(),
            source,
        })?;
        Ok(Store {
            inner: Arc::new(inner),
        })
    }

    /// The database folder.
    pub fn path(&self) -> &Path {
        &self.inner.path
    }

    /// Forces everything to disk (each write already does) and re-applies file permissions
    /// to files sled has created since opening.
    pub fn flush(&self) -> Result<(), StoreError> {
        self.sync()?;
        secure(&self.inner.path).map_err(|source| StoreError::Io {
            path: self.inner.path.clone(),
            source,
        })
    }

    /// fsyncs the log: what makes a write durable.
    pub(super) fn sync(&self) -> Result<(), StoreError> {
        self.inner
            .db
            .flush()
            .map(|_| ())
            .map_err(|e| self.db_err(e))
    }

    pub(super) fn db_err(&self, source: sled::Error) -> StoreError {
        StoreError::Db {
            path: self.inner.path.clone(),
            source,
        }
    }

    pub(super) fn lock(&self) -> MutexGuard<'_, ()> {
        // A panic while holding the lock leaves no half-written state (sled writes are
        // atomic), so a poisoned lock is safe to take over.
        self.inner
            .write_lock
            .lock()
            .unwrap_or_else(|p| p.into_inner())
    }

    /// Reads a counter in `meta` (absent = 1).
    pub(super) fn next_id(&self, key: &[u8]) -> Result<u64, StoreError> {
        match self.inner.meta.get(key).map_err(|e| self.db_err(e))? {
            None => Ok(1),
            Some(v) => schema::be_u64(&v).ok_or_else(|| StoreError::Corrupt {
                what: "id counter",
                key: format!("meta/{}", String::from_utf8_lossy(key)),
            }),
        }
    }
}

/// What sled 0.34 keeps in its folder: `conf`, `db`, `blobs/` and `snap.<n>` files.
fn is_sled_entry(name: &std::ffi::OsStr) -> bool {
    let name = name.to_string_lossy();
    matches!(name.as_ref(), "conf" | "db" | "blobs") || name.starts_with("snap.")
}

/// Refuses a path that exists and is not a database folder: a file, a folder with files of
/// its own and none of sled's, or one without sled's `conf` (opening it would write sled's
/// files among the user's — sled replaces a `db` file it cannot read with a fresh one — and
/// [`secure`] would change their permissions). A missing path or an empty folder is a new
/// database; a database folder may hold a stranger's file, which is left alone.
fn refuse_foreign(path: &Path) -> Result<(), StoreError> {
    let Ok(meta) = std::fs::metadata(path) else {
        return Ok(());
    };
    let refuse = |what| {
        Err(StoreError::NotADatabase {
            path: path.to_path_buf(),
            what,
        })
    };
    if !meta.is_dir() {
        return refuse("a file");
    }
    let entries: Vec<_> = std::fs::read_dir(path)
        .map_err(|source| StoreError::Io {
            path: path.to_path_buf(),
            source,
        })?
        .filter_map(Result::ok)
        .map(|e| e.file_name())
        .collect();
    let sled = entries.iter().any(|n| n == "conf" || n == "db");
    if !entries.is_empty() && !sled {
        return refuse("a folder of other files");
    }
    // sled's `conf` opens its folder: without it (or with one that is not sled's) this is not
    // a database, and sled would write a fresh one, replacing a `db` file it cannot read
    let conf_is_sleds =
        std::fs::read(path.join("conf")).is_ok_and(|c| c.starts_with(b"segment_size:"));
    if !entries.is_empty() && !conf_is_sleds {
        return refuse("a folder without a sled database's conf file");
    }
    Ok(())
}

/// Creates `dir` and missing parents (0700 on unix) and makes `dir` itself 0700.
fn create_private_dir(dir: &Path) -> Result<(), StoreError> {
    let io_err = |source| StoreError::Io {
        path: dir.to_path_buf(),
        source,
    };
    crate::paths::create_private_dir(dir).map_err(io_err)?;
    // an existing folder too
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700)).map_err(io_err)?;
    }
    Ok(())
}

/// Folder 0700 and sled's files in it 0600 (its `blobs/` folder 0700, the files there 0600);
/// anything else in the folder is left as it is. No-op off unix.
pub(super) fn secure(dir: &Path) -> io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let set = |p: &Path, mode: u32| -> io::Result<()> {
            let m = std::fs::symlink_metadata(p)?;
            if m.file_type().is_symlink() || m.permissions().mode() & 0o777 == mode {
                return Ok(());
            }
            std::fs::set_permissions(p, std::fs::Permissions::from_mode(mode))
        };
        set(dir, 0o700)?;
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for entry in std::fs::read_dir(&d)? {
                let entry = entry?;
                if d == dir && !is_sled_entry(&entry.file_name()) {
                    continue;
                }
                let ft = entry.file_type()?;
                if ft.is_dir() {
                    set(&entry.path(), 0o700)?;
                    stack.push(entry.path());
                } else if ft.is_file() {
                    set(&entry.path(), 0o600)?;
                }
            }
        }
    }
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::schema::{SCHEMA_VERSION, meta_key, stored_version};

    #[test]
    fn a_new_database_gets_the_current_schema_and_every_tree() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a/b/db");
        let s = Store::open(&path).unwrap();
        assert_eq!(stored_version(&s.inner.db, &path).unwrap(), SCHEMA_VERSION);
        for t in schema::TREES {
            let mut k = meta_key::TREE_PREFIX.to_vec();
            k.extend_from_slice(t.name.as_bytes());
            assert!(s.inner.meta.get(k).unwrap().is_some(), "{}", t.name);
            assert!(
                s.inner
                    .db
                    .tree_names()
                    .iter()
                    .any(|n| n == t.name.as_bytes())
            );
        }
        assert_eq!(s.next_id(meta_key::NEXT_SESSION_ID).unwrap(), 1);
        assert_eq!(s.path(), path);
    }

    #[test]
    fn a_second_open_in_this_process_is_in_use_not_a_hang() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("db");
        let _s = Store::open(&path).unwrap();
        let t = std::time::Instant::now();
        let e = Store::open(&path).unwrap_err();
        assert!(matches!(e, StoreError::InUse { .. }), "{e}");
        assert_eq!(
            e.to_string(),
            format!(
                "database {} is in use by another myoteleop process",
                path.display()
            )
        );
        assert!(t.elapsed().as_secs() < 2);
    }

    #[test]
    fn an_empty_v0_database_and_a_half_done_migration_are_brought_to_v1() {
        let dir = tempfile::tempdir().unwrap();
        for (name, partial) in [("empty", false), ("half", true)] {
            let path = dir.path().join(name);
            {
                let db = sled::open(&path).unwrap();
                if partial {
                    // crashed after creating some trees, before recording the version
                    let meta = db.open_tree(tree::META).unwrap();
                    meta.insert(b"tree/users", &b"x"[..]).unwrap();
                    meta.insert(meta_key::NEXT_SESSION_ID, &5u64.to_be_bytes())
                        .unwrap();
                    db.open_tree(tree::USERS).unwrap();
                }
                db.flush().unwrap();
            }
            let s = open_at_current_version(&path, b"questionnaires");
            let next = s.next_id(meta_key::NEXT_SESSION_ID).unwrap();
            assert_eq!(
                next,
                if partial { 5 } else { 1 },
                "{name}: counters are kept"
            );
        }
    }

    /// A user and a task trial as v2 encodes them, and as v1 did: v2 appended fields, so the
    /// v1 bytes are the v2 bytes without their tail (1 byte for the user, 4 for the trial).
    /// Opens `path` (migrating it) and checks it is now the current version with `tree`.
    fn open_at_current_version(path: &std::path::Path, tree: &[u8]) -> Store {
        let s = Store::open(path).unwrap();
        assert_eq!(stored_version(&s.inner.db, path).unwrap(), SCHEMA_VERSION);
        assert!(s.inner.db.tree_names().iter().any(|n| n == tree));
        s
    }

    fn v1_and_v2_records() -> (
        crate::store::User,
        crate::store::TaskTrialRecord,
        Vec<u8>,
        Vec<u8>,
    ) {
        let t = crate::profile::ProfileTemplate::builtin("study-participant").unwrap();
        let user = crate::store::User::from_template("p01", "P", &t, "2026-01-01T00:00:00Z".into())
            .unwrap();
        let trial = crate::store::TaskTrialRecord {
            user: "p01".into(),
            date: chrono::NaiveDate::from_ymd_opt(2026, 1, 2).unwrap(),
            at_utc: "2026-01-02T10:00:00Z".into(),
            task: "open-door".into(),
            pilot: crate::store::Pilot::Scripted,
            completed: true,
            time_s: 8.0,
            time_limit_s: 300.0,
            mode_switches: 0,
            switching_time_s: 0.0,
            collisions: 0,
            ended_by: None,
            commands: Vec::new(),
            mode_changes: Vec::new(),
            stops: Vec::new(),
            classifier: Default::default(),
            stability: user.stability,
            autonomy: crate::autonomy::Condition::Teleop,
            assist: Default::default(),
            contact_rest_s: None,
        };
        let u2 = postcard::to_stdvec(&user).unwrap();
        let t2 = postcard::to_stdvec(&trial).unwrap();
        let u1 = u2[..u2.len() - 1].to_vec();
        // v1 had neither `autonomy` and `assist` (four zero bytes) nor v4's `contact_rest_s`
        // (`None`, one zero byte)
        let t1 = t2[..t2.len() - 5].to_vec();
        (user, trial, u1, t1)
    }

    #[test]
    fn a_v1_database_is_migrated_keeping_its_data_and_rerunning_is_harmless() {
        let (user, trial, u1, t1) = v1_and_v2_records();
        // crashed: the v1 → v2 migration had run once before a crash kept its version from
        // being recorded, so opening runs it again on records it already migrated
        for crashed in [false, true] {
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("v1");
            {
                // a v1 database as v1 wrote it: its trees, counters, version 1, a user, a trial
                let db = sled::open(&path).unwrap();
                (schema::MIGRATIONS[0].apply)(&db).unwrap();
                let meta = db.open_tree(tree::META).unwrap();
                meta.insert(meta_key::SCHEMA_VERSION, &1u32.to_be_bytes())
                    .unwrap();
                meta.insert(meta_key::NEXT_SESSION_ID, &9u64.to_be_bytes())
                    .unwrap();
                db.open_tree(tree::USERS)
                    .unwrap()
                    .insert("p01", u1.clone())
                    .unwrap();
                db.open_tree(tree::TASK_TRIALS)
                    .unwrap()
                    .insert("p01\0trial", t1.clone())
                    .unwrap();
                assert!(!db.tree_names().iter().any(|n| n == b"demonstrations"));
                if crashed {
                    (schema::MIGRATIONS[1].apply)(&db).unwrap();
                }
                db.flush().unwrap();
            }
            let s = open_at_current_version(&path, b"demonstrations");
            assert!(s.inner.meta.get(b"tree/demonstrations").unwrap().is_some());
            assert_eq!(s.next_id(meta_key::NEXT_SESSION_ID).unwrap(), 9);
            // every byte belongs to the current record: nothing appended twice
            fn exact<T: serde::de::DeserializeOwned>(v: &[u8]) -> T {
                let (t, rest) = postcard::take_from_bytes::<T>(v).unwrap();
                assert!(rest.is_empty(), "{} bytes left over", rest.len());
                t
            }
            let read_back = |s: &Store| {
                let u = s.inner.users.get("p01").unwrap().unwrap();
                let t = s.inner.task_trials.get("p01\0trial").unwrap().unwrap();
                (
                    exact::<crate::store::User>(&u),
                    exact::<crate::store::TaskTrialRecord>(&t),
                )
            };
            // the old records read with the defaults every v1 record had, and no contact time
            assert_eq!(
                read_back(&s),
                (user.clone(), trial.clone()),
                "crashed {crashed}"
            );
            assert_eq!(trial.contact_rest_s, None);
            // re-running the task trials' v4 migration (a crash before v4 was recorded) keeps
            // records
            let v4 = &schema::MIGRATIONS[3];
            assert_eq!(v4.from, 3);
            (v4.apply)(&s.inner.db).unwrap();
            assert_eq!(
                read_back(&s),
                (user.clone(), trial.clone()),
                "crashed {crashed}"
            );
        }
    }

    /// A database as version `v` wrote it: its trees, version `v`, user `p01` = `user`.
    fn database_at(path: &Path, v: u32, user: &crate::store::User) -> sled::Db {
        let db = sled::open(path).unwrap();
        for m in &schema::MIGRATIONS[..v as usize] {
            (m.apply)(&db).unwrap();
        }
        let meta = db.open_tree(tree::META).unwrap();
        meta.insert(meta_key::SCHEMA_VERSION, &v.to_be_bytes())
            .unwrap();
        db.open_tree(tree::USERS)
            .unwrap()
            .insert("p01", postcard::to_stdvec(user).unwrap())
            .unwrap();
        db
    }

    #[test]
    fn a_v5_database_gains_an_empty_activation_log_and_keeps_its_active_models() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v5");
        let (mut user, ..) = v1_and_v2_records();
        user.active_model.insert(crate::signal::Arm::Left, 3);
        {
            // a v5 database as v5 wrote it: every tree up to v5, version 5, a user whose left
            // arm decodes with model 3 (v5 did not log when it was activated)
            let db = database_at(&path, 5, &user);
            assert!(!db.tree_names().iter().any(|n| n == b"model_activations"));
            db.flush().unwrap();
        }
        let s = open_at_current_version(&path, b"model_activations");
        assert!(
            s.inner
                .meta
                .get(b"tree/model_activations")
                .unwrap()
                .is_some()
        );
        assert_eq!(s.user("p01").unwrap().unwrap(), user);
        assert!(s.model_activations("p01", None).unwrap().is_empty());
        // re-running the migration (a crash before v6 was recorded) is harmless
        (schema::MIGRATIONS[5].apply)(&s.inner.db).unwrap();
        assert_eq!(s.user("p01").unwrap().unwrap(), user);
    }

    #[test]
    fn v6_activations_gain_no_reason_and_rerunning_the_migration_is_harmless() {
        use crate::store::ModelActivation;
        use serde::Serialize;
        /// `ModelActivation` as v6 wrote it: no reason.
        #[derive(Serialize)]
        struct V6 {
            user: String,
            date: chrono::NaiveDate,
            arm: crate::signal::Arm,
            model_id: u64,
            previous: Option<u64>,
            at_utc: String,
        }
        let day = chrono::NaiveDate::from_ymd_opt(2026, 3, 2).unwrap();
        let v6 = V6 {
            user: "p01".into(),
            date: day,
            arm: crate::signal::Arm::Right,
            model_id: 4,
            previous: Some(2),
            at_utc: "2026-03-02T10:00:00Z".into(),
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v6");
        {
            let db = database_at(&path, 6, &v1_and_v2_records().0);
            db.open_tree(tree::MODEL_ACTIVATIONS)
                .unwrap()
                .insert(
                    schema::user_day_seq_key("p01", day, 0),
                    postcard::to_stdvec(&v6).unwrap(),
                )
                .unwrap();
            db.flush().unwrap();
        }
        let want = ModelActivation {
            user: "p01".into(),
            date: day,
            arm: crate::signal::Arm::Right,
            model_id: 4,
            previous: Some(2),
            at_utc: "2026-03-02T10:00:00Z".into(),
            reason: None,
        };
        let s = Store::open(&path).unwrap();
        assert_eq!(
            s.model_activations("p01", None).unwrap(),
            vec![want.clone()]
        );
        // a crash before v7 was recorded: the migration runs again on migrated entries
        let v7 = &schema::MIGRATIONS[6];
        assert_eq!(v7.from, 6);
        (v7.apply)(&s.inner.db).unwrap();
        assert_eq!(s.model_activations("p01", None).unwrap(), vec![want]);
    }

    #[test]
    fn store_handles_cross_threads() {
        fn send_sync<T: Send + Sync + Clone>() {}
        send_sync::<Store>();
    }

    #[test]
    fn unversioned_data_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("db");
        {
            let db = sled::open(&path).unwrap();
            db.open_tree("users").unwrap().insert("x", "y").unwrap();
            db.flush().unwrap();
        }
        let e = Store::open(&path).unwrap_err();
        assert!(e.to_string().contains("no schema version"), "{e}");
    }
}
