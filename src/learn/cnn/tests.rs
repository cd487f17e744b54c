//! Finite-difference gradient checks of every layer and of the whole network, against a naive
//! f64 reference implementation written from the layer definitions (not from the fast code).

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::batchnorm::{self, BatchStats, Layout};
use super::conv;
use super::linear;
use super::model::{Dims, PARAM_NAMES};
use super::{AdamConfig, Cnn, IN_COLS, IN_ROWS, INPUT_LEN, Trainer};

fn rand_vec(rng: &mut Xoshiro256PlusPlus, n: usize, scale: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

fn f32s(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

fn f64s(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| x as f64).collect()
}

/// Central differences of `f` at `x` for the entries `idx`.
fn numeric_grad(f: &dyn Fn(&[f64]) -> f64, x: &[f64], idx: &[usize], h: f64) -> Vec<f64> {
    idx.iter()
        .map(|&i| {
            let mut xp = x.to_vec();
            xp[i] += h;
            let fp = f(&xp);
            xp[i] -= 2.0 * h;
            let fm = f(&xp);
            (fp - fm) / (2.0 * h)
        })
        .collect()
}

/// Asserts analytic ≈ numeric within `rtol` of the larger of the entry and the tensor's scale.
fn assert_close(what: &str, analytic: &[f64], numeric: &[f64], rtol: f64) {
    let scale = numeric.iter().fold(1e-6f64, |m, v| m.max(v.abs()));
    for (i, (a, n)) in analytic.iter().zip(numeric).enumerate() {
        let tol = rtol * (n.abs() + 0.1 * scale);
        assert!(
            (a - n).abs() <= tol,
            "{what}[{i}]: analytic {a} vs numeric {n} (tol {tol})"
        );
    }
}

fn all(n: usize) -> Vec<usize> {
    (0..n).collect()
}

// ---------- naive f64 reference layers, NCHW ----------

/// 3×3 convolution, padding 1: x `[b, ci, 8, 16]`, w `[co, ci, 3, 3]`.
fn ref_conv(x: &[f64], w: &[f64], bias: &[f64], b: usize, ci: usize) -> Vec<f64> {
    let co = bias.len();
    let mut y = vec![0.0; b * co * INPUT_LEN];
    for s in 0..b {
        for o in 0..co {
            for r in 0..IN_ROWS {
                for c in 0..IN_COLS {
                    let mut acc = bias[o];
                    for i in 0..ci {
                        for ky in 0..3 {
                            for kx in 0..3 {
                                let (yy, xx) = (r as isize + ky - 1, c as isize + kx - 1);
                                if yy < 0
                                    || xx < 0
                                    || yy >= IN_ROWS as isize
                                    || xx >= IN_COLS as isize
                                {
                                    continue;
                                }
                                let xv = x[((s * ci + i) * IN_ROWS + yy as usize) * IN_COLS
                                    + xx as usize];
                                acc += w[((o * ci + i) * 3 + ky as usize) * 3 + kx as usize] * xv;
                            }
                        }
                    }
                    y[((s * co + o) * IN_ROWS + r) * IN_COLS + c] = acc;
                }
            }
        }
    }
    y
}

/// Train-mode BatchNorm (biased batch variance) followed by ReLU, x `[b, c, HW]`.
fn ref_bn_relu(x: &[f64], g: &[f64], beta: &[f64], b: usize) -> Vec<f64> {
    let c = g.len();
    let m = (b * INPUT_LEN) as f64;
    let mut y = vec![0.0; x.len()];
    for ch in 0..c {
        let vals =
            || (0..b).flat_map(move |s| (0..INPUT_LEN).map(move |p| (s * c + ch) * INPUT_LEN + p));
        let mean = vals().map(|i| x[i]).sum::<f64>() / m;
        let var = vals().map(|i| (x[i] - mean).powi(2)).sum::<f64>() / m;
        for i in vals() {
            y[i] = ((x[i] - mean) / (var + 1e-5).sqrt() * g[ch] + beta[ch]).max(0.0);
        }
    }
    y
}

/// `x [rows, k] · wᵀ + b`.
fn ref_linear(x: &[f64], w: &[f64], bias: &[f64], rows: usize) -> Vec<f64> {
    let m = bias.len();
    let k = w.len() / m;
    let mut y = vec![0.0; rows * m];
    for r in 0..rows {
        for j in 0..m {
            y[r * m + j] = bias[j] + (0..k).map(|t| x[r * k + t] * w[j * k + t]).sum::<f64>();
        }
    }
    y
}

/// Mean cross-entropy of softmax(logits).
fn ref_ce(logits: &[f64], labels: &[u32], k: usize) -> f64 {
    let mut loss = 0.0;
    for (row, &l) in logits.chunks(k).zip(labels) {
        let mx = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lse = mx + row.iter().map(|v| (v - mx).exp()).sum::<f64>().ln();
        loss += lse - row[l as usize];
    }
    loss / labels.len() as f64
}

/// The whole network's train-mode loss from f64 tensors in `PARAM_NAMES` order.
fn ref_net_loss(t: &[Vec<f64>], x: &[f64], labels: &[u32], b: usize) -> f64 {
    let c = t[1].len();
    let y1 = ref_conv(x, &t[0], &t[1], b, 1);
    let a1 = ref_bn_relu(&y1, &t[2], &t[3], b);
    let y2 = ref_conv(&a1, &t[4], &t[5], b, c);
    let a2 = ref_bn_relu(&y2, &t[6], &t[7], b);
    let mut h = ref_linear(&a2, &t[8], &t[9], b);
    h.iter_mut().for_each(|v| *v = v.max(0.0));
    let z = ref_linear(&h, &t[10], &t[11], b);
    ref_ce(&z, labels, t[11].len())
}

/// Channel-major `[c, b·HW]` → NCHW `[b, c, HW]`.
fn to_nchw(v: &[f32], c: usize, b: usize) -> Vec<f64> {
    let mut out = vec![0.0; v.len()];
    for ch in 0..c {
        for s in 0..b {
            for p in 0..INPUT_LEN {
                out[(s * c + ch) * INPUT_LEN + p] =
                    v[ch * b * INPUT_LEN + s * INPUT_LEN + p] as f64;
            }
        }
    }
    out
}

fn to_channel_major(v: &[f64], c: usize, b: usize) -> Vec<f32> {
    let mut out = vec![0.0; v.len()];
    for ch in 0..c {
        for s in 0..b {
            for p in 0..INPUT_LEN {
                out[ch * b * INPUT_LEN + s * INPUT_LEN + p] =
                    v[(s * c + ch) * INPUT_LEN + p] as f32;
            }
        }
    }
    out
}

// ---------- per-layer checks ----------

/// Every convolution implementation this CPU runs, each pinned (whatever the shape), and the
/// one it selects by shape.
fn conv_implementations() -> Vec<conv::Weights> {
    let pinned = [
        conv::Kernel::Direct,
        conv::Kernel::Winograd,
        conv::Kernel::WinogradGemm,
        conv::Kernel::Gemm,
    ];
    std::iter::once(conv::Weights::empty())
        .chain(
            pinned
                .into_iter()
                .filter(|k| k.available())
                .map(conv::Weights::pinned),
        )
        .collect()
}

#[test]
fn the_wide_convolution_is_winograd_everywhere_and_the_narrow_one_direct_where_avx512_runs() {
    let (c, w1, w2) = (32, vec![0.1f32; 32 * 9], vec![0.1f32; 32 * 32 * 9]);
    let conv1 = conv::Weights::forward(&w1, c, 1);
    let conv2 = conv::Weights::forward(&w2, c, c);
    let mut dx2 = conv::Weights::empty();
    dx2.set_input_grad(&w2, c, c);
    if conv::Kernel::Winograd.available() {
        assert_eq!(conv1.kernel(), conv::Kernel::Direct);
        assert_eq!(conv2.kernel(), conv::Kernel::Winograd);
        assert_eq!(dx2.kernel(), conv::Kernel::Winograd);
    } else {
        assert_eq!(conv2.kernel(), conv::Kernel::WinogradGemm);
        assert_eq!(dx2.kernel(), conv::Kernel::WinogradGemm);
        if !conv::Kernel::Direct.available() {
            assert_eq!(conv1.kernel(), conv::Kernel::Gemm);
        }
    }
}

#[test]
fn conv_forward_and_gradients_match_reference() {
    // 3 output channels and 2 input channels: partial tiles of every kernel.
    for (fwd, mut wt) in conv_implementations()
        .into_iter()
        .zip(conv_implementations())
    {
        check_conv(fwd, &mut wt);
    }
}

#[test]
fn conv_kernels_match_reference_over_several_input_channel_passes() {
    // 40 input channels: more than one pass of the direct kernels' 32-channel blocks (their
    // accumulate path); 7 output channels: a partial tile of the forward
    // kernel's 4, of Winograd's 8 and of the weight gradient's 2. Then 6 windows: Winograd's
    // weight gradient in a whole block of 4 windows and a short one, 20 input channels (a
    // partial block of 8), 9 output channels.
    check_conv_kernels(5, 2, 40, 7);
    check_conv_kernels(6, 6, 20, 9);
    // 18 windows: a whole block of the GEMM Winograd's 16 and a short one.
    check_conv_kernels(7, 18, 20, 9);
}

fn check_conv_kernels(seed: u64, b: usize, ci: usize, co: usize) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let n = b * INPUT_LEN;
    let x = rand_vec(&mut rng, b * ci * INPUT_LEN, 1.0);
    let w = rand_vec(&mut rng, co * ci * 9, 0.2);
    let bias = rand_vec(&mut rng, co, 0.5);
    let r = rand_vec(&mut rng, b * co * INPUT_LEN, 1.0);
    let (xc, rc) = (to_channel_major(&x, ci, b), to_channel_major(&r, co, b));
    let want = ref_conv(&x, &w, &bias, b, ci);
    let loss = |x: &[f64], w: &[f64]| {
        let y = ref_conv(x, w, &bias, b, ci);
        y.iter().zip(&r).map(|(a, b)| a * b).sum::<f64>()
    };
    // Entries spread over channels, rows and both grid edges.
    let xi: Vec<usize> = (0..x.len()).step_by(331).collect();
    let wi: Vec<usize> = (0..w.len()).step_by(37).collect();
    let nx = numeric_grad(&|v| loss(v, &w), &x, &xi, 1e-3);
    let nw = numeric_grad(&|v| loss(&x, v), &w, &wi, 1e-3);
    for (mut fwd, mut wt) in conv_implementations()
        .into_iter()
        .zip(conv_implementations())
    {
        let mut scratch = conv::Scratch::default();
        fwd.set_forward(&f32s(&w), co, ci);
        let mut y = vec![0.0f32; co * n];
        conv::forward(&fwd, Some(&f32s(&bias)), &xc, b, &mut y, &mut scratch);
        assert_close("conv forward", &to_nchw(&y, co, b), &want, 1e-4);
        wt.set_input_grad(&f32s(&w), co, ci);
        let mut dx = vec![0.0f32; ci * n];
        conv::backward_input(&wt, &rc, b, &mut dx, &mut scratch);
        let dx = to_nchw(&dx, ci, b);
        let dx: Vec<f64> = xi.iter().map(|&i| dx[i]).collect();
        assert_close("conv dx", &dx, &nx, 1e-3);
        let (mut dw, mut db) = (vec![0.0f32; w.len()], vec![0.0f32; co]);
        conv::backward_params(&fwd, &rc, &xc, b, (&mut dw, &mut db), &mut scratch);
        let dw: Vec<f64> = wi.iter().map(|&i| dw[i] as f64).collect();
        assert_close("conv dW", &dw, &nw, 1e-3);
    }
}

