"""Would the pipeline's filters meet the 1e-4 RMS tolerance in float32?

The batch target of issue 2 (>= 1000x real time on one core) would need the cascade in f32
(twice the lanes per vector); this measures what f32 state would cost in accuracy. It runs the
pipeline's cascade (scipy's 4th-order 20 Hz Butterworth high-pass + iirnotch(60, 30)) as
transposed direct-form II sections, as src/signal/filter.rs does, once in float64 (the
reference is scipy's sosfilt) and once with float32 state and coefficients, on 10 s at 4 kHz
of resting EMG (2.4 uV RMS, the amplifier's noise floor) or active EMG (20 uV), 30 uV of
60 Hz mains and a slow electrode drift, then compares the 80 ms / 40 ms windowed RMS.

Run: python3 benches/filter_precision.py   (numpy, scipy; about a minute: the loops are Python)
"""

import numpy as np
import scipy.signal as ss

FS = 4000.0
N = 40_000
SOS = ss.butter(4, 20, "highpass", fs=FS, output="sos")
B, A = ss.iirnotch(60, 30, FS)
CASCADE = np.vstack([SOS, np.concatenate([B, A])[None, :]])


def df2t(x, sections, dtype):
    y = x.astype(dtype)
    for s in sections.astype(dtype):
        b0, b1, b2, _, a1, a2 = s
        z0 = dtype(0)
        z1 = dtype(0)
        out = np.empty_like(y)
        for i in range(len(y)):
            xi = y[i]
            yi = b0 * xi + z0
            z0 = b1 * xi - a1 * yi + z1
            z1 = b2 * xi - a2 * yi
            out[i] = yi
        y = out
    return y


def rms(y, length=320, stride=160):
    k = (len(y) - length) // stride + 1
    y = y.astype(np.float64)
    return np.array([np.sqrt(np.mean(y[i * stride : i * stride + length] ** 2)) for i in range(k)])


def signal(rng, drift_uv, emg_uv):
    t = np.arange(N) / FS
    emg = ss.sosfilt(ss.butter(4, [20, 450], "bandpass", fs=FS, output="sos"), rng.standard_normal(N))
    emg = emg / emg.std() * emg_uv
    drift = ss.sosfilt(ss.butter(2, 2, fs=FS, output="sos"), np.cumsum(rng.standard_normal(N)))
    drift = drift / np.abs(drift).max() * drift_uv
    return (emg + drift + 30 * np.sin(2 * np.pi * 60 * t)).astype(np.float32)


def main():
    rng = np.random.default_rng(1)
    for drift_uv, emg_uv in [(50, 2.4), (300, 2.4), (300, 20), (1000, 2.4)]:
        x = signal(rng, drift_uv, emg_uv)
        ref = rms(ss.sosfilt(CASCADE, x.astype(np.float64)))
        for name, y in [
            ("all f32", df2t(x, CASCADE, np.float32)),
            ("notch f32", df2t(df2t(x, CASCADE[:2], np.float64).astype(np.float32), CASCADE[2:], np.float32)),
            ("all f64", df2t(x, CASCADE, np.float64)),
        ]:
            rel = np.abs(rms(y) - ref) / ref
            print(f"drift {drift_uv:4} uV, EMG {emg_uv:4} uV, {name:9}: worst {rel.max():.2e}, median {np.median(rel):.2e}")


if __name__ == "__main__":
    main()
