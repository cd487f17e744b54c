//! Speed and size of the store. Targets: committing one trial (100 windows × 256 f32 + the
//! Trial record, fsynced) ≤ 5 ms p99; opening a database holding twelve days (12 × 4 sessions ×
//! 75 trials × 100 windows) ≤ 200 ms; ≤ 20 MB of database per collection session (without the
//! raw .rhd). Percentiles and sizes are printed besides criterion's means.
//! Run: `cargo bench --bench store` (builds a ~0.5 GB database in the temp dir).
//! `STORE_BENCH_DAYS=N` shrinks the twelve-day database for a quick run.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use chrono::NaiveDate;
use criterion::{Criterion, criterion_group, criterion_main};
use myoteleop::gesture::Gesture;
use myoteleop::profile::ProfileTemplate;
use myoteleop::signal::Arm;
use myoteleop::store::{
    CollectionSession, EffortBand, Heatmap, SessionKind, SessionStatus, Store, Trial, User,
};
use rand::{Rng, SeedableRng};

const WINDOWS_PER_TRIAL: usize = 100;
const TRIALS_PER_SESSION: u32 = 75;
const SESSIONS_PER_DAY: u32 = 4;

fn user(id: &str) -> User {
    let t = ProfileTemplate::builtin("study-participant").unwrap();
    User::from_template(id, "Bench", &t, "2025-03-01T09:00:00Z".into()).unwrap()
}

fn session(date: NaiveDate) -> CollectionSession {
    CollectionSession {
        id: 0,
        user: "p01".into(),
        date,
        seq_in_day: 0,
        kind: SessionKind::Collection,
        protocol: "standard-5x3".into(),
        protocol_toml: "name = \"standard-5x3\"\n".repeat(20),
        effort_band: Some(EffortBand {
            low_pct: 15.0,
            high_pct: 30.0,
        }),
        gestures: vec![
            Gesture::Rest,
            Gesture::WristFlexion,
            Gesture::WristExtension,
            Gesture::Fist,
            Gesture::Pinch,
        ],
        planned_trials: TRIALS_PER_SESSION,
        status: SessionStatus::InProgress,
        started_utc: "2025-03-01T09:10:00Z".into(),
        ended_utc: None,
        recording: Some("recordings/p01.rhd".into()),
        sample_rate_hz: 4000.0,
        notes: String::new(),
    }
}

fn trial(index: u32) -> Trial {
    let g = Gesture::ALL[(index as usize % 4) + 1];
    Trial {
        index,
        set: index / 15,
        rep: index % 3,
        gesture: g,
        labels: BTreeMap::from([(Arm::Left, g), (Arm::Right, Gesture::Rest)]),
        cue_start_ms: u64::from(index) * 8000,
        hold_start_ms: u64::from(index) * 8000 + 3000,
        hold_end_ms: u64::from(index) * 8000 + 8000,
        kept_start_ms: u64::from(index) * 8000 + 4000,
        kept_start_sample: (u64::from(index) * 8000 + 4000) * 4,
        effort_pct_mvc: BTreeMap::from([(Arm::Left, 22.5), (Arm::Right, 3.0)]),
        in_band: true,
        redo_of: None,
        marked_for_redo: false,
    }
}

/// Plausible RMS heatmaps (µV, log-spread): random mantissas, as real data has.
fn heatmaps(rng: &mut impl Rng) -> Vec<Heatmap> {
    (0..WINDOWS_PER_TRIAL)
        .map(|_| {
            Heatmap(
                (0..Heatmap::LEN)
                    .map(|_| 2.0f32.powf(rng.random_range(1.0..8.0)))
                    .collect(),
            )
        })
        .collect()
}

fn dir_size(p: &Path) -> u64 {
    let mut total = 0;
    for e in std::fs::read_dir(p).unwrap() {
        let e = e.unwrap();
        let m = e.metadata().unwrap();
        total += if m.is_dir() {
            dir_size(&e.path())
        } else {
            m.len()
        };
    }
    total
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn report(name: &str, mut samples: Vec<Duration>) {
    samples.sort();
    if samples.is_empty() {
        return;
    }
    println!(
        "{name}: n={} p50={:.3} ms p99={:.3} ms max={:.3} ms",
        samples.len(),
        percentile(&samples, 0.5).as_secs_f64() * 1e3,
        percentile(&samples, 0.99).as_secs_f64() * 1e3,
        samples.last().unwrap().as_secs_f64() * 1e3
    );
}

fn commit(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("db")).unwrap();
    store.create_user(&user("p01")).unwrap();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    let pool: Vec<Vec<Heatmap>> = (0..8).map(|_| heatmaps(&mut rng)).collect();
    let date = NaiveDate::from_ymd_opt(2025, 3, 1).unwrap();
    let state = RefCell::new((store.begin_session(session(date)).unwrap(), 0u32));
    let samples = RefCell::new(Vec::new());
    let mut g = c.benchmark_group("store");
    g.sample_size(20).measurement_time(Duration::from_secs(6));
    g.bench_function("commit_trial_100_windows", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let mut st = state.borrow_mut();
                if st.1 == TRIALS_PER_SESSION {
                    // a new session every 75 trials, as in a real day
                    *st = (store.begin_session(session(date)).unwrap(), 0);
                }
                let (sess, i) = (st.0.id, st.1);
                let w = &pool[i as usize % pool.len()];
                let t = Instant::now();
                store.commit_trial(sess, &trial(i), w).unwrap();
                let e = t.elapsed();
                st.1 += 1;
                total += e;
                samples.borrow_mut().push(e);
            }
            total
        })
    });
    g.finish();
    report(
        "commit_trial (per commit, incl. fsync)",
        samples.into_inner(),
    );
}

