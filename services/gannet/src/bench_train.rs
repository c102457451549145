//! `gannet bench train`: the compute the loop waits on, one piece at a time, for regressions.
//!
//! - one cost-and-gradient of Setup I's difference network on 4000 samples (on each
//!   instruction set the CPU has, and on two threads), and of Setup II's plain network on
//!   5000 (one thread and two),
//! - one retrain with Setup I's settings (the run file's defaults) on 2500 samples, warm as
//!   in the loop, beside one thread and the other optimisers and line searches,
//! - one inference of that network (what the controller does per step),
//! - one blob search per 256² camera frame, over frames that hold nothing, a disc inside the
//!   image and a disc cut by its border.
//!
//! The data are seeded and synthetic (a random teacher network of the same shape gives the
//! targets), so the figures compare one build with another, not one run with another. Each
//! figure is the time of one call, from repeated batches: min and median over `--repeats`.

use std::time::Instant;

use anyhow::Result;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use gannet_neural::kernel::{cost_and_gradient_with, with_helper, Batch, Helper, Isa, Workspace};
use gannet_neural::{train, Method, Mlp, TrainConfig};
use gannet_schema::{CameraFrame, Header};

use crate::config::RunFile;
use crate::setup::reach_train_config;

#[derive(Debug, Clone, clap::Args)]
pub struct TrainArgs {
    /// Batches timed per figure (each figure's min and median are over these).
    #[arg(long, default_value_t = 15)]
    pub repeats: usize,
    /// Samples of the cost-and-gradient figure.
    #[arg(long, default_value_t = 4000)]
    pub samples: usize,
    /// Samples of the retrain figure (Setup I's `reach.learner.train_samples`).
    #[arg(long, default_value_t = 2500)]
    pub train_samples: usize,
    /// Also write the figures as JSON to this file.
    #[arg(long)]
    pub json: Option<std::path::PathBuf>,
}

/// One figure: the time of one call, over repeated batches.
#[derive(Debug, Clone, Serialize)]
pub struct Figure {
    pub name: String,
    pub unit: String,
    pub min: f64,
    pub median: f64,
    /// Calls per timed batch.
    pub calls: usize,
}

/// A retrain's own account: the evaluations it spent and the cost it reached.
#[derive(Debug, Clone, Serialize)]
pub struct Retrain {
    pub name: String,
    pub iterations: u64,
    pub evaluations: u64,
    pub cost_before: f64,
    pub cost_after: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct TrainBench {
    pub figures: Vec<Figure>,
    pub retrains: Vec<Retrain>,
}

/// Times `f` (which makes `calls` calls) `repeats` times, after one warm-up batch.
fn time(
    pb: &indicatif::ProgressBar,
    name: &str,
    unit: &str,
    scale: f64,
    repeats: usize,
    calls: usize,
    mut f: impl FnMut(),
) -> Figure {
    pb.set_message(name.to_string());
    pb.tick();
    f();
    let mut t: Vec<f64> = (0..repeats.max(1))
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * scale / calls as f64
        })
        .collect();
    t.sort_by(f64::total_cmp);
    Figure {
        name: name.to_string(),
        unit: unit.to_string(),
        min: t[0],
        median: t[t.len() / 2],
        calls,
    }
}

/// One cost-and-gradient of `net` over `batch` on `isa` and `threads` threads (1 or 2),
/// timed in batches of 20.
#[allow(clippy::too_many_arguments)]
fn gradient_figure(
    pb: &indicatif::ProgressBar,
    name: &str,
    repeats: usize,
    isa: Isa,
    threads: usize,
    net: &Mlp,
    batch: &Batch,
    ws: &mut Workspace,
) -> Figure {
    const CALLS: usize = 20;
    let mut grad = vec![0.0; net.params.len()];
    let mut timed = |mut helper: Option<&mut Helper>| {
        time(pb, name, "ms", 1e3, repeats, CALLS, || {
            for _ in 0..CALLS {
                std::hint::black_box(cost_and_gradient_with(
                    isa,
                    net,
                    &net.params,
                    batch,
                    ws,
                    &mut grad,
                    helper.as_deref_mut(),
                ));
            }
        })
    };
    if threads > 1 {
        with_helper(isa, net, batch, |h| timed(Some(h)))
    } else {
        timed(None)
    }
}

