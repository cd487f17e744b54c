//! Vocabulary selection (paper, §3.2–3.3 and Supplementary A.1): from screening trials, the
//! average RMS heatmap of every candidate gesture on one arm, the cosine similarity between
//! those averages, and the most separable subset of a requested size. Rest is always in the
//! vocabulary (the decoder needs a "do nothing" class), so the size `k` counts it.
//!
//! Objective: minimise the largest pairwise cosine similarity among the chosen gestures (the
//! pair most likely to be confused bounds the decoder), ties broken by the lower mean pairwise
//! similarity, remaining ties by the earliest subset in catalog order (deterministic). With at
//! most [`EXHAUSTIVE_MAX_CANDIDATES`] candidates every subset is scored (C(11, k-1) ≤ 462, a few
//! microseconds); above that a greedy search is used (see [`most_separable`]).
//!
//! Pure computation: no store, no terminal. Heatmaps are one arm's channel RMS in µV; the
//! length is whatever the caller passes (128 for a sleeve), as long as every window agrees.

use chrono::NaiveDate;
use serde::{Deserialize, Serialize};

use crate::gesture::Gesture;
use crate::signal::Arm;
use crate::store::{SessionId, VocabDecision};

/// Largest candidate count searched exhaustively; beyond it the greedy search runs.
pub const EXHAUSTIVE_MAX_CANDIDATES: usize = 12;

/// Why a selection cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VocabError {
    #[error("no screening windows to select a vocabulary from")]
    NoData,
    #[error("the screening data holds no rest windows; rest is always part of a vocabulary")]
    MissingRest,
    /// An override without rest (the decoder's no-motion class).
    #[error(
        "the chosen set has no rest: rest is always part of a vocabulary (the decoder's no-motion class)"
    )]
    ChoiceWithoutRest,
    #[error("vocabulary size {k} is too small: it counts rest, so it must be at least 2")]
    SizeTooSmall { k: usize },
    #[error(
        "vocabulary size {k} is too large: only {available} gestures (rest included) have screening data"
    )]
    SizeTooLarge { k: usize, available: usize },
    #[error("a {gesture} window has {len} values, the others {expected}")]
    WrongLength {
        gesture: Gesture,
        len: usize,
        expected: usize,
    },
    #[error("a {gesture} window holds a value that is not a finite number")]
    NonFinite { gesture: Gesture },
    #[error("the average {gesture} heatmap is all zeros; its similarity is undefined")]
    ZeroHeatmap { gesture: Gesture },
    #[error("{gesture} is not a candidate (no screening data); candidates: {candidates}")]
    NotACandidate {
        gesture: Gesture,
        candidates: String,
    },
    #[error("{gesture} is listed twice")]
    Duplicate { gesture: Gesture },
    #[error("the similarity matrix is {rows} x {cols} for {n} candidates")]
    BadMatrix { rows: usize, cols: usize, n: usize },
}

/// The average heatmap of each gesture that has windows, in catalog order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeanHeatmaps {
    pub gestures: Vec<Gesture>,
    /// One average per gesture, µV, channel order as given.
    pub means_uv: Vec<Vec<f32>>,
    /// Windows averaged per gesture.
    pub windows: Vec<usize>,
}

/// Averages windows per label. `pairs` yields `(label, one arm's window)`.
pub fn mean_heatmaps<'a>(
    pairs: impl IntoIterator<Item = (Gesture, &'a [f32])>,
) -> Result<MeanHeatmaps, VocabError> {
    let mut sums: Vec<Option<(Vec<f64>, usize)>> = vec![None; Gesture::ALL.len()];
    let mut expected: Option<usize> = None;
    for (g, w) in pairs {
        let len = *expected.get_or_insert(w.len());
        if w.len() != len || len == 0 {
            return Err(VocabError::WrongLength {
                gesture: g,
                len: w.len(),
                expected: len,
            });
        }
        if w.iter().any(|v| !v.is_finite()) {
            return Err(VocabError::NonFinite { gesture: g });
        }
        let (sum, n) = sums[g.index()].get_or_insert_with(|| (vec![0.0; len], 0));
        for (s, v) in sum.iter_mut().zip(w) {
            *s += f64::from(*v);
        }
        *n += 1;
    }
    let mut out = MeanHeatmaps {
        gestures: Vec::new(),
        means_uv: Vec::new(),
        windows: Vec::new(),
    };
    for (g, slot) in Gesture::ALL.into_iter().zip(sums) {
        if let Some((sum, n)) = slot {
            out.gestures.push(g);
            out.means_uv
                .push(sum.iter().map(|s| (s / n as f64) as f32).collect());
            out.windows.push(n);
        }
    }
    if out.gestures.is_empty() {
        return Err(VocabError::NoData);
    }
    Ok(out)
}

