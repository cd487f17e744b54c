//! The study's descriptive statistics, as the paper reports them: mean ± sd, the least-squares
//! trend of task time over days (Fig. 5), and Spearman's rank correlation with its two-sided
//! p-value from Student's t with n − 2 degrees of freedom (statrs), as `scipy.stats.spearmanr`
//! computes it. Checked against scipy values in `tests/fixtures/review/`.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};
use statrs::statistics::Statistics;

/// Mean, sample standard deviation (n − 1) and count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanSd {
    pub mean: f64,
    /// `None` for a single value (the sample sd is undefined).
    pub sd: Option<f64>,
    pub n: usize,
}

impl MeanSd {
    /// `None` for no values.
    pub fn of(values: &[f64]) -> Option<MeanSd> {
        if values.is_empty() {
            return None;
        }
        let n = values.len();
        Some(MeanSd {
            mean: values.mean(),
            sd: (n >= 2).then(|| values.std_dev()),
            n,
        })
    }
}

/// A least-squares line `y = intercept + slope · x`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Trend {
    pub slope: f64,
    pub intercept: f64,
    pub n: usize,
}

/// The least-squares line through the points; `None` with fewer than two distinct x.
pub fn least_squares(x: &[f64], y: &[f64]) -> Option<Trend> {
    let n = x.len().min(y.len());
    if n < 2 {
        return None;
    }
    let (x, y) = (&x[..n], &y[..n]);
    let (mx, my) = (x.mean(), y.mean());
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let slope = sxy / sxx;
    Some(Trend {
        slope,
        intercept: my - slope * mx,
        n,
    })
}

/// Spearman's ρ with its two-sided p-value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Correlation {
    pub rho: f64,
    /// `None` with fewer than three pairs (no degrees of freedom left).
    pub p: Option<f64>,
    pub n: usize,
}

/// Ranks 1..n, ties sharing the mean of their ranks (as scipy's `rankdata(method="average")`).
pub fn average_ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut ranks = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let r = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            ranks[k] = r;
        }
        i = j + 1;
    }
    ranks
}

fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    let (mx, my) = (x.mean(), y.mean());
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    (sxx > 0.0 && syy > 0.0).then(|| (sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

/// Spearman's rank correlation of paired values; `None` with fewer than two pairs, non-finite
/// values, or a constant variable (ρ undefined, scipy returns NaN).
pub fn spearman(x: &[f64], y: &[f64]) -> Option<Correlation> {
    let n = x.len();
    if n != y.len() || n < 2 || x.iter().chain(y).any(|v| !v.is_finite()) {
        return None;
    }
    let rho = pearson(&average_ranks(x), &average_ranks(y))?;
    let p = (n >= 3).then(|| {
        let df = (n - 2) as f64;
        if rho.abs() >= 1.0 {
            return 0.0;
        }
        let t = rho * (df / ((1.0 - rho) * (1.0 + rho))).sqrt();
        // df ≥ 1 and unit scale are always valid parameters
        StudentsT::new(0.0, 1.0, df).map_or(f64::NAN, |d| 2.0 * d.sf(t.abs()))
    });
    Some(Correlation { rho, p, n })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize)]
    struct Case {
        x: Vec<f64>,
        y: Vec<f64>,
        rho: f64,
        p: f64,
        slope: f64,
        intercept: f64,
        mean_y: f64,
        sd_y: f64,
    }

    /// Values from scipy 1.17 / numpy (tests/fixtures/review/make_stats.py).
    #[test]
    fn matches_scipy_spearmanr_linregress_and_numpy_std() {
        let cases: Vec<Case> =
            serde_json::from_str(include_str!("../../tests/fixtures/review/stats.json")).unwrap();
        assert!(cases.len() >= 5);
        for (i, c) in cases.iter().enumerate() {
            let s = spearman(&c.x, &c.y).unwrap();
            assert!(
                (s.rho - c.rho).abs() < 1e-12,
                "case {i}: rho {} vs {}",
                s.rho,
                c.rho
            );
            let p = s.p.unwrap();
            assert!(
                (p - c.p).abs() < 1e-9 * c.p.max(1e-3),
                "case {i}: p {p} vs {}",
                c.p
            );
            let t = least_squares(&c.x, &c.y).unwrap();
            assert!(
                (t.slope - c.slope).abs() < 1e-9 * c.slope.abs().max(1.0),
                "case {i}"
            );
            assert!((t.intercept - c.intercept).abs() < 1e-9 * c.intercept.abs().max(1.0));
            let m = MeanSd::of(&c.y).unwrap();
            assert!((m.mean - c.mean_y).abs() < 1e-9 * c.mean_y.abs().max(1.0));
            assert!((m.sd.unwrap() - c.sd_y).abs() < 1e-9 * c.sd_y.max(1.0));
        }
    }

    #[test]
    fn degenerate_inputs_give_none_not_nan() {
        assert!(spearman(&[1.0], &[2.0]).is_none());
        assert!(spearman(&[1.0, 2.0, 3.0], &[5.0, 5.0, 5.0]).is_none());
        assert!(spearman(&[1.0, f64::NAN, 3.0], &[1.0, 2.0, 3.0]).is_none());
        assert_eq!(spearman(&[1.0, 2.0], &[3.0, 4.0]).unwrap().p, None);
        let perfect = spearman(&[1.0, 2.0, 3.0, 4.0], &[10.0, 9.0, 8.0, 1.0]).unwrap();
        assert_eq!((perfect.rho, perfect.p), (-1.0, Some(0.0)));
        assert!(least_squares(&[2.0, 2.0], &[1.0, 3.0]).is_none());
        assert!(MeanSd::of(&[]).is_none());
        assert_eq!(MeanSd::of(&[4.0]).unwrap().sd, None);
        assert_eq!(
            average_ranks(&[3.0, 1.0, 3.0, 2.0]),
            vec![3.5, 1.0, 3.5, 2.0]
        );
    }
}
