//! What the Setup I policies that need no weights share — the oracle and the two
//! visual-servoing peers of the learned controller: one [`Policy`] for all of them over
//! their [`Servo`] step, the damped least-squares step the peers take through their image
//! Jacobian, and the bookkeeping of a step-mode goal (the frame last commanded from, the cap
//! on a step).

use nalgebra::{DMatrix, DVector};

use crate::policy::{reach_shape, Loaded, Policy, Shape};
use crate::reaching::{reaching_on, step_command};
use gannet_neural::Reach;
use gannet_schema::{Goal, JointCommand, Observation};

/// A Setup I policy that needs no weights: on each settled frame of a reaching goal, a step
/// of the hand joints.
pub trait Servo: Send + std::fmt::Debug {
    /// The reaching layout, for the shape of the weights it is sent (and ignores).
    fn reach(&self) -> &Reach;
    /// The hand joints' turn from `o` toward `goal`; `None` commands nothing.
    fn hand_step(&mut self, goal: &Goal, o: &Observation) -> Option<Vec<f64>>;
}

impl<T: Servo> Policy for T {
    fn acts_on(&self, o: &Observation) -> bool {
        o.settled
    }

    fn shape(&self) -> Shape {
        reach_shape(self.reach())
    }

    fn waits(&self) -> bool {
        false
    }

    fn command(
        &mut self,
        goal: &Goal,
        o: &Observation,
        _weights: Option<&Loaded>,
        _present: bool,
    ) -> Option<JointCommand> {
        if !reaching_on(goal, o) {
            return None;
        }
        self.hand_step(goal, o).map(|d| step_command(o, d))
    }
}

/// The damped least-squares solution of `j · d = e`: `Σ σᵢ/(σᵢ² + μ²) vᵢ uᵢᵀ e` over the
/// singular values σᵢ of `j`, with μ = `damping` × the largest. At 0 it is the pseudo-inverse
/// step; a little damping keeps a nearly singular Jacobian from asking for huge moves.
pub fn damped_step(j: &DMatrix<f64>, e: &DVector<f64>, damping: f64) -> DVector<f64> {
    let svd = j.clone().svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return DVector::zeros(j.ncols());
    };
    let s = &svd.singular_values;
    let largest = s.iter().copied().fold(0.0, f64::max);
    if !(largest > 0.0 && largest.is_finite()) {
        return DVector::zeros(j.ncols());
    }
    let mu2 = (damping * largest).powi(2);
    let ut_e = u.transpose() * e;
    let scaled = DVector::from_iterator(
        s.len(),
        s.iter().zip(ut_e.iter()).map(|(&si, &ui)| {
            let d = si * si + mu2;
            if d > (largest * 1e-12).powi(2) {
                si / d * ui
            } else {
                0.0
            }
        }),
    );
    v_t.transpose() * scaled
}

/// Scales `d` down as a whole so that no joint turns by more than `max_rad`.
pub fn cap(d: &mut DVector<f64>, max_rad: f64) {
    if d.iter().any(|v| !v.is_finite()) {
        d.fill(0.0);
        return;
    }
    let big = d.amax();
    if big > max_rad {
        *d *= max_rad / big;
    }
}

/// The hand joints of `o`.
pub fn hand_joints(o: &Observation, hand: &[usize]) -> DVector<f64> {
    DVector::from_iterator(
        hand.len(),
        hand.iter()
            .map(|&i| o.joints_rad.get(i).copied().unwrap_or(0.0)),
    )
}

/// The settled frame a step-mode peer last commanded from, to learn from the move that
/// followed.
#[derive(Debug, Clone)]
pub struct Last {
    pub goal: u32,
    pub step: u32,
    /// Its features, and whether they can be trusted (the object seen whole).
    pub features: DVector<f64>,
    pub whole: bool,
    pub hand: DVector<f64>,
}

impl Last {
    /// Whether `o` is the frame right after this one, in the same goal.
    pub fn followed_by(&self, o: &Observation) -> bool {
        self.goal == o.goal && o.step == self.step + 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undamped_the_step_solves_the_system_and_damping_shortens_it() {
        let j = DMatrix::from_row_slice(3, 3, &[2.0, 0.5, 0.0, -0.3, 1.0, 0.2, 0.0, 0.4, 3.0]);
        let want = DVector::from_row_slice(&[0.1, -0.2, 0.05]);
        let e = &j * &want;
        let d = damped_step(&j, &e, 0.0);
        assert!((d - &want).amax() < 1e-12);
        let damped = damped_step(&j, &e, 0.3);
        assert!(damped.norm() < want.norm());
        // A singular direction gets no move: the step is the least-norm one.
        let flat = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
        let d = damped_step(&flat, &DVector::from_row_slice(&[2.0, 5.0]), 0.0);
        assert_eq!((d[0], d[1]), (2.0, 0.0));
        // Nothing known: no move.
        let zero = DMatrix::zeros(3, 3);
        assert_eq!(damped_step(&zero, &e, 0.1), DVector::zeros(3));
    }

    #[test]
    fn a_capped_step_keeps_its_direction() {
        let mut d = DVector::from_row_slice(&[0.4, -0.1, 0.2]);
        cap(&mut d, 0.2);
        assert!((d - DVector::from_row_slice(&[0.2, -0.05, 0.1])).amax() < 1e-15);
        let mut small = DVector::from_row_slice(&[0.01, 0.0]);
        cap(&mut small, 0.2);
        assert_eq!(small[0], 0.01);
        let mut bad = DVector::from_row_slice(&[f64::NAN, 0.1]);
        cap(&mut bad, 0.2);
        assert_eq!(bad, DVector::zeros(2));
    }
}