/// Cosine similarity between every pair of heatmaps (1 on the diagonal), in f64. A zero
/// heatmap has no direction and is refused.
pub fn cosine_matrix(m: &MeanHeatmaps) -> Result<Vec<Vec<f64>>, VocabError> {
    let norms: Vec<f64> = m
        .means_uv
        .iter()
        .map(|v| v.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>().sqrt())
        .collect();
    if let Some(i) = norms.iter().position(|n| *n == 0.0) {
        return Err(VocabError::ZeroHeatmap {
            gesture: m.gestures[i],
        });
    }
    let n = m.gestures.len();
    let mut s = vec![vec![1.0; n]; n];
    for i in 0..n {
        for j in i + 1..n {
            let dot: f64 = m.means_uv[i]
                .iter()
                .zip(&m.means_uv[j])
                .map(|(a, b)| f64::from(*a) * f64::from(*b))
                .sum();
            let c = (dot / (norms[i] * norms[j])).clamp(-1.0, 1.0);
            s[i][j] = c;
            s[j][i] = c;
        }
    }
    Ok(s)
}

/// How a choice was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SearchMethod {
    /// Every subset scored.
    Exhaustive,
    /// Greedy, for more than [`EXHAUSTIVE_MAX_CANDIDATES`] candidates.
    Greedy,
}

/// A subset and its score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Choice {
    /// In candidate (catalog) order, rest included.
    pub gestures: Vec<Gesture>,
    /// Largest pairwise cosine similarity among them.
    pub max_similarity: f64,
    /// Mean pairwise cosine similarity among them.
    pub mean_similarity: f64,
    pub method: SearchMethod,
}

/// `(max, mean)` pairwise similarity of the candidates at `idx` (sorted indices); `(-inf, -inf)`
/// for fewer than two. Pairs are summed in index order so equal sets score bit-identically.
pub fn score(sim: &[Vec<f64>], idx: &[usize]) -> (f64, f64) {
    let mut max = f64::NEG_INFINITY;
    let mut sum = 0.0;
    let mut pairs = 0usize;
    for (a, &i) in idx.iter().enumerate() {
        for &j in &idx[a + 1..] {
            max = max.max(sim[i][j]);
            sum += sim[i][j];
            pairs += 1;
        }
    }
    if pairs == 0 {
        (f64::NEG_INFINITY, f64::NEG_INFINITY)
    } else {
        (max, sum / pairs as f64)
    }
}

