//! Setup II's representation (landing by time-to-contact, the paper's section 3.2), the parts
//! that do not depend on the network: the scale-free features of equation 9, the local
//! polynomial fit that gives a0[i] and a1[i] per feature, and the time-dependent constraint
//! of equation 18, a0[i]/a1[i] = −(τd − t[i])/n, in a form that stays finite ([`constraints`]).
//! (The paper's control loop, step 4, prints r = a0/a1 − (τd − t)/n; with equation 18 and
//! time running forward to τd the sign is +, which the tests below check on the trajectory
//! that lands.)
//!
//! Why these features: the camera sees ξx = f·dx/dz, ξy = f·dy/dz and ξA = f²A/dz², with the
//! object's area A and the focal length f unknown. ξ'x = ξx/√ξA = dx/√A, ξ'y = ξy/√ξA = dy/√A
//! and ξ'z = 1/√ξA = dz/(f√A) are the distance components, each scaled by a constant. A
//! polynomial fit of a feature over time has coefficients v_j = c·a_j of the distance's, so
//! the ratio a0/a1 (the time it would take to close the distance at the present rate, with a
//! minus sign) is the same from the features as from the true distance: depth is not needed,
//! and neither is the object's size.
//!
//! Why n = 2 (the paper's practical case): a trajectory that meets r = 0 at every moment is
//! d(t) = d0·((τd − t)/τd)^n. With n = 2 it is constant deceleration: the controller commands
//! accelerations held over a tick, so a piecewise-constant command can follow it exactly, and
//! speed falls linearly to zero at τd. With n = 1 the speed would be constant and still
//! non-zero at τd (a crash). With n = 3 the acceleration must change within each tick, and
//! the approach ends so slowly that noise in a0/a1 dominates the last ticks.

use gannet_schema::{Observation, Xi};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Setup II's network layout, shared by the learner and the controller: the learner fits
/// N(r[i−1], r[i], θ[i−1], θ̇[i−1], θ̈[i−1]) → θ̈d[i] from what happened over a tick, the
/// controller asks N(r[i], 0, θ[i], θ̇[i], θ̈[i]) for the command that brings r to zero. θ
/// enters as the context joints, θ̇ and θ̈ as the hand joints'.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Land {
    /// Joints the network drives (their accelerations are its outputs).
    pub hand: Vec<usize>,
    /// Joints it sees as context.
    pub context: Vec<usize>,
    /// The trajectory's order: d ∝ (τd − t)^n.
    pub n: u32,
    /// Frames in one local fit, and the fit's degree.
    pub window: usize,
    pub order: usize,
}

impl Land {
    pub fn inputs(&self) -> usize {
        7 + self.context.len() + 2 * self.hand.len()
    }
    pub fn outputs(&self) -> usize {
        self.hand.len()
    }

    /// The constraint at the newest of `frames` (see [`constraints`]), over the last
    /// `window` of them.
    pub fn constraint(&self, frames: &[(f64, Xi)], tau_d: f64) -> Option<[f64; 3]> {
        let from = frames.len().checked_sub(self.window)?;
        constraints(&frames[from..], self.order, tau_d, self.n)
    }

    /// The constraint at frame `at` of `frames` from a fit centred on it, over up to `half`
    /// frames either side (see [`constraints_at`]): what the learner, who has the frames
    /// after `at`, reads of it.
    pub fn centred_constraint(
        &self,
        frames: &[(f64, Xi)],
        tau_d: f64,
        at: usize,
        half: usize,
    ) -> Option<[f64; 3]> {
        let (from, to) = (at.saturating_sub(half), (at + half + 1).min(frames.len()));
        constraints_at(frames.get(from..to)?, self.order, tau_d, self.n, at - from)
    }