fn check_conv(mut fwd: conv::Weights, wt: &mut conv::Weights) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let (b, ci, co) = (2, 2, 3);
    let n = b * INPUT_LEN;
    let x = rand_vec(&mut rng, b * ci * INPUT_LEN, 1.0);
    let w = rand_vec(&mut rng, co * ci * 9, 0.5);
    let bias = rand_vec(&mut rng, co, 0.5);
    let r = rand_vec(&mut rng, b * co * INPUT_LEN, 1.0); // dL/dy, NCHW

    let xc = to_channel_major(&x, ci, b);
    let mut scratch = conv::Scratch::default();
    fwd.set_forward(&f32s(&w), co, ci);
    let mut y = vec![0.0f32; co * n];
    let bias32 = f32s(&bias);
    conv::forward(&fwd, Some(&bias32), &xc, b, &mut y, &mut scratch);
    let want = ref_conv(&x, &w, &bias, b, ci);
    assert_close("conv forward", &to_nchw(&y, co, b), &want, 1e-4);

    let rc = to_channel_major(&r, co, b);
    let (mut dw, mut db) = (vec![0.0f32; w.len()], vec![0.0f32; co]);
    conv::backward_params(&fwd, &rc, &xc, b, (&mut dw, &mut db), &mut scratch);
    wt.set_input_grad(&f32s(&w), co, ci);
    let mut dx = vec![0.0f32; ci * n];
    conv::backward_input(wt, &rc, b, &mut dx, &mut scratch);

    let loss = |x: &[f64], w: &[f64], bias: &[f64]| {
        ref_conv(x, w, bias, b, ci)
            .iter()
            .zip(&r)
            .map(|(a, b)| a * b)
            .sum::<f64>()
    };
    let nw = numeric_grad(&|v| loss(&x, v, &bias), &w, &all(w.len()), 1e-4);
    assert_close("conv dW", &f64s(&dw), &nw, 1e-3);
    let nb = numeric_grad(&|v| loss(&x, &w, v), &bias, &all(co), 1e-4);
    assert_close("conv db", &f64s(&db), &nb, 1e-3);
    let nx = numeric_grad(&|v| loss(v, &w, &bias), &x, &all(x.len()), 1e-4);
    assert_close("conv dx", &to_nchw(&dx, ci, b), &nx, 1e-3);
}