fn better(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

/// Indices (sorted) of the `k` candidates, `always` among them, that minimise the largest
/// pairwise similarity, then the mean; earlier subsets in lexicographic index order win ties.
///
/// Up to [`EXHAUSTIVE_MAX_CANDIDATES`] candidates every subset is scored. Above, greedily: start
/// from `always` and repeatedly add the candidate whose addition gives the best score (same
/// objective and tie order). Greedy is not guaranteed optimal; it is the documented fallback for
/// catalogs too large to enumerate quickly. `k` is clamped to `1..=sim.len()`; an empty
/// matrix or an `always` outside it gives no indices.
pub fn most_separable(sim: &[Vec<f64>], always: usize, k: usize) -> (Vec<usize>, SearchMethod) {
    let n = sim.len();
    if n == 0 || always >= n {
        return (Vec::new(), SearchMethod::Exhaustive);
    }
    let k = k.clamp(1, n);
    let others: Vec<usize> = (0..n).filter(|i| *i != always).collect();
    let with_always = |mut v: Vec<usize>| {
        v.push(always);
        v.sort_unstable();
        v
    };
    if n <= EXHAUSTIVE_MAX_CANDIDATES {
        let mut best: Option<((f64, f64), Vec<usize>)> = None;
        let mut pick: Vec<usize> = (0..k - 1).collect();
        loop {
            let set = with_always(pick.iter().map(|p| others[*p]).collect());
            let s = score(sim, &set);
            if best
                .as_ref()
                .is_none_or(|(b, bset)| better(s, *b) || (s == *b && set < *bset))
            {
                best = Some((s, set));
            }
            if !next_combination(&mut pick, others.len()) {
                break;
            }
        }
        (
            best.map(|b| b.1).unwrap_or_default(),
            SearchMethod::Exhaustive,
        )
    } else {
        let mut set = vec![always];
        while set.len() < k {
            let mut best: Option<((f64, f64), Vec<usize>)> = None;
            for &c in others.iter().filter(|c| !set.contains(c)) {
                let mut trial = set.clone();
                trial.push(c);
                trial.sort_unstable();
                let s = score(sim, &trial);
                if best.as_ref().is_none_or(|(b, _)| better(s, *b)) {
                    best = Some((s, trial));
                }
            }
            match best {
                Some((_, t)) => set = t,
                None => break,
            }
        }
        (set, SearchMethod::Greedy)
    }
}

/// Advances `pick` (strictly increasing indices below `n`) to the next combination in
/// lexicographic order; `false` after the last.
fn next_combination(pick: &mut [usize], n: usize) -> bool {
    let k = pick.len();
    for i in (0..k).rev() {
        if pick[i] < n - k + i {
            pick[i] += 1;
            for j in i + 1..k {
                pick[j] = pick[j - 1] + 1;
            }
            return true;
        }
    }
    false
}

fn check_matrix(candidates: &[Gesture], sim: &[Vec<f64>]) -> Result<(), VocabError> {
    let n = candidates.len();
    if sim.len() != n || sim.iter().any(|r| r.len() != n) {
        return Err(VocabError::BadMatrix {
            rows: sim.len(),
            cols: sim.first().map_or(0, Vec::len),
            n,
        });
    }
    Ok(())
}

/// The most separable `k` of `candidates` (rest included and counted) for their similarity
/// matrix `sim` (rows and columns in candidate order).
pub fn select(candidates: &[Gesture], sim: &[Vec<f64>], k: usize) -> Result<Choice, VocabError> {
    if candidates.is_empty() {
        return Err(VocabError::NoData);
    }
    check_matrix(candidates, sim)?;
    let rest = candidates
        .iter()
        .position(|g| *g == Gesture::Rest)
        .ok_or(VocabError::MissingRest)?;
    if k < 2 {
        return Err(VocabError::SizeTooSmall { k });
    }
    if k > candidates.len() {
        return Err(VocabError::SizeTooLarge {
            k,
            available: candidates.len(),
        });
    }
    let (idx, method) = most_separable(sim, rest, k);
    let (max_similarity, mean_similarity) = score(sim, &idx);
    Ok(Choice {
        gestures: idx.iter().map(|i| candidates[*i]).collect(),
        max_similarity,
        mean_similarity,
        method,
    })
}

/// Scores a clinician's own choice: every gesture must be a candidate, listed once, rest among
/// them, at least two. Returned in candidate order.
pub fn evaluate_override(
    candidates: &[Gesture],
    sim: &[Vec<f64>],
    chosen: &[Gesture],
) -> Result<Choice, VocabError> {
    check_matrix(candidates, sim)?;
    let mut idx = Vec::with_capacity(chosen.len());
    for g in chosen {
        let i =
            candidates
                .iter()
                .position(|c| c == g)
                .ok_or_else(|| VocabError::NotACandidate {
                    gesture: *g,
                    candidates: candidates
                        .iter()
                        .map(|c| c.name())
                        .collect::<Vec<_>>()
                        .join(", "),
                })?;
        if idx.contains(&i) {
            return Err(VocabError::Duplicate { gesture: *g });
        }
        idx.push(i);
    }
    if !chosen.contains(&Gesture::Rest) {
        return Err(VocabError::ChoiceWithoutRest);
    }
    if idx.len() < 2 {
        return Err(VocabError::SizeTooSmall { k: idx.len() });
    }
    idx.sort_unstable();
    let (max_similarity, mean_similarity) = score(sim, &idx);
    Ok(Choice {
        gestures: idx.iter().map(|i| candidates[*i]).collect(),
        max_similarity,
        mean_similarity,
        method: SearchMethod::Exhaustive,
    })
}

/// One arm's screening analysis: averages, their similarity, and the automatic choice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Analysis {
    pub means: MeanHeatmaps,
    /// Cosine similarity, rows and columns in `means.gestures` order.
    pub similarity: Vec<Vec<f64>>,
    pub choice: Choice,
}

impl Analysis {
    /// Averages `pairs` (`(label, one arm's window)`), compares them and picks `k` gestures.
    pub fn new<'a>(
        pairs: impl IntoIterator<Item = (Gesture, &'a [f32])>,
        k: usize,
    ) -> Result<Analysis, VocabError> {
        let means = mean_heatmaps(pairs)?;
        let similarity = cosine_matrix(&means)?;
        let choice = select(&means.gestures, &similarity, k)?;
        Ok(Analysis {
            means,
            similarity,
            choice,
        })
    }

