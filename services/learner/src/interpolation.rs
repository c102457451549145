//! Learning by interpolation, the paper's central idea: every pair of usable frames j < k of
//! one goal is a sample of how the arm moves, (ξ[j], ξ[k], θ[j]) → θ[k] − θ[j], whatever
//! the goal asked — the rotation that took the view from ξ[j] to ξ[k] is exactly what the
//! controller should have commanded had it wanted ξ[k].

use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;

use gannet_neural::{Bins, Reach, Sample};
use gannet_schema::Observation;

/// The frames a goal's samples are made of: those that see the object whole.
pub fn usable(frames: &[Observation]) -> Vec<&Observation> {
    frames
        .iter()
        .filter(|o| o.visible && !o.touches_border)
        .collect()
}

/// Which pairs (j, k), j < k, of `n` usable frames become samples: at most `per_goal`, a
/// seeded random choice, and always every pair that ends on the last frame (the nearest to
/// where the goal was headed).
pub fn pairs(n: usize, per_goal: usize, rng: &mut ChaCha8Rng) -> Vec<(usize, usize)> {
    let all: Vec<(usize, usize)> = (0..n)
        .flat_map(|j| (j + 1..n).map(move |k| (j, k)))
        .collect();
    let mut chosen: Vec<(usize, usize)> = if all.len() > per_goal {
        let mut idx = sample(rng, all.len(), per_goal).into_vec();
        idx.sort_unstable();
        idx.into_iter().map(|i| all[i]).collect()
    } else {
        all
    };
    if let Some(last) = n.checked_sub(1) {
        chosen.retain(|&(_, k)| k != last);
        chosen.extend((0..last).map(|j| (j, last)));
    }
    chosen
}

/// The sample of the pair (a, b) of goal `goal`, with its bin key: the start view and
/// context, and with `end_bins` the cell of the end view too.
pub fn sample_of(
    reach: &Reach,
    end_bins: Option<&Bins>,
    goal: u32,
    a: &Observation,
    b: &Observation,
) -> (Vec<f64>, Sample) {
    let input = reach.input(&a.xi, &b.xi, &a.joints_rad);
    let output = reach.delta(&a.joints_rad, &b.joints_rad);
    let mut key = reach.bin_key(&a.xi, &a.joints_rad);
    if let Some(ends) = end_bins {
        key.push(ends.cell(&[b.xi.x_px, b.xi.y_px, b.xi.area_px]) as f64);
    }
    (
        key,
        Sample {
            input,
            output,
            goal,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn every_pair_ending_on_the_last_frame_is_kept() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let p = pairs(10, 12, &mut rng);
        for j in 0..9 {
            assert!(p.contains(&(j, 9)), "({j}, 9)");
        }
        assert!(p.iter().all(|&(j, k)| j < k && k < 10));
        // Few enough frames: every pair.
        assert_eq!(pairs(4, 600, &mut rng).len(), 6);
        assert!(pairs(0, 600, &mut rng).is_empty());
    }
}
