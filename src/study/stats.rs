//! The statistics a study reports over its drops: the mean and the percentiles, with
//! linear interpolation between the closest ranks (NumPy's default `percentile`).

/// The `q`-th percentile (0 to 100) of `values`, interpolated linearly between the two
/// closest ranks of the sorted values; `None` for no values.
pub fn percentile(values: &[f64], q: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let h = (sorted.len() - 1) as f64 * q.clamp(0.0, 100.0) / 100.0;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// The mean of `values`; `None` for no values.
pub fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// The mean and the 5th and 95th percentiles of some values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    /// The mean.
    pub mean: f64,
    /// The 5th percentile.
    pub p5: f64,
    /// The 95th percentile.
    pub p95: f64,
}

impl Band {
    /// The band of `values`; `None` for no values.
    pub fn of(values: &[f64]) -> Option<Band> {
        Some(Band {
            mean: mean(values)?,
            p5: percentile(values, 5.0)?,
            p95: percentile(values, 95.0)?,
        })
    }
}
