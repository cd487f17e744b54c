//! The live screen's text panels, each a pure function of a [`LiveSnapshot`] (or the stored
//! trial) to lines: safety banner, mode mapping, hands, command stream, task, trial result.
//! Kept apart from the screen so the screen is only layout and keys.

use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};

use crate::autonomy::GuardHold;
use crate::control::{Binding, SafetyState};
use crate::gesture::Gesture;
use crate::live::LiveSnapshot;
use crate::store::TaskTrialRecord;
use crate::tui::theme;

/// The banner's style: green while gestures move the robot, red and bold for any stop (the
/// clinician must see at a glance that the robot will not move), yellow while waiting for rest.
pub fn safety_style(s: SafetyState) -> Style {
    let bg = match s {
        SafetyState::Live => Color::Green,
        SafetyState::WaitingForRest | SafetyState::GestureControlOff => Color::Yellow,
        SafetyState::Watchdog | SafetyState::Halted => Color::Red,
    };
    let fg = if bg == Color::Red {
        Color::White
    } else {
        Color::Black
    };
    Style::new().bg(bg).fg(fg).add_modifier(Modifier::BOLD)
}

/// What the banner says, with the key that gets out of the state.
pub fn safety_text(snap: &LiveSnapshot) -> String {
    let s = snap.safety;
    let what = match s {
        SafetyState::Live => "LIVE: gestures move the robot".to_string(),
        SafetyState::WaitingForRest => "STOPPED: waiting for rest on both hands".to_string(),
        SafetyState::Watchdog => format!(
            "STOPPED: WATCHDOG: no decision for {:.0} ms (timeout {:.0} ms)",
            snap.decision_age_ms, snap.decision_timeout_ms
        ),
        SafetyState::Halted => "STOPPED BY CLINICIAN: r resumes".to_string(),
        SafetyState::GestureControlOff => "GESTURE CONTROL OFF: g turns it on".to_string(),
    };
    format!("{what}   ·   mode {}", snap.mode.name().to_uppercase())
}

/// Whether `b` is what the newest command, still in its slot, is executing.
fn executing(snap: &LiveSnapshot, b: &Binding) -> bool {
    snap.recent_commands.last().is_some_and(|c| {
        c.until_ms > snap.now_ms && c.motions.contains(&(b.arm, b.motion)) && c.mode == b.mode
    })
}

/// The current mode's gesture → motion bindings grouped by hand, the executing one
/// highlighted; then the chord. (The mode's name is in the banner and the panel's title.)
pub fn mapping_lines(snap: &LiveSnapshot) -> Vec<Line<'static>> {
    let mut lines = Vec::new();
    let mut arm = None;
    for b in &snap.bindings {
        if arm != Some(b.arm) {
            arm = Some(b.arm);
            lines.push(Line::styled(b.arm.name().to_string(), theme::title()));
        }
        let text = format!("{:<15} → {}", b.gesture.name(), b.motion.name());
        lines.push(if executing(snap, b) {
            Line::styled(
                format!("▶ {text}"),
                Style::new()
                    .fg(Color::Black)
                    .bg(Color::LightGreen)
                    .add_modifier(Modifier::BOLD),
            )
        } else {
            Line::raw(format!("  {text}"))
        });
    }
    let chord = match snap.chord_held_ms {
        Some(ms) => format!("both wrist-extension → next mode (held {ms:.0} ms)"),
        None => "both wrist-extension → next mode".to_string(),
    };
    lines.push(Line::styled(chord, theme::dim()));
    lines
}

fn bar(frac: f32, width: usize) -> (String, String) {
    let n = (frac.clamp(0.0, 1.0) * width as f32).round() as usize;
    ("█".repeat(n), "░".repeat(width - n))
}

/// Per hand: the decoded gesture, its confidence as a bar and the votes behind it.
pub fn hand_lines(snap: &LiveSnapshot) -> Vec<Line<'static>> {
    if snap.arms.is_empty() {
        return vec![Line::styled("no decision yet", theme::dim())];
    }
    let mut lines = Vec::new();
    for a in &snap.arms {
        let (fill, empty) = bar(a.confidence, 10);
        let style = if a.gesture == Gesture::Rest {
            theme::dim()
        } else {
            theme::good()
        };
        lines.push(Line::from(vec![
            Span::styled(format!("{:<5} ", a.arm.name()), theme::title()),
            Span::styled(format!("{:<16}", a.gesture.name()), style),
        ]));
        let new_bad = snap.contact_new_bad[a.arm.index()];
        if crate::control::ContactGate::over_limit(new_bad) {
            // a held arm's confidence is the gate's 0, not the model's: say why instead, in
            // the panel's one line (the full wording is in the trial's summary and the help)
            lines.push(Line::styled(
                format!(
                    "  HELD: {new_bad} {}",
                    snap.contact_reference.bad_electrodes_short()
                ),
                theme::bad(),
            ));
        } else {
            lines.push(Line::from(vec![
                Span::raw("      "),
                Span::styled(fill, theme::bar_fill()),
                Span::styled(empty, theme::bar_empty()),
                Span::raw(format!(
                    " {:.2}  votes {}/{}",
                    a.confidence, a.votes, snap.vote_window
                )),
            ]));
        }
    }
    lines
}

