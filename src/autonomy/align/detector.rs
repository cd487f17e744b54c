//! A simulated open-vocabulary detector over a depth camera view (a stand-in for OWL-ViT /
//! Grounding DINO + a segmenter on the head RGB-D stream).
//!
//! The model (documented in the module docs of `align` and in `docs/autonomy-align.md`):
//!
//! 1. **Text match** `m(q, o) ∈ [0, 1]`: the query is lower-cased, split into words, stop words
//!    dropped, plurals singularised, and matched greedily to the longest known phrase (up to
//!    three words: "cup lid", "energy drink"). Each object has weighted descriptive
//!    attributes ([`attributes`]); a term scores its weight for the object (0 if absent; a
//!    phrase the object lacks scores half its best word's weight). `m` is the mean over the
//!    query's terms, so words nothing has ("red") dilute every match — a CLIP-score stand-in.
//! 2. **Appearance noise**: `s = m + ε`, `ε ~ N(0, NOISE_SD²)` drawn per (seed, query, object):
//!    lighting, viewpoint, the network's own quirks. Deterministic from the seed.
//! 3. **Visibility**: only objects with at least `min_pixels` pixels in the view can be
//!    detected; angular area `A` (deg²) gives `v = 1 − exp(−A / area_ref_deg2)`; beyond
//!    `range_full_m` the confidence falls 10 %/m (to 0.6 at most); a mask touching the image
//!    border (object cut off) is worth `truncated_factor`.
//! 4. A detection is reported when `s ≥ min_score` (0.5); its confidence is
//!    `logistic(8 (s − 0.5)) · v · range · truncation`. Detections are sorted by confidence.
//!    An object that matches nothing (`m = 0`) is reported in Φ(−0.5/σ) ≈ 0.6 % of seeds, a
//!    weak match (`m = 0.25`, the cup for "energy drink") in ≈ 11 %: open-vocabulary false
//!    positives, with low confidence and so a small α.
//!
//! Confusion follows from the attribute weights: the bicolour cup's rim band reads as a lid
//! (`lid` 0.7 on the cup) and the lid is the cup's own, same colours (`cup` 0.75 on the lid).
//! For two well-visible objects with text matches `m₁ > m₂`, the wrong one ranks first with
//! probability ≈ Φ(−(m₁ − m₂) / (σ √2)): "cup" (1.0 vs 0.75) ≈ 19 %, "lid" (1.0 vs 0.7) ≈ 14 %;
//! "cup with straw" (1.0 vs 0.375) ≈ 1.4 %; "cup lid" (1.0 vs 0.5) ≈ 3.9 %.
//!
//! The mask is the pixels the object's collider produced (an ideal instance segmenter); the 3-D
//! centroid is the midpoint of the world bounding box of the back-projected mask pixels
//! (nalgebra): for table-top objects seen from above (the head camera) the top face and the
//! front side are both visible, so the box spans the object and its midpoint is the centre.
//! Seen only from the side, it is biased towards the camera by up to half the object's depth.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use super::AlignError;
use crate::robot::Robot;
use crate::robot::camera::{self, CameraId, DepthImage};
use crate::robot::home::ObjectId;
use crate::robot::kinematics;

/// Words that carry no description.
const STOP_WORDS: &[&str] = &[
    "a", "an", "the", "my", "with", "of", "on", "in", "to", "and", "that", "this", "please", "me",
    "get", "find", "grab", "pick", "up", "some", "for", "it", "is",
];

