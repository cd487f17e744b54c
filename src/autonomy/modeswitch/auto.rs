//! Online automatic mode switching with hysteresis: a pure state machine fed the classifier's
//! prediction, the user's current mode class and the time (ms).
//!
//! 1. The prediction must differ from the current mode's class for `hold_ms` without a break
//!    (flicker of the classifier restarts the count).
//! 2. Then a switch is *pending*: [`AutoSwitchEvent::Pending`] announces the class and the
//!    time it will happen (`notice_ms` later), so the screen can show it first.
//! 3. If the prediction goes back to the current class (or the user switches by hand) before
//!    then, [`AutoSwitchEvent::Cancelled`]; otherwise at that time [`AutoSwitchEvent::Switch`].
//! 4. After any switch (automatic or manual) nothing is proposed for `refractory_ms`, so the
//!    robot never ping-pongs between modes.
//!
//! The caller applies `Switch(to)` (Wrist → the wrist mode; Translation → the translation mode
//! the user last had) and keeps the user's authority: a manual switch always wins.

use serde::{Deserialize, Serialize};

use super::demo::ModeClass;

/// Timing of the hysteresis (ms).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AutoSwitchParams {
    /// How long a differing prediction must persist before a switch is announced. 600 ms is
    /// six 10 Hz command slots, longer than the classifier's flicker at a boundary.
    pub hold_ms: f64,
    /// How long the announcement is shown before the switch: time to read it and object
    /// (the two-hand chord takes ≈ 0.2 s to hold).
    pub notice_ms: f64,
    /// No new proposal for this long after any switch.
    pub refractory_ms: f64,
}

impl Default for AutoSwitchParams {
    fn default() -> Self {
        AutoSwitchParams {
            hold_ms: 600.0,
            notice_ms: 1000.0,
            refractory_ms: 3000.0,
        }
    }
}

/// What an update decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AutoSwitchEvent {
    None,
    /// A switch to `to` will happen at `at_ms` unless cancelled.
    Pending {
        to: ModeClass,
        at_ms: f64,
    },
    /// The pending switch will not happen.
    Cancelled,
    /// Switch to `to` now.
    Switch(ModeClass),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Idle,
    /// The prediction has differed since `since_ms`.
    Holding {
        to: ModeClass,
        since_ms: f64,
    },
    Pending {
        to: ModeClass,
        at_ms: f64,
    },
}

/// The automatic switcher of one live session.
#[derive(Debug, Clone)]
pub struct AutoSwitch {
    params: AutoSwitchParams,
    enabled: bool,
    state: State,
    last_switch_ms: Option<f64>,
    last_current: Option<ModeClass>,
    last_now_ms: f64,
}

impl AutoSwitch {
    pub fn new(params: AutoSwitchParams) -> Self {
        AutoSwitch {
            params,
            enabled: true,
            state: State::Idle,
            last_switch_ms: None,
            last_current: None,
            last_now_ms: f64::NEG_INFINITY,
        }
    }