    /// The time until contact at the present rate, from the depth feature's fit over the
    /// last `window` of `frames`: −a0_z/a1_z (positive while closing in).
    pub fn time_to_contact(&self, frames: &[(f64, Xi)]) -> Option<f64> {
        let from = frames.len().checked_sub(self.window)?;
        let (t, z): (Vec<f64>, Vec<f64>) = frames[from..]
            .iter()
            .map(|(t, xi)| scale_free(xi).map(|f| (*t, f[2])))
            .collect::<Option<Vec<_>>>()?
            .into_iter()
            .unzip();
        let fit = local_fit(&t, &z, self.order)?;
        let tc = -fit.a0 / fit.a1;
        (tc > 0.0 && tc.is_finite()).then_some(tc)
    }

    /// Network input: the constraint now, the constraint wanted next, and the state seen in
    /// `o`.
    pub fn input(
        &self,
        r_now: &[f64; 3],
        r_next: &[f64; 3],
        t_left: f64,
        o: &Observation,
    ) -> Vec<f64> {
        let at = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(0.0);
        let mut v = Vec::with_capacity(self.inputs());
        v.extend(r_now);
        v.extend(r_next);
        v.push(t_left);
        v.extend(self.context.iter().map(|&i| at(&o.joints_rad, i)));
        v.extend(self.hand.iter().map(|&i| at(&o.velocities_rad_s, i)));
        v.extend(self.hand.iter().map(|&i| at(&o.accelerations_rad_s2, i)));
        v
    }

    /// Network target: the hand joints' accelerations over the tick that ended at `o` (with
    /// the plant's tracking, the command that was held).
    pub fn target(&self, o: &Observation) -> Vec<f64> {
        self.hand
            .iter()
            .map(|&i| o.accelerations_rad_s2.get(i).copied().unwrap_or(0.0))
            .collect()
    }
}

/// The object as the landing loop sees it in `o`: its centroid and area while it is whole in
/// view; once the image border cuts it, the disc through its visible edge (vision's
/// [`Observation::edge`]); `None` when neither shows (not seen, or the image all covered).
///
/// The edge circle keeps the approach in sight much longer: a disc that sits off-centre
/// touches the border from about 2.8 radii away (at the 0.3 half-image offset the goals may
/// have), but some of its edge stays in the image down to about 1.1 radii.
pub fn landing_view(o: &Observation) -> Option<Xi> {
    match (o.visible, o.touches_border) {
        (true, false) => Some(o.xi),
        (true, true) => o.edge,
        (false, _) => None,
    }
}

/// How clean the camera is over `frames` (time, ξ), as the depth feature's signal-to-noise
/// ratio ([`crate::noise::signal_to_noise`]), its noise taken in proportion to the feature
/// (the area's noise is relative). `None` with fewer than 4 frames or one without the object.
pub fn depth_signal_to_noise(frames: &[(f64, Xi)]) -> Option<f64> {
    let (t, z): (Vec<f64>, Vec<f64>) = frames
        .iter()
        .map(|(t, xi)| scale_free(xi).map(|f| (*t, f[2])))
        .collect::<Option<Vec<_>>>()?
        .into_iter()
        .unzip();
    let w: Vec<f64> = z.iter().map(|z| z * z).collect();
    crate::noise::signal_to_noise(&t, &z, &w)
}

/// The scale-free features (ξ'x, ξ'y, ξ'z) of equation 9, or `None` when nothing is seen (an
/// area that is not positive and finite).
pub fn scale_free(xi: &Xi) -> Option<[f64; 3]> {
    if !(xi.area_px > 0.0) || !xi.area_px.is_finite() {
        return None;
    }
    let s = xi.area_px.sqrt();
    Some([xi.x_px / s, xi.y_px / s, 1.0 / s])
}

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