/// Weighted descriptive attributes of each object (what a vision-language model would
/// associate with its appearance). Multi-word phrases match as one term.
pub fn attributes(id: ObjectId) -> &'static [(&'static str, f64)] {
    match id {
        // A two-tone plastic cup with a straw; its coloured rim band looks like a lid.
        ObjectId::Cup => &[
            ("cup", 1.0),
            ("straw", 1.0),
            ("mug", 0.8),
            ("tumbler", 0.8),
            ("glass", 0.6),
            ("bicolour", 0.9),
            ("bicolor", 0.9),
            ("two tone", 0.9),
            ("plastic", 0.6),
            ("drink", 0.5),
            ("water", 0.5),
            ("container", 0.5),
            ("lid", 0.7),
            ("can", 0.3),
        ],
        // The cup's own lid: same colours, round, flat.
        ObjectId::Lid => &[
            ("lid", 1.0),
            ("cup lid", 1.0),
            ("cap", 0.8),
            ("cover", 0.8),
            ("round", 0.6),
            ("disc", 0.6),
            ("flat", 0.5),
            ("bicolour", 0.9),
            ("bicolor", 0.9),
            ("two tone", 0.9),
            ("plastic", 0.6),
            ("cup", 0.75),
        ],
        ObjectId::SmallTowel => &[
            ("towel", 1.0),
            ("small towel", 1.0),
            ("hand towel", 1.0),
            ("washcloth", 0.9),
            ("cloth", 0.8),
            ("rag", 0.7),
            ("small", 0.8),
            ("folded", 0.6),
        ],
        ObjectId::LargeTowel => &[
            ("towel", 1.0),
            ("large towel", 1.0),
            ("bath towel", 1.0),
            ("big towel", 1.0),
            ("large", 0.8),
            ("big", 0.8),
            ("cloth", 0.7),
            ("blanket", 0.5),
            ("folded", 0.6),
        ],
        ObjectId::EnergyDrink => &[
            ("energy drink", 1.0),
            ("energy", 0.9),
            ("drink", 0.9),
            ("can", 0.8),
            ("soda", 0.8),
            ("beverage", 0.8),
            ("tin", 0.6),
            ("bottle", 0.4),
        ],
        ObjectId::Tablet => &[
            ("tablet", 1.0),
            ("ipad", 1.0),
            ("ipad mini", 1.0),
            ("screen", 0.7),
            ("device", 0.6),
            ("phone", 0.4),
            ("camera", 0.4),
        ],
    }
}

/// Every known term (union of the attributes), for phrase matching.
fn known(term: &str) -> bool {
    ObjectId::ALL
        .iter()
        .any(|&o| attributes(o).iter().any(|(t, _)| *t == term))
}

/// The query as terms: lower case, words split on anything not alphanumeric, stop words
/// dropped, a plural `s` dropped when the singular is known, then greedy longest phrases (≤ 3
/// words) among the known terms. Unknown words stay as terms (they match nothing).
pub fn query_terms(query: &str) -> Vec<String> {
    let words: Vec<String> = query
        .to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty() && !STOP_WORDS.contains(w))
        .map(|w| match w.strip_suffix('s') {
            Some(s) if !known(w) && known(s) => s.to_string(),
            _ => w.to_string(),
        })
        .collect();
    let mut terms = Vec::new();
    let mut i = 0;
    while i < words.len() {
        let mut taken = 1;
        for n in (2..=3).rev() {
            if i + n <= words.len() && known(&words[i..i + n].join(" ")) {
                taken = n;
                break;
            }
        }
        terms.push(words[i..i + taken].join(" "));
        i += taken;
    }
    terms
}

/// Text match of query terms to an object, in [0, 1] (see the module docs).
pub fn text_match(terms: &[String], id: ObjectId) -> f64 {
    if terms.is_empty() {
        return 0.0;
    }
    let attrs = attributes(id);
    let weight = |t: &str| {
        attrs
            .iter()
            .find(|(a, _)| *a == t)
            .map(|(_, w)| *w)
            .unwrap_or(0.0)
    };
    let total: f64 = terms
        .iter()
        .map(|t| {
            let w = weight(t);
            if w > 0.0 || !t.contains(' ') {
                w
            } else {
                0.5 * t.split(' ').map(weight).fold(0.0, f64::max)
            }
        })
        .sum();
    total / terms.len() as f64
}

/// The detector's parameters (defaults documented in the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DetectorParams {
    /// Standard deviation σ of the appearance noise added to the text match.
    pub noise_sd: f64,
    /// Noisy score below which nothing is reported.
    pub min_score: f64,
    /// Fewer mask pixels than this cannot be detected.
    pub min_pixels: usize,
    /// Angular area (deg²) at which visibility reaches 1 − 1/e.
    pub area_ref_deg2: f64,
    /// Beyond this range (m) confidence falls by 10 % per metre, to 0.6 at most.
    pub range_full_m: f64,
    /// Confidence factor of an object cut off by the image border.
    pub truncated_factor: f64,
}

impl Default for DetectorParams {
    fn default() -> Self {
        Self {
            noise_sd: 0.2,
            min_score: 0.5,
            min_pixels: 6,
            area_ref_deg2: 3.0,
            range_full_m: 2.0,
            truncated_factor: 0.85,
        }
    }
}

