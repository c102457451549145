//! `gannet compare`: the same seeds and scenes with each controller (Setup I), clean and
//! under camera noise, one `gannet up` per controller, condition and seed (the pool of
//! [`crate::sweep`]); then `compare.json`, `compare.svg` and the table (the figures are
//! [`gannet_experiment::compare`]'s).

use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use gannet_experiment::compare::{
    compare_table, write_compare, Column, CompareReport, FailedRun, Lines,
};
use gannet_experiment::sweep::{across, reach_figures, Failed};
use gannet_experiment::Report;

use crate::config::{ControllerArg, SetupArg};
use crate::sweep::{check_up_args, parse_seeds, run_jobs, Job, Pool};

#[derive(Debug, Clone, clap::Args)]
pub struct CompareArgs {
    /// The seeds: ranges and single seeds, comma-separated.
    #[arg(long, default_value = "1-3")]
    pub seeds: String,
    /// The controllers, comma-separated: learned, broyden, ibvs, oracle (the floor).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "learned,broyden,ibvs,oracle"
    )]
    pub controllers: Vec<ControllerArg>,
    /// The camera noise of the second condition: the centroid's standard deviation, pixels
    /// (with --noise-area 0 too, no noisy condition is run).
    #[arg(long, value_name = "PX", default_value_t = 1.0)]
    pub noise_px: f64,
    /// The camera noise of the second condition: the area's relative standard deviation.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.02)]
    pub noise_area: f64,
    /// Runs played at once (default: one per core).
    #[arg(long, value_name = "N")]
    pub jobs: Option<NonZeroUsize>,
    /// The longest a run may take, in minutes; one that takes longer is stopped and counted
    /// as failed.
    #[arg(long, value_name = "MIN", default_value_t = 60.0)]
    pub seed_timeout: f64,
    /// The comparison's folder (default runs/compare-<UTC date-time>/): a run folder per
    /// controller, condition and seed (CONTROLLER-CONDITION-sSEED/, its output beside it in
    /// .log), compare.json and compare.svg.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Arguments for every run's `gannet up`, after `--`: the robot, the goals, the run
    /// file, `--set`, … (e.g. `-- --robot kuka_kr6`).
    #[arg(last = true, value_name = "UP ARGS")]
    pub up: Vec<String>,
}

/// One condition: its name and the settings it adds.
struct Condition {
    name: String,
    set: Vec<String>,
}

fn conditions(a: &CompareArgs) -> Result<Vec<Condition>> {
    for (flag, v) in [("--noise-px", a.noise_px), ("--noise-area", a.noise_area)] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("{flag} {v}: want a standard deviation of 0 or more");
        }
    }
    let mut c = vec![Condition {
        name: "clean".into(),
        set: Vec::new(),
    }];
    if a.noise_px > 0.0 || a.noise_area > 0.0 {
        c.push(Condition {
            name: format!("noise {} px, {}% area", a.noise_px, a.noise_area * 100.0),
            set: vec![
                "--set".into(),
                format!("reach.experiment.noise_px={}", a.noise_px),
                "--set".into(),
                format!("reach.experiment.noise_area={}", a.noise_area),
            ],
        });
    }
    Ok(c)
}

/// What a run of `controller` is given beside the user's arguments: its controller, no
/// oracle floor after it (the oracle has a column of its own), and, for all but the learned
/// controller, no training (nothing uses the weights).
fn controller_args(controller: ControllerArg) -> Vec<String> {
    let mut v = vec![
        "--controller".into(),
        controller.name().into(),
        "--set".into(),
        "reach.experiment.oracle_goals=0".into(),
    ];
    if controller != ControllerArg::Learned {
        v.extend(["--set".into(), "learner.train_iters=0".into()]);
    }
    v
}

