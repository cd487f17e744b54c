//! What the calibration screens (users, dashboard, donning, sessions) share: the database,
//! opened lazily; the selected user; the day; where fresh streams come from; the protocols; and
//! the event channel their background threads report into.

use std::fmt;
use std::path::PathBuf;
use std::sync::mpsc::SyncSender;

use chrono::NaiveDate;

use crate::live::LiveRunner;
use crate::paths::DataPaths;
use crate::protocol::Protocol;
use crate::protocol::motion_runner::MotionRunner;
use crate::protocol::runner::SessionRunner;
use crate::store::{Store, User};
use crate::tui::event::AppEvent;
use crate::tui::source::SourceSpec;

pub use crate::protocol::builtin::{COLLECTION_TOML, MVC_TOML, SCREENING_TOML};

/// The built-in screening protocol (every catalog gesture on both arms).
pub fn builtin_screening() -> Protocol {
    crate::protocol::builtin::screening()
}

/// The built-in MVC protocol.
pub fn builtin_mvc() -> Protocol {
    crate::protocol::builtin::mvc()
}

/// The built-in daily collection protocol.
pub fn builtin_collection() -> Protocol {
    crate::protocol::builtin::collection()
}

/// How the calibration screens are set up.
#[derive(Debug, Clone)]
pub struct CalibSetup {
    /// The database; `None`: the calibration screens say there is none.
    pub db: Option<PathBuf>,
    /// Where the donning check and sessions get a fresh stream; `None`: they cannot stream.
    pub source: Option<SourceSpec>,
    /// The day sessions and donnings are recorded on.
    pub today: NaiveDate,
    /// Mains frequency to notch.
    pub mains_hz: Option<f64>,
    /// The MVC protocol (default: the built-in one).
    pub mvc: Protocol,
    /// The collection protocol (default: the built-in daily calibration).
    pub collection: Protocol,
    /// The vocabulary screening protocol (default: the built-in one).
    pub screening: Protocol,
    /// With the simulated sleeves: run sessions this many times faster than real time.
    pub speed: Option<f64>,
}

impl CalibSetup {
    /// The built-in protocols in real time.
    pub fn new(db: Option<PathBuf>, source: Option<SourceSpec>, today: NaiveDate) -> Self {
        CalibSetup {
            db,
            source,
            today,
            mains_hz: Some(60.0),
            mvc: builtin_mvc(),
            collection: builtin_collection(),
            screening: builtin_screening(),
            speed: None,
        }
    }
}

/// State shared by the calibration screens.
pub struct Ctx {
    pub setup: CalibSetup,
    store: Option<Store>,
    /// The selected user (as of the last reload).
    pub user: Option<User>,
    /// Where background threads send their events; `None` (tests): nothing is started.
    pub tx: Option<SyncSender<AppEvent>>,
    /// Runners of sessions left while running: aborted, joined when the app is dropped.
    pub retired: Vec<SessionRunner>,
    /// Motion Tests left while running: cancelled, joined when the app is dropped.
    pub retired_motion: Vec<MotionRunner>,
    /// Live trials left while running: ended (and stored), joined when the app is dropped.
    pub retired_live: Vec<LiveRunner>,
}

impl fmt::Debug for Ctx {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Ctx")
            .field("setup", &self.setup)
            .field("store_open", &self.store.is_some())
            .field("user", &self.user.as_ref().map(|u| &u.id))
            .field("retired", &self.retired.len())
            .finish()
    }
}

impl Ctx {
    pub fn new(setup: CalibSetup) -> Self {
        Ctx {
            setup,
            store: None,
            user: None,
            tx: None,
            retired: Vec::new(),
            retired_motion: Vec::new(),
            retired_live: Vec::new(),
        }
    }

    /// The database, opened on first use; the error as one line when it cannot be opened (it is
    /// tried again next time).
    pub fn store(&mut self) -> Result<Store, String> {
        if let Some(s) = &self.store {
            return Ok(s.clone());
        }
        let Some(db) = &self.setup.db else {
            return Err("no database configured (pass --db PATH)".into());
        };
        match Store::open(db) {
            Ok(s) => {
                self.store = Some(s.clone());
                Ok(s)
            }
            Err(e) => Err(e.to_string()),
        }
    }

    /// The open database, if it has been opened.
    pub fn opened_store(&self) -> Option<&Store> {
        self.store.as_ref()
    }

    /// Where recordings go, beside the database.
    pub fn paths(&self) -> Result<DataPaths, String> {
        let db = self.setup.db.as_deref().ok_or("no database configured")?;
        DataPaths::resolve(Some(db)).map_err(|e| e.to_string())
    }

    /// Reloads the selected user from the database (after an MVC session changed it).
    pub fn reload_user(&mut self) -> Result<(), String> {
        let Some(id) = self.user.as_ref().map(|u| u.id.clone()) else {
            return Ok(());
        };
        let store = self.store()?;
        self.user = store.user(&id).map_err(|e| e.to_string())?;
        Ok(())
    }
}

/// Now, RFC 3339 in UTC, as the store's records keep time.
pub fn now_utc() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_protocols_parse_and_a_missing_database_is_an_error_not_a_panic() {
        assert_eq!(builtin_mvc().name, "mvc");
        assert_eq!(builtin_collection().name, "daily-calibration");
        assert_eq!(builtin_screening().name, "screening");
        let mut c = Ctx::new(CalibSetup::new(
            None,
            None,
            NaiveDate::from_ymd_opt(2026, 12, 14).unwrap(),
        ));
        assert!(c.store().unwrap_err().contains("no database"));
    }
}
