//! The time-dependent constraint of equation 18, a0[i]/a1[i] = −(τd − t[i])/n, in a form
//! that stays finite ([`constraints`]), from local polynomial fits of the scale-free features.
//! (The paper's control loop, step 4, prints r = a0/a1 − (τd − t)/n; with equation 18 and
//! time running forward to τd the sign is +, which the tests in `land.rs` check on the
//! trajectory that lands.)
//!
//! Why n = 2 (the paper's practical case): a trajectory that meets r = 0 at every moment is
//! d(t) = d0·((τd − t)/τd)^n. With n = 2 it is constant deceleration: the controller commands
//! accelerations held over a tick, so a piecewise-constant command can follow it exactly, and
//! speed falls linearly to zero at τd. With n = 1 the speed would be constant and still
//! non-zero at τd (a crash). With n = 3 the acceleration must change within each tick, and
//! the approach ends so slowly that noise in a0/a1 dominates the last ticks.

use gannet_schema::Xi;

use crate::features::scale_free;
use crate::fits::{local_fit_at, LocalFit};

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
