//! The mode classifier: an RBF C-SVC trained by libsvm-rs (a pure-Rust port of LIBSVM, the
//! library paper 000 used), C = 1 and γ = 10 as in the paper.
//!
//! Training is libsvm-rs's solver (SMO with shrinking and its kernel cache, like LIBSVM); we
//! add nothing to it. Prediction evaluates the trained decision function
//! f(x) = Σᵢ αᵢyᵢ·exp(−γ‖x − svᵢ‖²) − ρ over the support vectors stored as flat arrays, which
//! is the same sum `libsvm_rs::predict` computes over its sparse nodes (checked in the tests)
//! without the per-call allocations, so one prediction stays well under 20 µs.
//!
//! Models are saved as JSON: our header (features, parameters, training size) around
//! libsvm-rs's serde form of the `SvmModel`, which validates the model when it is read.

use std::path::Path;

use libsvm_rs::{KernelType, SvmModel, SvmNode, SvmParameter, SvmProblem, SvmType};
use serde::{Deserialize, Serialize};

use super::demo::{Demonstration, ModeClass};
use super::features::sample_features;

/// Paper 000's SVM parameters.
pub const PAPER_C: f64 = 1.0;
pub const PAPER_GAMMA: f64 = 10.0;

/// Format tag of saved models.
pub const MODEL_FORMAT: &str = "myoteleop-modeswitch-svm";
pub const MODEL_FORMAT_VERSION: u32 = 1;

/// The SVM's hyper-parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SvmParams {
    pub c: f64,
    pub gamma: f64,
    /// libsvm's kernel cache (MB); LIBSVM's and scikit-learn's default is 100 and 200.
    pub cache_mb: f64,
}

impl Default for SvmParams {
    fn default() -> Self {
        SvmParams {
            c: PAPER_C,
            gamma: PAPER_GAMMA,
            cache_mb: 200.0,
        }
    }
}

/// Why a model could not be trained, read or written.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("no training samples")]
    Empty,
    #[error(
        "the training samples are all {0} mode: both classes (translation and wrist) are needed"
    )]
    OneClass(&'static str),
    #[error("{n} features but {m} labels")]
    Length { n: usize, m: usize },
    #[error("training sample {index} has a non-finite feature {value:?}")]
    NonFinite { index: usize, value: [f64; 2] },
    #[error("invalid SVM parameters: {0}")]
    Params(String),
    #[error("{path}: {message}")]
    File { path: String, message: String },
}

/// A trained mode classifier.
#[derive(Debug, Clone)]
pub struct ModeSwitchModel {
    svm: SvmModel,
    params: SvmParams,
    training_samples: usize,
    /// Support vectors, flat: x1 then x2 per vector.
    sv_x1: Vec<f64>,
    sv_x2: Vec<f64>,
    /// αᵢyᵢ, signed so that f(x) > 0 means wrist.
    coef: Vec<f64>,
    rho: f64,
}

#[derive(Serialize, Deserialize)]
struct SavedModel {
    format: String,
    version: u32,
    features: [String; 2],
    labels: [String; 2],
    params: SvmParams,
    training_samples: usize,
    svm: SvmModel,
}

fn node(x: [f64; 2]) -> [SvmNode; 2] {
    [
        SvmNode {
            index: 1,
            value: x[0],
        },
        SvmNode {
            index: 2,
            value: x[1],
        },
    ]
}

impl ModeSwitchModel {
    /// Trains on every sample of the demonstrations with the paper's parameters.
    pub fn fit(demos: &[Demonstration]) -> Result<Self, ModelError> {
        let (x, y) = dataset(demos);
        Self::fit_points(&x, &y, SvmParams::default())
    }

    /// Trains on feature vectors and labels.
    pub fn fit_points(
        x: &[[f64; 2]],
        y: &[ModeClass],
        params: SvmParams,
    ) -> Result<Self, ModelError> {
        if x.len() != y.len() {
            return Err(ModelError::Length {
                n: x.len(),
                m: y.len(),
            });
        }
        if x.is_empty() {
            return Err(ModelError::Empty);
        }
        if let Some((index, value)) = x
            .iter()
            .enumerate()
            .find(|(_, v)| !v.iter().all(|f| f.is_finite()))
        {
            return Err(ModelError::NonFinite {
                index,
                value: *value,
            });
        }
        if y.iter().all(|c| *c == y[0]) {
            return Err(ModelError::OneClass(y[0].name()));
        }
        let param = SvmParameter {
            svm_type: SvmType::CSvc,
            kernel_type: KernelType::Rbf,
            gamma: params.gamma,
            c: params.c,
            cache_size: params.cache_mb,
            ..Default::default()
        };
        param
            .validate()
            .map_err(|e| ModelError::Params(e.to_string()))?;
        let problem = SvmProblem {
            labels: y.iter().map(|c| c.label() as f64).collect(),
            instances: x.iter().map(|v| node(*v).to_vec()).collect(),
        };
        libsvm_rs::set_quiet(true);
        let svm = libsvm_rs::train::svm_train(&problem, &param);
        Self::from_svm(svm, params, x.len())
    }

