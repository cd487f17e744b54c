//! Collection sessions, their trials and the trials' kept windows.

use chrono::NaiveDate;
use sled::Transactional;
use sled::transaction::{ConflictableTransactionError, TransactionError};

use super::Store;
use super::error::StoreError;
use super::records::{CollectionSession, Heatmap, SessionId, SessionStatus, Trial};
use super::schema::{self, date_text, meta_key};
use super::users::render_user_key;

fn tx_err(s: &Store, e: TransactionError<StoreError>) -> StoreError {
    match e {
        TransactionError::Abort(e) => e,
        TransactionError::Storage(e) => s.db_err(e),
    }
}

impl Store {
    /// Stores a new session, assigning its id (next in the database) and `seq_in_day` (next
    /// for its user and date, from 1); returns it as stored. Durable on return.
    pub fn begin_session(&self, s: CollectionSession) -> Result<CollectionSession, StoreError> {
        schema::check_date(s.date)?;
        let _g = self.lock();
        self.require_user(&s.user)?;
        let id = self.next_id(meta_key::NEXT_SESSION_ID)?;
        let seq = self.next_seq(&self.inner.sessions_by_user_day, &s.user, s.date)?;
        let s = CollectionSession {
            id,
            seq_in_day: seq,
            ..s
        };
        let value = schema::encode("session", &s)?;
        let index_key = schema::user_day_seq_key(&s.user, s.date, seq);
        let i = &self.inner;
        (&i.meta, &i.sessions, &i.sessions_by_user_day)
            .transaction(|(meta, sessions, index)| {
                meta.insert(meta_key::NEXT_SESSION_ID, &(id + 1).to_be_bytes())?;
                sessions.insert(&schema::session_key(id), value.as_slice())?;
                index.insert(index_key.as_slice(), &schema::session_key(id))?;
                Ok::<_, ConflictableTransactionError<StoreError>>(())
            })
            .map_err(|e| tx_err(self, e))?;
        self.sync()?;
        Ok(s)
    }

    /// The session with this id, if any.
    pub fn session(&self, id: SessionId) -> Result<Option<CollectionSession>, StoreError> {
        self.inner
            .sessions
            .get(schema::session_key(id))
            .map_err(|e| self.db_err(e))?
            .map(|v| schema::decode("session", || format!("sessions/{id}"), &v))
            .transpose()
    }

    fn require_session(&self, id: SessionId) -> Result<CollectionSession, StoreError> {
        self.session(id)?.ok_or(StoreError::UnknownSession { id })
    }

