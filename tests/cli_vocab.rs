//! `myoteleop vocab` end to end: a user, a short MVC and screening session on the simulated
//! sleeves, then the matrix and choice as JSON — checked against the objective recomputed here
//! from the printed matrix — overrides, applying, and the one-line errors.

mod common;

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use common::{quick_protocol, repo};
use serde_json::Value;

fn db(dir: &Path) -> PathBuf {
    dir.join("data").join("myoteleop.db")
}

fn bin(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("myoteleop").unwrap();
    c.env("MYOTELEOP_DB", db(dir));
    c
}

fn stdout(cmd: &mut Command) -> String {
    let out = cmd.assert().success().get_output().clone();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fails(cmd: &mut Command) -> String {
    let out = cmd.assert().failure().get_output().clone();
    let e = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!e.contains("panicked"), "{e}");
    e
}

const DAY: &str = "2026-12-14";

fn screened_user(d: &Path) {
    bin(d)
        .args(["user", "create", "--id", "p1", "--template"])
        .arg(repo("profiles/study-participant.toml"))
        .assert()
        .success();
    let mut out = String::new();
    for protocol in ["mvc.toml", "screening.toml"] {
        out = stdout(
            bin(d)
                .args(["collect", "--user", "p1", "--protocol"])
                .arg(quick_protocol(d, protocol, 1, 1))
                .args(["--headless", "--speed", "100", "--date", DAY]),
        );
    }
    // hand-open is outside the study vocabulary: no MVC reference, so its effort is not judged
    let hand_open = out.lines().find(|l| l.contains("hand-open")).unwrap();
    assert!(hand_open.contains("effort not judged"), "{out}");
    assert!(out.contains("completed"), "{out}");
}

/// The best `(max, mean)` over every subset of size `k` holding index `rest`.
fn best_score(sim: &[Vec<f64>], rest: usize, k: usize) -> (f64, f64) {
    let n = sim.len();
    let mut best = (f64::INFINITY, f64::INFINITY);
    for mask in 0u32..(1 << n) {
        if mask & (1 << rest) == 0 || mask.count_ones() as usize != k {
            continue;
        }
        let idx: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
        let s = score(sim, &idx);
        if s.0 < best.0 || (s.0 == best.0 && s.1 < best.1) {
            best = s;
        }
    }
    best
}

fn score(sim: &[Vec<f64>], idx: &[usize]) -> (f64, f64) {
    let pairs: Vec<f64> = idx
        .iter()
        .enumerate()
        .flat_map(|(a, &i)| idx[a + 1..].iter().map(move |&j| sim[i][j]))
        .collect();
    let max = pairs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (max, pairs.iter().sum::<f64>() / pairs.len() as f64)
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect()
}