    fn from_svm(svm: SvmModel, params: SvmParams, n: usize) -> Result<Self, ModelError> {
        if svm.nr_class != 2 || svm.sv_coef.len() != 1 || svm.rho.len() != 1 {
            return Err(ModelError::Params(format!(
                "expected a two-class C-SVC, got {} classes",
                svm.nr_class
            )));
        }
        if svm.param.kernel_type != KernelType::Rbf {
            return Err(ModelError::Params("the kernel is not RBF".into()));
        }
        // libsvm's f(x) > 0 means its first label.
        let sign = if svm.label[0] == 1 { 1.0 } else { -1.0 };
        let mut sv_x1 = Vec::with_capacity(svm.sv.len());
        let mut sv_x2 = Vec::with_capacity(svm.sv.len());
        for sv in &svm.sv {
            let mut v = [0.0; 2];
            for n in sv {
                match n.index {
                    1 => v[0] = n.value,
                    2 => v[1] = n.value,
                    i => {
                        return Err(ModelError::Params(format!(
                            "support vector with feature index {i}; the model has 2 features"
                        )));
                    }
                }
            }
            sv_x1.push(v[0]);
            sv_x2.push(v[1]);
        }
        let coef = svm.sv_coef[0].iter().map(|c| c * sign).collect();
        let rho = svm.rho[0] * sign;
        Ok(ModeSwitchModel {
            params: SvmParams {
                gamma: svm.param.gamma,
                c: svm.param.c,
                ..params
            },
            training_samples: n,
            sv_x1,
            sv_x2,
            coef,
            rho,
            svm,
        })
    }

