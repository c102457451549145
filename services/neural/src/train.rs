//! Training, by argmin: Polak–Ribière conjugate gradient with Powell restarts (the paper's
//! method), or L-BFGS, each with a Moré–Thuente line search.
//!
//! argmin's `NonlinearConjugateGradient` asks for the cost and the gradient separately, and
//! asks again at the point its line search just evaluated; one backward pass gives both, so
//! the problem caches the last point.

use std::cell::RefCell;

use argmin::core::{CostFunction, Error as ArgminError, Executor, Gradient, IterState, State};
use argmin::solver::conjugategradient::{beta::PolakRibiere, NonlinearConjugateGradient};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use nalgebra::DMatrix;

use crate::kernel::{self, Batch, Helper, Isa, Workspace};
use crate::mlp::Mlp;

/// The optimiser of a retrain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Polak–Ribière conjugate gradient with Powell restarts, as the paper trains.
    ConjugateGradient,
    /// L-BFGS keeping this many past steps.
    Lbfgs { memory: usize },
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainConfig {
    pub method: Method,
    /// The line search's curvature condition (strong Wolfe): |g·d| at the step at most this
    /// times |g·d| at its start. Smaller is a more exact line search, at more evaluations.
    pub line_curvature: f64,
    /// Iterations per call.
    pub max_iters: u64,
    /// Threads an evaluation runs on (1 or 2): with 2, and a CPU with more than one core, the
    /// second half of a large batch goes to a helper thread. The result is the same bit for
    /// bit.
    pub threads: usize,
    /// Powell's restart: restart when |g_k+1 · g_k| ≥ this × |g_k+1|².
    pub restart_orthogonality: f64,
    /// Restart at least every this many iterations.
    pub restart_iters: u64,
    /// Stop when the cost falls below this.
    pub target_cost: f64,
    /// L2 weight decay: the cost adds ½·λ·‖w‖² with λ = decay·(1 + decay_samples / n) for n
    /// samples. Keeps a network fitted to few samples smooth, so it extrapolates like a local
    /// linear model, and lets the data speak as they grow.
    pub weight_decay: f64,
    pub decay_samples: f64,
    /// The n of the decay's λ; `None`: the samples trained on.
    pub decay_count: Option<usize>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            method: Method::ConjugateGradient,
            line_curvature: 0.1,
            max_iters: 40,
            threads: 1,
            restart_orthogonality: 0.2,
            restart_iters: 100,
            target_cost: 0.0,
            weight_decay: 0.0,
            decay_samples: 0.0,
            decay_count: None,
        }
    }
}

impl TrainConfig {
    /// The decay's λ for a retrain that fits `fitted` samples.
    pub fn decay(&self, fitted: usize) -> f64 {
        let n = self.decay_count.unwrap_or(fitted).max(1);
        self.weight_decay * (1.0 + self.decay_samples / n as f64)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainReport {
    pub cost_before: f64,
    pub cost_after: f64,
    pub iterations: u64,
    pub evaluations: u64,
}

type Evaluated = (Vec<f64>, f64, Vec<f64>);

struct Problem<'a> {
    net: &'a Mlp,
    batch: &'a Batch,
    work: RefCell<Workspace>,
    helper: RefCell<Option<&'a mut Helper>>,
    /// The last point evaluated: (parameters, cost, gradient).
    cache: RefCell<Option<Evaluated>>,
    evaluations: RefCell<u64>,
    decay: f64,
}

impl Problem<'_> {
    fn eval(&self, p: &[f64]) -> (f64, Vec<f64>) {
        if let Some((q, c, g)) = self.cache.borrow().as_ref() {
            if q.as_slice() == p {
                return (*c, g.clone());
            }
        }
        *self.evaluations.borrow_mut() += 1;
        let mut g = vec![0.0; p.len()];
        let mut c = kernel::cost_and_gradient_with(
            Isa::best(),
            self.net,
            p,
            self.batch,
            &mut self.work.borrow_mut(),
            &mut g,
            self.helper.borrow_mut().as_deref_mut(),
        );
        if self.decay > 0.0 {
            c += 0.5 * self.decay * p.iter().map(|v| v * v).sum::<f64>();
            for (gi, pi) in g.iter_mut().zip(p) {
                *gi += self.decay * pi;
            }
        }
        *self.cache.borrow_mut() = Some((p.to_vec(), c, g.clone()));
        (c, g)
    }
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, ArgminError> {
        Ok(self.eval(p).0)
    }
}

impl Gradient for Problem<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, p: &Vec<f64>) -> Result<Vec<f64>, ArgminError> {
        Ok(self.eval(p).1)
    }
}

