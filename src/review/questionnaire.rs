//! The two questionnaires of the study (paper §7.4, Fig. 10): the System Usability Scale and a
//! 7-point NASA-TLX, with their standard scoring. Answers are validated when built, so a stored
//! questionnaire always scores.

use serde::{Deserialize, Serialize};

/// SUS: ten statements answered 1 (strongly disagree) to 5 (strongly agree); odd items are
/// positive, even items negative (Brooke 1996).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SusAnswers(pub [u8; 10]);

/// The ten SUS statements, in order (Brooke 1996), with "the system" as the study used it.
pub const SUS_ITEMS: [&str; 10] = [
    "I think that I would like to use this system frequently.",
    "I found the system unnecessarily complex.",
    "I thought the system was easy to use.",
    "I think that I would need the support of a technical person to be able to use this system.",
    "I found the various functions in this system were well integrated.",
    "I thought there was too much inconsistency in this system.",
    "I would imagine that most people would learn to use this system very quickly.",
    "I found the system very cumbersome to use.",
    "I felt very confident using the system.",
    "I needed to learn a lot of things before I could get going with this system.",
];

impl SusAnswers {
    /// Checks every answer is 1–5.
    pub fn new(answers: [u8; 10]) -> Result<Self, String> {
        if let Some((i, a)) = answers
            .iter()
            .enumerate()
            .find(|(_, a)| !(1..=5).contains(*a))
        {
            return Err(format!("SUS item {}: answer {a} must be 1–5", i + 1));
        }
        Ok(SusAnswers(answers))
    }

    /// Standard score 0–100: odd items contribute answer − 1, even items 5 − answer, the sum
    /// times 2.5.
    pub fn score(&self) -> f64 {
        let sum: u32 = self
            .0
            .iter()
            .enumerate()
            .map(|(i, &a)| {
                if i % 2 == 0 {
                    a as u32 - 1
                } else {
                    5 - a as u32
                }
            })
            .sum();
        sum as f64 * 2.5
    }
}

/// Interpretive thresholds of SUS scores (Bangor, Kortum & Miller 2009; Sauro 2011): the
/// reference lines of the paper's Fig. 10.
pub const SUS_THRESHOLDS: [(f64, &str); 4] = [
    (51.0, "OK"),
    (68.0, "average"),
    (71.0, "good"),
    (80.3, "excellent"),
];

/// The adjective band a SUS score falls in.
pub fn sus_grade(score: f64) -> &'static str {
    SUS_THRESHOLDS
        .iter()
        .rev()
        .find(|(t, _)| score >= *t)
        .map_or("poor", |(_, name)| name)
}

/// NASA-TLX subscales, each answered on a 7-point scale (1 = very low, 7 = very high; for
/// performance 1 = perfect, 7 = failure, so that high always means more workload).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TlxAnswers {
    pub mental: u8,
    pub physical: u8,
    pub temporal: u8,
    pub performance: u8,
    pub effort: u8,
    pub frustration: u8,
}

/// The six subscale names and their questions.
pub const TLX_ITEMS: [(&str, &str); 6] = [
    ("mental", "How mentally demanding was the task?"),
    ("physical", "How physically demanding was the task?"),
    (
        "temporal",
        "How hurried or rushed was the pace of the task?",
    ),
    (
        "performance",
        "How successful were you in accomplishing what you were asked to do? (1 perfect, 7 failure)",
    ),
    (
        "effort",
        "How hard did you have to work to accomplish your level of performance?",
    ),
    (
        "frustration",
        "How insecure, discouraged, irritated, stressed and annoyed were you?",
    ),
];

impl TlxAnswers {
    /// From the six answers in [`TLX_ITEMS`] order, each 1–7.
    pub fn new(a: [u8; 6]) -> Result<Self, String> {
        if let Some((i, v)) = a.iter().enumerate().find(|(_, v)| !(1..=7).contains(*v)) {
            return Err(format!(
                "NASA-TLX {}: answer {v} must be 1–7",
                TLX_ITEMS[i].0
            ));
        }
        Ok(TlxAnswers {
            mental: a[0],
            physical: a[1],
            temporal: a[2],
            performance: a[3],
            effort: a[4],
            frustration: a[5],
        })
    }

    /// The answers in [`TLX_ITEMS`] order.
    pub fn values(&self) -> [u8; 6] {
        [
            self.mental,
            self.physical,
            self.temporal,
            self.performance,
            self.effort,
            self.frustration,
        ]
    }

    /// The paper's workload score: the median of the six subscales (Fig. 10, "median NASA-TLX
    /// workload score"); with six values, the mean of the middle two.
    pub fn median(&self) -> f64 {
        let mut v = self.values();
        v.sort_unstable();
        (v[2] as f64 + v[3] as f64) / 2.0
    }

    /// The raw-TLX mean of the subscales (Hart 2006), for comparison with other studies.
    pub fn raw_mean(&self) -> f64 {
        self.values().iter().map(|&v| v as f64).sum::<f64>() / 6.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sus_scores_follow_brookes_rule() {
        // all neutral → 50; best possible answers → 100; worst → 0
        assert_eq!(SusAnswers::new([3; 10]).unwrap().score(), 50.0);
        assert_eq!(
            SusAnswers::new([5, 1, 5, 1, 5, 1, 5, 1, 5, 1])
                .unwrap()
                .score(),
            100.0
        );
        assert_eq!(
            SusAnswers::new([1, 5, 1, 5, 1, 5, 1, 5, 1, 5])
                .unwrap()
                .score(),
            0.0
        );
        // Brooke's worked form: 4,2,4,2,4,2,4,2,4,2 → (3·5 + 3·5) · 2.5 = 75
        assert_eq!(
            SusAnswers::new([4, 2, 4, 2, 4, 2, 4, 2, 4, 2])
                .unwrap()
                .score(),
            75.0
        );
        assert!(SusAnswers::new([0, 3, 3, 3, 3, 3, 3, 3, 3, 3]).is_err());
        assert!(SusAnswers::new([3, 3, 3, 3, 3, 3, 3, 3, 3, 6]).is_err());
    }

    #[test]
    fn sus_grades_by_threshold() {
        assert_eq!(sus_grade(40.0), "poor");
        assert_eq!(sus_grade(51.0), "OK");
        assert_eq!(sus_grade(70.0), "average");
        assert_eq!(sus_grade(75.0), "good");
        assert_eq!(sus_grade(92.5), "excellent");
    }

    #[test]
    fn tlx_median_and_range() {
        let t = TlxAnswers::new([2, 6, 3, 1, 4, 7]).unwrap();
        // sorted 1,2,3,4,6,7 → (3+4)/2
        assert_eq!(t.median(), 3.5);
        assert!((t.raw_mean() - 23.0 / 6.0).abs() < 1e-12);
        let e = TlxAnswers::new([2, 6, 8, 1, 4, 7]).unwrap_err();
        assert!(e.contains("temporal") && e.contains('8'), "{e}");
    }
}