#[test]
fn a_screening_day_gives_the_matrix_and_the_most_separable_set() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    screened_user(d);
    let out = stdout(bin(d).args([
        "vocab", "--user", "p1", "--arm", "left", "--size", "4", "--format", "json",
    ]));
    let j: Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(
        (j["user"].as_str(), j["arm"].as_str()),
        (Some("p1"), Some("left"))
    );
    assert_eq!(j["day"], DAY);
    let candidates = strings(&j["candidates"]);
    assert_eq!(
        candidates.len(),
        10,
        "screening cues the whole catalog: {candidates:?}"
    );
    let sim: Vec<Vec<f64>> = j["similarity"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(sim.len(), 10);
    for (i, row) in sim.iter().enumerate() {
        assert_eq!(row.len(), 10);
        assert!((row[i] - 1.0).abs() < 1e-12);
        for (k, v) in row.iter().enumerate() {
            assert_eq!(*v, sim[k][i]);
            assert!((-1.0..=1.0).contains(v));
        }
    }
    let chosen = strings(&j["automatic"]["gestures"]);
    assert_eq!(chosen, strings(&j["chosen"]["gestures"]));
    assert_eq!(chosen.len(), 4);
    assert!(chosen.contains(&"rest".to_string()));
    let idx: Vec<usize> = chosen
        .iter()
        .map(|g| candidates.iter().position(|c| c == g).unwrap())
        .collect();
    let rest = candidates.iter().position(|c| c == "rest").unwrap();
    let ours = score(&sim, &idx);
    let best = best_score(&sim, rest, 4);
    assert!(
        (ours.0 - best.0).abs() < 1e-12 && (ours.1 - best.1).abs() < 1e-12,
        "{ours:?} vs {best:?}"
    );
    assert!((j["automatic"]["max_similarity"].as_f64().unwrap() - ours.0).abs() < 1e-12);
    assert_eq!(j["overridden"], false);
    assert_eq!(j["applied"], false);
    let maps = j["mean_heatmaps_uv"].as_array().unwrap();
    assert_eq!(maps.len(), 10);
    assert!(maps.iter().all(|m| m.as_array().unwrap().len() == 128));

    // the table: gesture names as heads, two decimals
    let table = stdout(bin(d).args(["vocab", "--user", "p1", "--arm", "right", "--size", "3"]));
    assert!(
        table.lines().next().unwrap().contains("radial-deviation"),
        "{table}"
    );
    assert!(
        table.contains("1.00") && table.contains("most separable 3"),
        "{table}"
    );

    // an override with its reason, stored and applied
    let apply = [
        "vocab",
        "--user",
        "p1",
        "--arm",
        "left",
        "--size",
        "3",
        "--format",
        "json",
        "--choose",
        "rest,fist,pinch",
        "--reason",
        "fist is easy for her",
        "--apply",
    ];
    // the user's mode mapping drives the base with left wrist flexion and extension: it does
    // not fit, so the vocabulary stays as it was until a mapping made for it comes along
    let out = bin(d).args(apply).assert().failure().get_output().clone();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("the left arm's vocabulary rest, fist, pinch does not fit the mode mapping")
            && e.contains("pass --mapping-from TEMPLATE"),
        "{e}"
    );
    let users = stdout(bin(d).args(["user", "list"]));
    assert!(users.contains("left 5, right 3"), "{users}");
    // a template whose left bindings are fist and pinch (the study's, re-bound)
    let mut t: toml::Value =
        toml::from_str(&std::fs::read_to_string(repo("profiles/study-participant.toml")).unwrap())
            .unwrap();
    t["vocabulary"]["left"] = toml::Value::try_from(["rest", "fist", "pinch"]).unwrap();
    let mapping = t["mapping"].as_array_mut().unwrap();
    mapping.retain(|b| {
        b["arm"].as_str() != Some("left")
            || matches!(
                b["gesture"].as_str(),
                Some("wrist-flexion" | "wrist-extension")
            )
    });
    for b in mapping
        .iter_mut()
        .filter(|b| b["arm"].as_str() == Some("left"))
    {
        let g = if b["gesture"].as_str() == Some("wrist-flexion") {
            "fist"
        } else {
            "pinch"
        };
        b["gesture"] = toml::Value::from(g);
    }
    let template = d.join("fist-pinch.toml");
    std::fs::write(&template, toml::to_string(&t).unwrap()).unwrap();
    let out = stdout(bin(d).args(apply).arg("--mapping-from").arg(&template));
    let j: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(strings(&j["chosen"]["gestures"]), ["rest", "fist", "pinch"]);
    assert_eq!(j["applied"], true);
    let overridden = j["overridden"].as_bool().unwrap();
    assert_eq!(overridden, j["override_reason"].is_string());
    // the standard template's mapping binds left wrist flexion again: refused, user unchanged
    let e = fails(bin(d).args([
        "user",
        "set-mapping",
        "--id",
        "p1",
        "--template",
        "study-participant",
    ]));
    assert!(
        e.contains("does not fit user p1's vocabulary (left rest, fist, pinch")
            && e.contains("wrist-flexion"),
        "{e}"
    );
    let out = stdout(
        bin(d)
            .args(["user", "set-mapping", "--id", "p1", "--template"])
            .arg(&template),
    );
    assert!(out.contains("user p1 now uses the mode mapping"), "{out}");
    // back to the standardized left arm: the fist-pinch mapping no longer fits, and the
    // refusal names the built-in template made for the set, which then applies it
    let back = [
        "vocab",
        "--user",
        "p1",
        "--arm",
        "left",
        "--size",
        "5",
        "--choose",
        "rest,wrist-flexion,wrist-extension,pronation,supination",
        "--reason",
        "back to the standardized set",
        "--apply",
    ];
    let e = fails(bin(d).args(back));
    assert!(
        e.contains("built-in template study-participant is made for it: pass --mapping-from study-participant"),
        "{e}"
    );
    stdout(
        bin(d)
            .args(back)
            .args(["--mapping-from", "study-participant"]),
    );
    let users = stdout(bin(d).args(["user", "list"]));
    assert!(users.contains("left 5, right 3"), "{users}");
    // and again the fist-pinch set, with its template, for the export below
    stdout(bin(d).args(apply).arg("--mapping-from").arg(&template));
    let exported = d.join("export");
    bin(d)
        .args(["export", "--user", "p1", "--out"])
        .arg(&exported)
        .assert()
        .success();
    let profile: Value =
        serde_json::from_str(&std::fs::read_to_string(exported.join("profile.json")).unwrap())
            .unwrap();
    let text = profile.to_string();
    assert!(text.contains(r#"["rest","fist","pinch"]"#), "{text}");
    // every decision, refused or applied, is in the export as the store holds it
    let decisions: Vec<Value> = std::fs::read_to_string(exported.join("vocab_decisions.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(decisions.len(), 5, "two refused, three applied");
    assert_eq!(strings(&decisions[4]["chosen"]), ["rest", "fist", "pinch"]);
    assert_eq!(decisions[4]["override_reason"], "fist is easy for her");
}

#[test]
fn bad_requests_get_one_line_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    screened_user(d);
    let vocab = |extra: &[&str]| {
        let mut c = bin(d);
        c.args(["vocab", "--arm", "left"]).args(extra);
        c
    };
    let cases: [(&[&str], &str); 7] = [
        (&["--user", "nobody", "--size", "3"], "--user nobody"),
        (&["--user", "p1", "--size", "11"], "--size 11"),
        (&["--user", "p1", "--size", "1"], "--size 1"),
        (
            &["--user", "p1", "--size", "3", "--day", "2020-01-01"],
            "no screening data that day",
        ),
        (
            &["--user", "p1", "--size", "3", "--choose", "rest,wave"],
            "unknown gesture 'wave'",
        ),
        (
            &[
                "--user",
                "p1",
                "--size",
                "3",
                "--choose",
                "fist,pinch",
                "--reason",
                "x",
            ],
            "--choose",
        ),
        (
            &["--user", "p1", "--size", "3", "--reason", "x"],
            "--reason",
        ),
    ];
    for (args, want) in cases {
        let e = fails(&mut vocab(args));
        assert!(e.contains(want), "{args:?}: {e}");
        assert_eq!(e.trim().lines().count(), 1, "{args:?}: {e}");
    }
}
