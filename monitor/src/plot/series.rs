//! Numeric helpers: decimation, robust ranges, distances.

/// Upper bound on the points drawn per curve.
pub(crate) const MAX_POINTS: usize = 2000;

/// Index and value of a bucket's extreme point.
type Extreme = Option<(usize, f64)>;

/// Min/max decimation of `y(i)` over times `t` to about `max_points` points.
///
/// Each bucket keeps its smallest and largest value (so spikes survive);
/// non-finite values break the curve, so the result is a list of segments.
pub(crate) fn decimate(t: &[f64], y: impl Fn(usize) -> f64, max_points: usize) -> Vec<Vec<(f64, f64)>> {
    let bucket = t.len().div_ceil((max_points / 2).max(1)).max(1);
    let mut segments = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let flush = |cur: &mut Vec<(f64, f64)>, lo: Extreme, hi: Extreme| {
        if let (Some(a), Some(b)) = (lo, hi) {
            let (first, second) = if a.0 <= b.0 { (a, b) } else { (b, a) };
            cur.push((t[first.0], first.1));
            if second.0 != first.0 {
                cur.push((t[second.0], second.1));
            }
        }
    };
    for start in (0..t.len()).step_by(bucket) {
        let (mut lo, mut hi): (Extreme, Extreme) = (None, None);
        for (i, ti) in t.iter().enumerate().take(start + bucket).skip(start) {
            let v = y(i);
            if !v.is_finite() || !ti.is_finite() {
                flush(&mut cur, lo.take(), hi.take());
                if !cur.is_empty() {
                    segments.push(std::mem::take(&mut cur));
                }
                continue;
            }
            if lo.is_none_or(|(_, l)| v < l) {
                lo = Some((i, v));
            }
            if hi.is_none_or(|(_, h)| v > h) {
                hi = Some((i, v));
            }
        }
        flush(&mut cur, lo, hi);
    }
    if !cur.is_empty() {
        segments.push(cur);
    }
    segments
}

/// Indices `0, s, 2s, ..., last` with about `max_points` entries in `0..=last`.
pub(crate) fn stride_indices(last: usize, max_points: usize) -> Vec<usize> {
    let step = (last + 1).div_ceil(max_points.max(1)).max(1);
    let mut v: Vec<usize> = (0..=last).step_by(step).collect();
    if v.last() != Some(&last) {
        v.push(last);
    }
    v
}

/// Smallest and largest finite value, or `None` if there is none.
pub(crate) fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values.into_iter().filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Range of the finite values, narrowed to the `q_lo`..`q_hi` percentiles (in
/// percent) when outliers would stretch it by more than 1.5x; the flag says
/// whether it was narrowed.
pub(crate) fn robust_range(values: &[f64], q_lo: f64, q_hi: f64) -> Option<(f64, f64, bool)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((q / 100.0 * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
    let (lo, hi) = (at(q_lo), at(q_hi));
    let (min, max) = (v[0], v[v.len() - 1]);
    if max - min <= 1.5 * (hi - lo) {
        return Some((min, max, false));
    }
    Some((lo, hi, true))
}

/// Widens `(lo, hi)` by 5 % on each side (and to a non-empty span).
pub(crate) fn padded((lo, hi): (f64, f64)) -> (f64, f64) {
    let span = hi - lo;
    let pad = if span > 1e-12 { 0.05 * span } else { 0.1 * lo.abs().max(1.0) };
    (lo - pad, hi + pad)
}

/// Euclidean distance of two points.
pub(crate) fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
