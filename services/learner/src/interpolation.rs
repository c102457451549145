//! Learning by interpolation, the paper's central idea: every pair of usable frames j < k of
//! one goal is a sample of how the arm moves, (ξ[j], ξ[k], θ[j]) → θ[k] − θ[j], whatever
//! the goal asked — the rotation that took the view from ξ[j] to ξ[k] is exactly what the
//! controller should have commanded had it wanted ξ[k].

use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;

use gannet_neural::{BinAxis, Bins, Reach, Sample};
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

/// How many times finer than its cell a finely binned end view is binned, along each
/// component.
pub const FINE: u32 = 8;

/// The bin axis of a key's fine part (see [`sample_of`]), entry `input` of the key. It goes
/// last among the axes, so that the bins' order of samples is the same without it.
pub fn fine_axis(input: usize) -> BinAxis {
    let parts = FINE.pow(3);
    BinAxis {
        input,
        lo: 0.0,
        hi: f64::from(parts),
        parts,
        log: false,
    }
}

/// The sample of the pair (a, b) of goal `goal`, with its bin key: the start view and
/// context, and with `end_bins` the cell of the end view too, then which of that cell's
/// [`FINE`]³ parts it falls in when `fine` (0 when not: every sample of the cell shares one
/// bin).
pub fn sample_of(
    reach: &Reach,
    end_bins: Option<&Bins>,
    fine: bool,
    goal: u32,
    a: &Observation,
    b: &Observation,
) -> (Vec<f64>, Sample) {
    let input = reach.input(&a.xi, &b.xi, &a.joints_rad);
    let output = reach.delta(&a.joints_rad, &b.joints_rad);
    let mut key = reach.bin_key(&a.xi, &a.joints_rad);
    if let Some(ends) = end_bins {
        let end = [b.xi.x_px, b.xi.y_px, b.xi.area_px];
        key.push(ends.cell(&end) as f64);
        let f = u64::from(FINE);
        let part = |k: usize| {
            let a = ends.axes[k];
            BinAxis {
                parts: FINE * a.parts,
                ..a
            }
            .index(end.get(a.input).copied().unwrap_or(0.0))
                % f
        };
        key.push(if fine {
            ((part(2) * f + part(1)) * f + part(0)) as f64
        } else {
            0.0
        });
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
pub(crate) mod tests {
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

    /// A settled, usable view of the object at (`x_px`, `y_px`) with `area_px`.
    pub(crate) fn view(x_px: f64, y_px: f64, area_px: f64) -> Observation {
        Observation {
            header: gannet_schema::Header::now(0),
            goal: 0,
            step: 0,
            frame: 0,
            settled: true,
            sim_time_s: 0.0,
            joints_rad: vec![0.1, 0.2, 0.3],
            visible: true,
            touches_border: false,
            xi: gannet_schema::Xi {
                x_px,
                y_px,
                area_px,
            },
            velocities_rad_s: vec![],
            accelerations_rad_s2: vec![],
            edge: None,
            land_at_s: None,
            learn_every: 0,
        }
    }

    #[test]
    fn a_fine_end_tells_apart_the_ends_that_share_a_cell() {
        let reach = Reach {
            area: gannet_neural::AreaFeature::InvSqrt,
            hand: vec![0, 1, 2],
            context: vec![1, 2],
        };
        let axes = reach.default_bins(64, 64, &[(-3.0, 3.0), (-3.0, 3.0)], 8, 8, 8);
        // The end cells: 4 parts of [-32, 32] px along x and y, 16 px wide (2 px, 8 times
        // finer).
        let ends = Bins::new(
            axes.iter()
                .take(3)
                .map(|a| BinAxis { parts: 4, ..*a })
                .collect(),
        );
        let mut bins = Bins::new(axes.clone());
        bins.axes.push(BinAxis {
            input: reach.context.len() + 3,
            lo: 0.0,
            hi: 64.0,
            parts: 64,
            log: false,
        });
        bins.axes.push(fine_axis(reach.context.len() + 4));
        let fine = FINE.pow(3);
        let start = view(0.0, 0.0, 900.0);
        // Both ends in the cell x ∈ [0, 16) px, 9 px apart along x.
        let (near, far) = (view(1.0, 5.0, 1000.0), view(10.0, 5.0, 1000.0));
        let cell = |fine: bool, end: &Observation| {
            let (key, _) = sample_of(&reach, Some(&ends), fine, 0, &start, end);
            (bins.cell(&key), key)
        };
        assert_eq!(cell(false, &near).0, cell(false, &far).0);
        assert_ne!(cell(true, &near).0, cell(true, &far).0);
        // Coarsely binned, a sample's bin is the coarse bin's first fine one: the coarse
        // bins keep their order.
        let (coarse, key) = cell(false, &near);
        assert_eq!(key.last(), Some(&0.0));
        assert_eq!(coarse % u64::from(fine), 0);
        assert_eq!(
            cell(true, &near).0 / u64::from(fine),
            coarse / u64::from(fine)
        );
        // Ends in other cells differ coarsely too.
        assert_ne!(cell(false, &view(-40.0, 5.0, 1000.0)).0, coarse);
    }
}
