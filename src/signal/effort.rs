//! Effort feedback: the 90th percentile of an arm's channel RMS values, robust to gestures whose
//! residual activity covers only a few electrodes (paper, Supplementary A.1), optionally as a
//! percentage of the gesture's MVC reference.

/// Percentile `p` (0–100) with linear interpolation between order statistics, numpy's default
/// (`numpy.percentile(x, p)`, method "linear"). Non-finite values are ignored; `None` when no
/// finite value remains.
pub fn percentile(values: &[f32], p: f64) -> Option<f32> {
    let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f32::total_cmp);
    let rank = p.clamp(0.0, 100.0) / 100.0 * (v.len() - 1) as f64;
    let lo = rank.floor() as usize;
    let hi = rank.ceil() as usize;
    let frac = rank - lo as f64;
    Some((v[lo] as f64 + (v[hi] as f64 - v[lo] as f64) * frac) as f32)
}

/// Effort of one arm: the 90th percentile of its channel RMS, µV.
pub fn effort_uv(arm_rms_uv: &[f32]) -> f32 {
    percentile(arm_rms_uv, 90.0).unwrap_or(0.0)
}

/// Effort as % of an MVC reference (the gesture's effort at maximum voluntary contraction).
/// `None` when the reference is missing or not positive.
pub fn effort_pct_mvc(arm_rms_uv: &[f32], mvc_reference_uv: f32) -> Option<f32> {
    (mvc_reference_uv.is_finite() && mvc_reference_uv > 0.0)
        .then(|| 100.0 * effort_uv(arm_rms_uv) / mvc_reference_uv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_interpolates_and_ignores_nan() {
        assert_eq!(percentile(&[], 90.0), None);
        assert_eq!(percentile(&[f32::NAN], 90.0), None);
        assert_eq!(percentile(&[5.0, f32::NAN, 1.0], 50.0), Some(3.0));
        assert_eq!(effort_pct_mvc(&[10.0; 128], 40.0), Some(25.0));
        assert_eq!(effort_pct_mvc(&[10.0; 128], 0.0), None);
    }
}
