use myoteleop::gesture::Gesture;
use myoteleop::signal::effort::effort_uv;
use myoteleop::signal::pipeline::{Pipeline, PipelineConfig};
use myoteleop::signal::sim::*;
use myoteleop::signal::{Arm, SignalSource};
fn main() {
    let mut cfg = SleevesConfig::demo(7);
    cfg.donning = cfg.donning.with_demo_faults(7);
    let faults = cfg.donning.bad_channels.clone();
    let mut s = SimulatedSleeves::new(cfg).unwrap();
    let ctl = s.control();
    let mut p = Pipeline::new(PipelineConfig {
        sample_rate_hz: 4000.0,
        n_channels: 256,
        mains_hz: Some(60.0),
    })
    .unwrap()
    .with_quality();
    let t = std::time::Instant::now();
    let mut buf = vec![];
    for (g, e) in [
        (Gesture::Rest, 0.0),
        (Gesture::WristFlexion, 30.0),
        (Gesture::Pronation, 30.0),
        (Gesture::WristExtension, 100.0),
    ] {
        ctl.set_both(ArmCommand {
            gesture: g,
            effort_pct: e,
        });
        buf.clear();
        s.read_frames(&mut buf, 8000).unwrap();
        let w = p.process_all(&buf);
        let last = w.last().unwrap();
        println!(
            "{g} {e}%: left effort {:.1} µV right {:.1} µV  raw range {:.0}..{:.0}",
            effort_uv(&last.rms_uv[..128]),
            effort_uv(&last.rms_uv[128..]),
            buf.iter().cloned().fold(f32::MAX, f32::min),
            buf.iter().cloned().fold(f32::MIN, f32::max)
        );
        let q = p.take_quality().unwrap();
        let v = q.assess();
        let bad: Vec<_> = v
            .iter()
            .enumerate()
            .filter(|(_, v)| v.name() != "ok")
            .map(|(i, v)| (i, v.name()))
            .collect();
        println!("   verdicts not ok: {bad:?}");
    }
    println!(
        "faults: {:?}",
        faults
            .iter()
            .map(|b| (b.arm.index() * 128 + b.channel, b.kind))
            .collect::<Vec<_>>()
    );
    let t0 = std::time::Instant::now();
    buf.clear();
    s.read_frames(&mut buf, 40000).unwrap();
    println!("sim 10 s in {:?}; total {:?}", t0.elapsed(), t.elapsed());
    let _ = Arm::Left;
}