#[test]
fn batchnorm_relu_gradients_match_reference_in_both_layouts() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let (b, c) = (2, 3);
    let n = b * INPUT_LEN;
    let x = rand_vec(&mut rng, b * c * INPUT_LEN, 2.0);
    let g = rand_vec(&mut rng, c, 1.0);
    let beta = rand_vec(&mut rng, c, 0.5);
    let r = rand_vec(&mut rng, x.len(), 1.0); // dL/d relu output, NCHW

    let loss = |x: &[f64], g: &[f64], beta: &[f64]| {
        ref_bn_relu(x, g, beta, b)
            .iter()
            .zip(&r)
            .map(|(a, b)| a * b)
            .sum::<f64>()
    };
    let nx = numeric_grad(&|v| loss(v, &g, &beta), &x, &all(x.len()), 1e-5);
    let ng = numeric_grad(&|v| loss(&x, v, &beta), &g, &all(c), 1e-5);
    let nbeta = numeric_grad(&|v| loss(&x, &g, v), &beta, &all(c), 1e-5);

    for layout in [Layout::ChannelMajor, Layout::Flat] {
        let mut y = to_channel_major(&x, c, b);
        let mut sums = vec![(0.0, 0.0); c];
        batchnorm::channel_sums(&y, c, n, &mut sums);
        let (mut rm, mut rv) = (vec![0.0f32; c], vec![1.0f32; c]);
        let st = BatchStats::from_sums(&sums, n, &f32s(&g), &f32s(&beta), &mut rm, &mut rv);
        let mut a = vec![0.0f32; c * n];
        let da = match layout {
            Layout::ChannelMajor => {
                batchnorm::affine_relu(&y, &st.scale, &st.shift, n, &mut a);
                assert_close(
                    "bn forward",
                    &to_nchw(&a, c, b),
                    &ref_bn_relu(&x, &g, &beta, b),
                    1e-4,
                );
                to_channel_major(&r, c, b)
            }
            Layout::Flat => {
                batchnorm::affine_relu_flat(&y, &st.scale, &st.shift, c, b, &mut a);
                assert_close(
                    "bn forward flat",
                    &f64s(&a),
                    &ref_bn_relu(&x, &g, &beta, b),
                    1e-4,
                );
                f32s(&r)
            }
        };
        let mut tot = vec![(0.0, 0.0); c];
        batchnorm::backward_sums(&da, &a, layout, &y, &st, c, b, &mut tot);
        batchnorm::backward_input(&da, &a, layout, &mut y, &st, &f32s(&g), &tot, c, b);
        assert_close("bn dx", &to_nchw(&y, c, b), &nx, 2e-3);
        let dg: Vec<f64> = tot.iter().map(|t| t.1).collect();
        let dbeta: Vec<f64> = tot.iter().map(|t| t.0).collect();
        assert_close("bn dgamma", &dg, &ng, 1e-3);
        assert_close("bn dbeta", &dbeta, &nbeta, 1e-3);
    }
}