/// The shared autonomy's line (what changes the user's commands), then the latest commands,
/// newest first: when, and each arm's motion.
pub fn command_lines(snap: &LiveSnapshot) -> Vec<Line<'static>> {
    let mut lines = vec![autonomy_line(snap)];
    if snap.recent_commands.is_empty() {
        lines.push(Line::styled("no command yet", theme::dim()));
        return lines;
    }
    lines.extend(snap.recent_commands.iter().rev().map(|c| {
        let motions: Vec<String> = c
            .motions
            .iter()
            .map(|(arm, m)| format!("{} {}", arm.name(), m.name()))
            .collect();
        let live = c.until_ms > snap.now_ms;
        Line::styled(
            format!("{:>7.2} s  {}", c.at_ms / 1000.0, motions.join(", ")),
            if live { theme::good() } else { theme::dim() },
        )
    }));
    lines
}

/// Task, timer, criterion, subgoals, switching, watchdog, robot flags.
pub fn task_lines(snap: &LiveSnapshot) -> Vec<Line<'static>> {
    let mut lines = Vec::new();
    if let Some(t) = &snap.task {
        lines.push(Line::from(vec![
            Span::styled(t.id.clone(), theme::title()),
            Span::raw(format!(
                "  {:.1} / {:.0} s{}",
                t.elapsed_s,
                t.time_limit_s,
                if t.complete { "  COMPLETE" } else { "" }
            )),
        ]));
        lines.push(Line::styled(t.criterion.clone(), theme::dim()));
        if let Some((done, of)) = t.subgoals {
            let (fill, empty) = bar(done as f32 / of.max(1) as f32, 10);
            lines.push(Line::from(vec![
                Span::raw("subgoals "),
                Span::styled(fill, theme::bar_fill()),
                Span::styled(empty, theme::bar_empty()),
                Span::raw(format!(" {done}/{of}")),
            ]));
        }
    }
    lines.push(Line::raw(format!(
        "mode switches {}  switching {:.1} s",
        snap.mode_switches, snap.switching_time_s
    )));
    let late = snap.decision_age_ms > snap.decision_timeout_ms;
    lines.push(Line::styled(
        format!(
            "watchdog: decision {:.0} ms ago (timeout {:.0} ms)  decode {:.0} µs",
            snap.decision_age_ms, snap.decision_timeout_ms, snap.decode_us
        ),
        if late { theme::bad() } else { theme::dim() },
    ));
    let r = &snap.robot;
    let mut flags = vec![format!("collisions {}", r.collisions)];
    if let Some(h) = r.held {
        flags.push(format!("holding {}", h.name()));
    }
    if r.base_capped {
        flags.push("base capped 0.1 m/s".into());
    }
    if r.base_blocked || r.arm_blocked {
        flags.push("blocked".into());
    }
    lines.push(Line::styled(
        flags.join("  "),
        if r.base_blocked || r.arm_blocked {
            theme::warn()
        } else {
            theme::dim()
        },
    ));
    lines
}

