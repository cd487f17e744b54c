//! Decoder latency: from the last sample of a window to its robot command, both arms, on the
//! calling thread (one core) — the pipeline's filters and RMS for one 40 ms stride of 256
//! channels, both arms' CNNs (the demo vocabulary's sizes, random weights: latency does not
//! depend on the weights), the stability filters, the controller and the speed mapping.
//! The stream is synthesised beforehand, so the simulator is not timed.

use std::collections::BTreeMap;
use std::time::Instant;

use serde::Serialize;

use crate::control::{ControlOutput, Controller, Decoder, MotionSpeeds};
use crate::learn::GestureClassifier;
use crate::learn::cnn::Cnn;
use crate::learn::cnn::bench::percentile;
use crate::learn::trained::TrainedModel;
use crate::profile::template::ProfileTemplate;
use crate::signal::pipeline::{Pipeline, PipelineConfig};
use crate::signal::sim::{ArmCommand, SimulatedSleeves, SleevesConfig};
use crate::signal::{Arm, SignalSource};
use crate::store::{Normalisation, NormalisationSource};

/// The measurement.
#[derive(Debug, Clone, Serialize)]
pub struct DecoderBench {
    pub strides: usize,
    pub median_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
    /// Strides that issued a command (the simulated user holds wrist flexion on the left).
    pub commands: usize,
}

/// Times `strides` strides after a warm-up of 50.
pub fn decoder_latency(strides: usize) -> anyhow::Result<DecoderBench> {
    let template = ProfileTemplate::builtin("demo")
        .ok_or_else(|| anyhow::anyhow!("the demo profile template is missing"))?;
    let mut classifiers: BTreeMap<Arm, Box<dyn GestureClassifier>> = BTreeMap::new();
    for (arm, classes) in &template.vocabulary {
        classifiers.insert(
            *arm,
            Box::new(TrainedModel {
                cnn: Cnn::new(classes.len(), 1),
                classes: classes.clone(),
                normalisation: Normalisation {
                    scale_uv: 50.0,
                    source: NormalisationSource::TrainingData,
                },
            }),
        );
    }
    let mut decoder = Decoder::new(
        template.vocabulary.keys().copied(),
        &mut classifiers,
        &template.stability,
    )?;
    let mut controller = Controller::new(
        template.mapping.clone(),
        &template.stability,
        &template.vocabulary,
        0.0,
    )?;
    let speeds = MotionSpeeds::default();
    let mut sleeves = SimulatedSleeves::new(SleevesConfig::demo(1))?;
    sleeves.control().set(
        Arm::Left,
        ArmCommand {
            gesture: crate::gesture::Gesture::WristFlexion,
            effort_pct: 25.0,
        },
    );
    let info = sleeves.info().clone();
    let mut pipeline = Pipeline::new(PipelineConfig {
        sample_rate_hz: info.sample_rate_hz,
        n_channels: info.n_channels,
        mains_hz: Some(60.0),
    })?;
    let stride = pipeline.window_spec().stride;
    let warmup = 50;
    let total = strides.max(1) + warmup;
    let mut chunks = Vec::with_capacity(total);
    for _ in 0..total {
        let mut buf = Vec::new();
        let mut got = 0;
        while got < stride {
            got += sleeves.read_frames(&mut buf, stride - got)?;
        }
        chunks.push(buf);
    }
    let mut times = Vec::with_capacity(strides);
    let mut commands = 0;
    for (k, chunk) in chunks.iter().enumerate() {
        let t0 = Instant::now();
        let mut window = None;
        pipeline.push(chunk, |w| window = Some(w));
        let Some(w) = window else { continue };
        let now_ms = (w.start_sample + stride as u64) as f64 * 1000.0 / info.sample_rate_hz;
        let decisions = decoder.decide(&w.rms_uv);
        let mut issued = None;
        for o in controller.on_decision(now_ms, &decisions) {
            if let ControlOutput::Command(slot) = o {
                issued = Some(speeds.joint_command(&slot));
            }
        }
        std::hint::black_box(&issued);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        if k >= warmup {
            times.push(us);
            commands += usize::from(issued.is_some());
        }
    }
    times.sort_by(f64::total_cmp);
    Ok(DecoderBench {
        strides: times.len(),
        median_us: percentile(&times, 0.5),
        p99_us: percentile(&times, 0.99),
        max_us: times.last().copied().unwrap_or(0.0),
        commands,
    })
}
