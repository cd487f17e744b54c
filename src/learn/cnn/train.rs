//! The training step: forward and backward in train mode with the batch split across up to two
//! cores, BatchNorm statistics and gradients summed between phases, then one Adam update.

use super::INPUT_LEN;
use super::adam::{self, AdamConfig, AdamState};
use super::batchnorm::{self, BatchStats, Layout};
use super::conv;
use super::error::CnnError;
use super::forward::{self, ConvWeights};
use super::linear;
use super::model::{Cnn, PARAM_NAMES, Params, check_batch};
use super::simd;
use super::workspace::Workspace;

/// One core's share of a batch: its windows, buffers and gradient sums.
struct Part {
    ws: Workspace,
    grads: Params,
    /// First window of the share in the batch, and how many.
    start: usize,
    len: usize,
}

/// Trains a [`Cnn`] with Adam, one batch at a time.
pub struct Trainer {
    model: Cnn,
    adam: AdamConfig,
    state: AdamState,
    threads: usize,
    parts: Vec<Part>,
    /// The convolutions' weights prepared for this step's forward pass.
    conv: ConvWeights,
    /// conv2's weights prepared for its input gradient.
    conv2_wt: conv::Weights,
    /// Whether `parts[0].grads` holds the gradient of the last batch.
    have_grads: bool,
}

type Sums = Vec<(f64, f64)>;

/// Runs `f` on every part, one per core (the calling thread takes the first).
fn on_parts<R: Send>(parts: &mut [Part], f: impl Fn(&mut Part) -> R + Sync) -> Vec<R> {
    match parts {
        [] => Vec::new(),
        [only] => vec![f(only)],
        [first, rest @ ..] => std::thread::scope(|s| {
            let f = &f;
            let handles: Vec<_> = rest.iter_mut().map(|p| s.spawn(move || f(p))).collect();
            let mut out = vec![f(first)];
            out.extend(
                handles
                    .into_iter()
                    .map(|h| h.join().expect("training worker panicked")),
            );
            out
        }),
    }
}

fn add_sums(all: Vec<Sums>) -> Sums {
    let mut it = all.into_iter();
    let mut total = it.next().unwrap_or_default();
    for s in it {
        for (t, v) in total.iter_mut().zip(s) {
            t.0 += v.0;
            t.1 += v.1;
        }
    }
    total
}

impl Trainer {
    /// A trainer of `model` with Adam `adam`, splitting each batch across `threads` cores
    /// (1 or 2; other values are clamped).
    pub fn new(model: Cnn, adam: AdamConfig, threads: usize) -> Trainer {
        let d = model.dims;
        Trainer {
            state: AdamState::new(d),
            adam,
            threads: threads.clamp(1, 2),
            parts: Vec::new(),
            conv: ConvWeights::new(&model.params, d),
            conv2_wt: conv::Weights::empty(),
            have_grads: false,
            model,
        }
    }

    /// The model as trained so far.
    pub fn model(&self) -> &Cnn {
        &self.model
    }

    /// The trained model.
    pub fn into_model(self) -> Cnn {
        self.model
    }

    /// Gradient of the batch-mean loss of the last [`Trainer::train_batch`] with respect to a
    /// parameter (by `state_dict` name), taken before that batch's Adam step; `None` before any
    /// batch or for a name that is no parameter.
    pub fn last_gradient(&self, name: &str) -> Option<&[f32]> {
        let i = PARAM_NAMES.iter().position(|n| *n == name)?;
        self.have_grads
            .then(|| self.parts[0].grads.tensors()[i].as_slice())
    }

    /// Train-mode softmax probabilities of the last [`Trainer::train_batch`]'s windows
    /// (`batch · n_classes`, before its Adam step); empty before any batch.
    pub fn last_probabilities(&self) -> Vec<f32> {
        if !self.have_grads {
            return Vec::new();
        }
        let k = self.model.dims.classes;
        self.parts
            .iter()
            .flat_map(|p| p.ws.probs[..p.len * k].iter().copied())
            .collect()
    }

    /// One Adam step on a batch (`labels.len()` windows, row-major in `xs`) in train mode;
    /// returns the batch's mean cross-entropy before the step. NaN, and no step, on bad input
    /// (see [`Trainer::try_train_batch`]).
    pub fn train_batch(&mut self, xs: &[f32], labels: &[u32]) -> f32 {
        self.try_train_batch(xs, labels).unwrap_or(f32::NAN)
    }