/// Trains `net` in place on (normalised) inputs `x` and targets `t`, starting from its
/// current weights. A failed line search ends training early, with the weights of the last run
/// of the optimiser that ended without one (argmin gives no state for a failed run).
pub fn train(net: &mut Mlp, x: &DMatrix<f64>, t: &DMatrix<f64>, cfg: &TrainConfig) -> TrainReport {
    let shape = net.clone();
    let batch = Batch::new(x, t);
    let on = |helper: Option<&mut Helper>| {
        let problem = Problem {
            net: &shape,
            batch: &batch,
            work: RefCell::new(Workspace::default()),
            helper: RefCell::new(helper),
            cache: RefCell::new(None),
            evaluations: RefCell::new(0),
            decay: cfg.decay(x.ncols()),
        };
        minimise(&problem, &net.params, cfg)
    };
    let (params, report) = if cfg.threads > 1 && batch.worth_splitting() && kernel::cores() > 1 {
        kernel::with_helper(Isa::best(), &shape, &batch, |h| on(Some(h)))
    } else {
        on(None)
    };
    net.params = params;
    report
}

/// Minimises `problem` from `start`: the best weights found, and the report.
fn minimise(problem: &Problem<'_>, start: &[f64], cfg: &TrainConfig) -> (Vec<f64>, TrainReport) {
    let (cost_before, _) = problem.eval(start);
    let mut best = (cost_before, start.to_vec());
    let mut iterations = 0;
    while iterations < cfg.max_iters && best.0 > cfg.target_cost {
        let chunk = match cfg.method {
            Method::ConjugateGradient => (cfg.max_iters - iterations).min(cfg.restart_iters.max(1)),
            Method::Lbfgs { .. } => cfg.max_iters - iterations,
        };
        let Ok(ls) = MoreThuenteLineSearch::new().with_c(1e-4, cfg.line_curvature) else {
            break;
        };
        let start = best.1.clone();
        let configure = |s: IterState<Vec<f64>, Vec<f64>, (), (), (), f64>| {
            s.param(start).max_iters(chunk).target_cost(cfg.target_cost)
        };
        let run = match cfg.method {
            Method::ConjugateGradient => {
                let solver = NonlinearConjugateGradient::new(ls, PolakRibiere::new())
                    .restart_orthogonality(cfg.restart_orthogonality);
                Executor::new(problem, solver)
                    .configure(configure)
                    .timer(false)
                    .run()
                    .map(|r| r.state().clone())
            }
            Method::Lbfgs { memory } => Executor::new(problem, LBFGS::new(ls, memory.max(1)))
                .configure(configure)
                .timer(false)
                .run()
                .map(|r| r.state().clone()),
        };
        let Ok(st) = run else { break };
        iterations += st.get_iter().max(1);
        let improved = match (st.get_best_param(), st.get_best_cost()) {
            (Some(p), c) if c < best.0 => {
                best = (c, p.clone());
                true
            }
            _ => false,
        };
        if !improved || st.get_iter() < chunk {
            break;
        }
    }
    let evaluations = *problem.evaluations.borrow();
    let report = TrainReport {
        cost_before,
        cost_after: best.0,
        iterations,
        evaluations,
    };
    (best.1, report)
}

impl<'a> CostFunction for &Problem<'a> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, ArgminError> {
        (*self).cost(p)
    }
}

impl<'a> Gradient for &Problem<'a> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, p: &Vec<f64>) -> Result<Vec<f64>, ArgminError> {
        (*self).gradient(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// y = sin(x0) + x1² on [-1, 1]², trained by `cfg` into a 2-12-1 network; the report and
    /// the network's value at (0.5, -0.5) less the true one.
    fn fit_known_function(cfg: &TrainConfig) -> (TrainReport, f64) {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let ins: Vec<Vec<f64>> = (0..300)
            .map(|_| vec![rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)])
            .collect();
        let outs: Vec<Vec<f64>> = ins.iter().map(|v| vec![v[0].sin() + v[1] * v[1]]).collect();
        let mut net = Mlp::new(&[2, 12, 1], 1).unwrap();
        net.fit_normalisation(&ins, &outs);
        let x = net.normalise_inputs(&ins);
        let t = net.normalise_outputs(&outs);
        let r = train(&mut net, &x, &t, cfg);
        (r, net.eval(&[0.5, -0.5])[0] - (0.5f64.sin() + 0.25))
    }

