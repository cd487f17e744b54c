//! Profile templates (`profiles/*.toml`): the starting configuration of a new user.
//!
//! ```toml
//! name = "study-participant"
//! description = "…"
//! arms = ["left", "right"]
//! auto_mode_switching = false  # optional; live trials switch modes automatically by default
//! [vocabulary]
//! left = ["rest", "wrist-flexion", …]
//! right = ["rest", "wrist-flexion", "wrist-extension"]
//! [stability]            # optional; defaults are the paper's
//! confidence_gate = 0.75
//! [[mapping]]
//! mode = "arm-drive"
//! arm = "left"
//! gesture = "wrist-flexion"
//! motion = "base-forward"
//! ```

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::config_file::{ConfigError, parse_toml, read_toml};
use crate::control::{Binding, ModeMapping, StabilityParams};
use crate::gesture::Gesture;
use crate::signal::Arm;

/// Templates built into the binary, by name: the demo and the paper's participant.
pub const BUILTIN: [(&str, &str); 3] = [
    ("demo", include_str!("../../profiles/demo.toml")),
    (
        "study-participant",
        include_str!("../../profiles/study-participant.toml"),
    ),
    (
        "exploratory",
        include_str!("../../profiles/exploratory.toml"),
    ),
];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TemplateFile {
    name: String,
    #[serde(default)]
    description: String,
    arms: Spanned<Vec<Arm>>,
    vocabulary: VocabularyFile,
    #[serde(default)]
    stability: Option<Spanned<StabilityParams>>,
    #[serde(default)]
    mapping: Vec<Spanned<Binding>>,
    /// Learned automatic mode switching in live trials (paper 000); off unless asked for.
    #[serde(default)]
    auto_mode_switching: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VocabularyFile {
    left: Option<Spanned<Vec<Gesture>>>,
    right: Option<Spanned<Vec<Gesture>>>,
}

impl VocabularyFile {
    fn get(&self, arm: &Arm) -> Option<&Spanned<Vec<Gesture>>> {
        match arm {
            Arm::Left => self.left.as_ref(),
            Arm::Right => self.right.as_ref(),
        }
    }
}

/// A validated profile template.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProfileTemplate {
    pub name: String,
    pub description: String,
    pub arms: Vec<Arm>,
    pub vocabulary: BTreeMap<Arm, Vec<Gesture>>,
    pub stability: StabilityParams,
    pub mapping: ModeMapping,
    /// Live trials switch modes automatically by default (the clinician may still choose).
    pub auto_mode_switching: bool,
}