/// `gannet compare`.
pub fn compare(a: CompareArgs) -> Result<()> {
    let seeds = parse_seeds(&a.seeds)?;
    if a.controllers.is_empty() {
        bail!("--controllers: name at least one (learned, broyden, ibvs, oracle)");
    }
    let mut controllers = Vec::new();
    for c in &a.controllers {
        if controllers.contains(c) {
            bail!("--controllers: {} is named twice", c.name());
        }
        controllers.push(*c);
    }
    if check_up_args(&a.up)? != SetupArg::Reach {
        bail!("after --: gannet compare compares Setup I (reach) controllers; Setup II has only the learned one");
    }
    for own in ["--controller", "--noise-level"] {
        if a.up
            .iter()
            .any(|u| u == own || u.starts_with(&format!("{own}=")))
        {
            bail!("after --, {own}: the comparison sets it itself (--controllers, --noise-px, --noise-area)");
        }
    }
    if !(a.seed_timeout.is_finite() && a.seed_timeout > 0.0) {
        bail!("--seed-timeout {}: want minutes above 0", a.seed_timeout);
    }
    let conds = conditions(&a)?;
    let out = crate::play::named_folder(a.out.as_deref(), "compare", "compare.json")?;
    let exe = std::env::current_exe().context("finding the gannet binary")?;

    // Every run: (controller, condition) × seed.
    let mut jobs = Vec::new();
    let mut labels = Vec::new();
    for &c in &controllers {
        for (k, cond) in conds.iter().enumerate() {
            let tag = if k == 0 { "clean" } else { "noise" };
            for &seed in &seeds {
                let name = format!("{}-{tag}-s{seed}", c.name());
                let mut up = a.up.clone();
                up.extend(controller_args(c));
                up.extend(cond.set.iter().cloned());
                jobs.push(Job {
                    seed,
                    up,
                    run: out.join(&name),
                    log: out.join(format!("{name}.log")),
                });
                labels.push((c, k));
            }
        }
    }
    let workers = a
        .jobs
        .map_or_else(
            || std::thread::available_parallelism().map_or(1, NonZeroUsize::get),
            NonZeroUsize::get,
        )
        .min(jobs.len());
    let pb = if a.quiet {
        ProgressBar::hidden()
    } else {
        let pb = ProgressBar::new(jobs.len() as u64);
        pb.set_style(
            ProgressStyle::with_template(
                "compare [{elapsed_precise}] {bar:40} {pos}/{len} runs, eta {eta} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        pb
    };
    let t0 = Instant::now();
    let pool = Pool {
        bus: false,
        workers,
        deadline: Duration::from_secs_f64(a.seed_timeout * 60.0),
    };
    let results = run_jobs(
        &exe,
        &jobs,
        pool,
        |j| {
            let path = j.run.join("report.json");
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            serde_json::from_str::<Report>(&text)
                .with_context(|| format!("{}: not a gannet report", path.display()))
        },
        |k, ok| {
            pb.set_message(format!(
                "{} {}",
                jobs[k]
                    .run
                    .file_name()
                    .and_then(|n| n.to_str())
                    .unwrap_or(""),
                if ok { "done" } else { "failed" }
            ));
            pb.inc(1);
        },
    );
    pb.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();

    let mut columns = Vec::new();
    let mut failed = Vec::new();
    let mut panels: Vec<(String, Lines<'_>)> =
        conds.iter().map(|c| (c.name.clone(), Vec::new())).collect();
    let mut robot = String::new();
    for &c in &controllers {
        for (k, cond) in conds.iter().enumerate() {
            let mut per_seed = Vec::new();
            let mut runs = Vec::new();
            for ((job, result), _) in jobs
                .iter()
                .zip(&results)
                .zip(&labels)
                .filter(|(_, l)| **l == (c, k))
            {
                match result {
                    Ok(r) => {
                        robot.clone_from(&r.robot);
                        per_seed.push((job.seed, reach_figures(r)));
                        runs.push(r);
                    }
                    Err(why) => failed.push(FailedRun {
                        controller: c.name().into(),
                        condition: cond.name.clone(),
                        failed: Failed {
                            seed: job.seed,
                            why: why.clone(),
                            log: job.log.display().to_string(),
                        },
                    }),
                }
            }
            columns.push(Column {
                controller: c.name().into(),
                condition: cond.name.clone(),
                figures: across(&per_seed),
            });
            panels[k].1.push((c.name().to_string(), runs));
        }
    }
    let report = CompareReport {
        robot,
        seeds: seeds.clone(),
        controllers: controllers.iter().map(|c| c.name().to_string()).collect(),
        conditions: conds.iter().map(|c| c.name.clone()).collect(),
        up_args: a.up.clone(),
        jobs: workers,
        wall_s,
        columns,
        failed,
    };
    write_compare(&out, &report, &panels)?;
    print!("{}", compare_table(&report));
    println!(
        "{} runs, {} at a time, in {:.1} s; compare.json, compare.svg and a run folder per run in {}",
        jobs.len(),
        workers,
        wall_s,
        out.display()
    );
    if !report.failed.is_empty() {
        bail!(
            "{} of {} runs failed; their logs are named above",
            report.failed.len(),
            jobs.len()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        a: CompareArgs,
    }

    fn args(v: &[&str]) -> CompareArgs {
        Cli::try_parse_from(std::iter::once("compare").chain(v.iter().copied()))
            .expect("parses")
            .a
    }

    #[test]
    fn what_the_comparison_sets_itself_is_refused() {
        for (bad, says) in [
            (&["--", "--controller", "oracle"][..], "--controllers"),
            (&["--", "--setup", "land"], "Setup II"),
            (&["--controllers", "learned,learned"], "twice"),
            (&["--noise-px=-1"], "--noise-px"),
            (&["--seeds", "3-1"], "backwards"),
        ] {
            let e = format!("{:#}", compare(args(bad)).unwrap_err());
            assert!(e.contains(says), "{bad:?}: {e}");
        }
    }

    #[test]
    fn the_noisy_condition_sets_both_noises_and_is_left_out_at_zero() {
        let c = conditions(&args(&["--noise-px", "2", "--noise-area", "0.05"])).unwrap();
        assert_eq!(c.len(), 2);
        assert!(c[1]
            .set
            .contains(&"reach.experiment.noise_px=2".to_string()));
        assert!(c[1]
            .set
            .contains(&"reach.experiment.noise_area=0.05".to_string()));
        let clean = conditions(&args(&["--noise-px", "0", "--noise-area", "0"])).unwrap();
        assert_eq!(clean.len(), 1);
        // Only the learned controller trains.
        assert!(!controller_args(ControllerArg::Learned).contains(&"learner.train_iters=0".into()));
        assert!(controller_args(ControllerArg::Ibvs).contains(&"learner.train_iters=0".into()));
    }
}