/// The constraint for each of (x, y, z) at the newest of `frames` (time, ξ), from a fit of
/// degree `order` over them, in the form the network sees:
///
/// r_c = (a0_c + a1_c·(τd − t)/n) / a0_z.
///
/// It is zero exactly where the paper's a0_c/a1_c = −(τd − t)/n holds (equation 18), but it
/// stays finite where a component stands still (a1 = 0, as at the start of every approach,
/// from rest), which a0/a1 does not. Dividing by a0_z = ξ'z keeps it free of the object's
/// size: every ξ' is a distance over √A, so their ratios are not. `None` if the features
/// cannot be fitted (too few frames, the object not seen).
pub fn constraints(frames: &[(f64, Xi)], order: usize, tau_d: f64, n: u32) -> Option<[f64; 3]> {
    constraints_at(frames, order, tau_d, n, frames.len().checked_sub(1)?)
}

/// As [`constraints`], but at frame `at` of `frames`, from a fit over all of them (those
/// after `at` included).
pub fn constraints_at(
    frames: &[(f64, Xi)],
    order: usize,
    tau_d: f64,
    n: u32,
    at: usize,
) -> Option<[f64; 3]> {
    let (fits, now) = fits_at(frames, order, at)?;
    let (ahead, z) = ((tau_d - now) / f64::from(n), fits[2].a0);
    Some(fits.map(|f| (f.a0 + f.a1 * ahead) / z))
}

/// The features' fits at frame `at` of `frames`, and that frame's time; `None` if a feature
/// cannot be fitted or the depth feature is not positive there.
fn fits_at(frames: &[(f64, Xi)], order: usize, at: usize) -> Option<([LocalFit; 3], f64)> {
    let t: Vec<f64> = frames.iter().map(|(t, _)| *t).collect();
    let feats: Vec<[f64; 3]> = frames
        .iter()
        .map(|(_, xi)| scale_free(xi))
        .collect::<Option<_>>()?;
    let now = *t.get(at)?;
    let mut fits = [LocalFit { a0: 0.0, a1: 0.0 }; 3];
    for (c, fit) in fits.iter_mut().enumerate() {
        let v: Vec<f64> = feats.iter().map(|f| f[c]).collect();
        *fit = local_fit_at(&t, &v, order, now)?;
    }
    (fits[2].a0 > 0.0).then_some((fits, now))
}

/// When a landing run also learns within its goals: on every `every`-th frame (after the
/// first) of each of its first `goals` goals, the learner retrains on what it has, the goal's
/// frames so far included, and the controller flies the rest of the goal on those weights.
/// The learner and the controller must be given the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Within {
    pub every: u32,
    pub goals: u32,
}

impl Within {
    /// Whether goal `goal` is learned within.
    pub fn applies(&self, goal: u32) -> bool {
        self.every > 0 && goal < self.goals
    }

