//! A multilayer perceptron: tanh hidden layers, linear outputs, inputs and outputs normalised
//! (x' = (x − mean) / scale on the way in, y = y' × scale + mean on the way out).

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

use gannet_schema::NetParams;

#[derive(Debug, Error, PartialEq)]
pub enum NetError {
    #[error("network needs at least an input and an output layer, got {0:?}")]
    Layers(Vec<usize>),
    #[error("{what}: expected {want} values, got {got}")]
    Shape {
        what: &'static str,
        want: usize,
        got: usize,
    },
    #[error("{what} holds a non-finite value")]
    NonFinite { what: &'static str },
}

/// The network. Its cost and gradient over a batch (`Mlp::cost_and_gradient`) are the
/// training kernel's, in `kernel.rs`.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    pub sizes: Vec<usize>,
    /// When not empty, the network is a difference N(x) − N(x with these raw inputs set to
    /// zero): its output is exactly zero when they are zero (a move asked for no change of
    /// the observation), and its error shrinks with them. The output mean is then zero.
    pub difference_inputs: Vec<usize>,
    pub params: Vec<f64>,
    pub input_mean: Vec<f64>,
    pub input_scale: Vec<f64>,
    pub output_mean: Vec<f64>,
    pub output_scale: Vec<f64>,
}

/// tanh by the rational approximation Eigen uses (about 1e-7 from the true value): libm's
/// tanh dominated training time.
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    let x = x.clamp(-7.905_311_107_635_498, 7.905_311_107_635_498);
    let x2 = x * x;
    let p = (((((-2.760_768_477_423_55e-16 * x2 + 2.000_187_904_824_77e-13) * x2
        - 8.604_671_522_137_35e-11)
        * x2
        + 5.122_297_090_371_14e-8)
        * x2
        + 1.485_722_357_179_79e-5)
        * x2
        + 6.372_619_288_754_36e-4)
        * x2
        + 4.893_524_558_917_86e-3;
    let q = ((1.198_258_394_667_02e-6 * x2 + 1.185_347_056_866_54e-4) * x2 + 2.268_434_632_439e-3)
        * x2
        + 4.893_525_185_543_85e-3;
    x * p / q
}

/// Number of weights and biases of a network with these layer sizes.
/// How near 0 every weight of a collapsed network lies ([`Mlp::is_collapsed`]); a trained
/// network's weights are many orders of magnitude larger.
pub const COLLAPSED: f64 = 1e-9;

pub fn param_count(sizes: &[usize]) -> usize {
    sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
}

impl Mlp {
    /// A network with small random weights (scaled by fan-in) and identity normalisation.
    pub fn new(sizes: &[usize], seed: u64) -> Result<Self, NetError> {
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(NetError::Layers(sizes.to_vec()));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = Vec::with_capacity(param_count(sizes));
        for w in sizes.windows(2) {
            let s = 1.0 / (w[0] as f64).sqrt();
            for _ in 0..w[0] * w[1] {
                params.push(rng.random_range(-s..s));
            }
            params.extend(std::iter::repeat_n(0.0, w[1]));
        }
        let (i, o) = (sizes[0], sizes[sizes.len() - 1]);
        Ok(Self {
            sizes: sizes.to_vec(),
            difference_inputs: Vec::new(),
            params,
            input_mean: vec![0.0; i],
            input_scale: vec![1.0; i],
            output_mean: vec![0.0; o],
            output_scale: vec![1.0; o],
        })
    }

