//! Users, their study days and their recalibration log.

use chrono::NaiveDate;

use crate::control::ModeMapping;
use crate::gesture::Gesture;

use super::Store;
use super::error::StoreError;
use super::records::{Day, DonningRecord, RecalibrationEvent, User, validate_user_id};
use super::schema::{self, date_text};
use super::text;

/// A display name is one line of 1 to [`text::MAX_NAME_CHARS`] characters.
fn check_display_name(u: &User) -> Result<(), StoreError> {
    let what = format!("user {}'s display name", u.id);
    if u.display_name.trim().is_empty() {
        return Err(StoreError::Invalid(format!("{what} is empty")));
    }
    text::check_line(&what, &u.display_name, text::MAX_NAME_CHARS)
}

impl Store {
    /// Adds a user; refuses an invalid or existing id.
    pub fn create_user(&self, u: &User) -> Result<(), StoreError> {
        validate_user_id(&u.id)?;
        check_display_name(u)?;
        let value = schema::encode("user", u)?;
        let _g = self.lock();
        let prev = self
            .inner
            .users
            .compare_and_swap(schema::user_key(&u.id), None as Option<&[u8]>, Some(value))
            .map_err(|e| self.db_err(e))?;
        if prev.is_err() {
            return Err(StoreError::UserExists { id: u.id.clone() });
        }
        self.sync()
    }

    /// The user with this id, if any.
    pub fn user(&self, id: &str) -> Result<Option<User>, StoreError> {
        validate_user_id(id)?;
        self.inner
            .users
            .get(schema::user_key(id))
            .map_err(|e| self.db_err(e))?
            .map(|v| schema::decode("user", || format!("users/{id}"), &v))
            .transpose()
    }

    /// All users, sorted by id.
    pub fn users(&self) -> Result<Vec<User>, StoreError> {
        self.inner
            .users
            .iter()
            .map(|kv| {
                let (k, v) = kv.map_err(|e| self.db_err(e))?;
                schema::decode(
                    "user",
                    || format!("users/{}", String::from_utf8_lossy(&k)),
                    &v,
                )
            })
            .collect()
    }

    /// Replaces a stored user (same id); refuses an unknown one.
    pub fn update_user(&self, u: &User) -> Result<(), StoreError> {
        validate_user_id(&u.id)?;
        check_display_name(u)?;
        let value = schema::encode("user", u)?;
        let _g = self.lock();
        self.require_user(&u.id)?;
        self.inner
            .users
            .insert(schema::user_key(&u.id), value)
            .map_err(|e| self.db_err(e))?;
        self.sync()
    }

    /// Replaces the user's mode mapping with `mapping` (a template's, after a vocabulary
    /// change), refusing one that binds a gesture outside the user's vocabulary or leaves a
    /// mode without motion; the stored user is unchanged then.
    pub fn set_mapping(&self, id: &str, mapping: &ModeMapping) -> Result<User, StoreError> {
        let mut u = self
            .user(id)?
            .ok_or_else(|| StoreError::UnknownUser { id: id.to_string() })?;
        let problems = mapping.problems(&u.vocabulary);
        if !problems.is_empty() {
            let vocab: Vec<String> = u
                .vocabulary
                .iter()
                .map(|(arm, g)| format!("{} {}", arm.name(), Gesture::list(g)))
                .collect();
            return Err(StoreError::Invalid(format!(
                "the mapping does not fit user {id}'s vocabulary ({}): {}",
                vocab.join("; "),
                problems.join("; ")
            )));
        }
        u.mapping = mapping.clone();
        self.update_user(&u)?;
        Ok(u)
    }

    /// Fails with `UnknownUser` (or `InvalidUserId`) unless `id` is stored.
    pub(super) fn require_user(&self, id: &str) -> Result<(), StoreError> {
        validate_user_id(id)?;
        let exists = self
            .inner
            .users
            .contains_key(schema::user_key(id))
            .map_err(|e| self.db_err(e))?;
        if exists {
            Ok(())
        } else {
            Err(StoreError::UnknownUser { id: id.to_string() })
        }
    }

    /// Creates or replaces the user's record of `d.date`.
    pub fn put_day(&self, user: &str, d: &Day) -> Result<(), StoreError> {
        schema::check_date(d.date)?;
        text::check_line(
            &format!("the notes field of {}", date_text(d.date)),
            &d.notes,
            text::MAX_NOTE_CHARS,
        )?;
        let value = schema::encode("day", d)?;
        let _g = self.lock();
        self.require_user(user)?;
        self.inner
            .days
            .insert(schema::day_key(user, d.date), value)
            .map_err(|e| self.db_err(e))?;
        self.sync()
    }

    /// The user's record of `date`, if any.
    pub fn day(&self, user: &str, date: NaiveDate) -> Result<Option<Day>, StoreError> {
        self.require_user(user)?;
        schema::check_date(date)?;
        self.inner
            .days
            .get(schema::day_key(user, date))
            .map_err(|e| self.db_err(e))?
            .map(|v| schema::decode("day", || format!("days/{user}/{}", date_text(date)), &v))
            .transpose()
    }

