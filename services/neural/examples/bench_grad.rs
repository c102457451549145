//! Times one cost-and-gradient evaluation of an 8-40-3 network on 4000 samples.

#![allow(clippy::unwrap_used, clippy::expect_used)]
use gannet_neural::Mlp;
use nalgebra::DMatrix;
fn main() {
    for diff in [false, true] {
        let mut net = Mlp::new(&[8, 40, 3], 1).unwrap();
        if diff {
            net.difference_inputs = vec![3, 4, 5];
        }
        let x = DMatrix::from_fn(8, 4000, |r, c| {
            ((r * 31 + c * 17) % 100) as f64 / 50.0 - 1.0
        });
        let t = DMatrix::from_fn(3, 4000, |r, c| ((r * 7 + c * 3) % 10) as f64 / 5.0 - 1.0);
        let t0 = std::time::Instant::now();
        let mut s = 0.0;
        for _ in 0..50 {
            s += net.cost_and_gradient(&net.params, &x, &t).0;
        }
        println!(
            "difference {diff}: {:.2} ms per evaluation ({s:.3})",
            t0.elapsed().as_secs_f64() * 1e3 / 50.0
        );
    }
}
