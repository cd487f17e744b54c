//! The questionnaire screen through the TUI's public API at 80×24: opened with `u` on a live
//! trial that has ended, the SUS and NASA-TLX entered by keys (digits, arrows, going back to
//! change an answer), saved as one record for that trial with the scores shown, skipping one
//! questionnaire, Esc cancelling (after asking when answers were entered), and the store's
//! refusal shown on screen.
//!
//! The trial is stored directly and its end fed to the app as the runner reports it
//! (`LiveUpdate::Ended` with the seq the store returned); `tests/tui_live.rs` runs a real one.

#[path = "common/tui_fixtures.rs"]
mod fixtures;
#[path = "common/store_fixtures.rs"]
mod store_fixtures;

use crossterm::event::KeyCode;
use myoteleop::autonomy::Condition;
use myoteleop::live::LiveUpdate;
use myoteleop::review::questionnaire::{SUS_ITEMS, TLX_ITEMS};
use myoteleop::store::{QuestionnaireRecord, Respondent};
use myoteleop::tui::screens::ScreenId;
use myoteleop::tui::screens::live::Stage;
use myoteleop::tui::{App, AppEvent};

use fixtures::*;

const W: u16 = 80;
const H: u16 = 24;

/// The app on the live screen of an `open-door` trial that has ended and is stored (under the
/// `room` condition, so the record's autonomy visibly comes from the trial).
fn ended(dir: &std::path::Path) -> App {
    let mut a = app(dir);
    start_open_door(&mut a);
    // no model and no collection: the start failed, and nothing offers a questionnaire
    assert!(matches!(a.live().stage(), Stage::Failed(_)));
    a.update(key(KeyCode::Char('u')));
    assert_eq!(a.active(), ScreenId::Live);
    let trial = store_fixtures::task_trial("P01", day(), "open-door", Condition::Room);
    let seq = a.store().unwrap().add_task_trial(&trial).unwrap();
    a.update(AppEvent::Live(LiveUpdate::Ended(Box::new(trial), seq)));
    assert!(matches!(a.live().stage(), Stage::Ended(_)));
    a
}

fn stored(a: &App) -> Vec<QuestionnaireRecord> {
    a.store()
        .unwrap()
        .questionnaires("P01", Some(day()))
        .unwrap()
}

fn digits(a: &mut App, answers: &str) {
    for c in answers.chars() {
        a.update(key(KeyCode::Char(c)));
    }
}

#[test]
fn a_full_sus_and_tlx_entered_by_keys_is_stored_for_the_trial_with_its_scores_shown() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = ended(dir.path());
    let s = text(&draw(&a, W, H));
    assert!(s.contains("u questionnaires"), "the footer offers it:\n{s}");
    a.update(key(KeyCode::Char('?')));
    let s = text(&draw(&a, W, H));
    assert!(
        s.contains("SUS and NASA-TLX answers") && s.contains("Everywhere"),
        "the whole help at 80x24:\n{s}"
    );
    a.update(key(KeyCode::Esc));

    a.update(key(KeyCode::Char('u')));
    assert_eq!(a.active(), ScreenId::Questionnaire);
    let s = text(&draw(&a, W, H));
    for want in [
        "trial 1 of 2026-12-14, open-door (room)",
        "SUS · System Usability Scale   item 1 of 10",
        SUS_ITEMS[0],
        "strongly disagree",
        "strongly agree",
        "score when complete (0 of 10)",
        "median when complete (0 of 6)",
        "Esc cancel",
    ] {
        assert!(s.contains(want), "{want:?} missing at 80x24:\n{s}");
    }
    // the longest SUS statement wraps but stays whole on screen
    digits(&mut a, "423");
    let s = text(&draw(&a, W, H));
    assert!(s.contains("item 4 of 10"), "{s}");
    assert!(
        s.contains("I think that I would need the support of a technical person"),
        "{s}"
    );
    // Enter before the end: the first missing item, and the focus goes there
    digits(&mut a, "2424");
    a.update(key(KeyCode::Enter));
    assert_eq!(a.active(), ScreenId::Questionnaire);
    assert_eq!(
        a.questionnaire().error(),
        Some("SUS item 8 has no answer (s skips the SUS)")
    );
    assert_eq!(a.questionnaire().form().cursor(), 7);
    // item 8 by digit; item 9 by arrows (→ enters the scale at 1) and Tab on
    digits(&mut a, "2");
    for _ in 0..4 {
        a.update(key(KeyCode::Right));
    }
    a.update(key(KeyCode::Tab));
    digits(&mut a, "2");
    // back to item 3 (answered 3) to change it to 4
    for _ in 0..8 {
        a.update(key(KeyCode::Up));
    }
    assert_eq!(a.questionnaire().form().cursor(), 2);
    a.update(key(KeyCode::Right));
    for _ in 0..8 {
        a.update(key(KeyCode::Down));
    }
    let s = text(&draw(&a, W, H));
    assert!(s.contains("score 75.0 (good)"), "{s}");
    assert!(
        s.contains("NASA-TLX · workload   mental (1 of 6)") && s.contains(TLX_ITEMS[0].1),
        "{s}"
    );
    assert!(s.contains("very low") && s.contains("very high"), "{s}");

    // the TLX: 8 is off its scale; mental first entered as 5, changed back to 3
    digits(&mut a, "8");
    assert_eq!(a.questionnaire().error(), Some("NASA-TLX answers are 1–7"));
    digits(&mut a, "522");
    let s = text(&draw(&a, W, H));
    assert!(
        s.contains("performance (4 of 6)") && s.contains("perfect") && s.contains("failure"),
        "{s}"
    );
    digits(&mut a, "231");
    for _ in 0..5 {
        a.update(key(KeyCode::BackTab));
    }
    digits(&mut a, "3");
    let s = text(&draw(&a, W, H));
    assert!(s.contains("median 2.0"), "{s}");
    assert!(s.contains("complete: Enter saves"), "{s}");

    a.update(key(KeyCode::Enter));
    assert_eq!(a.active(), ScreenId::Live);
    let s = text(&draw(&a, W, H));
    assert!(
        s.contains("questionnaire 1 saved for trial 1: SUS 75.0 (good) · NASA-TLX median 2.0"),
        "{s}"
    );
    let q = stored(&a);
    assert_eq!(q.len(), 1);
    let q = &q[0];
    assert_eq!(q.sus.unwrap().0, [4, 2, 4, 2, 4, 2, 4, 2, 4, 2]);
    assert_eq!(q.sus.unwrap().score(), 75.0);
    assert_eq!(q.tlx.unwrap().values(), [3, 2, 2, 2, 3, 1]);
    assert_eq!(
        (
            q.task_trial_seq,
            q.task.as_str(),
            q.autonomy,
            q.respondent,
            q.user.as_str(),
            q.date
        ),
        (
            Some(1),
            "open-door",
            Condition::Room,
            Respondent::Participant,
            "P01",
            day()
        )
    );
    // the ended trial stays in front; Enter goes on to the dashboard
    a.update(key(KeyCode::Enter));
    assert_eq!(a.active(), ScreenId::Dashboard);
}