/// Setup I's network: 8 inputs (ξ, Δξ, two context joints), the run file's hidden units,
/// 3 outputs, a difference network in Δξ.
fn reach_net(hidden: usize, seed: u64) -> Result<Mlp> {
    let mut net = Mlp::new(&[8, hidden, 3], seed)?;
    net.difference_inputs = vec![3, 4, 5];
    Ok(net)
}

/// `n` seeded samples: inputs spread like normalised features, targets from a teacher network
/// of the same shape.
fn samples(teacher: &Mlp, n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ins: Vec<Vec<f64>> = (0..n)
        .map(|_| {
            (0..teacher.inputs())
                .map(|_| rng.random_range(-2.0..2.0))
                .collect()
        })
        .collect();
    let outs = ins.iter().map(|x| teacher.eval(x)).collect();
    (ins, outs)
}

/// A 256² frame holding a disc of radius `r` pixels at (`cu`, `cv`) (none when `r` ≤ 0).
pub fn disc_frame(cu: f64, cv: f64, r: f64) -> CameraFrame {
    let (w, h) = (256u32, 256u32);
    let mut bits = vec![0u8; CameraFrame::packed_len(w, h)];
    for v in 0..h {
        for u in 0..w {
            let (du, dv) = (f64::from(u) + 0.5 - cu, f64::from(v) + 0.5 - cv);
            if du * du + dv * dv <= r * r {
                let i = (v * w + u) as usize;
                bits[i / 8] |= 1 << (i % 8);
            }
        }
    }
    CameraFrame {
        header: Header::now(0),
        goal: 0,
        step: 0,
        frame: 0,
        settled: true,
        sim_time_s: 0.0,
        joints_rad: vec![0.0; 6],
        width: w,
        height: h,
        bits,
        velocities_rad_s: vec![0.0; 6],
        accelerations_rad_s2: vec![0.0; 6],
        land_at_s: None,
        learn_every: 0,
    }
}

/// The frames of the blob figure: empty, small and large discs inside, discs cut by the
/// border (which the edge-circle fit reads).
pub fn bench_frames() -> Vec<CameraFrame> {
    vec![
        disc_frame(0.0, 0.0, 0.0),
        disc_frame(128.0, 128.0, 6.0),
        disc_frame(100.0, 150.0, 20.0),
        disc_frame(128.0, 128.0, 60.0),
        disc_frame(10.0, 128.0, 40.0),
        disc_frame(240.0, 30.0, 70.0),
    ]
}