/// The shared autonomy on one line: condition, what alignment / navigation / automatic
/// switching is doing, and the collision monitor (coloured when it limits the base).
pub fn autonomy_line(snap: &LiveSnapshot) -> Line<'static> {
    use crate::autonomy::assist::{AlignState, NavState};
    use crate::autonomy::collision::Zone;
    let a = &snap.assist;
    let mut spans = vec![Span::styled(a.condition.name().to_string(), theme::title())];
    let mut doing = Vec::new();
    if a.condition.aligns() {
        doing.push(match &a.align {
            AlignState::Aligning { label, alpha, .. } => format!("→ '{label}' α {alpha:.2}"),
            other => other.describe(),
        });
    }
    if a.condition.navigates() {
        doing.push(match &a.nav {
            NavState::Following {
                room, remaining_m, ..
            } => format!("→ {room} {remaining_m:.1} m"),
            other => other.describe(),
        });
    }
    if let Some(m) = &a.auto_mode {
        doing.push(match (m.pending, m.predicted) {
            (Some((to, at_ms)), _) => format!(
                "switching to {} in {:.1} s",
                to.name(),
                ((at_ms - snap.now_ms) / 1000.0).max(0.0)
            ),
            (None, Some(p)) => format!("suggests {}", p.name()),
            (None, None) => "no goal to predict from".into(),
        });
    }
    for d in doing {
        spans.push(Span::raw(format!(" {d}")));
    }
    let (text, style) = match &a.monitor {
        None => (" · monitor idle".to_string(), theme::dim()),
        Some(v) => {
            let style = match v.zone {
                Zone::Clear => theme::dim(),
                Zone::Approach | Zone::Slowdown => theme::warn(),
                Zone::Stop | Zone::NoScan => theme::bad(),
            };
            let ttc = v
                .time_to_collision_s
                .map(|t| format!(" {t:.1} s"))
                .unwrap_or_default();
            (
                format!(" · monitor {} ×{:.2}{ttc}", v.zone.name(), v.scale),
                style,
            )
        }
    };
    spans.push(Span::styled(text, style));
    if !a.arm_guard.is_empty() {
        let stopped = a.arm_guard.iter().any(|h| h.scale <= 0.0);
        spans.push(Span::styled(
            format!(" · arm guard {}", GuardHold::describe_all(&a.arm_guard)),
            if stopped { theme::bad() } else { theme::warn() },
        ));
    }
    Line::from(spans)
}

/// The "no progress" cue under the banner: motion commanded for a while and the robot not
/// moving (`live::stall`), with what holds it when the safety layers know.
pub fn stall_line(snap: &LiveSnapshot) -> Option<Line<'static>> {
    if snap.no_progress_s < crate::live::stall::STALL_CUE_S {
        return None;
    }
    let mut held = Vec::new();
    if let Some(v) = &snap.assist.monitor
        && v.zone.stops()
    {
        held.push(format!("the collision monitor ({})", v.zone.name()));
    }
    if !snap.assist.arm_guard.is_empty() {
        let joints = GuardHold::describe_all(&snap.assist.arm_guard);
        held.push(format!("the arm guard ({joints})"));
    }
    held.extend(snap.robot_holds.iter().cloned());
    let by = if held.is_empty() {
        "check the robot for a contact or a joint at its limit".to_string()
    } else {
        format!("held by {}", held.join(" and "))
    };
    Some(Line::styled(
        format!(
            "NO PROGRESS: motion commanded for {:.0} s and the robot has not moved: {by} · \
             space stops",
            snap.no_progress_s
        ),
        theme::failure_banner(),
    ))
}

/// The stored trial, as the clinician reads it after the end.
pub fn result_lines(r: &TaskTrialRecord) -> Vec<Line<'static>> {
    let (verdict, style) = if r.completed {
        ("COMPLETED", theme::good())
    } else {
        ("NOT COMPLETED", theme::warn())
    };
    let mut lines = vec![
        Line::from(vec![
            Span::styled(format!("{}  ", r.task), theme::title()),
            Span::styled(verdict, style),
        ]),
        Line::raw(format!(
            "time {:.1} s (limit {:.0} s)",
            r.time_s, r.time_limit_s
        )),
        Line::raw(format!(
            "mode switches {}   time switching {:.1} s",
            r.mode_switches, r.switching_time_s
        )),
        Line::raw(format!(
            "collisions {}   commands {}   stops {}",
            r.collisions,
            r.commands.len(),
            r.stops.len()
        )),
        Line::raw(format!(
            "autonomy {}   collision monitor {} interventions ({} stops)   arm guard {}",
            r.autonomy,
            r.assist.monitor_interventions,
            r.assist.monitor_stops,
            r.assist.reach_interventions
        )),
    ];
    if let Some([l, rt]) = r.contact_rest_s
        && (l > 0.0 || rt > 0.0)
    {
        // the participant was not slow: the contacts stopped the arm
        lines.push(Line::styled(
            format!(
                "held at rest for bad contacts: left {l:.1} s, right {rt:.1} s (check the sleeves)"
            ),
            theme::warn(),
        ));
    }
    if let Some(e) = &r.ended_by {
        lines.push(Line::styled(format!("ended: {e}"), theme::dim()));
    }
    lines.push(Line::styled(
        "stored for today",
        theme::good().add_modifier(Modifier::ITALIC),
    ));
    lines
}