    pub fn params(&self) -> AutoSwitchParams {
        self.params
    }

    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Turns automatic switching on or off (per profile); off drops any pending switch (the
    /// caller clears its announcement).
    pub fn set_enabled(&mut self, on: bool) {
        self.enabled = on;
        if !on {
            self.state = State::Idle;
        }
    }

    /// The pending switch, if any (for redrawing the announcement).
    pub fn pending(&self) -> Option<(ModeClass, f64)> {
        match self.state {
            State::Pending { to, at_ms } => Some((to, at_ms)),
            _ => None,
        }
    }

    /// One step: `predicted` is the classifier's class now, `current` the user's mode class.
    /// Time that goes backwards or is not finite is ignored (the event is `None`).
    pub fn update(
        &mut self,
        now_ms: f64,
        predicted: ModeClass,
        current: ModeClass,
    ) -> AutoSwitchEvent {
        if !now_ms.is_finite() || now_ms < self.last_now_ms {
            return AutoSwitchEvent::None;
        }
        self.last_now_ms = now_ms;
        let was_pending = matches!(self.state, State::Pending { .. });
        // A manual switch counts as a switch: refractory, and nothing pending survives it.
        if self.last_current.is_some_and(|c| c != current) {
            self.last_switch_ms = Some(now_ms);
            self.state = State::Idle;
        }
        self.last_current = Some(current);
        if !self.enabled {
            return AutoSwitchEvent::None;
        }
        let refractory = self
            .last_switch_ms
            .is_some_and(|t| now_ms < t + self.params.refractory_ms);
        if predicted == current || refractory {
            self.state = State::Idle;
            return if was_pending {
                AutoSwitchEvent::Cancelled
            } else {
                AutoSwitchEvent::None
            };
        }
        match self.state {
            State::Idle => {
                self.state = State::Holding {
                    to: predicted,
                    since_ms: now_ms,
                };
                self.after_hold(now_ms)
            }
            State::Holding { .. } => self.after_hold(now_ms),
            State::Pending { to, at_ms } => {
                if now_ms >= at_ms {
                    self.state = State::Idle;
                    self.last_switch_ms = Some(now_ms);
                    // the caller switches: the next update's `current` is `to`
                    self.last_current = Some(to);
                    AutoSwitchEvent::Switch(to)
                } else {
                    AutoSwitchEvent::None
                }
            }
        }
    }

    fn after_hold(&mut self, now_ms: f64) -> AutoSwitchEvent {
        if let State::Holding { to, since_ms } = self.state
            && now_ms - since_ms >= self.params.hold_ms
        {
            let at_ms = now_ms + self.params.notice_ms;
            self.state = State::Pending { to, at_ms };
            return AutoSwitchEvent::Pending { to, at_ms };
        }
        AutoSwitchEvent::None
    }
}

impl Default for AutoSwitch {
    fn default() -> Self {
        Self::new(AutoSwitchParams::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ModeClass::{Translation as T, Wrist as W};

    /// Feeds predictions every 100 ms from `start`, the current class following switches.
    fn run(
        a: &mut AutoSwitch,
        start: f64,
        preds: &[ModeClass],
        current: &mut ModeClass,
    ) -> Vec<(f64, AutoSwitchEvent)> {
        let mut out = Vec::new();
        for (i, p) in preds.iter().enumerate() {
            let t = start + 100.0 * i as f64;
            let e = a.update(t, *p, *current);
            if let AutoSwitchEvent::Switch(to) = e {
                *current = to;
            }
            if e != AutoSwitchEvent::None {
                out.push((t, e));
            }
        }
        out
    }

    #[test]
    fn flicker_shorter_than_the_hold_never_announces() {
        let mut a = AutoSwitch::default();
        let mut cur = T;
        let preds: Vec<_> = (0..100).map(|i| if i % 5 < 3 { W } else { T }).collect();
        assert!(run(&mut a, 0.0, &preds, &mut cur).is_empty());
        assert_eq!(cur, T);
    }

    #[test]
    fn a_persistent_prediction_is_announced_with_its_time_then_switches_at_it() {
        let mut a = AutoSwitch::default();
        let mut cur = T;
        let ev = run(&mut a, 0.0, &[W; 30], &mut cur);
        // differs from t = 0; held 600 ms at t = 600 → pending for t = 1600
        assert_eq!(
            ev,
            vec![
                (
                    600.0,
                    AutoSwitchEvent::Pending {
                        to: W,
                        at_ms: 1600.0
                    }
                ),
                (1600.0, AutoSwitchEvent::Switch(W)),
            ]
        );
        assert_eq!(cur, W);
    }

    #[test]
    fn flipping_back_cancels_the_pending_switch() {
        let mut a = AutoSwitch::default();
        let mut cur = T;
        let mut preds = vec![W; 9];
        preds.extend([T; 5]);
        let ev = run(&mut a, 0.0, &preds, &mut cur);
        assert_eq!(
            ev[0].1,
            AutoSwitchEvent::Pending {
                to: W,
                at_ms: 1600.0
            }
        );
        assert_eq!(ev[1], (900.0, AutoSwitchEvent::Cancelled));
        assert_eq!(ev.len(), 2);
        assert_eq!(cur, T);
        assert_eq!(a.pending(), None);
    }

    #[test]
    fn nothing_is_proposed_during_the_refractory_period() {
        let mut a = AutoSwitch::default();
        let mut cur = T;
        run(&mut a, 0.0, &[W; 17], &mut cur); // switched to W at 1600
        assert_eq!(cur, W);
        // the classifier wants translation right away: not before 1600 + 3000
        let ev = run(&mut a, 1700.0, &[T; 60], &mut cur);
        let (t, first) = ev[0];
        assert!(matches!(first, AutoSwitchEvent::Pending { to: T, .. }));
        assert!(t >= 1600.0 + 3000.0 + 600.0, "{t}");
    }

    #[test]
    fn a_manual_switch_cancels_and_starts_the_refractory_period() {
        let mut a = AutoSwitch::default();
        assert_eq!(a.update(0.0, W, T), AutoSwitchEvent::None);
        assert!(matches!(
            a.update(700.0, W, T),
            AutoSwitchEvent::Pending { .. }
        ));
        // the user switched to wrist by hand
        assert_eq!(a.update(800.0, W, W), AutoSwitchEvent::Cancelled);
        assert_eq!(a.update(900.0, T, W), AutoSwitchEvent::None);
        assert_eq!(a.update(2000.0, T, W), AutoSwitchEvent::None);
        // time backwards and NaN are ignored
        assert_eq!(a.update(100.0, T, W), AutoSwitchEvent::None);
        assert_eq!(a.update(f64::NAN, T, W), AutoSwitchEvent::None);
    }

    #[test]
    fn disabled_does_nothing() {
        let mut a = AutoSwitch::default();
        a.set_enabled(false);
        let mut cur = T;
        assert!(run(&mut a, 0.0, &[W; 40], &mut cur).is_empty());
    }
}