pub fn bench_train(a: TrainArgs) -> Result<()> {
    let run = RunFile::default();
    let hidden = run.learner.hidden.get();
    let teacher = {
        let mut t = reach_net(hidden, 99)?;
        t.params.iter_mut().for_each(|p| *p *= 2.0);
        t
    };
    let r = a.repeats;
    let mut figures = Vec::new();
    let pb = indicatif::ProgressBar::new_spinner();
    pb.set_style(
        indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] timing {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    pb.enable_steady_tick(std::time::Duration::from_millis(200));

    let (ins, outs) = samples(&teacher, a.samples, 1);
    let mut net = reach_net(hidden, 1)?;
    net.fit_normalisation(&ins, &outs);
    let (x, t) = (net.normalise_inputs(&ins), net.normalise_outputs(&outs));
    let batch = Batch::new(&x, &t);
    let mut ws = Workspace::default();
    let best = Isa::best();
    for isa in Isa::available() {
        let used = if isa == best { " (used)" } else { "" };
        let name = format!(
            "cost+gradient, 8-{hidden}-3 difference net, {} samples, {}{used}",
            a.samples,
            isa.name()
        );
        figures.push(gradient_figure(
            &pb, &name, r, isa, 1, &net, &batch, &mut ws,
        ));
    }
    let name = format!(
        "cost+gradient, 8-{hidden}-3 difference net, {} samples, two threads",
        a.samples
    );
    figures.push(gradient_figure(
        &pb, &name, r, best, 2, &net, &batch, &mut ws,
    ));

    // Setup II's network: 15 inputs, plain (no difference inputs), on its 5000 samples.
    let land_teacher = Mlp::new(&[15, hidden, 3], 98)?;
    let (ins, outs) = samples(&land_teacher, 5000, 4);
    let mut land = Mlp::new(&[15, hidden, 3], 4)?;
    land.fit_normalisation(&ins, &outs);
    let land_batch = Batch::new(&land.normalise_inputs(&ins), &land.normalise_outputs(&outs));
    for threads in [1, 2] {
        let name = format!(
            "cost+gradient, 15-{hidden}-3 plain net (Setup II), 5000 samples, {}",
            ["one thread", "two threads"][threads - 1]
        );
        figures.push(gradient_figure(
            &pb,
            &name,
            r,
            best,
            threads,
            &land,
            &land_batch,
            &mut ws,
        ));
    }

    // A retrain as the loop makes them: warm, from the network trained on the samples before,
    // a tenth of which have been replaced by new ones.
    let (ins, outs) = samples(&teacher, a.train_samples, 2);
    let mut start = reach_net(hidden, 2)?;
    start.fit_normalisation(&ins, &outs);
    let (x, t) = (start.normalise_inputs(&ins), start.normalise_outputs(&outs));
    let settings = reach_train_config(&run);
    train(
        &mut start,
        &x,
        &t,
        &TrainConfig {
            max_iters: 300,
            ..settings
        },
    );
    let (mut ins, mut outs) = (ins, outs);
    let (new_ins, new_outs) = samples(&teacher, a.train_samples / 10, 3);
    for (k, (i, o)) in new_ins.into_iter().zip(new_outs).enumerate() {
        ins[k * 10] = i;
        outs[k * 10] = o;
    }
    start.fit_normalisation(&ins, &outs);
    let (x, t) = (start.normalise_inputs(&ins), start.normalise_outputs(&outs));
    let mut retrains = Vec::new();
    for (name, cfg) in [
        ("the run file's", settings),
        (
            "CG, curvature 0.1, one thread",
            TrainConfig {
                method: Method::ConjugateGradient,
                line_curvature: 0.1,
                threads: 1,
                ..settings
            },
        ),
        (
            "CG, curvature 0.4",
            TrainConfig {
                method: Method::ConjugateGradient,
                line_curvature: 0.4,
                ..settings
            },
        ),
        (
            "L-BFGS 7, curvature 0.9",
            TrainConfig {
                method: Method::Lbfgs { memory: 7 },
                line_curvature: 0.9,
                ..settings
            },
        ),
        (
            "L-BFGS 7, curvature 0.4",
            TrainConfig {
                method: Method::Lbfgs { memory: 7 },
                line_curvature: 0.4,
                ..settings
            },
        ),
    ] {
        let mut report = None;
        figures.push(time(
            &pb,
            &format!(
                "retrain, {} samples, {} iterations, {name}",
                a.train_samples, cfg.max_iters
            ),
            "ms",
            1e3,
            r,
            1,
            || {
                let mut n = start.clone();
                report = Some(train(&mut n, &x, &t, &cfg));
            },
        ));
        let report = report.expect("timed at least once");
        retrains.push(Retrain {
            name: name.to_string(),
            iterations: report.iterations,
            evaluations: report.evaluations,
            cost_before: report.cost_before,
            cost_after: report.cost_after,
        });
    }

    let inputs: Vec<Vec<f64>> = ins.iter().take(1000).cloned().collect();
    figures.push(time(
        &pb,
        "inference, one input",
        "µs",
        1e6,
        r,
        inputs.len(),
        || {
            for i in &inputs {
                std::hint::black_box(net.eval(i));
            }
        },
    ));

    let frames = bench_frames();
    let calls = frames.len() * 20;
    figures.push(time(
        &pb,
        "blob, one 256² frame",
        "ms",
        1e3,
        r,
        calls,
        || {
            for _ in 0..20 {
                for f in &frames {
                    std::hint::black_box(gannet_vision::find_blob(f));
                }
            }
        },
    ));

    pb.finish_and_clear();
    let b = TrainBench { figures, retrains };
    println!("{}", table(&b));
    if let Some(p) = &a.json {
        std::fs::write(p, serde_json::to_string_pretty(&b)? + "\n")
            .map_err(|e| anyhow::anyhow!("writing {}: {e}", p.display()))?;
    }
    Ok(())
}

pub fn table(b: &TrainBench) -> String {
    let mut s = format!(
        "{:<72} {:>10} {:>10}\n",
        "figure (one call)", "min", "median"
    );
    for f in &b.figures {
        s += &format!(
            "{:<72} {:>7.4} {:<2} {:>7.4} {}\n",
            f.name, f.min, f.unit, f.median, f.unit
        );
    }
    for r in &b.retrains {
        s += &format!(
            "retrain, {:<31} {:>3} iterations, {:>3} evaluations, cost {:.4e} -> {:.4e}\n",
            r.name, r.iterations, r.evaluations, r.cost_before, r.cost_after
        );
    }
    s.trim_end().to_string()
}
