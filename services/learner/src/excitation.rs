//! Whether the samples' hand moves span every hand joint (persistent excitation). A network
//! trained on moves along fewer directions than the hand has joints steps only along those,
//! and the samples its own steps give teach it no other: the arm can go on for hundreds of
//! goals losing the object along one line. Until the moves span, the learner publishes no
//! network and the controller explores with small random moves, as before any.

use nalgebra::{DMatrix, DVector};

use gannet_neural::Sample;

/// How far the joint moves of `samples` spread over the hand's joints: the smallest singular
/// value of the matrix whose rows they are over its largest, in [0, 1] (0: no move at all, or
/// moves along fewer directions than joints; 1: as much along every direction). `None` when
/// the samples disagree on the number of joints.
pub fn spread<'a>(samples: impl IntoIterator<Item = &'a Sample>) -> Option<f64> {
    let mut gram: Option<DMatrix<f64>> = None;
    for s in samples {
        let n = s.output.len();
        let g = gram.get_or_insert_with(|| DMatrix::zeros(n, n));
        if g.nrows() != n {
            return None;
        }
        let o = DVector::from_column_slice(&s.output);
        *g += &o * o.transpose();
    }
    let Some(g) = gram else {
        return Some(0.0);
    };
    let e = g.symmetric_eigenvalues();
    let (lo, hi) = (e.min().max(0.0), e.max());
    Some(if hi > 0.0 { (lo / hi).sqrt() } else { 0.0 })
}

/// The [`spread`] of a young network's samples when it is too narrow to trust the network:
/// below `min` (0: never), over samples of at least two goals (the goal flown before any
/// network gives its bins one or two samples, which say little; the goal its first network
/// flew tells whether that network moves the arm along every joint). `None`: not too narrow.
pub fn too_narrow<'a>(
    samples: impl IntoIterator<Item = &'a Sample> + Clone,
    min: f64,
) -> Option<f64> {
    if !(min > 0.0) {
        return None;
    }
    let mut goals = samples.clone().into_iter().map(|s| s.goal);
    let first = goals.next()?;
    if goals.all(|g| g == first) {
        return None;
    }
    spread(samples).filter(|&s| s < min)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(goal: u32, output: &[f64]) -> Sample {
        Sample {
            input: vec![0.0; 8],
            output: output.to_vec(),
            goal,
        }
    }

    #[test]
    fn moves_along_one_line_do_not_spread_and_moves_along_every_joint_do() {
        let line = [
            sample(0, &[0.04, -0.03, 0.09]),
            sample(1, &[0.08, -0.06, 0.18]),
            sample(1, &[-0.02, 0.015, -0.045]),
        ];
        assert!(spread(&line).unwrap() < 1e-6, "{:?}", spread(&line));
        let axes = [
            sample(0, &[0.05, 0.0, 0.0]),
            sample(1, &[0.0, 0.05, 0.0]),
            sample(1, &[0.0, 0.0, 0.05]),
        ];
        assert!((spread(&axes).unwrap() - 1.0).abs() < 1e-9);
        // Twice as far along one joint: the spread is the ratio of the axes.
        let long = [
            sample(0, &[0.1, 0.0, 0.0]),
            sample(1, &[0.0, 0.05, 0.0]),
            sample(1, &[0.0, 0.0, 0.05]),
        ];
        assert!((spread(&long).unwrap() - 0.5).abs() < 1e-9);
        assert_eq!(spread(&[]), Some(0.0));
        assert_eq!(spread(&[sample(0, &[0.0; 3])]), Some(0.0));
        assert_eq!(spread(&[sample(0, &[0.1; 3]), sample(1, &[0.1; 2])]), None);
    }

    #[test]
    fn only_samples_of_two_goals_or_more_are_judged_too_narrow() {
        let one_goal = [sample(0, &[0.04, -0.03, 0.09]), sample(0, &[0.0; 3])];
        assert_eq!(too_narrow(&one_goal, 0.01), None);
        let two_goals = [
            sample(0, &[0.04, -0.03, 0.09]),
            sample(1, &[0.08, -0.06, 0.18]),
        ];
        assert!(too_narrow(&two_goals, 0.01).is_some_and(|s| s < 1e-6));
        assert_eq!(too_narrow(&two_goals, 0.0), None, "0 is never");
        let spread_out = [
            sample(0, &[0.05, 0.0, 0.0]),
            sample(1, &[0.0, 0.05, 0.01]),
            sample(1, &[0.0, 0.0, 0.05]),
        ];
        assert_eq!(too_narrow(&spread_out, 0.01), None);
        assert_eq!(too_narrow(&[], 0.01), None);
    }
}