    /// The user's days, by date.
    pub fn days(&self, user: &str) -> Result<Vec<Day>, StoreError> {
        self.require_user(user)?;
        self.inner
            .days
            .scan_prefix(schema::user_prefix(user))
            .map(|kv| {
                let (k, v) = kv.map_err(|e| self.db_err(e))?;
                schema::decode("day", || render_user_key("days", &k), &v)
            })
            .collect()
    }

    /// Logs a recalibration (after the user's others of that day).
    pub fn add_recalibration(&self, e: &RecalibrationEvent) -> Result<u32, StoreError> {
        text::check_line("the recalibration's note", &e.note, text::MAX_NOTE_CHARS)?;
        self.append_per_day(
            &self.inner.recalibrations,
            "recalibration",
            &e.user,
            e.date,
            e,
        )
    }

    /// The user's recalibrations (of one day, or all), in date then logging order.
    pub fn recalibrations(
        &self,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<RecalibrationEvent>, StoreError> {
        self.scan_per_day(
            &self.inner.recalibrations,
            "recalibration",
            "recalibrations",
            user,
            date,
        )
    }

    /// Records a donning check (after the user's others of that day).
    pub fn add_donning(&self, d: &DonningRecord) -> Result<u32, StoreError> {
        self.append_per_day(&self.inner.donnings, "donning", &d.user, d.date, d)
    }

    /// The user's donning checks (of one day, or all), in date then recording order.
    pub fn donnings(
        &self,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<DonningRecord>, StoreError> {
        self.scan_per_day(&self.inner.donnings, "donning", "donnings", user, date)
    }

    /// The verdicts of the user's last donning check on `date`: the baseline of that day's
    /// live contact gate ([`crate::control::ContactGate`]); `None` without a check.
    pub fn contact_baseline(
        &self,
        user: &str,
        date: NaiveDate,
    ) -> Result<Option<Vec<crate::signal::quality::ContactVerdict>>, StoreError> {
        Ok(self.donnings(user, Some(date))?.pop().map(|d| d.verdicts))
    }

    /// Appends a record under `user \0 date \0 next seq` of a per-day log tree, durably.
    pub(super) fn append_per_day<T: serde::Serialize>(
        &self,
        tree: &sled::Tree,
        what: &'static str,
        user: &str,
        date: NaiveDate,
        record: &T,
    ) -> Result<u32, StoreError> {
        schema::check_date(date)?;
        let value = schema::encode(what, record)?;
        let _g = self.lock();
        self.require_user(user)?;
        let seq = self.next_seq(tree, user, date)?;
        tree.insert(schema::user_day_seq_key(user, date, seq), value)
            .map_err(|e| self.db_err(e))?;
        self.sync()?;
        Ok(seq)
    }

    /// A per-day log's records of one user (one day, or all), in date then seq order.
    pub(super) fn scan_per_day<T: serde::de::DeserializeOwned>(
        &self,
        tree: &sled::Tree,
        what: &'static str,
        tree_name: &'static str,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<T>, StoreError> {
        Ok(self
            .scan_per_day_with_seq(tree, what, tree_name, user, date)?
            .into_iter()
            .map(|(_, r)| r)
            .collect())
    }

    /// [`Self::scan_per_day`] with each record's seq within its day, read from its key (what
    /// other records refer to it by).
    pub(super) fn scan_per_day_with_seq<T: serde::de::DeserializeOwned>(
        &self,
        tree: &sled::Tree,
        what: &'static str,
        tree_name: &'static str,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<(u32, T)>, StoreError> {
        self.require_user(user)?;
        let prefix = schema::user_or_day_prefix(user, date)?;
        tree.scan_prefix(prefix)
            .map(|kv| {
                let (k, v) = kv.map_err(|e| self.db_err(e))?;
                let key = || render_user_key(tree_name, &k);
                let seq = schema::seq_of_key(&k).ok_or_else(|| StoreError::Corrupt {
                    what: "day sequence key",
                    key: key(),
                })?;
                Ok((seq, schema::decode(what, key, &v)?))
            })
            .collect()
    }

    /// 1 + the highest seq stored under `user \0 date \0` in `tree` (1 for the first).
    pub(super) fn next_seq(
        &self,
        tree: &sled::Tree,
        user: &str,
        date: NaiveDate,
    ) -> Result<u32, StoreError> {
        let last = tree
            .scan_prefix(schema::user_day_prefix(user, date))
            .next_back()
            .transpose()
            .map_err(|e| self.db_err(e))?;
        match last {
            None => Ok(1),
            Some((k, _)) => schema::seq_of_key(&k)
                .and_then(|s| s.checked_add(1))
                .ok_or_else(|| StoreError::Corrupt {
                    what: "day sequence key",
                    key: render_user_key("", &k),
                }),
        }
    }
}

/// `tree/user/date[/#seq]` for error messages.
pub(super) fn render_user_key(tree: &str, key: &[u8]) -> String {
    let mut parts = key.splitn(3, |b| *b == 0);
    let user = String::from_utf8_lossy(parts.next().unwrap_or_default());
    let date = String::from_utf8_lossy(parts.next().unwrap_or_default());
    let mut s = format!("{tree}/{user}/{date}");
    if let Some(seq) = parts.next() {
        match <[u8; 4]>::try_from(seq) {
            Ok(b) => s.push_str(&format!("/#{}", u32::from_be_bytes(b))),
            Err(_) => s.push_str(&format!("/{seq:02x?}")),
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::ProfileTemplate;
    use crate::store::records::{Phase, RecalibrationReason};

    fn store() -> (tempfile::TempDir, Store) {
        let dir = tempfile::tempdir().unwrap();
        let s = Store::open(&dir.path().join("db")).unwrap();
        (dir, s)
    }

    fn user(id: &str) -> User {
        let t = ProfileTemplate::builtin("demo").unwrap();
        User::from_template(id, "Someone", &t, "2025-01-01T00:00:00Z".into()).unwrap()
    }

    fn date(d: u32) -> NaiveDate {
        NaiveDate::from_ymd_opt(2025, 3, d).unwrap()
    }

    #[test]
    fn users_round_trip_and_ids_are_unique() {
        let (_d, s) = store();
        let mut u = user("p01");
        s.create_user(&u).unwrap();
        assert_eq!(s.user("p01").unwrap(), Some(u.clone()));
        let e = s.create_user(&u).unwrap_err();
        assert_eq!(e.to_string(), "user 'p01' already exists");
        u.display_name = "Renamed".into();
        s.update_user(&u).unwrap();
        assert_eq!(s.user("p01").unwrap().unwrap().display_name, "Renamed");
        let e = s.update_user(&user("p02")).unwrap_err();
        assert!(matches!(e, StoreError::UnknownUser { .. }), "{e}");
        assert!(s.user("nobody").unwrap().is_none());
    }

    #[test]
    fn names_and_notes_are_one_bounded_line_and_a_refusal_stores_nothing() {
        let (_d, s) = store();
        let mut u = user("p01");
        u.display_name = "x".repeat(81);
        let e = s.create_user(&u).unwrap_err().to_string();
        assert!(e.contains("p01's display name is 81 characters"), "{e}");
        assert!(s.user("p01").unwrap().is_none(), "nothing stored");
        u.display_name = "  ".into();
        assert!(
            s.create_user(&u)
                .unwrap_err()
                .to_string()
                .contains("is empty")
        );
        s.create_user(&user("p01")).unwrap();
        u.display_name = "Jo\nDoe".into();
        assert!(s.update_user(&u).is_err());
        assert_eq!(s.user("p01").unwrap().unwrap().display_name, "Someone");
        let day = |notes: String| Day {
            date: date(2),
            phase: Phase::Exploratory,
            notes,
        };
        s.put_day("p01", &day("sleeve re-donned at 10:40".into()))
            .unwrap();
        let e = s
            .put_day("p01", &day("a\tb".into()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("the notes field of 2025-03-02 holds a control character"),
            "{e}"
        );
        let e = s
            .put_day("p01", &day("n".repeat(text::MAX_NOTE_CHARS + 1)))
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most 1000"), "{e}");
        assert_eq!(
            s.day("p01", date(2)).unwrap().unwrap().notes,
            "sleeve re-donned at 10:40"
        );
        let e = s
            .add_recalibration(&RecalibrationEvent {
                user: "p01".into(),
                date: date(2),
                at_utc: "t".into(),
                reason: RecalibrationReason::Other,
                note: "two\nlines".into(),
            })
            .unwrap_err()
            .to_string();
        assert!(e.contains("the recalibration's note holds"), "{e}");
        assert!(s.recalibrations("p01", None).unwrap().is_empty());
    }

    #[test]
    fn recalibration_seqs_keep_logging_order() {
        let (_d, s) = store();
        s.create_user(&user("p01")).unwrap();
        for (i, reason) in [RecalibrationReason::Fatigue, RecalibrationReason::Other]
            .into_iter()
            .enumerate()
        {
            let e = RecalibrationEvent {
                user: "p01".into(),
                date: date(2),
                at_utc: format!("t{i}"),
                reason,
                note: String::new(),
            };
            s.add_recalibration(&e).unwrap();
        }
        let got = s.recalibrations("p01", Some(date(2))).unwrap();
        assert_eq!(
            got.iter().map(|e| e.at_utc.as_str()).collect::<Vec<_>>(),
            ["t0", "t1"]
        );
        assert!(s.recalibrations("p01", Some(date(3))).unwrap().is_empty());
        s.put_day(
            "p01",
            &Day {
                date: date(2),
                phase: Phase::Exploratory,
                notes: String::new(),
            },
        )
        .unwrap();
        assert_eq!(s.days("p01").unwrap().len(), 1);
    }

    #[test]
    fn key_rendering_names_user_date_and_seq() {
        let k = schema::user_day_seq_key("p01", date(2), 3);
        assert_eq!(
            render_user_key("recalibrations", &k),
            "recalibrations/p01/2025-03-02/#3"
        );
        assert_eq!(
            render_user_key("days", &schema::day_key("p01", date(2))),
            "days/p01/2025-03-02"
        );
    }
}
