//! Teleoperation demonstrations for learned mode switching (paper 000): tree `demonstrations`,
//! key `user \0 task \0 index u32 BE`, value postcard [`Demonstration`].
//!
//! The key's seq is the demonstration's own `index` (its order among the user's
//! demonstrations of the task), so a demonstration is stored once: adding an index that exists
//! is refused. Simulated demonstrators (`sim-user1`, …) are not enrolled users, so the user id
//! is validated but need not be in `users`.

use super::Store;
use super::error::StoreError;
use super::records::validate_user_id;
use super::schema;
use crate::autonomy::modeswitch::Demonstration;

/// Task ids in keys: like user ids (no `\0`, so `user \0 task \0` is an exact prefix).
fn validate_task(task: &str) -> Result<(), StoreError> {
    let ok = !task.is_empty()
        && task.len() <= 64
        && task
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if ok {
        Ok(())
    } else {
        Err(StoreError::Invalid(format!(
            "invalid task id '{task}': use 1-64 letters, digits, '_' or '-'"
        )))
    }
}

/// `user \0 task \0`.
fn user_task_prefix(user: &str, task: &str) -> Vec<u8> {
    let mut k = schema::user_prefix(user);
    k.extend_from_slice(task.as_bytes());
    k.push(0);
    k
}

/// `user \0 task \0 index BE`.
pub fn demonstration_key(user: &str, task: &str, index: u32) -> Vec<u8> {
    let mut k = user_task_prefix(user, task);
    k.extend_from_slice(&index.to_be_bytes());
    k
}

fn render_key(key: &[u8]) -> String {
    let mut parts = key.splitn(3, |b| *b == 0);
    let user = String::from_utf8_lossy(parts.next().unwrap_or_default()).to_string();
    let task = String::from_utf8_lossy(parts.next().unwrap_or_default()).to_string();
    let seq = parts
        .next()
        .and_then(|b| <[u8; 4]>::try_from(b).ok())
        .map(|b| format!("#{}", u32::from_be_bytes(b)))
        .unwrap_or_else(|| "?".into());
    format!("demonstrations/{user}/{task}/{seq}")
}

impl Store {
    /// Stores a demonstration durably; refuses an existing (user, task, index) and samples
    /// with non-finite values.
    pub fn add_demonstration(&self, d: &Demonstration) -> Result<(), StoreError> {
        validate_user_id(&d.user)?;
        validate_task(&d.task)?;
        if let Some(i) = d.samples.iter().position(|s| {
            !(s.t_s.is_finite()
                && s.ee_position_m
                    .iter()
                    .chain(&s.ee_orientation_wxyz)
                    .chain(&s.goal_position_m)
                    .chain(&s.goal_orientation_wxyz)
                    .all(|v| v.is_finite()))
        }) {
            return Err(StoreError::Invalid(format!(
                "demonstration {}/{}/#{}: sample {i} has a non-finite value",
                d.user, d.task, d.index
            )));
        }
        let value = schema::encode("demonstration", d)?;
        let key = demonstration_key(&d.user, &d.task, d.index);
        let _g = self.lock();
        let prev = self
            .inner
            .demonstrations
            .compare_and_swap(key, None as Option<&[u8]>, Some(value))
            .map_err(|e| self.db_err(e))?;
        if prev.is_err() {
            return Err(StoreError::Invalid(format!(
                "demonstration {}/{}/#{} already exists",
                d.user, d.task, d.index
            )));
        }
        self.sync()
    }

    /// A user's demonstrations (of one task, or all), by task then index.
    pub fn demonstrations(
        &self,
        user: &str,
        task: Option<&str>,
    ) -> Result<Vec<Demonstration>, StoreError> {
        validate_user_id(user)?;
        let prefix = match task {
            Some(t) => {
                validate_task(t)?;
                user_task_prefix(user, t)
            }
            None => schema::user_prefix(user),
        };
        self.inner
            .demonstrations
            .scan_prefix(prefix)
            .map(|kv| {
                let (k, v) = kv.map_err(|e| self.db_err(e))?;
                schema::decode("demonstration", || render_key(&k), &v)
            })
            .collect()
    }

    /// The users with demonstrations, sorted.
    pub fn demonstration_users(&self) -> Result<Vec<String>, StoreError> {
        let mut users: Vec<String> = Vec::new();
        for kv in self.inner.demonstrations.iter() {
            let (k, _) = kv.map_err(|e| self.db_err(e))?;
            let user = k.split(|b| *b == 0).next().unwrap_or_default();
            let user = String::from_utf8_lossy(user).to_string();
            if users.last() != Some(&user) {
                users.push(user);
            }
        }
        Ok(users)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autonomy::modeswitch::{DemoSample, DemoSource, ModeClass};

    fn demo(user: &str, task: &str, index: u32) -> Demonstration {
        Demonstration {
            user: user.into(),
            task: task.into(),
            index,
            source: DemoSource::Simulated("translate-first".into()),
            samples: (0..3)
                .map(|i| DemoSample {
                    t_s: i as f64 * 0.1,
                    ee_position_m: [0.1, 0.2, 0.3 + i as f64],
                    ee_orientation_wxyz: [1.0, 0.0, 0.0, 0.0],
                    goal_position_m: [0.0, 0.0, 1.0],
                    goal_orientation_wxyz: [0.0, 1.0, 0.0, 0.0],
                    mode: if i == 2 {
                        ModeClass::Wrist
                    } else {
                        ModeClass::Translation
                    },
                })
                .collect(),
        }
    }

    #[test]
    fn demonstrations_round_trip_by_user_and_task_in_index_order() {
        let dir = tempfile::tempdir().unwrap();
        let s = Store::open(&dir.path().join("db")).unwrap();
        for (u, t, i) in [
            ("a", "top", 1),
            ("a", "side", 0),
            ("a", "top", 0),
            ("a-b", "top", 0),
            ("ab", "top", 0),
        ] {
            s.add_demonstration(&demo(u, t, i)).unwrap();
        }
        let a = s.demonstrations("a", None).unwrap();
        let ids: Vec<_> = a.iter().map(|d| (d.task.as_str(), d.index)).collect();
        assert_eq!(ids, [("side", 0), ("top", 0), ("top", 1)]);
        assert_eq!(a[2], demo("a", "top", 1));
        assert_eq!(s.demonstrations("a", Some("top")).unwrap().len(), 2);
        assert!(s.demonstrations("nobody", None).unwrap().is_empty());
        assert_eq!(s.demonstration_users().unwrap(), ["a", "a-b", "ab"]);
        let e = s.add_demonstration(&demo("a", "top", 1)).unwrap_err();
        assert!(e.to_string().contains("already exists"), "{e}");
        assert!(s.add_demonstration(&demo("a", "bad\0task", 0)).is_err());
        let mut bad = demo("a", "top", 9);
        bad.samples[1].ee_position_m[0] = f64::NAN;
        assert!(s.add_demonstration(&bad).is_err());
        assert!(matches!(
            s.add_demonstration(&demo("a b", "top", 0)),
            Err(StoreError::InvalidUserId { .. })
        ));
    }

    #[test]
    fn garbage_is_corrupt_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let s = Store::open(&dir.path().join("db")).unwrap();
        s.inner
            .demonstrations
            .insert(demonstration_key("a", "top", 3), &[0xff, 0xff][..])
            .unwrap();
        let e = s.demonstrations("a", None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "corrupt demonstration record at demonstrations/a/top/#3: it does not decode; restore the database from a backup"
        );
    }
}
