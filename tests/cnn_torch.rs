//! The gesture CNN against PyTorch 2.15 (`tests/fixtures/make_torch_cnn_fixture.py`): the same
//! closed-form weights and batch on both sides; train-mode loss, probabilities, gradients,
//! BatchNorm running stats, parameters after one and three Adam steps, eval probabilities.

use myoteleop::learn::cnn::{AdamConfig, Cnn, INPUT_LEN, Trainer};
use serde_json::Value;

const FIXTURE: &str = include_str!("fixtures/torch/cnn_reference.json");

fn fan_in(layer: &str) -> f64 {
    match layer {
        "conv1" => 9.0,
        "conv2" => 1152.0,
        "fc1" => 16384.0,
        _ => 128.0,
    }
}

/// Tensor `k` of the state_dict, as the fixture script defines it.
fn formula(name: &str, k: usize, n: usize) -> Vec<f32> {
    let layer = name.split('.').next().unwrap();
    (0..n)
        .map(|i| {
            let s = (0.37 * i as f64 + k as f64).sin();
            let v = if layer.starts_with("bn") {
                if name.ends_with("weight") {
                    1.0 + 0.1 * s
                } else {
                    0.1 * s
                }
            } else {
                s / fan_in(layer).sqrt()
            };
            v as f32
        })
        .collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn indices(v: &Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect()
}

struct Setup {
    fx: Value,
    names: Vec<String>,
    xs: Vec<f32>,
    labels: Vec<u32>,
    model: Cnn,
}

fn setup() -> Setup {
    let fx: Value = serde_json::from_str(FIXTURE).unwrap();
    let n = fx["n"].as_u64().unwrap() as usize;
    let k = fx["classes"].as_u64().unwrap() as usize;
    let names: Vec<String> = fx["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    let mut model = Cnn::new(k, 0);
    for (ti, name) in names.iter().enumerate() {
        let len = model.tensor(name).unwrap().len();
        model.set_tensor(name, &formula(name, ti, len)).unwrap();
    }
    let xs = (0..n * INPUT_LEN)
        .map(|i| ((0.11 * i as f64 + 0.3).sin() + 0.5 * (0.023 * i as f64).cos()) as f32)
        .collect();
    let labels = (0..n).map(|j| (j % k) as u32).collect();
    Setup {
        fx,
        names,
        xs,
        labels,
        model,
    }
}

/// The conv biases sit right before BatchNorm, which cancels them: their true gradient is 0 and
/// both sides compute rounding noise (~1e-10), which Adam then turns into ±lr steps of random
/// sign. Their gradients are checked to be ~0, their values only to stay within the steps.
fn is_cancelled(name: &str) -> bool {
    name == "conv1.bias" || name == "conv2.bias"
}

fn check(what: &str, got: f64, want: f64, atol: f64, rtol: f64) {
    assert!(
        (got - want).abs() <= atol + rtol * want.abs(),
        "{what}: rust {got} vs torch {want} (atol {atol}, rtol {rtol})"
    );
}

#[test]
fn one_training_step_matches_pytorch() {
    for threads in [1, 2] {
        let s = setup();
        let mut tr = Trainer::new(s.model.clone(), AdamConfig::default(), threads);
        let loss = tr.train_batch(&s.xs, &s.labels);
        let want = floats(&s.fx["losses"]);
        check("loss", loss as f64, want[0], 0.0, 1e-5);

        // Train-mode probabilities = softmax of torch's logits.
        let logits = floats(&s.fx["logits"]);
        let k = tr.model().n_classes();
        let probs = tr.last_probabilities();
        for (row, got) in logits.chunks(k).zip(probs.chunks(k)) {
            let mx = row.iter().cloned().fold(f64::MIN, f64::max);
            let z: f64 = row.iter().map(|v| (v - mx).exp()).sum();
            for (l, p) in row.iter().zip(got) {
                check(
                    "train probability",
                    *p as f64,
                    (l - mx).exp() / z,
                    1e-5,
                    1e-4,
                );
            }
        }

        for name in &s.names {
            let g = tr.last_gradient(name).unwrap();
            let r = &s.fx["grads"][name.as_str()];
            let max_abs = r["max_abs"].as_f64().unwrap();
            let sum: f64 = g.iter().map(|v| *v as f64).sum();
            let sumsq: f64 = g.iter().map(|v| (*v as f64).powi(2)).sum();
            if is_cancelled(name) {
                assert!(g.iter().all(|v| v.abs() < 1e-7), "{name}: {g:?}");
                continue;
            }
            check(
                &format!("{name} grad sumsq"),
                sumsq,
                r["sumsq"].as_f64().unwrap(),
                0.0,
                2e-3,
            );
            let scale = max_abs * (g.len() as f64).sqrt();
            check(
                &format!("{name} grad sum"),
                sum,
                r["sum"].as_f64().unwrap(),
                1e-3 * scale,
                1e-3,
            );
            for (i, want) in indices(&r["index"]).into_iter().zip(floats(&r["value"])) {
                check(
                    &format!("{name} grad[{i}]"),
                    g[i] as f64,
                    want,
                    2e-3 * max_abs,
                    2e-3,
                );
            }
        }

        let m = tr.model();
        for name in [
            "bn1.running_mean",
            "bn1.running_var",
            "bn2.running_mean",
            "bn2.running_var",
        ] {
            for (i, (got, want)) in m
                .tensor(name)
                .unwrap()
                .iter()
                .zip(floats(&s.fx["running"][name]))
                .enumerate()
            {
                check(&format!("{name}[{i}]"), *got as f64, want, 1e-6, 1e-4);
            }
        }
        assert_eq!(m.batches_tracked(), (1, 1));
        check_params(m, &s, "params_after_1", 1);
    }
}

/// Strided parameters after `steps` Adam steps. An Adam step moves each parameter by ≈lr, so
/// an error of 5 % of lr per step is a wrong update direction or magnitude.
fn check_params(m: &Cnn, s: &Setup, key: &str, steps: usize) {
    let lr = AdamConfig::default().lr as f64;
    for name in &s.names {
        let r = &s.fx[key][name.as_str()];
        let got = m.tensor(name).unwrap();
        for (i, want) in indices(&r["index"]).into_iter().zip(floats(&r["value"])) {
            let atol = if is_cancelled(name) {
                2.0 * lr * steps as f64
            } else {
                0.05 * lr * steps as f64
            };
            check(
                &format!("{key} {name}[{i}]"),
                got[i] as f64,
                want,
                atol,
                0.0,
            );
        }
    }
}

#[test]
fn three_training_steps_and_eval_match_pytorch() {
    let s = setup();
    let mut tr = Trainer::new(s.model.clone(), AdamConfig::default(), 2);
    let want = floats(&s.fx["losses"]);
    for (step, w) in want.iter().enumerate() {
        let loss = tr.train_batch(&s.xs, &s.labels);
        check(
            &format!("loss of step {}", step + 1),
            loss as f64,
            *w,
            0.0,
            1e-3,
        );
    }
    let m = tr.into_model();
    check_params(&m, &s, "params_after_3", 3);
    // Eval mode uses the running means, which (unlike the batch means) do not cancel the conv
    // biases' noise-driven ±lr steps (see `is_cancelled`), so the two sides differ by a few 1e-4.
    let probs = m.predict_proba_batch(&s.xs, s.labels.len());
    for (i, (got, want)) in probs.iter().zip(floats(&s.fx["eval_probs"])).enumerate() {
        check(
            &format!("eval probability {i}"),
            *got as f64,
            want,
            2e-3,
            1e-2,
        );
    }
    // Single-window prediction is the same computation, summed in another order (fc1 as dot
    // products over its rows instead of a GEMM whose kernel depends on the CPU: AVX2 or
    // AVX-512): f32 rounding only, a few 1e-7 of each logit.
    let k = m.n_classes();
    let mut one = vec![0.0f32; k];
    m.predict_proba(&s.xs[..INPUT_LEN], &mut one);
    for (a, b) in one.iter().zip(&probs[..k]) {
        assert!((a - b).abs() < 1e-5, "single {a} vs batch {b}");
    }
}

#[test]
fn safetensors_carry_the_pytorch_names_and_shapes() {
    let s = setup();
    let bytes = s.model.to_safetensors().unwrap();
    let back = Cnn::from_safetensors(&bytes).unwrap();
    assert_eq!(back.tensor("fc1.weight"), s.model.tensor("fc1.weight"));
    assert_eq!(
        back.tensor_shape("conv2.weight"),
        Some(vec![128, 128, 3, 3])
    );
    // A file whose fc1 has the wrong width: the error names the tensor and both shapes.
    let m = Cnn::new(5, 0);
    let owned: Vec<(String, Vec<usize>, Vec<u8>)> = myoteleop::learn::cnn::TENSOR_NAMES
        .iter()
        .map(|&name| {
            let mut shape = m.tensor_shape(name).unwrap();
            let mut v = m.tensor(name).unwrap().to_vec();
            if name == "fc1.weight" {
                shape = vec![128, 100];
                v.truncate(128 * 100);
            }
            (
                name.to_string(),
                shape,
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            )
        })
        .collect();
    let views = owned.iter().map(|(n, shape, d)| {
        (
            n.clone(),
            safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), d)
                .unwrap(),
        )
    });
    let bad = safetensors::serialize(views, None).unwrap();
    let err = Cnn::from_safetensors(&bad).unwrap_err().to_string();
    assert!(
        err.contains("fc1.weight") && err.contains("16384") && err.contains("100"),
        "{err}"
    );
}