    /// The automatic choice for another size, from the same matrix.
    pub fn resize(&mut self, k: usize) -> Result<(), VocabError> {
        self.choice = select(&self.means.gestures, &self.similarity, k)?;
        Ok(())
    }

    /// The record of accepting `chosen` (the automatic choice, or an override with `reason`).
    pub fn decision(
        &self,
        at: DecisionContext,
        chosen: &Choice,
        reason: Option<String>,
    ) -> VocabDecision {
        let overridden = chosen.gestures != self.choice.gestures;
        VocabDecision {
            user: at.user,
            date: at.date,
            arm: at.arm,
            candidates: self.means.gestures.clone(),
            similarity: self.similarity.clone(),
            mean_heatmaps_uv: self.means.means_uv.clone(),
            windows: self
                .means
                .windows
                .iter()
                .map(|n| u32::try_from(*n).unwrap_or(u32::MAX))
                .collect(),
            size: u32::try_from(self.choice.gestures.len()).unwrap_or(u32::MAX),
            automatic: self.choice.gestures.clone(),
            chosen: chosen.gestures.clone(),
            overridden,
            override_reason: if overridden { reason } else { None },
            source_sessions: at.sessions,
            at_utc: at.at_utc,
        }
    }
}

/// Whose, which arm and day, from which sessions, and when: what a decision record needs
/// besides the analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct DecisionContext {
    pub user: String,
    pub date: NaiveDate,
    pub arm: Arm,
    pub sessions: Vec<SessionId>,
    pub at_utc: String,
}

#[cfg(test)]
mod tests {
    use super::*;
    use Gesture::*;
    use proptest::prelude::*;

    fn means(rows: &[(Gesture, Vec<f32>)]) -> MeanHeatmaps {
        mean_heatmaps(rows.iter().map(|(g, v)| (*g, v.as_slice()))).unwrap()
    }

    #[test]
    fn averages_are_per_label_in_catalog_order() {
        let m = means(&[
            (Fist, vec![1.0, 3.0]),
            (Rest, vec![0.5, 0.5]),
            (Fist, vec![3.0, 5.0]),
        ]);
        assert_eq!(m.gestures, vec![Rest, Fist]);
        assert_eq!(m.means_uv, vec![vec![0.5, 0.5], vec![2.0, 4.0]]);
        assert_eq!(m.windows, vec![1, 2]);
    }

    #[test]
    fn bad_windows_are_errors_naming_the_gesture() {
        let e = mean_heatmaps([(Rest, &[1.0f32, 2.0][..]), (Fist, &[1.0][..])]).unwrap_err();
        assert_eq!(e.to_string(), "a fist window has 1 values, the others 2");
        let e = mean_heatmaps([(Pinch, &[f32::NAN][..])]).unwrap_err();
        assert!(matches!(e, VocabError::NonFinite { gesture: Pinch }));
        assert_eq!(mean_heatmaps([]).unwrap_err(), VocabError::NoData);
        let m = means(&[(Rest, vec![1.0, 0.0]), (Fist, vec![0.0, 0.0])]);
        assert!(matches!(
            cosine_matrix(&m),
            Err(VocabError::ZeroHeatmap { gesture: Fist })
        ));
    }

    /// Hand-computed: rest (1,0,0), flexion (1,1,0), extension (0,1,0), fist (0,0,1).
    /// cos(rest, flex) = 1/√2 ≈ 0.707, cos(flex, ext) ≈ 0.707, every other pair 0.
    /// k = 3: {rest, ext, fist} has all pairs 0 (max 0) — the only zero-max triple with rest.
    /// k = 2: rest with ext or fist both score (0, 0); ext comes first in the catalog.
    /// k = 4: all four, max 0.707, mean (0.707 + 0.707) / 6.
    #[test]
    fn a_small_case_matches_the_hand_computation() {
        let m = means(&[
            (Rest, vec![1.0, 0.0, 0.0]),
            (WristFlexion, vec![1.0, 1.0, 0.0]),
            (WristExtension, vec![0.0, 1.0, 0.0]),
            (Fist, vec![0.0, 0.0, 1.0]),
        ]);
        let s = cosine_matrix(&m).unwrap();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((s[0][1] - h).abs() < 1e-7 && (s[1][2] - h).abs() < 1e-7);
        assert_eq!((s[0][2], s[0][3], s[2][3]), (0.0, 0.0, 0.0));
        let c = select(&m.gestures, &s, 3).unwrap();
        assert_eq!(c.gestures, vec![Rest, WristExtension, Fist]);
        assert_eq!((c.max_similarity, c.mean_similarity), (0.0, 0.0));
        assert_eq!(c.method, SearchMethod::Exhaustive);
        assert_eq!(
            select(&m.gestures, &s, 2).unwrap().gestures,
            vec![Rest, WristExtension]
        );
        let all = select(&m.gestures, &s, 4).unwrap();
        assert!((all.max_similarity - h).abs() < 1e-7);
        assert!((all.mean_similarity - 2.0 * h / 6.0).abs() < 1e-7);
    }