    pub fn inputs(&self) -> usize {
        self.sizes[0]
    }
    pub fn outputs(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    /// Checks shapes and values; a network that passes can be evaluated without panics.
    pub fn check(&self) -> Result<(), NetError> {
        if self.sizes.len() < 2 || self.sizes.contains(&0) {
            return Err(NetError::Layers(self.sizes.clone()));
        }
        let shape = |what, want: usize, got: usize| {
            if want == got {
                Ok(())
            } else {
                Err(NetError::Shape { what, want, got })
            }
        };
        shape("params", param_count(&self.sizes), self.params.len())?;
        if let Some(&i) = self.difference_inputs.iter().find(|&&i| i >= self.inputs()) {
            return Err(NetError::Shape {
                what: "difference_inputs",
                want: self.inputs(),
                got: i,
            });
        }
        shape("input_mean", self.inputs(), self.input_mean.len())?;
        shape("input_scale", self.inputs(), self.input_scale.len())?;
        shape("output_mean", self.outputs(), self.output_mean.len())?;
        shape("output_scale", self.outputs(), self.output_scale.len())?;
        for (what, v) in [
            ("params", &self.params),
            ("input_mean", &self.input_mean),
            ("input_scale", &self.input_scale),
            ("output_mean", &self.output_mean),
            ("output_scale", &self.output_scale),
        ] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(NetError::NonFinite { what });
            }
        }
        if self
            .input_scale
            .iter()
            .chain(&self.output_scale)
            .any(|&s| s == 0.0)
        {
            return Err(NetError::NonFinite {
                what: "scale (zero)",
            });
        }
        Ok(())
    }

    /// Whether every weight and bias lies within [`COLLAPSED`] of 0. Such a network computes
    /// a constant (a difference network: nothing), and every gradient of its cost is 0 there,
    /// a saddle that training from it cannot leave.
    pub fn is_collapsed(&self) -> bool {
        self.params.iter().all(|w| w.abs() < COLLAPSED)
    }

    /// Sets the normalisation from data (per column mean and standard deviation), keeping the
    /// function the network computes ([`Mlp::renormalise`]).
    pub fn fit_normalisation(&mut self, inputs: &[Vec<f64>], outputs: &[Vec<f64>]) {
        let stats = |rows: &[Vec<f64>], n: usize| -> (Vec<f64>, Vec<f64>) {
            let m = rows.len().max(1) as f64;
            let mut mean = vec![0.0; n];
            for r in rows {
                for (a, b) in mean.iter_mut().zip(r) {
                    *a += b / m;
                }
            }
            let mut var = vec![0.0; n];
            for r in rows {
                for ((v, b), mu) in var.iter_mut().zip(r).zip(&mean) {
                    *v += (b - mu).powi(2) / m;
                }
            }
            let scale = var
                .iter()
                .map(|v| if v.sqrt() > 1e-12 { v.sqrt() } else { 1.0 })
                .collect();
            (mean, scale)
        };
        let (im, is) = stats(inputs, self.inputs());
        let (mut om, mut os) = stats(outputs, self.outputs());
        if !self.difference_inputs.is_empty() {
            // A difference network has no output offset: scale by the root mean square.
            for (m, sd) in om.iter_mut().zip(os.iter_mut()) {
                let rms = (*sd * *sd + *m * *m).sqrt();
                *sd = if rms > 1e-12 { rms } else { 1.0 };
                *m = 0.0;
            }
        }
        self.renormalise(im, is, om, os);
    }

    /// Changes the normalisation to new statistics while leaving the function the network
    /// computes unchanged (the first and last layers absorb the change), so training can
    /// warm-start from the old weights.
    pub fn renormalise(
        &mut self,
        input_mean: Vec<f64>,
        input_scale: Vec<f64>,
        output_mean: Vec<f64>,
        output_scale: Vec<f64>,
    ) {
        let (n_in, n_h) = (self.sizes[0], self.sizes[1]);
        // First layer: x_old = (x_new * s_new + m_new - m_old) / s_old.
        for r in 0..n_h {
            let mut shift = 0.0;
            for c in 0..n_in {
                let w = self.params[r * n_in + c];
                shift += w * (input_mean[c] - self.input_mean[c]) / self.input_scale[c];
                self.params[r * n_in + c] = w * input_scale[c] / self.input_scale[c];
            }
            self.params[n_in * n_h + r] += shift;
        }
        // Last layer: y_new = (y_old * so_old + mo_old - mo_new) / so_new.
        let l = self.sizes.len() - 2;
        let off = param_count(&self.sizes[..=l]);
        let (i, o) = (self.sizes[l], self.sizes[l + 1]);
        for r in 0..o {
            let k = self.output_scale[r] / output_scale[r];
            for c in 0..i {
                self.params[off + r * i + c] *= k;
            }
            let b = &mut self.params[off + i * o + r];
            *b = (*b * self.output_scale[r] + self.output_mean[r] - output_mean[r])
                / output_scale[r];
        }
        self.input_mean = input_mean;
        self.input_scale = input_scale;
        self.output_mean = output_mean;
        self.output_scale = output_scale;
    }

    /// Normalised input matrix (inputs × samples) of raw rows.
    pub fn normalise_inputs(&self, rows: &[Vec<f64>]) -> DMatrix<f64> {
        let n = self.inputs();
        DMatrix::from_fn(n, rows.len(), |r, c| {
            (rows[c][r] - self.input_mean[r]) / self.input_scale[r]
        })
    }

    /// Normalised target matrix (outputs × samples) of raw rows.
    pub fn normalise_outputs(&self, rows: &[Vec<f64>]) -> DMatrix<f64> {
        let n = self.outputs();
        DMatrix::from_fn(n, rows.len(), |r, c| {
            (rows[c][r] - self.output_mean[r]) / self.output_scale[r]
        })
    }

    /// One raw sample's part of the training cost: ½‖y − t‖² over the normalised outputs (the
    /// cost of [`Mlp::cost_and_gradient`] is the mean of these).
    ///
    /// # Panics
    /// When `input` holds fewer values than the network has inputs.
    pub fn sample_cost(&self, input: &[f64], target: &[f64]) -> f64 {
        let y = self.eval(input);
        let e = y.iter().zip(target).zip(&self.output_scale);
        0.5 * e.map(|((y, t), sc)| ((y - t) / sc).powi(2)).sum::<f64>()
    }

    /// Evaluates the network on one raw input.
    ///
    /// # Panics
    /// When `input` holds fewer values than the network has inputs.
    pub fn eval(&self, input: &[f64]) -> Vec<f64> {
        thread_local! {
            static SCRATCH: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        SCRATCH.with_borrow_mut(|buf| self.eval_with(input, buf))
    }

    /// [`Mlp::eval`] with its buffers in `buf` (main and baseline activations, in and out).
    fn eval_with(&self, input: &[f64], buf: &mut Vec<f64>) -> Vec<f64> {
        let s = &self.sizes;
        let layers = s.len() - 1;
        let diff = !self.difference_inputs.is_empty();
        let width = s.iter().copied().max().unwrap_or(0);
        buf.clear();
        buf.resize(4 * width, 0.0);
        let (a, rest) = buf.split_at_mut(width);
        let (a0, rest) = rest.split_at_mut(width);
        let (z, z0) = rest.split_at_mut(width);
        for i in 0..s[0] {
            a[i] = (input[i] - self.input_mean[i]) / self.input_scale[i];
            a0[i] = a[i];
        }
        for &r in &self.difference_inputs {
            a0[r] = -self.input_mean[r] / self.input_scale[r];
        }
        let mut off = 0;
        for l in 0..layers {
            let (i_n, o_n) = (s[l], s[l + 1]);
            let (w, b) = self.params[off..off + i_n * o_n + o_n].split_at(i_n * o_n);
            off += i_n * o_n + o_n;
            let last = l + 1 == layers;
            for o in 0..o_n {
                let row = &w[o * i_n..(o + 1) * i_n];
                if diff && last {
                    // y = W (a − a₀): the output bias cancels.
                    let mut acc = 0.0;
                    for ((wv, x), x0) in row.iter().zip(&a[..i_n]).zip(&a0[..i_n]) {
                        acc += wv * (x - x0);
                    }
                    z[o] = acc;
                    continue;
                }
                let mut acc = b[o];
                for (wv, x) in row.iter().zip(&a[..i_n]) {
                    acc += wv * x;
                }
                z[o] = if last { acc } else { tanh(acc) };
                if diff {
                    let mut acc0 = b[o];
                    for (wv, x0) in row.iter().zip(&a0[..i_n]) {
                        acc0 += wv * x0;
                    }
                    z0[o] = tanh(acc0);
                }
            }
            a[..o_n].copy_from_slice(&z[..o_n]);
            a0[..o_n].copy_from_slice(&z0[..o_n]);
        }
        (0..self.outputs())
            .map(|r| a[r] * self.output_scale[r] + self.output_mean[r])
            .collect()
    }

    pub fn to_wire(&self) -> NetParams {
        NetParams {
            layer_sizes: self.sizes.iter().map(|&s| s as u32).collect(),
            difference_inputs: self.difference_inputs.iter().map(|&s| s as u32).collect(),
            input_mean: self.input_mean.clone(),
            input_scale: self.input_scale.clone(),
            output_mean: self.output_mean.clone(),
            output_scale: self.output_scale.clone(),
            params: self.params.clone(),
        }
    }

    /// A network from the wire, checked.
    pub fn from_wire(p: &NetParams) -> Result<Self, NetError> {
        let m = Self {
            sizes: p.layer_sizes.iter().map(|&s| s as usize).collect(),
            difference_inputs: p.difference_inputs.iter().map(|&s| s as usize).collect(),
            params: p.params.clone(),
            input_mean: p.input_mean.clone(),
            input_scale: p.input_scale.clone(),
            output_mean: p.output_mean.clone(),
            output_scale: p.output_scale.clone(),
        };
        m.check()?;
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_network_of_weights_near_zero_is_collapsed_and_training_cannot_move_it() {
        // A difference network, as the learner's: zero move for zero asked change.
        let mut net = Mlp::new(&[3, 4, 2], 1).unwrap();
        net.difference_inputs = vec![1, 2];
        assert!(!net.is_collapsed());
        net.params.iter_mut().for_each(|w| *w *= 1e-12);
        assert!(net.is_collapsed());
        // Every gradient is (all but) 0 there: a saddle.
        let x = DMatrix::from_fn(3, 5, |r, c| (r + c) as f64 - 2.0);
        let t = DMatrix::from_fn(2, 5, |r, c| (r * c) as f64 * 0.1 + 0.3);
        let (_, g) = net.cost_and_gradient(&net.params, &x, &t);
        assert!(g.iter().all(|v| v.abs() < 1e-9), "{g:?}");
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let mut net = Mlp::new(&[4, 6, 5, 3], 7).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for p in net.params.iter_mut() {
            *p += rng.random_range(-0.3..0.3);
        }
        let x = DMatrix::from_fn(4, 9, |_, _| rng.random_range(-2.0..2.0));
        let t = DMatrix::from_fn(3, 9, |_, _| rng.random_range(-1.0..1.0));
        assert_gradient_matches_finite_differences(&net, &x, &t);
    }

    /// Every component of the backpropagated gradient against a central difference.
    fn assert_gradient_matches_finite_differences(net: &Mlp, x: &DMatrix<f64>, t: &DMatrix<f64>) {
        let (_, g) = net.cost_and_gradient(&net.params, x, t);
        let h = 1e-6;
        for k in 0..net.params.len() {
            let mut p = net.params.clone();
            p[k] += h;
            let (cp, _) = net.cost_and_gradient(&p, x, t);
            p[k] -= 2.0 * h;
            let (cm, _) = net.cost_and_gradient(&p, x, t);
            let fd = (cp - cm) / (2.0 * h);
            assert!(
                (fd - g[k]).abs() < 1e-7 * (1.0 + fd.abs()),
                "param {k}: {fd} vs {}",
                g[k]
            );
        }
    }

    #[test]
    fn fast_tanh_is_close_to_tanh() {
        for k in -2000..=2000 {
            let x = k as f64 / 100.0;
            assert!((tanh(x) - x.tanh()).abs() < 1e-6, "{x}");
        }
    }

    #[test]
    fn renormalising_keeps_the_function() {
        let mut net = Mlp::new(&[3, 5, 2], 4).unwrap();
        let x = [0.3, -1.0, 2.0];
        let before = net.eval(&x);
        net.renormalise(
            vec![1.0, 2.0, -3.0],
            vec![0.5, 4.0, 2.0],
            vec![7.0, -1.0],
            vec![3.0, 0.1],
        );
        let after = net.eval(&x);
        for (a, b) in before.iter().zip(&after) {
            assert!((a - b).abs() < 1e-12, "{before:?} {after:?}");
        }
    }

    #[test]
    fn difference_network_gradient_and_zero() {
        let mut net = Mlp::new(&[4, 6, 2], 9).unwrap();
        net.difference_inputs = vec![2, 3];
        net.input_mean = vec![0.1, -0.2, 0.3, 0.4];
        net.input_scale = vec![1.0, 2.0, 0.5, 3.0];
        // No change asked, no move.
        assert_eq!(net.eval(&[0.7, 0.1, 0.0, 0.0]), vec![0.0, 0.0]);
        assert!(net
            .eval(&[0.7, 0.1, 0.5, 0.0])
            .iter()
            .any(|v| v.abs() > 1e-6));
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let x = DMatrix::from_fn(4, 7, |_, _| rng.random_range(-2.0..2.0));
        let t = DMatrix::from_fn(2, 7, |_, _| rng.random_range(-1.0..1.0));
        assert_gradient_matches_finite_differences(&net, &x, &t);
    }

    #[test]
    fn normalisation_is_undone_on_output() {
        let mut net = Mlp::new(&[2, 3, 1], 0).unwrap();
        let ins = vec![vec![1.0, 10.0], vec![3.0, 30.0]];
        let outs = vec![vec![5.0], vec![7.0]];
        net.fit_normalisation(&ins, &outs);
        // Zero weights: the normalised output is 0, so the raw output is the output mean.
        net.params.iter_mut().for_each(|p| *p = 0.0);
        assert_eq!(net.input_mean, vec![2.0, 20.0]);
        assert_eq!(net.input_scale, vec![1.0, 10.0]);
        assert_eq!(net.eval(&[100.0, -4.0]), vec![6.0]);
    }

    #[test]
    fn the_training_cost_is_the_mean_of_the_sample_costs() {
        for difference in [false, true] {
            let mut net = Mlp::new(&[4, 6, 3], 5).unwrap();
            if difference {
                net.difference_inputs = vec![2, 3];
            }
            let mut rng = ChaCha8Rng::seed_from_u64(2);
            let ins: Vec<Vec<f64>> = (0..7)
                .map(|_| (0..4).map(|_| rng.random_range(-3.0..3.0)).collect())
                .collect();
            let outs: Vec<Vec<f64>> = (0..7)
                .map(|_| (0..3).map(|_| rng.random_range(-1.0..5.0)).collect())
                .collect();
            net.fit_normalisation(&ins, &outs);
            for p in net.params.iter_mut() {
                *p += rng.random_range(-0.5..0.5);
            }
            let (batch, _) = net.cost_and_gradient(
                &net.params,
                &net.normalise_inputs(&ins),
                &net.normalise_outputs(&outs),
            );
            let mean = ins
                .iter()
                .zip(&outs)
                .map(|(i, o)| net.sample_cost(i, o))
                .sum::<f64>()
                / ins.len() as f64;
            assert!(batch > 0.01, "a cost to compare: {batch}");
            assert!((batch - mean).abs() < 1e-3 * batch, "{batch} vs {mean}");
        }
    }

    #[test]
    fn wire_round_trip_and_rejections() {
        let net = Mlp::new(&[3, 4, 2], 3).unwrap();
        assert_eq!(Mlp::from_wire(&net.to_wire()).unwrap(), net);
        let mut w = net.to_wire();
        w.params.pop();
        assert!(matches!(
            Mlp::from_wire(&w),
            Err(NetError::Shape { what: "params", .. })
        ));
        let mut w = net.to_wire();
        w.params[0] = f64::INFINITY;
        assert!(matches!(
            Mlp::from_wire(&w),
            Err(NetError::NonFinite { .. })
        ));
        assert!(Mlp::new(&[3], 0).is_err());
    }
}