#[test]
fn esc_cancels_without_storing_and_asks_first_once_answers_are_entered() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = ended(dir.path());
    // nothing entered: Esc leaves at once
    a.update(key(KeyCode::Char('u')));
    a.update(key(KeyCode::Esc));
    assert_eq!(a.active(), ScreenId::Live);
    assert!(text(&draw(&a, W, H)).contains("questionnaire cancelled: nothing stored"));

    // answers entered: Esc asks; n keeps them, y discards
    a.update(key(KeyCode::Char('u')));
    digits(&mut a, "44");
    a.update(key(KeyCode::Esc));
    assert_eq!(a.active(), ScreenId::Questionnaire);
    assert!(a.questionnaire().confirming_cancel());
    let s = text(&draw(&a, W, H));
    assert!(s.contains("Discard the answers entered?"), "{s}");
    // other keys wait for the answer
    digits(&mut a, "3");
    assert_eq!(a.questionnaire().form().answer(2), None);
    a.update(key(KeyCode::Char('n')));
    assert!(!a.questionnaire().confirming_cancel());
    assert_eq!(a.questionnaire().form().answer(1), Some(4));
    a.update(key(KeyCode::Esc));
    a.update(key(KeyCode::Char('y')));
    assert_eq!(a.active(), ScreenId::Live);
    assert!(stored(&a).is_empty());
    // a new form starts blank
    a.update(key(KeyCode::Char('u')));
    assert!(!a.questionnaire().form().any_answer());
}

#[test]
fn one_questionnaire_may_be_skipped_and_a_refused_save_is_shown() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = ended(dir.path());
    // TLX only: s skips the SUS and moves to the TLX; skipping the TLX too is refused
    a.update(key(KeyCode::Char('u')));
    a.update(key(KeyCode::Char('s')));
    assert_eq!(a.questionnaire().form().cursor(), SUS_ITEMS.len());
    a.update(key(KeyCode::Char('s')));
    assert!(
        a.questionnaire()
            .error()
            .is_some_and(|e| e.contains("one questionnaire must be answered")),
        "{:?}",
        a.questionnaire().error()
    );
    digits(&mut a, "465532");
    let s = text(&draw(&a, W, H));
    assert!(s.contains("skipped") && s.contains("median 4.5"), "{s}");
    a.update(key(KeyCode::Enter));
    assert_eq!(a.active(), ScreenId::Live);
    assert!(
        text(&draw(&a, W, H)).contains("SUS skipped · NASA-TLX median 4.5"),
        "{}",
        text(&draw(&a, W, H))
    );
    let q = stored(&a);
    assert_eq!(q.len(), 1);
    assert!(q[0].sus.is_none());
    assert_eq!(q[0].tlx.unwrap().values(), [4, 6, 5, 5, 3, 2]);

    // a trial the day does not have (the runner's seq wrong): the store refuses, the screen says
    // why and keeps the answers
    let trial = store_fixtures::task_trial("P01", day(), "open-door", Condition::Teleop);
    a.update(AppEvent::Live(LiveUpdate::Ended(Box::new(trial), 5)));
    a.update(key(KeyCode::Char('u')));
    digits(&mut a, "3333333333");
    a.update(key(KeyCode::Char('s')));
    a.update(key(KeyCode::Enter));
    assert_eq!(a.active(), ScreenId::Questionnaire);
    let e = a.questionnaire().error().unwrap_or_default().to_string();
    assert!(
        e.starts_with("not saved:") && e.contains("task trial 5 does not exist"),
        "{e}"
    );
    let s = text(&draw(&a, W, H));
    assert!(s.contains("not saved:"), "{s}");
    assert_eq!(a.questionnaire().form().answer(0), Some(3));
    assert_eq!(stored(&a).len(), 1);
}

#[test]
fn the_form_draws_in_small_and_tiny_terminals_without_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = ended(dir.path());
    a.update(key(KeyCode::Char('u')));
    digits(&mut a, "4242424242");
    for (w, h) in [(60, 20), (W, H), (200, 60), (30, 8)] {
        assert!(!text(&draw(&a, w, h)).trim().is_empty(), "{w}x{h}");
    }
    a.update(key(KeyCode::Char('?')));
    let s = text(&draw(&a, W, H));
    assert!(
        s.contains("Help: Questionnaires") && s.contains("skip this"),
        "{s}"
    );
}