    #[test]
    fn sizes_rest_and_overrides_are_checked() {
        let g = [Rest, Fist, Pinch];
        let s = vec![
            vec![1.0, 0.2, 0.3],
            vec![0.2, 1.0, 0.9],
            vec![0.3, 0.9, 1.0],
        ];
        assert_eq!(
            select(&g, &s, 1).unwrap_err(),
            VocabError::SizeTooSmall { k: 1 }
        );
        assert_eq!(
            select(&g, &s, 4).unwrap_err().to_string(),
            "vocabulary size 4 is too large: only 3 gestures (rest included) have screening data"
        );
        assert_eq!(
            select(&[Fist, Pinch], &[vec![1.0, 0.5], vec![0.5, 1.0]], 2).unwrap_err(),
            VocabError::MissingRest
        );
        assert!(matches!(
            select(&g, &s[..2], 2),
            Err(VocabError::BadMatrix { .. })
        ));
        let o = evaluate_override(&g, &s, &[Pinch, Rest]).unwrap();
        assert_eq!((o.gestures, o.max_similarity), (vec![Rest, Pinch], 0.3));
        let e = evaluate_override(&g, &s, &[Rest, HandOpen]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "hand-open is not a candidate (no screening data); candidates: rest, fist, pinch"
        );
        assert_eq!(
            evaluate_override(&g, &s, &[Fist, Pinch]).unwrap_err(),
            VocabError::ChoiceWithoutRest
        );
        assert_eq!(
            evaluate_override(&g, &s, &[Rest, Fist, Rest]).unwrap_err(),
            VocabError::Duplicate { gesture: Rest }
        );
    }

    #[test]
    fn more_than_twelve_candidates_use_the_greedy_search() {
        // 14 candidates on a line: similarity falls with distance, so greedy spreads them out.
        let n = 14;
        let sim: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| 1.0 - (i as f64 - j as f64).abs() / n as f64)
                    .collect()
            })
            .collect();
        let (set, method) = most_separable(&sim, 0, 3);
        assert_eq!(method, SearchMethod::Greedy);
        assert_eq!(set.len(), 3);
        assert!(set.contains(&0) && set.contains(&13), "{set:?}");
    }

    fn brute_force(sim: &[Vec<f64>], k: usize) -> (f64, f64) {
        let n = sim.len();
        let mut best = (f64::INFINITY, f64::INFINITY);
        for mask in 0u32..(1 << n) {
            if mask & 1 == 0 || mask.count_ones() as usize != k {
                continue;
            }
            let idx: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
            let s = score(sim, &idx);
            if better(s, best) {
                best = s;
            }
        }
        best
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Against every bitmask subset: same best score, and the choice holds rest (index 0).
        #[test]
        fn exhaustive_search_finds_the_brute_force_optimum(
            (n, vals, k) in (2usize..=10).prop_flat_map(|n| (
                Just(n),
                proptest::collection::vec(0u8..8, n * n),
                2..=n,
            ))
        ) {
            // coarse values make ties frequent, which exercises the tie rules
            let mut sim = vec![vec![1.0; n]; n];
            for i in 0..n {
                for j in i + 1..n {
                    let v = f64::from(vals[i * n + j]) / 8.0;
                    sim[i][j] = v;
                    sim[j][i] = v;
                }
            }
            let g = &Gesture::ALL[..n];
            let c = select(g, &sim, k).unwrap();
            prop_assert_eq!(c.gestures.len(), k);
            prop_assert_eq!(c.gestures[0], Rest);
            prop_assert_eq!((c.max_similarity, c.mean_similarity), brute_force(&sim, k));
            // deterministic: the same input gives the same set
            prop_assert_eq!(select(g, &sim, k).unwrap().gestures, c.gestures);
        }
    }
}