    /// Whether frame `frame` of goal `goal` is one to retrain on.
    pub fn at(&self, goal: u32, frame: u32) -> bool {
        self.applies(goal) && frame > 0 && frame % self.every == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_recovers_value_and_slope_of_exact_polynomials() {
        // Quadratic and cubic trajectories, fitted at their own degree, any time origin.
        for (order, coef) in [(2, vec![3.0, -2.0, 0.5]), (3, vec![0.2, 0.7, -0.3, 0.05])] {
            let now = 1.7;
            let t: Vec<f64> = (0..9).map(|k| now - 0.04 * f64::from(8 - k)).collect();
            let p = |x: f64| -> f64 {
                coef.iter()
                    .enumerate()
                    .map(|(j, c)| c * (x - now).powi(j as i32))
                    .sum()
            };
            let v: Vec<f64> = t.iter().map(|&x| p(x)).collect();
            let f = local_fit(&t, &v, order).unwrap();
            assert!((f.a0 - coef[0]).abs() < 1e-9, "{f:?}");
            assert!((f.a1 - coef[1]).abs() < 1e-7, "{f:?}");
        }
        // Too few samples, or time not increasing: no fit.
        assert_eq!(local_fit(&[0.0, 1.0], &[1.0, 2.0], 2), None);
        assert_eq!(local_fit(&[0.0, 0.0, 1.0], &[1.0, 2.0, 3.0], 2), None);
    }

    #[test]
    fn a_centred_fit_recovers_value_and_slope_where_the_curvature_changes() {
        // Value and slope continuous at `now`, the acceleration one on the left and another
        // on the right (a new command from that frame on), four frames either side.
        let now = 0.8;
        let p = |x: f64| {
            let d = x - now;
            1.5 - 0.7 * d + if d < 0.0 { 2.0 } else { -5.0 } * d * d
        };
        for (left, right) in [(4, 4), (2, 5)] {
            let t: Vec<f64> = (-left..=right).map(|k| now + 0.04 * f64::from(k)).collect();
            let v: Vec<f64> = t.iter().map(|&x| p(x)).collect();
            let f = local_fit_at(&t, &v, 2, now).unwrap();
            assert!((f.a0 - 1.5).abs() < 1e-9, "{left}+{right}: {f:?}");
            assert!((f.a1 + 0.7).abs() < 1e-7, "{left}+{right}: {f:?}");
        }
    }

    #[test]
    fn the_origin_read_takes_out_a_sideways_miss_the_depth_path_keeps() {
        // A joint affine in where the camera stands, plus curvature in depth; views along
        // an approach that still drifts sideways (ξ'x, ξ'y not yet proportional to ξ'z), on
        // a curve the fit's terms can tell apart from depth.
        let q = |[x, y, z]: [f64; 3]| 0.3 + 0.8 * x - 0.5 * y + 2.0 * z - 9.0 * z * z;
        let views: Vec<[f64; 3]> = (0..12)
            .map(|k| {
                let s = 1.0 - 0.06 * f64::from(k);
                [0.02 + 0.04 * s * s * s, -0.01 + 0.03 * s, 0.05 * s * s]
            })
            .collect();
        let y: Vec<f64> = views.iter().map(|&v| q(v)).collect();
        let w: Vec<f64> = (0..12).map(|k| 0.8_f64.powi(11 - k)).collect();
        let c = extrapolate_to_origin(&views, &y, &w).unwrap();
        assert!((c - 0.3).abs() < 1e-9, "{c}");
        // The path in depth alone ends where the drift leaves it, beside the object.
        let z: Vec<f64> = views.iter().map(|v| v[2]).collect();
        let along = extrapolate(&z, &y, 2, 0.0).unwrap();
        assert!((along - 0.3).abs() > 1e-3, "{along}");
        // Views on a line through the object say nothing sideways; the read is still exact.
        let line: Vec<[f64; 3]> = (0..8)
            .map(|k| [0.1, -0.2, 0.04].map(|v| v * f64::from(k + 1) / 8.0))
            .collect();
        let y: Vec<f64> = line.iter().map(|&v| q(v)).collect();
        let c = extrapolate_to_origin(&line, &y, &[1.0; 8]).unwrap();
        assert!((c - 0.3).abs() < 1e-9, "{c}");
        // Too few views, or a weight that is not finite: no read.
        assert_eq!(extrapolate_to_origin(&line[..4], &y[..4], &[1.0; 4]), None);
        let mut w = vec![1.0; 8];
        w[3] = f64::NAN;
        assert_eq!(extrapolate_to_origin(&line, &y, &w), None);
    }

    #[test]
    fn extrapolation_reads_the_fitted_polynomial_outside_the_data() {
        let x: Vec<f64> = (0..10).map(|k| 1.0 + 0.1 * f64::from(k)).collect();
        let y: Vec<f64> = x.iter().map(|x| 2.0 - x + 0.5 * x * x).collect();
        assert!((extrapolate(&x, &y, 2, 0.0).unwrap() - 2.0).abs() < 1e-9);
        assert!((extrapolate(&x, &y, 2, -1.0).unwrap() - 3.5).abs() < 1e-8);
        // Fewer points than coefficients, or all at one x: nothing to read.
        assert_eq!(extrapolate(&x[..2], &y[..2], 2, 0.0), None);
        assert_eq!(extrapolate(&[1.0; 4], &[2.0; 4], 1, 0.0), None);
    }

    #[test]
    fn the_features_cancel_the_objects_size() {
        // Two objects, one twice the size and twice as far: the same ξ', hence the same r.
        let seen = |dx: f64, dz: f64, area_m2: f64| Xi {
            x_px: 500.0 * dx / dz,
            y_px: 0.0,
            area_px: 500.0 * 500.0 * area_m2 / (dz * dz),
        };
        let small: Vec<(f64, Xi)> = (0..6)
            .map(|k| {
                let t = 0.1 * f64::from(k);
                (t, seen(0.05 - 0.01 * t, 0.4 - 0.1 * t, 1e-3))
            })
            .collect();
        let big: Vec<(f64, Xi)> = small
            .iter()
            .map(|(t, _)| {
                (
                    *t,
                    seen(2.0 * (0.05 - 0.01 * t), 2.0 * (0.4 - 0.1 * t), 4e-3),
                )
            })
            .collect();
        let a = constraints(&small, 2, 3.0, 2).unwrap();
        let b = constraints(&big, 2, 3.0, 2).unwrap();
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() < 1e-9, "{a:?} {b:?}");
        }
        assert_eq!(a[1], 0.0, "ξy is zero and still: nothing to close");
    }

    #[test]
    fn on_the_landing_trajectory_the_constraint_is_zero() {
        // d(t) = d0 ((τd − t)/τd)², seen through the camera: r = 0 at every frame.
        let (tau, n) = (2.0, 2);
        let d = |t: f64, d0: f64| d0 * ((tau - t) / tau).powi(2);
        let frames: Vec<(f64, Xi)> = (0..40)
            .map(|k| {
                let t = 0.04 * f64::from(k);
                let (dx, dz) = (d(t, 0.03), d(t, 0.3));
                (
                    t,
                    Xi {
                        x_px: 400.0 * dx / dz,
                        y_px: 0.0,
                        area_px: 400.0 * 400.0 * 2e-3 / (dz * dz),
                    },
                )
            })
            .collect();
        for end in 6..frames.len() {
            let r = constraints(&frames[end - 6..end], 2, tau, n).unwrap();
            assert!(r[0].abs() < 1e-6, "x at frame {end}: {r:?}");
            assert!(r[2].abs() < 1e-6, "z at frame {end}: {r:?}");
        }
        // From rest (a1 = 0) the constraint is finite: what is left to close over ξ'z, which
        // for x is the centroid itself (f·dx/dz = ξx, pixels) and for z is 1.
        let still = vec![frames[0]; 6]
            .into_iter()
            .enumerate()
            .map(|(k, (_, xi))| (0.04 * k as f64, xi))
            .collect::<Vec<_>>();
        let r = constraints(&still, 2, tau, n).unwrap();
        assert!(
            (r[2] - 1.0).abs() < 1e-9 && (r[0] - frames[0].1.x_px).abs() < 1e-9,
            "{r:?}"
        );
        {}
    }

    #[test]
    fn keeping_the_constraint_at_every_tick_stops_at_tau_d() {
        // A double integrator commanded, once per tick, with the acceleration that makes the
        // next tick meet r = 0 (n = 2): it arrives at τd at rest.
        let (tau_d, tick, n) = (2.0, 0.02, 2.0);
        let (mut d, mut v, mut t) = (0.3_f64, 0.0_f64, 0.0_f64);
        let mut peak = 0.0_f64;
        while t < tau_d - tick / 2.0 {
            let s = (tau_d - t - tick) / n;
            // Next tick on the constraint, d' = −s·v':  d + vT + uT²/2 = −s (v + uT)  →  u.
            let u = -(d + v * tick + s * v) / (tick * tick / 2.0 + s * tick);
            d += v * tick + u * tick * tick / 2.0;
            v += u * tick;
            t += tick;
            peak = peak.max(v.abs());
        }
        assert!(d.abs() < 1e-9, "distance at τd: {d}");
        assert!(
            v.abs() < 0.05 * peak,
            "speed at τd {v} against a peak of {peak}"
        );
    }
}
