//! Protocol definitions, `sessions/*.toml`, parsed and checked before anything starts: impossible
//! timings (a hold shorter than its kept part, zero sets …) are rejected with file, line, column,
//! field and value.

use std::path::Path;

use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::config_file::{ConfigError, parse_toml, read_toml};
use crate::signal::window::{STRIDE_S, WINDOW_S};

/// What kind of session a protocol runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProtocolKind {
    /// Cue-based collection of training data within an effort band.
    Collection,
    /// Each gesture once at maximum voluntary contraction.
    Mvc,
    /// Collection of only the gestures with the lowest online accuracy.
    TargetedRecollection,
    /// Every gesture of the catalog on every arm in use, to choose a vocabulary from.
    Screening,
}

/// Durations of one trial, seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    pub cue_s: f64,
    pub hold_s: f64,
    /// Final part of the hold kept for training (reaction time is spent in the rest).
    pub keep_s: f64,
    pub rest_s: f64,
}

/// Order of trials within a set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlanOrder {
    /// g1 g2 g3 g1 g2 g3 …
    Cycled,
    /// g1 g1 g1 g2 g2 g2 …
    Blocked,
}

/// Which gestures a protocol cues.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum GestureSelection {
    /// `"vocabulary"`: every gesture of the user's vocabularies; `"catalog"`: every gesture of
    /// the catalog ([`crate::gesture::Gesture::ALL`]), performed by every arm in use.
    Named(String),
    /// `{ lowest_online_accuracy = N }`: the N gestures with the lowest online accuracy.
    Lowest { lowest_online_accuracy: usize },
}