#[test]
fn batchnorm_running_stats_follow_pytorch() {
    // Channel values 0..M: mean (M−1)/2, unbiased variance M(M+1)/12.
    let n = INPUT_LEN;
    let y: Vec<f32> = (0..n).map(|i| i as f32).collect();
    let mut sums = vec![(0.0, 0.0)];
    batchnorm::channel_sums(&y, 1, n, &mut sums);
    let (mut rm, mut rv) = (vec![0.0f32], vec![1.0f32]);
    BatchStats::from_sums(&sums, n, &[1.0], &[0.0], &mut rm, &mut rv);
    let m = n as f32;
    assert!((rm[0] - 0.1 * (m - 1.0) / 2.0).abs() < 1e-4);
    assert!((rv[0] - (0.9 + 0.1 * m * (m + 1.0) / 12.0)).abs() < 1e-2);
}

#[test]
fn linear_and_cross_entropy_gradients_match_reference() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let (rows, k, m) = (3, 7, 4);
    let x = rand_vec(&mut rng, rows * k, 1.0);
    let w = rand_vec(&mut rng, m * k, 0.5);
    let bias = rand_vec(&mut rng, m, 0.5);
    let labels = [1u32, 3, 0];
    let loss =
        |x: &[f64], w: &[f64], bias: &[f64]| ref_ce(&ref_linear(x, w, bias, rows), &labels, m);

    let mut z = vec![0.0f32; rows * m];
    linear::forward(&f32s(&x), &f32s(&w), &f32s(&bias), rows, k, &mut z);
    assert_close(
        "linear forward",
        &f64s(&z),
        &ref_linear(&x, &w, &bias, rows),
        1e-4,
    );
    let mut dz = vec![0.0f32; rows * m];
    let l = linear::softmax_cross_entropy(&mut z, &labels, m, rows, &mut dz) / rows as f64;
    assert!((l - loss(&x, &w, &bias)).abs() < 1e-5);
    let (mut dw, mut db, mut dx) = (
        vec![0.0f32; w.len()],
        vec![0.0f32; m],
        vec![0.0f32; x.len()],
    );
    linear::backward_params(&dz, &f32s(&x), rows, k, &mut dw, &mut db);
    linear::backward_input(&dz, &f32s(&w), rows, k, &mut dx);
    let nw = numeric_grad(&|v| loss(&x, v, &bias), &w, &all(w.len()), 1e-5);
    let nb = numeric_grad(&|v| loss(&x, &w, v), &bias, &all(m), 1e-5);
    let nx = numeric_grad(&|v| loss(v, &w, &bias), &x, &all(x.len()), 1e-5);
    assert_close("linear dW", &f64s(&dw), &nw, 1e-3);
    assert_close("linear db", &f64s(&db), &nb, 1e-3);
    assert_close("linear dx", &f64s(&dx), &nx, 1e-3);
}

