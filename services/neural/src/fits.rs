//! Local polynomial fits: a feature's value a0 and slope a1 at a frame, from a least-squares
//! polynomial over nearby frames; and the extrapolations the blind finish reads its end point
//! from.

use nalgebra::{DMatrix, DVector};

/// The local polynomial of one feature at the newest frame: value a0 and slope a1 there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFit {
    pub a0: f64,
    pub a1: f64,
}

/// Fits a polynomial of degree `order` to the samples (t, v) by least squares, in time
/// relative to the newest sample (the last one), and returns its value and slope there.
/// `None` with fewer samples than coefficients, times not increasing, or values that are not
/// finite.
pub fn local_fit(t: &[f64], v: &[f64], order: usize) -> Option<LocalFit> {
    local_fit_at(t, v, order, *t.last()?)
}

/// As [`local_fit`], but the value and slope at time `now`, which may be any time the
/// samples span (a centred fit, for the learner, who has the frames after `now` too). With
/// samples after `now`, the terms above the slope are fitted apart on either side: the
/// commands change at the frames, so the motion's value and slope are continuous at `now`
/// but its curvature is not.
pub fn local_fit_at(t: &[f64], v: &[f64], order: usize, now: f64) -> Option<LocalFit> {
    let m = t.len();
    if m != v.len() || m < order + 1 || order == 0 {
        return None;
    }
    if t.windows(2).any(|w| !(w[1] > w[0])) || v.iter().any(|x| !x.is_finite()) {
        return None;
    }
    // Scale time by the window's span so the columns are of one size.
    let span = t[m - 1] - t[0];
    let split = order >= 2 && t[m - 1] > now;
    let cols = if split {
        2 + 2 * (order - 1)
    } else {
        order + 1
    };
    let a = DMatrix::from_fn(m, cols, |r, c| {
        let x = (t[r] - now) / span;
        if !split || c < 2 {
            x.powi(c as i32)
        } else {
            let (p, right) = (2 + (c - 2) / 2, (c - 2) % 2 == 1);
            if (x > 0.0) == right {
                x.powi(p as i32)
            } else {
                0.0
            }
        }
    });
    let b = DVector::from_column_slice(v);
    let coef = a.svd(true, true).solve(&b, 1e-12).ok()?;
    Some(LocalFit {
        a0: coef[0],
        a1: coef[1] / span,
    })
}

/// The least-squares polynomial of degree `order` through the points (x, y), evaluated at
/// `at`; `None` with fewer points than coefficients or a degenerate spread of x.
pub fn extrapolate(x: &[f64], y: &[f64], order: usize, at: f64) -> Option<f64> {
    let m = x.len();
    if m != y.len() || m < order + 1 {
        return None;
    }
    let (lo, hi) = x
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let span = hi - lo;
    if !(span > 0.0) || x.iter().chain(y).any(|v| !v.is_finite()) {
        return None;
    }
    // In x relative to `at`, scaled by the spread, so the value there is the constant term.
    let a = DMatrix::from_fn(m, order + 1, |r, c| ((x[r] - at) / span).powi(c as i32));
    let b = DVector::from_column_slice(y);
    let coef = a.svd(true, true).solve(&b, 1e-12).ok()?;
    Some(coef[0])
}

/// Coefficients of [`extrapolate_to_origin`]'s model: 1, ξ'x, ξ'y, ξ'z and ξ'z².
pub const ORIGIN_TERMS: usize = 5;

/// Where a joint stands when the scale-free features (ξ'x, ξ'y, ξ'z) all reach zero, the
/// camera on the object's centre, from the views `x` with that joint's values `y`: the
/// weighted least-squares fit y ≈ c + b·ξ' + e·ξ'z², read at ξ' = 0 (the constant c).
///
/// Each ξ' is a camera-frame distance over √A, so ξ' is linear in where the camera stands
/// relative to the object; a joint is then as smooth a function of ξ' as of the camera's
/// place, near-affine over the last centimetres, with ξ'z² for the curvature of a long
/// approach. Unlike a path extrapolated in depth alone, the lateral terms also take out a
/// sideways miss the views still show.
///
/// The views must move sideways apart from depth, as an approach's views do once
/// exploration and the network's corrections have shaken it. Where ξ'x or ξ'y is affine in
/// ξ'z over all the views, c is not determined, and the solve (minimum-norm, on columns
/// scaled to their largest value) returns one of the fits; views on a line through the
/// object still read right. `None` with fewer views than coefficients, mismatched lengths,
/// or values or weights that are not finite.
pub fn extrapolate_to_origin(x: &[[f64; 3]], y: &[f64], weights: &[f64]) -> Option<f64> {
    let m = x.len();
    if m != y.len() || m != weights.len() || m < ORIGIN_TERMS {
        return None;
    }
    if x.iter()
        .flatten()
        .chain(y)
        .chain(weights)
        .any(|v| !v.is_finite())
    {
        return None;
    }
    let col = |r: usize, c: usize| match c {
        0 => 1.0,
        1..=3 => x[r][c - 1],
        _ => x[r][2] * x[r][2],
    };
    let scale: Vec<f64> = (0..ORIGIN_TERMS)
        .map(|c| (0..m).map(|r| col(r, c).abs()).fold(0.0, f64::max))
        .map(|s| if s > 0.0 { s } else { 1.0 })
        .collect();
    let w: Vec<f64> = weights.iter().map(|w| w.max(0.0).sqrt()).collect();
    let a = DMatrix::from_fn(m, ORIGIN_TERMS, |r, c| w[r] * col(r, c) / scale[c]);
    let b = DVector::from_fn(m, |r, _| w[r] * y[r]);
    let svd = a.svd(true, true);
    let rank_tol = 1e-9 * svd.singular_values.max();
    let coef = svd.solve(&b, rank_tol).ok()?;
    Some(coef[0] / scale[0])
}