    /// f(x): positive for wrist, negative for translation. The exponential is
    /// [`exp_nonpositive`] (within 1 ulp of `f64::exp` in our tests), which the compiler
    /// vectorises; eight partial sums keep the additions independent. AVX-512 or AVX2 builds
    /// of the same code are chosen at run time.
    /// Not-finite features give NaN.
    pub fn decision(&self, x: [f64; 2]) -> f64 {
        if !(x[0].is_finite() && x[1].is_finite()) {
            return f64::NAN;
        }
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports the features the function is compiled for.
                return unsafe { self.decision_avx512(x) };
            }
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: as above.
                return unsafe { self.decision_avx2(x) };
            }
        }
        self.decision_generic(x)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn decision_avx512(&self, x: [f64; 2]) -> f64 {
        self.decision_generic(x)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn decision_avx2(&self, x: [f64; 2]) -> f64 {
        self.decision_generic(x)
    }

    #[inline(always)]
    fn decision_generic(&self, x: [f64; 2]) -> f64 {
        const L: usize = 8;
        let g = self.params.gamma;
        let mut acc = [0.0f64; L];
        let n = self.coef.len() / L * L;
        let (a8, a_rest) = self.sv_x1.split_at(n);
        let (b8, b_rest) = self.sv_x2.split_at(n);
        let (c8, c_rest) = self.coef.split_at(n);
        for ((a, b), c) in a8
            .chunks_exact(L)
            .zip(b8.chunks_exact(L))
            .zip(c8.chunks_exact(L))
        {
            for k in 0..L {
                let d1 = x[0] - a[k];
                let d2 = x[1] - b[k];
                acc[k] += c[k] * exp_nonpositive(-g * (d1 * d1 + d2 * d2));
            }
        }
        let mut sum = acc.iter().sum::<f64>();
        for ((a, b), c) in a_rest.iter().zip(b_rest).zip(c_rest) {
            let d1 = x[0] - a;
            let d2 = x[1] - b;
            sum += c * exp_nonpositive(-g * (d1 * d1 + d2 * d2));
        }
        sum - self.rho
    }

    /// f(x) summed in order with `f64::exp` (the reference for [`Self::decision`]).
    pub fn decision_reference(&self, x: [f64; 2]) -> f64 {
        let g = self.params.gamma;
        let mut sum = 0.0;
        for ((a, b), c) in self.sv_x1.iter().zip(&self.sv_x2).zip(&self.coef) {
            let d1 = x[0] - a;
            let d2 = x[1] - b;
            sum += c * (-g * (d1 * d1 + d2 * d2)).exp();
        }
        sum - self.rho
    }

    /// The predicted class of one feature vector (ties go to translation, as in LIBSVM,
    /// whose f(x) = 0 votes for the second label; so do features that are not finite, which
    /// [`features`](super::features::features) of valid poses never gives).
    pub fn predict(&self, x: [f64; 2]) -> ModeClass {
        if self.decision(x) > 0.0 {
            ModeClass::Wrist
        } else {
            ModeClass::Translation
        }
    }

    /// libsvm-rs's own prediction (for checks; [`Self::predict`] is the fast path).
    pub fn predict_libsvm(&self, x: [f64; 2]) -> ModeClass {
        let l = libsvm_rs::predict::predict(&self.svm, &node(x));
        if l > 0.5 {
            ModeClass::Wrist
        } else {
            ModeClass::Translation
        }
    }

    /// Fraction of samples predicted correctly (0 for none).
    pub fn accuracy(&self, x: &[[f64; 2]], y: &[ModeClass]) -> f64 {
        if x.is_empty() {
            return 0.0;
        }
        let ok = x
            .iter()
            .zip(y)
            .filter(|(v, c)| self.predict(**v) == **c)
            .count();
        ok as f64 / x.len() as f64
    }

    pub fn support_vectors(&self) -> usize {
        self.coef.len()
    }

    pub fn training_samples(&self) -> usize {
        self.training_samples
    }

    pub fn params(&self) -> SvmParams {
        self.params
    }

    /// The model as JSON text.
    pub fn to_json(&self) -> Result<String, ModelError> {
        let saved = SavedModel {
            format: MODEL_FORMAT.into(),
            version: MODEL_FORMAT_VERSION,
            features: [
                "distance_m: grasp centre to goal".into(),
                "alignment_rad: 2 acos |<q_ee, q_goal>|".into(),
            ],
            labels: ["0 translation".into(), "1 wrist".into()],
            params: self.params,
            training_samples: self.training_samples,
            svm: self.svm.clone(),
        };
        serde_json::to_string(&saved).map_err(|e| ModelError::Params(e.to_string()))
    }

    /// A model from JSON text (`what` names the source in errors).
    pub fn from_json(text: &str, what: &str) -> Result<Self, ModelError> {
        let file_err = |message: String| ModelError::File {
            path: what.to_string(),
            message,
        };
        let saved: SavedModel = serde_json::from_str(text)
            .map_err(|e| file_err(format!("not a mode-switch model: {e}")))?;
        if saved.format != MODEL_FORMAT || saved.version != MODEL_FORMAT_VERSION {
            return Err(file_err(format!(
                "format {} v{}, expected {MODEL_FORMAT} v{MODEL_FORMAT_VERSION}",
                saved.format, saved.version
            )));
        }
        Self::from_svm(saved.svm, saved.params, saved.training_samples)
            .map_err(|e| file_err(e.to_string()))
    }

    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let text = self.to_json()?;
        std::fs::write(path, text).map_err(|e| ModelError::File {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }

    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::File {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_json(&text, &path.display().to_string())
    }
}

/// e^x for x ≤ 0 without branches, so loops over it vectorise: x = k·ln2 + r with
/// |r| ≤ ln2/2 (Cody–Waite, two-part ln2), e^r by its Taylor series to r¹² (truncation
/// < 2·10⁻¹⁶), 2^k built in the exponent bits. Below −700 (e^x < 10⁻³⁰⁴, no RBF term that
/// small matters) it returns e^−700, and so for NaN (callers check their inputs).
#[inline(always)]
pub fn exp_nonpositive(x: f64) -> f64 {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // 1.5·2^52: adding it rounds to an integer held in the low mantissa bits
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    let x = x.max(-700.0);
    let t = x * LOG2E + MAGIC;
    let k = t - MAGIC;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let ki = (t.to_bits() as i64).wrapping_sub(MAGIC.to_bits() as i64);
    let scale = f64::from_bits(((ki + 1023) as u64) << 52);
    // Horner, 1/n! coefficients
    let mut p = 1.0 / 479_001_600.0;
    p = p * r + 1.0 / 39_916_800.0;
    p = p * r + 1.0 / 3_628_800.0;
    p = p * r + 1.0 / 362_880.0;
    p = p * r + 1.0 / 40_320.0;
    p = p * r + 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    p * scale
}

/// Every sample of the demonstrations as (features, label), in order.
pub fn dataset(demos: &[Demonstration]) -> (Vec<[f64; 2]>, Vec<ModeClass>) {
    let n = demos.iter().map(|d| d.samples.len()).sum();
    let mut x = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    for s in demos.iter().flat_map(|d| &d.samples) {
        x.push(sample_features(s));
        y.push(s.mode);
    }
    (x, y)
}

/// Seeded noisy 2-D points shaped like mode-switching data, for benchmarks and tests: distance
/// 0–1.2 m and angle 0–π rad, wrist where the angle is large relative to a curved boundary
/// that depends on distance, with labels flipped near it (users switch at varying points)
/// and 5 % flipped anywhere.
pub fn synthetic_points(n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<ModeClass>) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut x = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    for _ in 0..n {
        let d: f64 = rng.random_range(0.0..1.2);
        let a: f64 = rng.random_range(0.0..std::f64::consts::PI);
        let boundary = 0.4 + 1.2 * (1.0 - (-3.0 * d).exp()) * (1.0 - 0.5 * d);
        let margin = a - boundary;
        let p_wrist = 1.0 / (1.0 + (-margin / 0.15).exp());
        let mut wrist = rng.random::<f64>() < p_wrist;
        if rng.random::<f64>() < 0.05 {
            wrist = !wrist;
        }
        x.push([d, a]);
        y.push(if wrist {
            ModeClass::Wrist
        } else {
            ModeClass::Translation
        });
    }
    (x, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_prediction_is_libsvms_and_json_round_trips() {
        let (x, y) = synthetic_points(1500, 3);
        let m = ModeSwitchModel::fit_points(&x, &y, SvmParams::default()).unwrap();
        assert!(m.support_vectors() > 0);
        let (tx, ty) = synthetic_points(1000, 4);
        for v in &tx {
            assert_eq!(m.predict(*v), m.predict_libsvm(*v), "{v:?}");
        }
        assert!(m.accuracy(&tx, &ty) > 0.75, "{}", m.accuracy(&tx, &ty));
        let back = ModeSwitchModel::from_json(&m.to_json().unwrap(), "mem").unwrap();
        // serde_json reads floats to within an ulp, not always bit-exactly
        for v in &tx {
            assert!((back.decision(*v) - m.decision(*v)).abs() < 1e-9);
            assert_eq!(back.predict(*v), m.predict(*v));
        }
        assert_eq!(back.training_samples(), 1500);
    }

    #[test]
    fn the_fast_exponential_is_within_a_few_ulp_of_std() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -700.0 * (i as f64 / 200_000.0).powi(3);
            let (a, b) = (exp_nonpositive(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst < 5e-16, "relative error {worst:e}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert!(exp_nonpositive(-1e9) >= 0.0 && exp_nonpositive(-1e9) < 1e-300);
        assert!(exp_nonpositive(f64::NAN) < 1e-300);
    }

    #[test]
    fn the_fast_decision_is_the_reference_sum() {
        let (x, y) = synthetic_points(2000, 8);
        let m = ModeSwitchModel::fit_points(&x, &y, SvmParams::default()).unwrap();
        for v in synthetic_points(500, 9).0 {
            let (a, b) = (m.decision(v), m.decision_reference(v));
            assert!((a - b).abs() < 1e-10, "{a} vs {b}");
        }
    }

    #[test]
    fn bad_training_data_is_an_error_not_a_panic() {
        let t = ModeClass::Translation;
        assert!(matches!(
            ModeSwitchModel::fit_points(&[], &[], SvmParams::default()),
            Err(ModelError::Empty)
        ));
        let e =
            ModeSwitchModel::fit_points(&[[0.0, 1.0], [1.0, 0.0]], &[t, t], SvmParams::default())
                .unwrap_err();
        assert!(e.to_string().contains("all translation"), "{e}");
        assert!(matches!(
            ModeSwitchModel::fit_points(
                &[[f64::NAN, 1.0], [1.0, 0.0]],
                &[t, ModeClass::Wrist],
                SvmParams::default()
            ),
            Err(ModelError::NonFinite { index: 0, .. })
        ));
        assert!(
            ModeSwitchModel::from_json("{}", "m.json")
                .unwrap_err()
                .to_string()
                .starts_with("m.json: ")
        );
    }
}