// ---------- whole network ----------

fn small_model() -> Cnn {
    let dims = Dims {
        channels: 3,
        hidden: 5,
        classes: 4,
    };
    let mut m = Cnn::with_dims(dims, 11);
    // Non-trivial BatchNorm affine parameters.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
    for name in ["bn1.weight", "bn1.bias", "bn2.weight", "bn2.bias"] {
        let v: Vec<f32> = (0..3).map(|_| rng.random_range(0.5..1.5)).collect();
        m.set_tensor(name, &v).unwrap();
    }
    m
}

#[test]
fn whole_network_gradients_match_finite_differences_on_one_and_two_cores() {
    let model = small_model();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(13);
    let b = 5;
    let x = rand_vec(&mut rng, b * INPUT_LEN, 1.0);
    let labels = [0u32, 3, 1, 2, 3];
    let tensors: Vec<Vec<f64>> = PARAM_NAMES
        .iter()
        .map(|n| f64s(model.tensor(n).unwrap()))
        .collect();
    let want_loss = ref_net_loss(&tensors, &x, &labels, b);

    let mut numeric = Vec::new();
    for (ti, t) in tensors.iter().enumerate() {
        // Every entry of small tensors, a stride of the large ones.
        let stride = (t.len() / 40).max(1);
        let idx: Vec<usize> = (0..t.len()).step_by(stride).collect();
        let f = |v: &[f64]| {
            let mut ts = tensors.clone();
            ts[ti] = v.to_vec();
            ref_net_loss(&ts, &x, &labels, b)
        };
        numeric.push((idx.clone(), numeric_grad(&f, t, &idx, 1e-5)));
    }

    for threads in [1, 2] {
        let mut tr = Trainer::new(model.clone(), AdamConfig::default(), threads);
        let loss = tr.train_batch(&f32s(&x), &labels);
        assert!(
            (loss as f64 - want_loss).abs() < 1e-5,
            "loss {loss} vs {want_loss}"
        );
        for (name, (idx, num)) in PARAM_NAMES.iter().zip(&numeric) {
            let g = tr.last_gradient(name).unwrap();
            if name.starts_with("conv") && name.ends_with("bias") {
                // BatchNorm cancels the conv biases: their gradient is 0 up to rounding.
                assert!(g.iter().all(|v| v.abs() < 1e-5), "{name}: {g:?}");
                continue;
            }
            let a: Vec<f64> = idx.iter().map(|&i| g[i] as f64).collect();
            assert_close(&format!("{name} ({threads} threads)"), &a, num, 5e-3);
        }
    }
}

