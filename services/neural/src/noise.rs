//! How clean the camera is, read from one goal's frames: the signal-to-noise ratio of a
//! feature, as the ratio q/R that makes a Kalman filter of the plant's own motion model
//! likeliest (maximum likelihood over a grid).
//!
//! The model: the command is an acceleration held over each tick, so a feature moves as value
//! and slope driven by an acceleration that is constant within a tick and new at every frame
//! (taken as white, variance q), and it is seen with noise of variance R·wᵢ at frame i (wᵢ
//! the caller's relative weights). Frames that follow a smooth path closely give a large
//! q/R; frames scattered about it give a small one. The learner uses it to decide how much to
//! smooth its samples (see gannet-learner's `LandLearner`): it needs no noise setting.
//!
//! (The same filter with a Rauch–Tung–Striebel pass would give smoothed values and slopes.
//! As the learner's reading of what a tick achieved it did worse than the centred fits, at
//! every noise level: see the Setup II notes in the README.)

use nalgebra::{Matrix2, Vector2};

/// The grid of log10 q·tick⁴/R searched: from −4 (nearly one parabola through the whole
/// goal) to 8 (the frames followed exactly), in quarter decades.
const LOG_RATIO: (f64, f64, f64) = (-4.0, 8.0, 0.25);

/// log10 of the likeliest q·tick⁴/R for samples `v` at times `t` (increasing), seen with
/// noise of relative variance `w` (positive; R is per unit of the mean weight): how much one
/// tick's change of acceleration moves the feature, against the noise, both as variances.
/// Frames that follow the model exactly read 5 or more (the likelihood stops growing once
/// the noise is negligible); each tenfold of noise takes 2 off. `None`
/// with fewer than 4 samples, times not increasing, or values or weights that are not
/// finite and positive.
pub fn signal_to_noise(t: &[f64], v: &[f64], w: &[f64]) -> Option<f64> {
    let m = t.len();
    if m < 4 || v.len() != m || w.len() != m {
        return None;
    }
    if t.windows(2).any(|p| !(p[1] > p[0]))
        || v.iter().any(|x| !x.is_finite())
        || w.iter().any(|x| !(x.is_finite() && *x > 0.0))
    {
        return None;
    }
    let tick = (t[m - 1] - t[0]) / (m - 1) as f64;
    let scale = w.iter().sum::<f64>() / m as f64 / tick.powi(4);
    let (lo, hi, step) = LOG_RATIO;
    let steps = ((hi - lo) / step).round() as usize;
    let mut best: Option<(f64, f64)> = None;
    for k in 0..=steps {
        let g = lo + step * k as f64;
        let Some(ll) = log_likelihood(t, v, w, scale * 10f64.powf(g)) else {
            continue;
        };
        if best.is_none_or(|(b, _)| ll > b) {
            best = Some((ll, g));
        }
    }
    best.map(|(_, g)| g)
}

/// The log-likelihood of the frames under the filter at process variance `q` (R = 1, then
/// concentrated out), over the innovations after the first two frames (which only set value
/// and slope).
fn log_likelihood(t: &[f64], v: &[f64], w: &[f64], q: f64) -> Option<f64> {
    // A diffuse start: the first frame's value, any slope.
    let spread = v.iter().fold(0.0f64, |a, x| a.max((x - v[0]).abs())) + w[0].sqrt();
    let big = 1e6 * spread * spread;
    let mut x = Vector2::new(v[0], 0.0);
    let mut p = Matrix2::new(big, 0.0, 0.0, big / (t[1] - t[0]).powi(2));
    let (mut sum_e2, mut sum_ln_s, mut count) = (0.0, 0.0, 0usize);
    for i in 0..t.len() {
        if i > 0 {
            let dt = t[i] - t[i - 1];
            let f = Matrix2::new(1.0, dt, 0.0, 1.0);
            let g = Vector2::new(dt * dt / 2.0, dt);
            x = f * x;
            p = f * p * f.transpose() + g * g.transpose() * q;
        }
        // Update with the frame (H = [1, 0]).
        let s = p[(0, 0)] + w[i];
        let e = v[i] - x[0];
        if i >= 2 {
            sum_e2 += e * e / s;
            sum_ln_s += s.ln();
            count += 1;
        }
        let k = Vector2::new(p[(0, 0)], p[(1, 0)]) / s;
        x += k * e;
        p -= k * Vector2::new(p[(0, 0)], p[(0, 1)]).transpose();
    }
    let n = count as f64;
    let ll = -0.5 * n * (sum_e2 / n).ln() - 0.5 * sum_ln_s;
    ll.is_finite().then_some(ll)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A feature driven by a new random acceleration every tick, as the plant moves, seen at
    /// its 50 frames with uniform noise of half-width `noise`: times and values.
    fn driven(seed: u64, noise: f64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let dt = 0.04;
        let (mut p, mut v) = (0.3, -0.2);
        let (mut t, mut seen) = (vec![], vec![]);
        for k in 0..50 {
            t.push(dt * f64::from(k));
            seen.push(p + noise * rng.random_range(-1.0..=1.0));
            let a = rng.random_range(-1.0..=1.0);
            p += v * dt + a * dt * dt / 2.0;
            v += a * dt;
        }
        (t, seen)
    }

    #[test]
    fn the_ratio_read_is_the_motions_against_the_noises() {
        let snr = |noise: f64, w: f64| {
            let (t, v) = driven(3, noise);
            signal_to_noise(&t, &v, &vec![w; t.len()]).unwrap()
        };
        // The truth: accelerations of variance 1/3 over ticks of 0.04 s, against uniform
        // noise of variance noise²/3.
        let truth = |noise: f64| (0.04f64.powi(4) / (noise * noise)).log10();
        for noise in [1e-4, 1e-3, 2e-3] {
            let g = snr(noise, 1.0);
            assert!(
                (g - truth(noise)).abs() <= 0.5,
                "{noise}: {g} against {}",
                truth(noise)
            );
        }
        // Exact frames read as cleaner than any of those.
        assert!(snr(0.0, 1.0) > truth(1e-4) + 1.0, "{}", snr(0.0, 1.0));
        // Weights are relative: the same noise declared 100 times larger reads the same.
        assert!((snr(2e-3, 100.0) - snr(2e-3, 1.0)).abs() <= 0.25);
    }

    #[test]
    fn too_few_or_bad_samples_give_none() {
        let t = [0.0, 1.0, 2.0, 3.0];
        assert_eq!(signal_to_noise(&t[..3], &[0.0; 3], &[1.0; 3]), None);
        assert_eq!(
            signal_to_noise(&[0.0, 1.0, 1.0, 2.0], &[0.0; 4], &[1.0; 4]),
            None
        );
        assert_eq!(
            signal_to_noise(&t, &[0.0, f64::NAN, 1.0, 2.0], &[1.0; 4]),
            None
        );
        assert_eq!(signal_to_noise(&t, &[0.0; 4], &[1.0, 0.0, 1.0, 1.0]), None);
        assert_eq!(signal_to_noise(&t, &[0.0; 3], &[1.0; 4]), None);
    }
}