    /// The user's sessions (of one day, or all), by date then seq.
    pub fn sessions(
        &self,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<CollectionSession>, StoreError> {
        self.require_user(user)?;
        let prefix = schema::user_or_day_prefix(user, date)?;
        self.inner
            .sessions_by_user_day
            .scan_prefix(prefix)
            .map(|kv| {
                let (k, v) = kv.map_err(|e| self.db_err(e))?;
                let key = || render_user_key("sessions_by_user_day", &k);
                let id = schema::be_u64(&v).ok_or_else(|| StoreError::Corrupt {
                    what: "session index",
                    key: key(),
                })?;
                self.session(id)?.ok_or_else(|| StoreError::Corrupt {
                    what: "session index",
                    key: format!("{} (no session {id})", key()),
                })
            })
            .collect()
    }

    /// Replaces a stored session (status, end time, notes, recording…). Its id, user, date
    /// and seq are its keys and cannot change. Durable on return.
    pub fn update_session(&self, s: &CollectionSession) -> Result<(), StoreError> {
        let value = schema::encode("session", s)?;
        let _g = self.lock();
        let old = self.require_session(s.id)?;
        if (old.user.as_str(), old.date, old.seq_in_day) != (s.user.as_str(), s.date, s.seq_in_day)
        {
            return Err(StoreError::Invalid(format!(
                "session {}: user, date and seq_in_day cannot change (stored {} {} #{}, given {} {} #{})",
                s.id,
                old.user,
                date_text(old.date),
                old.seq_in_day,
                s.user,
                s.date,
                s.seq_in_day
            )));
        }
        self.inner
            .sessions
            .insert(schema::session_key(s.id), value)
            .map_err(|e| self.db_err(e))?;
        self.sync()
    }

    /// Atomically stores the trial and its kept windows (one sled transaction over the trees)
    /// and flushes to disk before returning: a completed trial survives kill -9, and a trial is
    /// never visible without all of its windows.
    ///
    /// Refuses a trial index the session already has (leaving the stored one untouched), an
    /// unknown session, one not in progress, and heatmaps that are not 256 values.
    pub fn commit_trial(
        &self,
        session: SessionId,
        t: &Trial,
        windows: &[Heatmap],
    ) -> Result<(), StoreError> {
        let trial_value = schema::encode("trial", t)?;
        let mut window_values = Vec::with_capacity(windows.len());
        for (w, h) in windows.iter().enumerate() {
            let w = u32::try_from(w)
                .map_err(|_| StoreError::Invalid("a trial has too many windows".into()))?;
            let bytes = schema::encode_heatmap(h).map_err(|e| {
                StoreError::Invalid(format!(
                    "session {session} trial {} window {w}: {e}",
                    t.index
                ))
            })?;
            window_values.push((schema::window_key(session, t.index, w), bytes));
        }
        let trial_key = schema::trial_key(session, t.index);
        let _g = self.lock();
        let s = self.require_session(session)?;
        if s.status != SessionStatus::InProgress {
            return Err(StoreError::SessionNotInProgress {
                id: session,
                status: s.status,
            });
        }
        let i = &self.inner;
        (&i.trials, &i.windows)
            .transaction(|(trials, wins)| {
                if trials.get(trial_key)?.is_some() {
                    return Err(ConflictableTransactionError::Abort(
                        StoreError::TrialExists {
                            session,
                            index: t.index,
                        },
                    ));
                }
                trials.insert(&trial_key, trial_value.as_slice())?;
                for (k, v) in &window_values {
                    wins.insert(k, v.as_slice())?;
                }
                Ok(())
            })
            .map_err(|e| tx_err(self, e))?;
        self.sync()
    }

    /// The session's trials, by index.
    pub fn trials(&self, session: SessionId) -> Result<Vec<Trial>, StoreError> {
        self.require_session(session)?;
        self.inner
            .trials
            .scan_prefix(schema::session_key(session))
            .map(|kv| {
                let (k, v) = kv.map_err(|e| self.db_err(e))?;
                schema::decode("trial", || render_numeric_key("trials", &k), &v)
            })
            .collect()
    }

    /// One trial's kept windows, in time order.
    pub fn trial_windows(
        &self,
        session: SessionId,
        trial: u32,
    ) -> Result<Vec<Heatmap>, StoreError> {
        let key = schema::trial_key(session, trial);
        if !self
            .inner
            .trials
            .contains_key(key)
            .map_err(|e| self.db_err(e))?
        {
            self.require_session(session)?;
            return Err(StoreError::UnknownTrial {
                session,
                index: trial,
            });
        }
        self.inner
            .windows
            .scan_prefix(key)
            .map(|kv| {
                let (k, v) = kv.map_err(|e| self.db_err(e))?;
                schema::decode_heatmap(&v).ok_or_else(|| StoreError::Corrupt {
                    what: "heatmap",
                    key: render_numeric_key("windows", &k),
                })
            })
            .collect()
    }
}

/// `tree/session N trial N window N` for error messages.
fn render_numeric_key(tree: &str, k: &[u8]) -> String {
    let mut s = tree.to_string();
    if let Some(id) = k.get(..8).and_then(schema::be_u64) {
        s.push_str(&format!("/session {id}"));
    }
    for (name, range) in [("trial", 8..12), ("window", 12..16)] {
        if let Some(b) = k.get(range).and_then(|b| <[u8; 4]>::try_from(b).ok()) {
            s.push_str(&format!(" {name} {}", u32::from_be_bytes(b)));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numeric_keys_render_readably() {
        assert_eq!(
            render_numeric_key("windows", &schema::window_key(3, 4, 5)),
            "windows/session 3 trial 4 window 5"
        );
        assert_eq!(
            render_numeric_key("trials", &schema::trial_key(3, 4)),
            "trials/session 3 trial 4"
        );
    }
}