#[test]
fn two_cores_train_like_one() {
    let model = small_model();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(14);
    let x = f32s(&rand_vec(&mut rng, 7 * INPUT_LEN, 1.0));
    let labels = [0u32, 1, 2, 3, 0, 1, 2];
    let mut t1 = Trainer::new(model.clone(), AdamConfig::default(), 1);
    let mut t2 = Trainer::new(model, AdamConfig::default(), 2);
    for step in 0..3 {
        let (l1, l2) = (t1.train_batch(&x, &labels), t2.train_batch(&x, &labels));
        assert!((l1 - l2).abs() < 1e-5);
        if step > 0 {
            continue;
        }
        for name in PARAM_NAMES {
            let (a, b) = (
                t1.last_gradient(name).unwrap(),
                t2.last_gradient(name).unwrap(),
            );
            let scale = a.iter().fold(1e-6f32, |m, v| m.max(v.abs()));
            if name.starts_with("conv") && name.ends_with("bias") {
                assert!(a.iter().chain(b).all(|v| v.abs() < 1e-5));
                continue;
            }
            for (u, v) in a.iter().zip(b) {
                assert!((u - v).abs() < 1e-4 * scale, "{name}: {u} vs {v}");
            }
        }
    }
    // After three steps, the weights that BatchNorm does not cancel agree too (the conv biases'
    // gradient is rounding noise, which Adam turns into ±lr steps of either sign).
    for name in [
        "conv1.weight",
        "conv2.weight",
        "fc1.weight",
        "fc2.weight",
        "bn2.running_var",
    ] {
        let (a, b) = (
            t1.model().tensor(name).unwrap(),
            t2.model().tensor(name).unwrap(),
        );
        for (u, v) in a.iter().zip(b) {
            assert!((u - v).abs() < 1e-4 * (1.0 + u.abs()), "{name}: {u} vs {v}");
        }
    }
}