impl GestureSelection {
    /// `"catalog"`: every gesture, on every arm in use.
    pub fn is_catalog(&self) -> bool {
        matches!(self, GestureSelection::Named(n) if n == "catalog")
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimingFile {
    cue_s: Spanned<f64>,
    hold_s: Spanned<f64>,
    keep_s: Spanned<f64>,
    rest_s: Spanned<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    sets: Spanned<i64>,
    repetitions: Spanned<i64>,
    #[serde(default = "cycled")]
    order: PlanOrder,
    /// Read as a plain value and checked here, so a bad one gets a message naming the
    /// choices (serde's for an untagged enum names only the enum).
    gestures: Spanned<toml::Value>,
}

fn cycled() -> PlanOrder {
    PlanOrder::Cycled
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EffortFile {
    bands: Spanned<Vec<Vec<f64>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProtocolFile {
    name: String,
    kind: ProtocolKind,
    #[serde(default)]
    description: String,
    timing: TimingFile,
    plan: PlanFile,
    effort: Option<EffortFile>,
}

/// A validated protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    pub name: String,
    pub kind: ProtocolKind,
    pub description: String,
    pub timing: Timing,
    pub sets: u32,
    pub repetitions: u32,
    pub order: PlanOrder,
    pub gestures: GestureSelection,
    /// Effort bands in % MVC, used in turn by the sessions of a day (empty for MVC).
    pub effort_bands: Vec<(f32, f32)>,
    /// The file's text, kept with every session that runs it.
    pub source_toml: String,
}

/// Longest trial phase accepted, seconds (a typo guard: 10 minutes).
const MAX_PHASE_S: f64 = 600.0;

impl Protocol {
    /// Reads and validates `path`.
    pub fn load(path: &Path) -> Result<Protocol, ConfigError> {
        let (file, text): (ProtocolFile, String) = read_toml(path)?;
        validate(path, &text, file)
    }

    /// Validates protocol text (`path` names it in errors).
    pub fn parse(path: &Path, text: &str) -> Result<Protocol, ConfigError> {
        let file: ProtocolFile = parse_toml(path, text)?;
        validate(path, text, file)
    }

    /// Duration of one trial, seconds.
    pub fn trial_s(&self) -> f64 {
        self.timing.cue_s + self.timing.hold_s + self.timing.rest_s
    }

    /// The effort band of the day's `n`-th session of this protocol (0-based), alternating.
    pub fn band_for_session(&self, n: usize) -> Option<(f32, f32)> {
        (!self.effort_bands.is_empty()).then(|| self.effort_bands[n % self.effort_bands.len()])
    }
}

/// `plan.gestures`: `"vocabulary"`, `"catalog"` or `{ lowest_online_accuracy = N }`, N ≥ 1.
fn gesture_selection(v: &toml::Value) -> Result<GestureSelection, String> {
    const CHOICES: &str = "must be \"vocabulary\", \"catalog\" or { lowest_online_accuracy = N }";
    match v {
        toml::Value::String(n) if n == "vocabulary" || n == "catalog" => {
            Ok(GestureSelection::Named(n.clone()))
        }
        toml::Value::Table(t) if t.len() == 1 && t.contains_key("lowest_online_accuracy") => {
            match t["lowest_online_accuracy"].as_integer() {
                Some(n) if (1..=100).contains(&n) => Ok(GestureSelection::Lowest {
                    lowest_online_accuracy: n as usize,
                }),
                _ => Err(format!(
                    "lowest_online_accuracy = {} must be a whole number of gestures from 1 to 100",
                    t["lowest_online_accuracy"]
                )),
            }
        }
        other => Err(format!("{other} {CHOICES}")),
    }
}

fn validate(path: &Path, text: &str, f: ProtocolFile) -> Result<Protocol, ConfigError> {
    let err = |span: std::ops::Range<usize>, field: &str, msg: &str| {
        Err(ConfigError::at(path, text, span, field, msg))
    };
    let t = &f.timing;
    for (name, v) in [
        ("timing.cue_s", &t.cue_s),
        ("timing.hold_s", &t.hold_s),
        ("timing.keep_s", &t.keep_s),
        ("timing.rest_s", &t.rest_s),
    ] {
        let x = *v.get_ref();
        if !(x.is_finite() && (0.0..=MAX_PHASE_S).contains(&x)) {
            return err(v.span(), name, "must be a number of seconds from 0 to 600");
        }
    }
    if *t.hold_s.get_ref() <= 0.0 {
        return err(
            t.hold_s.span(),
            "timing.hold_s",
            "the hold must last longer than 0 s",
        );
    }
    // wherever the kept part starts, it then holds one whole window of the 40 ms grid
    let min_keep_s = WINDOW_S + STRIDE_S;
    if *t.keep_s.get_ref() < min_keep_s - 1e-9 {
        return err(
            t.keep_s.span(),
            "timing.keep_s",
            &format!(
                "the kept part must last at least {min_keep_s:.2} s, to hold one whole {:.0} ms \
                 RMS window wherever it starts on the windows' {:.0} ms stride",
                WINDOW_S * 1000.0,
                STRIDE_S * 1000.0
            ),
        );
    }
    if t.keep_s.get_ref() > t.hold_s.get_ref() {
        return err(
            t.keep_s.span(),
            "timing.keep_s",
            &format!(
                "the kept part cannot be longer than the hold ({} s)",
                t.hold_s.get_ref()
            ),
        );
    }
    let p = &f.plan;
    for (name, v) in [("plan.sets", &p.sets), ("plan.repetitions", &p.repetitions)] {
        if !(1..=100).contains(v.get_ref()) {
            return err(v.span(), name, "must be a whole number from 1 to 100");
        }
    }
    let gestures = match gesture_selection(p.gestures.get_ref()) {
        Ok(g) => g,
        Err(why) => return err(p.gestures.span(), "plan.gestures", &why),
    };
    let name = f.name.trim();
    if name.is_empty() || name.chars().count() > 80 || name.chars().any(char::is_control) {
        return Err(ConfigError::general(
            path,
            "name",
            format!("{:?} must be 1 to 80 characters on one line", f.name),
        ));
    }
    let mut bands = Vec::new();
    if let Some(e) = &f.effort {
        for b in e.bands.get_ref() {
            let &[lo, hi] = b.as_slice() else {
                return err(
                    e.bands.span(),
                    "effort.bands",
                    &format!("{b:?} is not a band: give [low, high] in % MVC"),
                );
            };
            if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi && hi <= 100.0) {
                return err(
                    e.bands.span(),
                    "effort.bands",
                    &format!("[{lo}, {hi}] is not a band of % MVC with 0 <= low < high <= 100"),
                );
            }
            bands.push((lo as f32, hi as f32));
        }
    }
    match f.kind {
        ProtocolKind::Mvc if !bands.is_empty() => {
            return Err(ConfigError::general(
                path,
                "effort",
                "an MVC protocol has no effort band (effort is maximal)",
            ));
        }
        ProtocolKind::Collection | ProtocolKind::TargetedRecollection | ProtocolKind::Screening
            if bands.is_empty() =>
        {
            return Err(ConfigError::general(
                path,
                "effort.bands",
                "a collection protocol needs at least one effort band",
            ));
        }
        _ => {}
    }
    if matches!(f.kind, ProtocolKind::TargetedRecollection)
        != matches!(gestures, GestureSelection::Lowest { .. })
    {
        return err(
            p.gestures.span(),
            "plan.gestures",
            "targeted-recollection protocols (and only they) select { lowest_online_accuracy = N }",
        );
    }
    if (f.kind == ProtocolKind::Screening) != gestures.is_catalog() && f.kind != ProtocolKind::Mvc {
        return err(
            p.gestures.span(),
            "plan.gestures",
            "screening protocols (and, besides MVC, only they) cue gestures = \"catalog\"",
        );
    }
    Ok(Protocol {
        name: name.to_string(),
        kind: f.kind,
        description: f.description,
        timing: Timing {
            cue_s: *t.cue_s.get_ref(),
            hold_s: *t.hold_s.get_ref(),
            keep_s: *t.keep_s.get_ref(),
            rest_s: *t.rest_s.get_ref(),
        },
        sets: *p.sets.get_ref() as u32,
        repetitions: *p.repetitions.get_ref() as u32,
        order: p.order,
        gestures,
        effort_bands: bands,
        source_toml: text.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> Protocol {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("sessions")
            .join(name);
        Protocol::load(&p).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn the_shipped_protocols_are_the_papers() {
        let d = shipped("daily-calibration.toml");
        assert_eq!(
            (d.timing.cue_s, d.timing.hold_s, d.timing.keep_s),
            (3.0, 5.0, 4.0)
        );
        assert_eq!((d.sets, d.repetitions), (5, 3));
        assert_eq!(d.band_for_session(0), Some((15.0, 30.0)));
        assert_eq!(d.band_for_session(1), Some((20.0, 40.0)));
        assert_eq!(d.band_for_session(2), Some((15.0, 30.0)));
        let m = shipped("mvc.toml");
        assert_eq!(
            (m.kind, m.sets, m.repetitions, m.band_for_session(0)),
            (ProtocolKind::Mvc, 1, 1, None)
        );
        let s = shipped("screening.toml");
        assert_eq!(
            (s.kind, s.sets, s.repetitions, s.gestures.is_catalog()),
            (ProtocolKind::Screening, 2, 2, true)
        );
        assert_eq!(
            (s.timing.cue_s, s.timing.hold_s, s.timing.keep_s),
            (3.0, 5.0, 4.0)
        );
        assert!(s.band_for_session(0).is_some());
        // an MVC of the whole catalog gives screening references for every gesture
        let m = Protocol::parse(
            Path::new("m.toml"),
            &m.source_toml
                .replace("gestures = \"vocabulary\"", "gestures = \"catalog\""),
        )
        .unwrap();
        assert!(m.gestures.is_catalog());
        let t = shipped("targeted-recollection.toml");
        assert_eq!(
            t.gestures,
            GestureSelection::Lowest {
                lowest_online_accuracy: 2
            }
        );
    }

    #[test]
    fn impossible_timings_are_rejected_with_their_place() {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/daily-calibration.toml"),
        )
        .unwrap();
        let p = Path::new("s.toml");
        let e = Protocol::parse(p, &text.replace("keep_s = 4.0", "keep_s = 6.0")).unwrap_err();
        assert_eq!(e.field, "timing.keep_s");
        assert_eq!(e.value.as_deref(), Some("6.0"));
        assert!(
            e.line.is_some() && e.to_string().contains("longer than the hold"),
            "{e}"
        );
        // too short to hold a whole window: every trial would be discarded and redone forever
        let e = Protocol::parse(p, &text.replace("keep_s = 4.0", "keep_s = 0.1")).unwrap_err();
        assert_eq!(e.field, "timing.keep_s");
        assert!(
            e.to_string()
                .contains("must last at least 0.12 s, to hold one whole 80 ms RMS window"),
            "{e}"
        );
        assert!(Protocol::parse(p, &text.replace("keep_s = 4.0", "keep_s = 0.12")).is_ok());
        // bad gesture selections name the choices; a band is two numbers; a name is a line
        for (from, to, says) in [
            (
                "gestures = \"vocabulary\"",
                "gestures = []",
                "[] must be \"vocabulary\", \"catalog\" or { lowest_online_accuracy = N }",
            ),
            (
                "gestures = \"vocabulary\"",
                "gestures = \"wave\"",
                "\"wave\" must be \"vocabulary\"",
            ),
            (
                "gestures = \"vocabulary\"",
                "gestures = 3",
                "3 must be \"vocabulary\"",
            ),
            (
                "bands = [[15.0, 30.0], [20.0, 40.0]]",
                "bands = [[15.0, 30.0, 45.0]]",
                "[15.0, 30.0, 45.0] is not a band: give [low, high] in % MVC",
            ),
            (
                "name = \"daily-calibration\"",
                "name = \"  \"",
                "must be 1 to 80 characters on one line",
            ),
            (
                "name = \"daily-calibration\"",
                "name = \"a\\nb\"",
                "must be 1 to 80 characters on one line",
            ),
        ] {
            assert!(text.contains(from), "{from}");
            let e = Protocol::parse(p, &text.replace(from, to)).unwrap_err();
            assert!(e.to_string().contains(says), "{to}: {e}");
        }
        let targeted = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/targeted-recollection.toml"),
        )
        .unwrap();
        for n in ["0", "-1", "2.5"] {
            let e = Protocol::parse(
                p,
                &targeted.replace(
                    "lowest_online_accuracy = 2",
                    &format!("lowest_online_accuracy = {n}"),
                ),
            )
            .unwrap_err();
            assert_eq!(e.field, "plan.gestures");
            assert!(
                e.to_string().contains(&format!(
                    "lowest_online_accuracy = {n} must be a whole number of gestures from 1 to 100"
                )),
                "{e}"
            );
        }
        let e = Protocol::parse(p, &text.replace("sets = 5", "sets = 0")).unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.value.as_deref()),
            ("plan.sets", Some("0")),
            "{e}"
        );
        let e = Protocol::parse(p, &text.replace("hold_s = 5.0", "hold_s = \"long\"")).unwrap_err();
        assert_eq!(e.field, "timing.hold_s", "{e}");
        let e = Protocol::parse(p, &text.replace("[[15.0, 30.0]", "[[35.0, 30.0]")).unwrap_err();
        assert_eq!(e.field, "effort.bands", "{e}");
        let e = Protocol::parse(
            p,
            &text.replace("gestures = \"vocabulary\"", "gestures = \"all\""),
        )
        .unwrap_err();
        assert_eq!(e.field, "plan.gestures", "{e}");
        let e = Protocol::parse(
            p,
            &text.replace("gestures = \"vocabulary\"", "gestures = \"catalog\""),
        )
        .unwrap_err();
        assert!(e.to_string().contains("screening protocols"), "{e}");
        let e = Protocol::parse(
            p,
            &text.replace("kind = \"collection\"", "kind = \"screening\""),
        )
        .unwrap_err();
        assert_eq!(e.field, "plan.gestures", "{e}");
    }
}