/// Fills a database like twelve study days; returns the number of sessions.
fn fill(path: &Path, days: u32) -> u32 {
    let store = Store::open(path).unwrap();
    store.create_user(&user("p01")).unwrap();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(2);
    let pool: Vec<Vec<Heatmap>> = (0..8).map(|_| heatmaps(&mut rng)).collect();
    let start = NaiveDate::from_ymd_opt(2025, 3, 1).unwrap();
    for d in 0..days {
        let date = start + chrono::Days::new(u64::from(d));
        for _ in 0..SESSIONS_PER_DAY {
            let mut s = store.begin_session(session(date)).unwrap();
            for i in 0..TRIALS_PER_SESSION {
                store
                    .commit_trial(s.id, &trial(i), &pool[(i as usize + d as usize) % 8])
                    .unwrap();
            }
            s.status = SessionStatus::Completed;
            store.update_session(&s).unwrap();
        }
    }
    store.flush().unwrap();
    days * SESSIONS_PER_DAY
}

fn open_and_size(c: &mut Criterion) {
    let days: u32 = std::env::var("STORE_BENCH_DAYS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(12);
    let dir = tempfile::tempdir().unwrap();

    // One session alone: the database cost of a collection session.
    let one = dir.path().join("one");
    drop(Store::open(&one).unwrap());
    let empty = dir_size(&one);
    let t = Instant::now();
    fill_one(&one);
    println!(
        "one session: 75 trials committed in {:.2} s",
        t.elapsed().as_secs_f64()
    );
    let per_session = dir_size(&one) - empty;
    println!(
        "db size of one collection session: {per_session} bytes ({:.2} MiB; raw windows {:.2} MiB)",
        per_session as f64 / 1048576.0,
        (TRIALS_PER_SESSION as usize * WINDOWS_PER_TRIAL * Heatmap::LEN * 4) as f64 / 1048576.0
    );

    let path = dir.path().join("twelve");
    let t = Instant::now();
    let sessions = fill(&path, days);
    println!(
        "filled {days} days ({sessions} sessions) in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    let size = dir_size(&path);
    println!(
        "db size after {days} days: {size} bytes ({:.1} MiB), {:.2} MiB per session",
        size as f64 / 1048576.0,
        size as f64 / 1048576.0 / f64::from(sessions)
    );
    // The first open after the writes replays the log written since the last snapshot.
    let t = Instant::now();
    let s = Store::open(&path).unwrap();
    println!(
        "first open after writing {days} days: {:.1} ms",
        t.elapsed().as_secs_f64() * 1e3
    );
    let n = s.sessions("p01", None).unwrap().len();
    assert_eq!(n as u32, sessions);
    drop(s);

    let samples = RefCell::new(Vec::new());
    let mut g = c.benchmark_group("store");
    g.sample_size(20);
    g.bench_function("open_twelve_days", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let t = Instant::now();
                let s = Store::open(&path).unwrap();
                let e = t.elapsed();
                drop(s);
                total += e;
                samples.borrow_mut().push(e);
            }
            total
        })
    });
    g.bench_function("open_twelve_days_and_list_sessions", |b| {
        b.iter(|| {
            let s = Store::open(&path).unwrap();
            std::hint::black_box(s.sessions("p01", None).unwrap().len())
        })
    });
    g.finish();
    report("open (steady state)", samples.into_inner());
    println!("db size after opening: {} bytes", dir_size(&path));
}

fn fill_one(path: &Path) {
    let store = Store::open(path).unwrap();
    store.create_user(&user("p01")).unwrap();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
    let s = store
        .begin_session(session(NaiveDate::from_ymd_opt(2025, 3, 1).unwrap()))
        .unwrap();
    for i in 0..TRIALS_PER_SESSION {
        store
            .commit_trial(s.id, &trial(i), &heatmaps(&mut rng))
            .unwrap();
    }
    store.flush().unwrap();
}

criterion_group!(benches, commit, open_and_size);
criterion_main!(benches);