impl ProfileTemplate {
    /// Reads and validates a template file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let (file, text): (TemplateFile, String) = read_toml(path)?;
        Self::validate(path, &text, file)
    }

    /// Parses and validates template text (`path` names it in errors).
    pub fn parse(path: &Path, text: &str) -> Result<Self, ConfigError> {
        let file: TemplateFile = parse_toml(path, text)?;
        Self::validate(path, text, file)
    }

    /// A built-in template by name (`demo`, `study-participant`, `exploratory`).
    /// Parsed once per process: screens call this while drawing.
    pub fn builtin(name: &str) -> Option<Self> {
        static PARSED: std::sync::LazyLock<Vec<(&'static str, Option<ProfileTemplate>)>> =
            std::sync::LazyLock::new(|| {
                BUILTIN
                    .iter()
                    .map(|(n, text)| {
                        let t =
                            ProfileTemplate::parse(Path::new(&format!("profiles/{n}.toml")), text);
                        (*n, t.ok())
                    })
                    .collect()
            });
        PARSED
            .iter()
            .find(|(n, _)| *n == name)
            .and_then(|(_, t)| t.clone())
    }

    /// The built-in templates made for `vocabulary` (the same gestures on every arm, and a
    /// mode mapping that fits them), the demonstration's last: what a vocabulary change can
    /// take its mode mapping from (the paper's move from the exploratory to the standardized
    /// phase is exactly this).
    pub fn builtins_for(vocabulary: &BTreeMap<Arm, Vec<Gesture>>) -> Vec<ProfileTemplate> {
        let as_sets = |v: &BTreeMap<Arm, Vec<Gesture>>| {
            v.iter()
                .map(|(arm, g)| {
                    (
                        *arm,
                        g.iter().copied().collect::<std::collections::BTreeSet<_>>(),
                    )
                })
                .collect::<BTreeMap<_, _>>()
        };
        let wanted = as_sets(vocabulary);
        let mut out: Vec<ProfileTemplate> = BUILTIN
            .iter()
            .filter_map(|(n, _)| Self::builtin(n))
            .filter(|t| {
                as_sets(&t.vocabulary) == wanted && t.mapping.problems(vocabulary).is_empty()
            })
            .collect();
        out.sort_by_key(|t| t.name == "demo");
        out
    }

    fn validate(path: &Path, text: &str, f: TemplateFile) -> Result<Self, ConfigError> {
        let at = |span: std::ops::Range<usize>, field: &str, msg: String| {
            ConfigError::at(path, text, span, field, msg)
        };
        if f.name.trim().is_empty() {
            return Err(ConfigError::general(path, "name", "must not be empty"));
        }
        let arms_span = f.arms.span();
        let arms = f.arms.into_inner();
        if arms.is_empty() {
            return Err(at(arms_span, "arms", "name at least one arm".into()));
        }
        for (i, arm) in arms.iter().enumerate() {
            if arms[..i].contains(arm) {
                return Err(at(
                    arms_span,
                    "arms",
                    format!("the {} arm is listed twice", arm.name()),
                ));
            }
        }
        let mut vocabulary = BTreeMap::new();
        for arm in &arms {
            let Some(v) = f.vocabulary.get(arm) else {
                return Err(ConfigError::general(
                    path,
                    format!("vocabulary.{}", arm.name()),
                    "missing: every arm in use needs a vocabulary",
                ));
            };
            let field = format!("vocabulary.{}", arm.name());
            let list = v.get_ref();
            if !list.contains(&Gesture::Rest) {
                return Err(at(
                    v.span(),
                    &field,
                    "must include rest (the decoder's no-motion class)".into(),
                ));
            }
            if list.len() < 2 {
                return Err(at(
                    v.span(),
                    &field,
                    "needs rest and at least one gesture".into(),
                ));
            }
            for (i, g) in list.iter().enumerate() {
                if list[..i].contains(g) {
                    return Err(at(v.span(), &field, format!("{g} is listed twice")));
                }
            }
            vocabulary.insert(*arm, list.clone());
        }
        for arm in Arm::BOTH.iter().filter(|a| f.vocabulary.get(a).is_some()) {
            if !arms.contains(arm) {
                return Err(ConfigError::general(
                    path,
                    format!("vocabulary.{}", arm.name()),
                    format!("the {} arm is not in `arms`", arm.name()),
                ));
            }
        }
        let (stability, stability_span) = match f.stability {
            Some(s) => (*s.get_ref(), Some(s.span())),
            None => (StabilityParams::default(), None),
        };
        if let Some((field, value, msg)) = stability.problems().into_iter().next() {
            let mut e = match stability_span {
                Some(span) => at(
                    crate::config_file::value_span_in(text, span.clone(), field).unwrap_or(span),
                    &format!("stability.{field}"),
                    msg.to_string(),
                ),
                None => ConfigError::general(path, format!("stability.{field}"), msg),
            };
            e.value = Some(value);
            return Err(e);
        }
        let mapping = ModeMapping {
            bindings: f.mapping.iter().map(|b| *b.get_ref()).collect(),
        };
        for (i, b) in f.mapping.iter().enumerate() {
            let single = ModeMapping {
                bindings: mapping.bindings[..=i].to_vec(),
            };
            let problems = single.problems(&vocabulary);
            if let Some(p) = problems.into_iter().find(|p| {
                // report each problem at the binding that introduces it
                p.contains(b.get_ref().gesture.name())
            }) {
                let mut e = at(b.span(), &format!("mapping[{i}]"), p);
                e.value = Some(format!("\"{}\"", b.get_ref().gesture));
                return Err(e);
            }
            if !arms.contains(&b.get_ref().arm) {
                return Err(at(
                    b.span(),
                    &format!("mapping[{i}]"),
                    format!("the {} arm is not in `arms`", b.get_ref().arm.name()),
                ));
            }
        }
        Ok(ProfileTemplate {
            name: f.name,
            description: f.description,
            arms,
            vocabulary,
            stability,
            mapping,
            auto_mode_switching: f.auto_mode_switching,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_templates_are_valid_and_the_study_participant_has_five_and_three() {
        for (name, _) in BUILTIN {
            assert!(
                ProfileTemplate::builtin(name).is_some(),
                "{name} does not validate"
            );
        }
        let p = ProfileTemplate::builtin("study-participant").unwrap();
        assert_eq!(p.vocabulary[&Arm::Left].len(), 5);
        assert_eq!(p.vocabulary[&Arm::Right].len(), 3);
        assert_eq!(p.stability, StabilityParams::default());
    }

    #[test]
    fn a_reduced_right_arm_is_offered_the_standardized_mapping_and_others_nothing() {
        let exploratory = ProfileTemplate::builtin("exploratory").unwrap();
        let mut reduced = exploratory.vocabulary.clone();
        // the paper's day 6: the right arm keeps rest and the two wrist motions, in any order
        reduced.insert(
            Arm::Right,
            vec![
                Gesture::WristExtension,
                Gesture::Rest,
                Gesture::WristFlexion,
            ],
        );
        let names: Vec<String> = ProfileTemplate::builtins_for(&reduced)
            .into_iter()
            .map(|t| t.name)
            .collect();
        assert_eq!(names, ["study-participant", "demo"]);
        let names: Vec<String> = ProfileTemplate::builtins_for(&exploratory.vocabulary)
            .into_iter()
            .map(|t| t.name)
            .collect();
        assert_eq!(names, ["exploratory"]);
        reduced.insert(
            Arm::Left,
            vec![Gesture::Rest, Gesture::Fist, Gesture::Pinch],
        );
        assert!(ProfileTemplate::builtins_for(&reduced).is_empty());
    }

    #[test]
    fn bad_templates_are_located() {
        let base = "name = \"x\"\narms = [\"left\"]\n[vocabulary]\nleft = [\"rest\", \"fist\"]\n";
        let e = ProfileTemplate::parse(Path::new("p.toml"), &base.replace("\"fist\"", "\"wave\""))
            .unwrap_err();
        assert_eq!(
            (e.line, e.field.as_str()),
            (Some(4), "vocabulary.left[1]"),
            "{e}"
        );
        let e = ProfileTemplate::parse(Path::new("p.toml"), &base.replace("\"rest\", ", ""))
            .unwrap_err();
        assert!(e.to_string().contains("must include rest"), "{e}");
        let e = ProfileTemplate::parse(
            Path::new("p.toml"),
            &format!("{base}[stability]\nvote_window = 5\nvote_min_agree = 6\n"),
        )
        .unwrap_err();
        assert_eq!(e.field, "stability.vote_min_agree", "{e}");
        assert_eq!(e.value.as_deref(), Some("6"));
        assert_eq!(
            (e.line, e.column),
            (Some(7), Some(18)),
            "the field's own line: {e}"
        );
        let e = ProfileTemplate::parse(
            Path::new("p.toml"),
            &format!("{base}[[mapping]]\nmode = \"wrist\"\narm = \"left\"\ngesture = \"pinch\"\nmotion = \"lift-up\"\n"),
        )
        .unwrap_err();
        assert_eq!((e.field.as_str(), e.line), ("mapping[0]", Some(5)), "{e}");
        assert_eq!(e.value.as_deref(), Some("\"pinch\""));
        assert!(e.to_string().contains("not in that arm's vocabulary"));
        let e = ProfileTemplate::parse(Path::new("p.toml"), &format!("{base}colour = 3\n"))
            .unwrap_err();
        assert!(e.to_string().contains("colour"), "{e}");
        let e = ProfileTemplate::parse(
            Path::new("p.toml"),
            &base.replace("[\"left\"]", "[\"left\", \"left\"]"),
        )
        .unwrap_err();
        assert_eq!((e.field.as_str(), e.line), ("arms", Some(2)), "{e}");
        assert!(
            e.to_string().contains("the left arm is listed twice"),
            "{e}"
        );
        // a vote window too long to allocate is named, not a crash when live control starts
        let e = ProfileTemplate::parse(
            Path::new("p.toml"),
            &format!("{base}[stability]\nvote_window = 9223372036854775807\n"),
        )
        .unwrap_err();
        assert_eq!(e.field, "stability.vote_window", "{e}");
    }
}
