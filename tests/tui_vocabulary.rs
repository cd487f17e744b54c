//! The vocabulary screen through the TUI's public API on a `TestBackend` at 80x24: reached from
//! the dashboard, matrix and heatmaps drawn, K adjusted, an override toggled and stored with its
//! reason.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use chrono::NaiveDate;
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use myoteleop::gesture::Gesture;
use myoteleop::profile::ProfileTemplate;
use myoteleop::signal::StreamInfo;
use myoteleop::signal::layout::Arm;
use myoteleop::store::{
    CollectionSession, EffortBand, Heatmap, SessionKind, SessionStatus, Store, Trial, User,
};
use myoteleop::tui::screens::ScreenId;
use myoteleop::tui::{App, AppEvent, CalibSetup};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

fn day() -> NaiveDate {
    NaiveDate::from_ymd_opt(2026, 12, 14).unwrap()
}

fn db(dir: &Path) -> PathBuf {
    dir.join("data").join("myoteleop.db")
}

/// A study-participant user with a screening session of `gestures`: each gesture lights its own
/// band of channels.
fn seed(dir: &Path, gestures: &[Gesture]) {
    seed_from(dir, "study-participant", gestures)
}

/// [`seed`] for a user created from the built-in `template`.
fn seed_from(dir: &Path, template: &str, gestures: &[Gesture]) {
    let store = Store::open(&db(dir)).unwrap();
    let t = ProfileTemplate::builtin(template).unwrap();
    let u = User::from_template("P01", "First", &t, "2026-12-14T08:00:00Z".into()).unwrap();
    store.create_user(&u).unwrap();
    let s = store
        .begin_session(CollectionSession {
            id: 0,
            user: "P01".into(),
            date: day(),
            seq_in_day: 0,
            kind: SessionKind::Screening,
            protocol: "screening".into(),
            protocol_toml: String::new(),
            effort_band: Some(EffortBand {
                low_pct: 15.0,
                high_pct: 30.0,
            }),
            gestures: gestures.to_vec(),
            planned_trials: gestures.len() as u32,
            status: SessionStatus::InProgress,
            started_utc: "2026-12-14T09:00:00Z".into(),
            ended_utc: None,
            recording: None,
            sample_rate_hz: 4000.0,
            notes: String::new(),
        })
        .unwrap();
    for (i, g) in gestures.iter().enumerate() {
        let trial = Trial {
            index: i as u32,
            set: 0,
            rep: 0,
            gesture: *g,
            labels: BTreeMap::from([(Arm::Left, *g), (Arm::Right, *g)]),
            cue_start_ms: 0,
            hold_start_ms: 0,
            hold_end_ms: 0,
            kept_start_ms: 0,
            kept_start_sample: 0,
            effort_pct_mvc: BTreeMap::new(),
            in_band: true,
            redo_of: None,
            marked_for_redo: false,
        };
        let w = Heatmap(
            (0..256)
                .map(|c| {
                    2.0 + if (c % 128) / 13 == i {
                        30.0
                    } else {
                        (c % 7) as f32
                    }
                })
                .collect(),
        );
        store.commit_trial(s.id, &trial, &[w.clone(), w]).unwrap();
    }
}

fn app(dir: &Path) -> App {
    let info = StreamInfo {
        sample_rate_hz: 4000.0,
        n_channels: 256,
        label: "sim (seed 7)".into(),
    };
    App::new(info, None, "demo", "2026-12-14").with_calibration(CalibSetup::new(
        Some(db(dir)),
        None,
        day(),
    ))
}

fn press(a: &mut App, code: KeyCode) {
    a.update(AppEvent::Key(KeyEvent::new(code, KeyModifiers::NONE)));
}

fn key(a: &mut App, c: char) {
    press(a, KeyCode::Char(c));
}