    /// [`Trainer::train_batch`] that reports bad input.
    pub fn try_train_batch(&mut self, xs: &[f32], labels: &[u32]) -> Result<f32, CnnError> {
        check_batch(xs, labels, self.model.dims.classes)?;
        let loss = self.gradients(xs, labels);
        self.adam_step();
        Ok(loss)
    }

    /// Splits a batch of `b` windows into the parts, growing workspaces when needed.
    fn layout_parts(&mut self, b: usize) {
        let threads = self.threads.min(b);
        let d = self.model.dims;
        let per = b.div_ceil(threads);
        self.parts.truncate(threads);
        for i in 0..threads {
            let start = i * per;
            let len = per.min(b - start);
            if i == self.parts.len() {
                self.parts.push(Part {
                    ws: Workspace::new(d, per),
                    grads: Params::zeros(d),
                    start,
                    len,
                });
            }
            let p = &mut self.parts[i];
            if !p.ws.fits(d, len) {
                p.ws = Workspace::new(d, per);
            }
            p.start = start;
            p.len = len;
            p.grads.fill_zero();
        }
    }

    /// Forward and backward of one batch in train mode: gradients summed into
    /// `parts[0].grads`, BatchNorm running stats updated; returns the mean loss.
    fn gradients(&mut self, xs: &[f32], labels: &[u32]) -> f32 {
        let b = labels.len();
        self.layout_parts(b);
        let d = self.model.dims;
        let c = d.channels;
        let count = b * INPUT_LEN;
        let model = &mut self.model;
        self.conv.update(&model.params, d);
        self.conv2_wt.set_input_grad(&model.params.conv2_w, c, c);
        let (cw, wt) = (&self.conv, &self.conv2_wt);

        // Phase 1: conv1, partial bn1 statistics.
        let p = &model.params;
        let sums = add_sums(on_parts(&mut self.parts, |part| {
            let n = part.len * INPUT_LEN;
            let x = &xs[part.start * INPUT_LEN..(part.start + part.len) * INPUT_LEN];
            forward::conv1(p, cw, &mut part.ws, x, part.len);
            let mut s = vec![(0.0, 0.0); c];
            batchnorm::channel_sums(&part.ws.y1, c, n, &mut s);
            s
        }));
        let st1 = BatchStats::from_sums(
            &sums,
            count,
            &model.params.bn1_w,
            &model.params.bn1_b,
            &mut model.bn1.mean,
            &mut model.bn1.var,
        );
        model.bn1.batches += 1;

        // Phase 2: bn1+relu, conv2, partial bn2 statistics.
        let p = &model.params;
        let sums = add_sums(on_parts(&mut self.parts, |part| {
            let n = part.len * INPUT_LEN;
            forward::block2(p, cw, &mut part.ws, part.len, &st1.scale, &st1.shift);
            let mut s = vec![(0.0, 0.0); c];
            batchnorm::channel_sums(&part.ws.y2, c, n, &mut s);
            s
        }));
        let st2 = BatchStats::from_sums(
            &sums,
            count,
            &model.params.bn2_w,
            &model.params.bn2_b,
            &mut model.bn2.mean,
            &mut model.bn2.var,
        );
        model.bn2.batches += 1;

        // Phase 3: bn2+relu, head, loss, head backward, partial bn2 backward sums.
        let p = &model.params;
        let out = on_parts(&mut self.parts, |part| {
            let (ws, g, len) = (&mut part.ws, &mut part.grads, part.len);
            forward::head(p, None, ws, len, &st2.scale, &st2.shift);
            let k = d.classes;
            let lab = &labels[part.start..part.start + len];
            let loss = linear::softmax_cross_entropy(
                &mut ws.probs[..len * k],
                lab,
                k,
                b,
                &mut ws.dlogits[..len * k],
            );
            linear::backward_params(
                &ws.dlogits,
                &ws.h1,
                len,
                d.hidden,
                &mut g.fc2_w,
                &mut g.fc2_b,
            );
            linear::backward_input(&ws.dlogits, &p.fc2_w, len, d.hidden, &mut ws.dh1);
            for (dh, &h) in ws.dh1[..len * d.hidden].iter_mut().zip(&ws.h1) {
                if h <= 0.0 {
                    *dh = 0.0;
                }
            }
            linear::backward_params(&ws.dh1, &ws.flat, len, d.flat(), &mut g.fc1_w, &mut g.fc1_b);
            linear::backward_input(&ws.dh1, &p.fc1_w, len, d.flat(), &mut ws.dflat);
            let mut s = vec![(0.0, 0.0); c];
            batchnorm::backward_sums(
                &ws.dflat,
                &ws.flat,
                Layout::Flat,
                &ws.y2,
                &st2,
                c,
                len,
                &mut s,
            );
            (loss, s)
        });
        let loss: f64 = out.iter().map(|o| o.0).sum();
        let tot2 = add_sums(out.into_iter().map(|o| o.1).collect());

        // Phase 4: bn2 backward, conv2 backward, partial bn1 backward sums.
        let out = on_parts(&mut self.parts, |part| {
            let (ws, g, len) = (&mut part.ws, &mut part.grads, part.len);
            let gamma = &p.bn2_w;
            batchnorm::backward_input(
                &ws.dflat,
                &ws.flat,
                Layout::Flat,
                &mut ws.y2,
                &st2,
                gamma,
                &tot2,
                c,
                len,
            );
            let (dy2, s) = (&ws.y2, &mut ws.conv);
            let grads = (g.conv2_w.as_mut_slice(), g.conv2_b.as_mut_slice());
            conv::backward_params(&cw.conv2, dy2, &ws.a1, len, grads, s);
            conv::backward_input(wt, dy2, len, &mut ws.da1, s);
            let mut s = vec![(0.0, 0.0); c];
            batchnorm::backward_sums(
                &ws.da1,
                &ws.a1,
                Layout::ChannelMajor,
                &ws.y1,
                &st1,
                c,
                len,
                &mut s,
            );
            s
        });
        let tot1 = add_sums(out);

        // Phase 5: bn1 backward, conv1 weight gradients.
        on_parts(&mut self.parts, |part| {
            let (ws, g, len) = (&mut part.ws, &mut part.grads, part.len);
            let x = &xs[part.start * INPUT_LEN..(part.start + len) * INPUT_LEN];
            batchnorm::backward_input(
                &ws.da1,
                &ws.a1,
                Layout::ChannelMajor,
                &mut ws.y1,
                &st1,
                &p.bn1_w,
                &tot1,
                c,
                len,
            );
            let grads = (g.conv1_w.as_mut_slice(), g.conv1_b.as_mut_slice());
            conv::backward_params(&cw.conv1, &ws.y1, x, len, grads, &mut ws.conv);
        });

        // Sum the parts' gradients into the first; BatchNorm's γ/β gradients are the totals.
        let (first, rest) = self.parts.split_at_mut(1);
        let g0 = &mut first[0].grads;
        for other in rest {
            for (t, o) in g0.tensors_mut().into_iter().zip(other.grads.tensors()) {
                simd::add_into(t, o);
            }
        }
        for (ch, (sg, sgx)) in tot1.iter().enumerate() {
            g0.bn1_b[ch] = *sg as f32;
            g0.bn1_w[ch] = *sgx as f32;
        }
        for (ch, (sg, sgx)) in tot2.iter().enumerate() {
            g0.bn2_b[ch] = *sg as f32;
            g0.bn2_w[ch] = *sgx as f32;
        }
        self.have_grads = true;
        (loss / b as f64) as f32
    }

    /// Adam update of every parameter with `parts[0].grads`.
    fn adam_step(&mut self) {
        self.state.step += 1;
        let (step_size, bc2) = adam::corrections(&self.adam, self.state.step);
        let cfg = self.adam;
        let st = &mut self.state;
        for (((p, g), m), v) in self
            .model
            .params
            .tensors_mut()
            .into_iter()
            .zip(self.parts[0].grads.tensors())
            .zip(st.m.tensors_mut())
            .zip(st.v.tensors_mut())
        {
            adam::update(&cfg, step_size, bc2, p, g, m, v);
        }
        self.model.prepared.clear();
    }
}
