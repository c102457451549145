//! Setup II's network layout (landing by time-to-contact, the paper's section 3.2): what the
//! network is asked and learns, built from the scale-free features ([`crate::features`]), the
//! local fits ([`crate::fits`]) and the time-to-contact constraint ([`crate::constraint`]).

use gannet_schema::{Observation, Xi};
use serde::{Deserialize, Serialize};

use crate::constraint::{constraints, constraints_at};
use crate::features::scale_free;
use crate::fits::local_fit;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fits::{extrapolate, extrapolate_to_origin, local_fit_at};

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