#[test]
fn training_reduces_the_loss_and_eval_uses_running_stats() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(15);
    let x = f32s(&rand_vec(&mut rng, 8 * INPUT_LEN, 1.0));
    let labels = [0u32, 1, 2, 3, 0, 1, 2, 3];
    let mut tr = Trainer::new(
        small_model(),
        AdamConfig {
            lr: 1e-2,
            ..AdamConfig::default()
        },
        2,
    );
    let first = tr.train_batch(&x, &labels);
    let mut last = first;
    for _ in 0..30 {
        last = tr.train_batch(&x, &labels);
    }
    assert!(last < 0.75 * first, "loss {first} → {last}");
    let m = tr.into_model();
    assert_eq!(m.batches_tracked(), (31, 31));
    let probs = m.predict_proba_batch(&x, 8);
    for row in probs.chunks(4) {
        assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    }
    let mut one = vec![0.0f32; 4];
    m.predict_proba(&x[INPUT_LEN..2 * INPUT_LEN], &mut one);
    for (a, b) in one.iter().zip(&probs[4..8]) {
        assert!((a - b).abs() < 1e-5);
    }
    let (loss, pred) = m.evaluate(&x, &labels);
    assert!(loss.is_finite() && pred.len() == 8);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let m = small_model();
    let mut out = vec![0.0f32; 4];
    assert!(m.try_predict_proba(&[0.0; 5], &mut out).is_err());
    assert!(
        m.try_predict_proba(&[0.0; INPUT_LEN], &mut out[..2])
            .is_err()
    );
    m.predict_proba(&[0.0; 3], &mut out);
    assert!(out.iter().all(|v| v.is_nan()));
    assert!(m.predict_proba_batch(&[0.0; 10], 2).is_empty());
    assert!(m.try_evaluate(&[0.0; INPUT_LEN], &[9]).is_err());
    assert!(m.try_evaluate(&[], &[]).is_err());
    let mut tr = Trainer::new(m, AdamConfig::default(), 2);
    assert!(tr.try_train_batch(&[0.0; INPUT_LEN], &[4]).is_err());
    assert!(tr.train_batch(&[0.0; 7], &[0]).is_nan());
    assert!(tr.last_gradient("conv1.weight").is_none());
    let mut m = tr.into_model();
    assert!(m.set_tensor("conv9.weight", &[0.0]).is_err());
    assert!(m.set_tensor("fc2.bias", &[0.0]).is_err());
}

#[test]
fn safetensors_round_trip_and_corruption() {
    let mut tr = Trainer::new(small_model(), AdamConfig::default(), 1);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(16);
    let x = f32s(&rand_vec(&mut rng, 3 * INPUT_LEN, 1.0));
    tr.train_batch(&x, &[0, 1, 2]);
    let m = tr.into_model();
    let bytes = m.to_safetensors().unwrap();
    let back = Cnn::from_safetensors(&bytes).unwrap();
    assert_eq!(back, m);
    let paper = Cnn::new(3, 1);
    assert_eq!(
        Cnn::from_safetensors(&paper.to_safetensors().unwrap()).unwrap(),
        paper
    );

    assert!(Cnn::from_safetensors(&[]).is_err());
    assert!(Cnn::from_safetensors(&bytes[..bytes.len() / 2]).is_err());
    let mut flipped = bytes.clone();
    for b in flipped.iter_mut().take(40).skip(8) {
        *b ^= 0x5a;
    }
    assert!(Cnn::from_safetensors(&flipped).is_err());
    // Every single-byte corruption of the header is an error or a valid model, never a panic.
    let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    for i in (0..8 + header_len).step_by(7) {
        let mut c = bytes.clone();
        c[i] = c[i].wrapping_add(1);
        let _ = Cnn::from_safetensors(&c);
    }
}