    #[test]
    fn cg_fits_a_known_function() {
        // A 2-12-1 network fits it closely.
        let (r, miss) = fit_known_function(&TrainConfig {
            max_iters: 400,
            ..TrainConfig::default()
        });
        assert!(r.cost_after < r.cost_before * 1e-3, "{r:?}");
        assert!(miss.abs() < 0.02, "{miss}");
    }

    #[test]
    fn lbfgs_fits_the_same_function_in_fewer_evaluations_per_iteration() {
        let (r, miss) = fit_known_function(&TrainConfig {
            method: Method::Lbfgs { memory: 7 },
            line_curvature: 0.9,
            max_iters: 400,
            ..TrainConfig::default()
        });
        assert!(r.cost_after < r.cost_before * 1e-3, "{r:?}");
        assert!(r.evaluations < 2 * r.iterations, "{r:?}");
        assert!(miss.abs() < 0.02, "{miss}");
    }

    #[test]
    fn two_threads_train_to_the_same_bits_as_one() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let ins: Vec<Vec<f64>> = (0..1500)
            .map(|_| (0..4).map(|_| rng.random_range(-1.0..1.0)).collect())
            .collect();
        let outs: Vec<Vec<f64>> = ins
            .iter()
            .map(|v| vec![(v[0] * v[1]).sin() + v[2], v[3] * v[3]])
            .collect();
        let trained = |threads: usize| {
            let mut net = Mlp::new(&[4, 10, 2], 2).unwrap();
            net.fit_normalisation(&ins, &outs);
            let x = net.normalise_inputs(&ins);
            let t = net.normalise_outputs(&outs);
            let cfg = TrainConfig {
                max_iters: 30,
                threads,
                ..TrainConfig::default()
            };
            let r = train(&mut net, &x, &t, &cfg);
            (r, net.params)
        };
        let (one, two) = (trained(1), trained(2));
        assert!(one.0.cost_after < one.0.cost_before * 0.5, "{:?}", one.0);
        assert_eq!(one.0, two.0);
        assert!(one
            .1
            .iter()
            .zip(&two.1)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn the_decay_is_reckoned_on_the_count_it_is_given() {
        // A linear network on a linear target: the decay pulls the weights to zero, as
        // strongly as λ = decay·(1 + decay_samples / n) says for the n it is reckoned on.
        let ins: Vec<Vec<f64>> = (0..20)
            .map(|i| vec![i as f64, (i * i % 7) as f64])
            .collect();
        let outs: Vec<Vec<f64>> = ins.iter().map(|v| vec![3.0 * v[0] - 2.0 * v[1]]).collect();
        let fitted = |decay_count: Option<usize>| {
            let mut net = Mlp::new(&[2, 1], 0).unwrap();
            net.fit_normalisation(&ins, &outs);
            let x = net.normalise_inputs(&ins);
            let t = net.normalise_outputs(&outs);
            let cfg = TrainConfig {
                weight_decay: 0.01,
                decay_samples: 1000.0,
                decay_count,
                ..TrainConfig::default()
            };
            train(&mut net, &x, &t, &cfg);
            let miss = net.cost_and_gradient(&net.params, &x, &t).0;
            (net.params.iter().map(|v| v * v).sum::<f64>(), miss)
        };
        let (trained_on, told_20) = (fitted(None), fitted(Some(20)));
        assert_eq!(trained_on.0.to_bits(), told_20.0.to_bits());
        // Reckoned on many more samples than the 20 trained on, λ is 0.01·2 instead of
        // 0.01·51: the weights stay larger and fit the data closer.
        let many = fitted(Some(1000));
        assert!(many.0 > 2.0 * trained_on.0, "{many:?} {trained_on:?}");
        assert!(many.1 < 0.1 * trained_on.1, "{many:?} {trained_on:?}");
    }

    #[test]
    fn cg_minimises_a_quadratic_exactly() {
        // A linear network on a linear target is a convex quadratic: CG gets to zero.
        let ins: Vec<Vec<f64>> = (0..20)
            .map(|i| vec![i as f64, (i * i % 7) as f64])
            .collect();
        let outs: Vec<Vec<f64>> = ins
            .iter()
            .map(|v| vec![3.0 * v[0] - 2.0 * v[1] + 1.0])
            .collect();
        let mut net = Mlp::new(&[2, 1], 0).unwrap();
        net.fit_normalisation(&ins, &outs);
        let x = net.normalise_inputs(&ins);
        let t = net.normalise_outputs(&outs);
        let r = train(&mut net, &x, &t, &TrainConfig::default());
        assert!(r.cost_after < 1e-12, "{r:?}");
        assert!((net.eval(&[2.0, 3.0])[0] - 1.0).abs() < 1e-5);
    }
}