fn screen(a: &App) -> String {
    let mut t = Terminal::new(TestBackend::new(80, 24)).unwrap();
    t.draw(|f| a.draw(f)).unwrap();
    let buf = t.backend().buffer().clone();
    (0..buf.area.height)
        .map(|y| {
            (0..buf.area.width)
                .map(|x| buf[(x, y)].symbol())
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn open_vocabulary(a: &mut App) {
    key(a, 'u');
    press(a, KeyCode::Enter);
    assert_eq!(a.active(), ScreenId::Dashboard);
    key(a, 'v');
    assert_eq!(a.active(), ScreenId::Vocabulary);
}

#[test]
fn the_matrix_heatmaps_and_choice_are_drawn_and_k_changes_the_choice() {
    let dir = tempfile::tempdir().unwrap();
    seed(dir.path(), &Gesture::ALL);
    let mut a = app(dir.path());
    open_vocabulary(&mut a);
    let v = a.vocabulary();
    assert_eq!(v.k(), 5, "starts at the size of the arm's vocabulary");
    assert_eq!(v.view().unwrap().analysis.means.gestures.len(), 10);
    let s = screen(&a);
    for want in [
        "left",
        "right",
        "radial-deviati",
        " re ",
        " ud",
        "automatic",
        "K 5",
    ] {
        assert!(s.contains(want), "lacks {want:?}:\n{s}");
    }
    assert!(s.contains("µV"), "a heatmap tile is drawn:\n{s}");
    // matrix cells and heatmap electrodes are coloured (viridis backgrounds)
    let mut t = Terminal::new(TestBackend::new(80, 24)).unwrap();
    t.draw(|f| a.draw(f)).unwrap();
    let buf = t.backend().buffer();
    let coloured = |x0: u16, x1: u16, y: u16| {
        (x0..x1).all(|x| matches!(buf[(x, y)].bg, ratatui::style::Color::Rgb(..)))
    };
    assert!(coloured(24, 60, 5), "matrix row 2 has heat colours");
    assert!(coloured(62, 78, 6), "heatmap row 1 has heat colours:\n{s}");
    key(&mut a, '-');
    assert_eq!(a.vocabulary().k(), 4);
    let chosen = &a.vocabulary().view().unwrap().chosen;
    assert_eq!(chosen.len(), 4);
    assert!(chosen.contains(&Gesture::Rest));
    for _ in 0..20 {
        key(&mut a, '-');
    }
    assert_eq!(a.vocabulary().k(), 2, "K stops at rest + one");
    press(&mut a, KeyCode::Right);
    assert_eq!(a.vocabulary().arm(), Arm::Right);
    assert!(screen(&a).contains("K 2"));
    key(&mut a, '?');
    let help = screen(&a);
    assert!(
        help.contains("Help: Vocabulary") && help.contains("override"),
        "{help}"
    );
    key(&mut a, '?');
    press(&mut a, KeyCode::Esc);
    assert_eq!(a.active(), ScreenId::Dashboard);
}

#[test]
fn an_override_is_stored_with_its_reason_and_becomes_the_vocabulary() {
    let dir = tempfile::tempdir().unwrap();
    seed(dir.path(), &Gesture::ALL[..5]);
    let mut a = app(dir.path());
    open_vocabulary(&mut a);
    key(&mut a, '-');
    key(&mut a, '-');
    key(&mut a, '-');
    assert_eq!(a.vocabulary().k(), 2);
    let auto = a
        .vocabulary()
        .view()
        .unwrap()
        .analysis
        .choice
        .gestures
        .clone();
    // space on rest is refused; then toggle every other gesture the automatic set lacks
    key(&mut a, ' ');
    assert!(a.vocabulary().notice().unwrap().contains("rest is always"));
    let gestures = a
        .vocabulary()
        .view()
        .unwrap()
        .analysis
        .means
        .gestures
        .clone();
    let extra = *gestures.iter().find(|g| !auto.contains(g)).unwrap();
    for g in &gestures {
        if *g == extra {
            key(&mut a, ' ');
        }
        press(&mut a, KeyCode::Down);
    }
    let chosen = a.vocabulary().view().unwrap().chosen.clone();
    assert_eq!(chosen.len(), 3);
    assert!(screen(&a).contains("override"));
    press(&mut a, KeyCode::Enter);
    assert!(a.vocabulary().typing_reason());
    // q is typed into the reason, not quitting
    for c in "quick fatigue".chars() {
        key(&mut a, c);
    }
    assert!(!a.should_quit());
    press(&mut a, KeyCode::Enter);
    assert!(!a.vocabulary().typing_reason());
    // the decision is on record; the user's mode mapping binds gestures the choice drops, so
    // the vocabulary stays as it was and the notice says how to apply it with a mapping
    let notice = a.vocabulary().notice().unwrap().to_string();
    assert!(
        notice.starts_with("decision stored, vocabulary not changed: the left arm's vocabulary")
            && notice.contains("does not fit the mode mapping")
            && notice.contains("no built-in template is made for this set")
            && notice.contains("--mapping-from"),
        "{notice}"
    );
    let store = a.store().unwrap();
    let d = store.vocab_decisions("P01", Some(day())).unwrap();
    assert_eq!(d.len(), 1);
    assert_eq!(
        (d[0].arm, &d[0].chosen, d[0].overridden),
        (Arm::Left, &chosen, true)
    );
    assert_eq!(d[0].automatic, auto);
    assert_eq!(d[0].override_reason.as_deref(), Some("quick fatigue"));
    assert_eq!(d[0].similarity.len(), 5);
    let u = store.user("P01").unwrap().unwrap();
    assert_ne!(u.vocabulary[&Arm::Left], chosen);
    assert_eq!(u.vocabulary[&Arm::Left].len(), 5);
    // the automatic choice needs no reason
    key(&mut a, 'a');
    press(&mut a, KeyCode::Enter);
    assert!(!a.vocabulary().typing_reason());
    let d = a.store().unwrap().vocab_decisions("P01", None).unwrap();
    assert_eq!((d.len(), d[1].overridden), (2, false));
}

#[test]
fn a_reduced_set_the_mapping_refuses_is_applied_with_the_template_made_for_it_on_m() {
    let dir = tempfile::tempdir().unwrap();
    seed_from(dir.path(), "exploratory", &Gesture::ALL[..5]);
    let mut a = app(dir.path());
    open_vocabulary(&mut a);
    press(&mut a, KeyCode::Right);
    assert_eq!(a.vocabulary().arm(), Arm::Right);
    key(&mut a, '-');
    key(&mut a, '-');
    assert_eq!(a.vocabulary().k(), 3);
    // the paper's standardized right arm: rest and the two wrist motions
    let wanted = [
        Gesture::Rest,
        Gesture::WristFlexion,
        Gesture::WristExtension,
    ];
    let view = a.vocabulary().view().unwrap().clone();
    for g in &view.analysis.means.gestures {
        if view.chosen.contains(g) != wanted.contains(g) {
            key(&mut a, ' ');
        }
        press(&mut a, KeyCode::Down);
    }
    let chosen = a.vocabulary().view().unwrap().chosen.clone();
    assert_eq!(chosen.len(), 3);
    assert!(wanted.iter().all(|g| chosen.contains(g)));
    press(&mut a, KeyCode::Enter);
    if a.vocabulary().typing_reason() {
        for c in "the paper's day 6".chars() {
            key(&mut a, c);
        }
        press(&mut a, KeyCode::Enter);
    }
    // the exploratory mapping binds right pronation and supination: refused, with the offer
    let notice = a.vocabulary().notice().unwrap().to_string();
    assert!(
        notice.starts_with("decision stored, vocabulary not changed")
            && notice.contains("Template study-participant is made for this set: m applies"),
        "{notice}"
    );
    assert_eq!(
        a.store().unwrap().user("P01").unwrap().unwrap().vocabulary[&Arm::Right].len(),
        5
    );
    key(&mut a, 'm');
    let notice = a.vocabulary().notice().unwrap().to_string();
    assert!(
        notice.contains("the right arm's vocabulary is now")
            && notice.contains("mode mapping of template study-participant"),
        "{notice}"
    );
    let u = a.store().unwrap().user("P01").unwrap().unwrap();
    assert_eq!(u.vocabulary[&Arm::Right], chosen);
    assert_eq!(
        u.mapping,
        ProfileTemplate::builtin("study-participant")
            .unwrap()
            .mapping
    );
    // m again: nothing left to apply
    key(&mut a, 'm');
    assert!(
        a.vocabulary()
            .notice()
            .unwrap()
            .starts_with("nothing to apply")
    );
}

#[test]
fn a_user_without_screening_data_gets_a_line_saying_what_to_run() {
    let dir = tempfile::tempdir().unwrap();
    {
        let store = Store::open(&db(dir.path())).unwrap();
        let t = ProfileTemplate::builtin("study-participant").unwrap();
        let u = User::from_template("P01", "First", &t, "2026-12-14T08:00:00Z".into()).unwrap();
        store.create_user(&u).unwrap();
    }
    let mut a = app(dir.path());
    open_vocabulary(&mut a);
    let s = screen(&a);
    assert!(
        s.contains("no screening data") && s.contains("screening.toml"),
        "{s}"
    );
    // the dashboard starts a screening session with the built-in protocol
    press(&mut a, KeyCode::Esc);
    assert!(screen(&a).contains("Screening"));
    key(&mut a, 's');
    assert_eq!(a.active(), ScreenId::Session);
}