/// A 2-D box in pixels (inclusive; columns from the left, rows from the top).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PixelBox {
    pub col_min: usize,
    pub row_min: usize,
    pub col_max: usize,
    pub row_max: usize,
}

/// One detection: what the detector says (label, confidence, box, centroid) and, for
/// evaluation only, which object it really is.
#[derive(Clone, Debug, PartialEq)]
pub struct Detection {
    /// The query's terms, joined: what the detector was asked for and claims this is.
    pub label: String,
    /// The object the pixels belong to (ground truth; a real detector does not know it).
    pub object: ObjectId,
    /// In [0, 1].
    pub confidence: f64,
    /// The noiseless text match m(q, o) (for analysis).
    pub text_match: f64,
    pub bbox: PixelBox,
    pub pixels: usize,
    /// 3-D centroid (world, m) from the back-projected mask.
    pub centroid_world: Vector3<f64>,
    /// Distance from the camera to the centroid (m).
    pub range_m: f64,
}

struct Mask {
    pixels: usize,
    bbox: PixelBox,
    min: Vector3<f64>,
    max: Vector3<f64>,
}

/// FNV-1a: a stable hash of the query (std's hasher is not guaranteed stable).
fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The appearance noise ε for one (seed, query, object), ~ N(0, 1) before scaling.
fn unit_noise(seed: u64, terms_key: &str, id: ObjectId) -> f64 {
    let key =
        seed ^ fnv1a(terms_key).rotate_left(17) ^ (id as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(key);
    rng.sample(StandardNormal)
}

/// Detects the object named by `query` in a depth view taken from `camera_pose` (the
/// camera's world pose: `kinematics::forward(&state.base, &state.joints).head_camera` for the
/// head). Returns detections sorted by confidence (highest first); empty when nothing in view
/// matches. Deterministic from `seed`.
pub fn detect(
    image: &DepthImage,
    camera_pose: &Isometry3<f64>,
    query: &str,
    seed: u64,
    params: &DetectorParams,
) -> Result<Vec<Detection>, AlignError> {
    let terms = query_terms(query);
    if terms.is_empty() {
        return Err(AlignError::EmptyQuery(query.to_string()));
    }
    if image.width == 0
        || image.height == 0
        || image.depth_m.len() != image.width * image.height
        || image.hit.len() != image.width * image.height
    {
        return Err(AlignError::BadImage {
            width: image.width,
            height: image.height,
        });
    }
    let key = terms.join(" ");
    let (w, h) = (image.width, image.height);
    let mut masks: [Option<Mask>; 6] = Default::default();
    for row in 0..h {
        for col in 0..w {
            let i = row * w + col;
            let Some(id) = image.hit[i].and_then(|hit| hit.object) else {
                continue;
            };
            let d = image.depth_m[i] as f64;
            if !d.is_finite() {
                continue;
            }
            let p_cam = d * camera::pixel_direction(image.camera, w, h, col, row);
            let p = (camera_pose * Point3::from(p_cam)).coords;
            let m = masks[id as usize].get_or_insert(Mask {
                pixels: 0,
                bbox: PixelBox {
                    col_min: col,
                    row_min: row,
                    col_max: col,
                    row_max: row,
                },
                min: p,
                max: p,
            });
            m.pixels += 1;
            m.bbox.col_min = m.bbox.col_min.min(col);
            m.bbox.col_max = m.bbox.col_max.max(col);
            m.bbox.row_min = m.bbox.row_min.min(row);
            m.bbox.row_max = m.bbox.row_max.max(row);
            m.min = m.min.inf(&p);
            m.max = m.max.sup(&p);
        }
    }
    let (hfov, vfov) = image.camera.fov_rad();
    let pixel_deg2 = hfov.to_degrees() * vfov.to_degrees() / (w * h) as f64;
    let origin = camera_pose.translation.vector;
    let mut out = Vec::new();
    for id in ObjectId::ALL {
        let Some(m) = &masks[id as usize] else {
            continue;
        };
        if m.pixels < params.min_pixels {
            continue;
        }
        let matched = text_match(&terms, id);
        let score = matched + params.noise_sd * unit_noise(seed, &key, id);
        if score < params.min_score {
            continue;
        }
        let centroid = (m.min + m.max) / 2.0;
        let range_m = (centroid - origin).norm();
        let visibility = 1.0 - (-(m.pixels as f64 * pixel_deg2) / params.area_ref_deg2).exp();
        let range = (1.0 - 0.1 * (range_m - params.range_full_m).max(0.0)).max(0.6);
        let cut = m.bbox.col_min == 0
            || m.bbox.row_min == 0
            || m.bbox.col_max + 1 == w
            || m.bbox.row_max + 1 == h;
        let truncation = if cut { params.truncated_factor } else { 1.0 };
        let logistic = 1.0 / (1.0 + (-8.0 * (score - 0.5)).exp());
        out.push(Detection {
            label: key.clone(),
            object: id,
            confidence: (logistic * visibility * range * truncation).clamp(0.0, 1.0),
            text_match: matched,
            bbox: m.bbox,
            pixels: m.pixels,
            centroid_world: centroid,
            range_m,
        });
    }
    out.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
    Ok(out)
}

/// Renders the head camera at `width × height` through the [`Robot`] trait and detects
/// `query` in it; the camera pose comes from the robot's state (base, joints with the head's
/// pan and tilt) by forward kinematics, as on a real robot. 160 × 96 gives centroids within a
/// few millimetres at table distance (the render dominates the cost; see the bench).
pub fn detect_in_head_view<R: Robot + ?Sized>(
    robot: &R,
    query: &str,
    seed: u64,
    width: usize,
    height: usize,
    params: &DetectorParams,
) -> Result<Vec<Detection>, AlignError> {
    let image = robot.render_depth(CameraId::Head, width, height)?;
    let state = robot.state();
    let pose = kinematics::forward(&state.base, &state.joints).head_camera;
    detect(&image, &pose, query, seed, params)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn terms(q: &str) -> Vec<String> {
        query_terms(q)
    }

    #[test]
    fn queries_become_terms_with_phrases_plurals_and_stop_words() {
        assert_eq!(terms("The cup with a straw"), vec!["cup", "straw"]);
        assert_eq!(terms("cup lid"), vec!["cup lid"]);
        assert_eq!(terms("Energy-drink cans"), vec!["energy drink", "can"]);
        assert_eq!(terms("two-tone cups"), vec!["two tone", "cup"]);
        assert_eq!(terms("glass"), vec!["glass"]);
        assert!(terms("the a with").is_empty());
    }

    #[test]
    fn text_match_follows_the_attribute_weights() {
        let m = |q: &str, o| text_match(&terms(q), o);
        assert_eq!(m("cup", ObjectId::Cup), 1.0);
        assert_eq!(m("cup", ObjectId::Lid), 0.75);
        assert_eq!(m("cup with straw", ObjectId::Cup), 1.0);
        assert_eq!(m("cup with straw", ObjectId::Lid), 0.375);
        // "cup lid" is a phrase the cup lacks: half its best word (cup 1.0).
        assert_eq!(m("cup lid", ObjectId::Lid), 1.0);
        assert_eq!(m("cup lid", ObjectId::Cup), 0.5);
        // An unknown word dilutes every match.
        assert_eq!(m("red cup", ObjectId::Cup), 0.5);
        assert_eq!(m("banana", ObjectId::Cup), 0.0);
        assert!(m("energy drink", ObjectId::EnergyDrink) > m("can", ObjectId::EnergyDrink));
    }

    #[test]
    fn noise_is_deterministic_and_standard() {
        let a = unit_noise(3, "cup", ObjectId::Cup);
        assert_eq!(a, unit_noise(3, "cup", ObjectId::Cup));
        assert_ne!(a, unit_noise(4, "cup", ObjectId::Cup));
        let n = 4000;
        let xs: Vec<f64> = (0..n)
            .map(|s| unit_noise(s, "cup", ObjectId::Lid))
            .collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 0.06 && (var - 1.0).abs() < 0.08,
            "{mean} {var}"
        );
    }

    #[test]
    fn bad_inputs_are_errors() {
        let img = DepthImage {
            camera: CameraId::Head,
            width: 2,
            height: 2,
            depth_m: vec![1.0; 3],
            hit: vec![None; 4],
        };
        let pose = Isometry3::identity();
        let p = DetectorParams::default();
        assert!(matches!(
            detect(&img, &pose, "cup", 0, &p),
            Err(AlignError::BadImage { .. })
        ));
        assert!(matches!(
            detect(&img, &pose, "the", 0, &p),
            Err(AlignError::EmptyQuery(_))
        ));
    }
}
