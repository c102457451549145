//! `gannet sweep`: one `gannet up` per seed (in lockstep unless `--bus`), as many at once as
//! `--jobs`, each in its own process and run folder; then `sweep.json`, `sweep.svg` and the
//! table (the figures are [`gannet_experiment::sweep`]'s).

use std::collections::{BTreeMap, VecDeque};
use std::num::NonZeroUsize;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};

use gannet_experiment::sweep::{
    across, land_figures, reach_figures, table, write_sweep, Failed, RunFigures, Runs, SweepReport,
};
use gannet_experiment::{LandReport, Report};

use crate::config::SetupArg;
use crate::up::UpArgs;

#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    /// The seeds: ranges and single seeds, comma-separated (1-8, or 1-4,9,12-16).
    #[arg(long, default_value = "1-8")]
    pub seeds: String,
    /// More seeds, run the same way and reported beside the first in a table of their own
    /// (e.g. 9-16, kept out of tuning to show that a change holds beyond the seeds it was
    /// tuned on).
    #[arg(long, value_name = "SEEDS")]
    pub beside: Option<String>,
    /// Seeds run at once (default: one per core).
    #[arg(long, value_name = "N")]
    pub jobs: Option<NonZeroUsize>,
    /// Run each seed over Zenoh (`gannet up`) instead of in lockstep (`gannet up --no-bus`):
    /// the same records, more slowly.
    #[arg(long)]
    pub bus: bool,
    /// The longest a seed's run may take, in minutes; one that takes longer is stopped and
    /// counted as failed.
    #[arg(long, value_name = "MIN", default_value_t = 60.0)]
    pub seed_timeout: f64,
    /// The sweep's folder (default runs/sweep-<UTC date-time>/): a run folder per seed
    /// (seed-S/, its output in seed-S.log), sweep.json and sweep.svg.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Arguments for every seed's `gannet up`, after `--`: the setup, the goals, the run file,
    /// `--set`, … (e.g. `-- --setup land --noise-level 7`).
    #[arg(last = true, value_name = "UP ARGS")]
    pub up: Vec<String>,
}

/// The seeds of `--seeds`: comma-separated seeds and ranges A-B (A ≤ B), each seed once.
pub fn parse_seeds(s: &str) -> Result<Vec<u64>> {
    const MAX: usize = 10_000;
    let bad = |why: &str| anyhow::anyhow!("--seeds {s:?}: {why} (e.g. 1-8, or 1-4,9,12-16)");
    let mut seeds = Vec::new();
    for part in s.split(',').map(str::trim) {
        let num = |t: &str| {
            t.trim()
                .parse::<u64>()
                .map_err(|_| bad(&format!("{t:?} is not a seed")))
        };
        let (a, b) = match part.split_once('-') {
            Some((a, b)) => (num(a)?, num(b)?),
            None => (num(part)?, num(part)?),
        };
        if a > b {
            return Err(bad(&format!("the range {part} runs backwards")));
        }
        if (b - a) as usize >= MAX || seeds.len() + (b - a) as usize >= MAX {
            return Err(bad(&format!("more than {MAX} seeds")));
        }
        for seed in a..=b {
            if seeds.contains(&seed) {
                return Err(bad(&format!("seed {seed} is given twice")));
            }
            seeds.push(seed);
        }
    }
    Ok(seeds)
}

/// `gannet up` as the sweep's runs are given it: the arguments after `--`, parsed.
#[derive(Debug, Parser)]
#[command(name = "gannet up")]
struct UpOnly {
    #[command(flatten)]
    up: UpArgs,
}

/// The setup of the runs `up` describes; refuses what the sweep sets itself or cannot do.
pub fn check_up_args(up: &[String]) -> Result<SetupArg> {
    let parsed =
        UpOnly::try_parse_from(std::iter::once("gannet up".to_string()).chain(up.iter().cloned()))
            .map_err(|e| anyhow::anyhow!("the arguments after -- are `gannet up`'s: {e}"))?
            .up;
    let own = [
        (
            parsed.run.seed.is_some(),
            "--seed: the sweep gives each run its seed (--seeds)",
        ),
        (
            parsed.out.is_some(),
            "--out: the sweep puts each run in its folder (--out)",
        ),
        (
            parsed.no_bus,
            "--no-bus: the sweep runs in lockstep unless given --bus",
        ),
        (
            parsed.noise_sweep.is_some(),
            "--noise-sweep: a sweep runs one noise level (--noise-level L); sweep each level",
        ),
        (
            !parsed.listen.is_empty(),
            "--listen: runs played at once cannot share an endpoint",
        ),
    ];
    if let Some((_, why)) = own.iter().find(|o| o.0) {
        bail!("after --, {why}");
    }
    Ok(parsed.run_file()?.setup)
}

/// One `gannet up` of many: its seed, the arguments it adds, its run folder and log.
#[derive(Debug, Clone)]
pub struct Job {
    pub seed: u64,
    pub up: Vec<String>,
    pub run: PathBuf,
    pub log: PathBuf,
}

/// How the jobs of a sweep run: in lockstep or over Zenoh, how many at once, each within
/// its deadline.
#[derive(Debug, Clone, Copy)]
pub struct Pool {
    pub bus: bool,
    pub workers: usize,
    pub deadline: Duration,
}

/// Runs `jobs`, `pool.workers` at once, each to its end or its deadline; per job (in order),
/// what `read` makes of its run folder, or why it failed. `done` is told each job's index,
/// and whether it went well, as it ends.
pub fn run_jobs<T: Send>(
    exe: &Path,
    jobs: &[Job],
    pool: Pool,
    read: impl Fn(&Job) -> Result<T> + Sync,
    done: impl Fn(usize, bool) + Sync,
) -> Vec<Result<T, String>> {
    let queue = Mutex::new((0..jobs.len()).collect::<VecDeque<usize>>());
    let results = Mutex::new(BTreeMap::<usize, Result<T, String>>::new());
    std::thread::scope(|s| {
        for _ in 0..pool.workers.max(1) {
            s.spawn(|| {
                // The queue's lock is held only to take a job, not while it runs.
                let next = || queue.lock().ok()?.pop_front();
                while let Some(k) = next() {
                    let j = &jobs[k];
                    let played = run_seed(exe, j, pool).and_then(|()| read(j));
                    done(k, played.is_ok());
                    if let Ok(mut r) = results.lock() {
                        r.insert(k, played.map_err(|e| format!("{e:#}")));
                    }
                }
            });
        }
    });
    let mut results = results.into_inner().unwrap_or_default();
    (0..jobs.len())
        .map(|k| results.remove(&k).unwrap_or_else(|| Err("not run".into())))
        .collect()
}

/// One job's `gannet up`, to its end or its deadline; its output in the job's log.
fn run_seed(exe: &Path, job: &Job, pool: Pool) -> Result<()> {
    let (seed, run, log, deadline) = (job.seed, &job.run, &job.log, pool.deadline);
    let f = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
    let mut c = Command::new(exe);
    c.arg("up")
        .arg("--quiet")
        .arg("--seed")
        .arg(seed.to_string())
        .arg("--out")
        .arg(run);
    if !pool.bus {
        c.arg("--no-bus");
    }
    c.args(&job.up)
        .stdin(Stdio::null())
        .stdout(Stdio::from(f.try_clone()?))
        .stderr(Stdio::from(f));
    let mut child = c.spawn().context("starting gannet up")?;
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s;
        }
        if t0.elapsed() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            bail!(
                "stopped after {:.0} min (--seed-timeout)",
                deadline.as_secs_f64() / 60.0
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    if !status.success() {
        let text = std::fs::read_to_string(log).unwrap_or_default();
        let last = text
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("");
        bail!("gannet up ended with {status}: {last}");
    }
    Ok(())
}

fn read<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a gannet report", path.display()))
}

/// A seed's report, of either setup.
enum Played {
    Reach(Report),
    Land(LandReport),
}

impl Played {
    fn figures(&self) -> RunFigures {
        match self {
            Self::Reach(r) => reach_figures(r),
            Self::Land(r) => land_figures(r),
        }
    }
}

/// `gannet sweep`.
pub fn sweep(a: SweepArgs) -> Result<()> {
    let seeds = parse_seeds(&a.seeds)?;
    let beside = match &a.beside {
        Some(b) => parse_seeds(b)
            .map_err(|e| anyhow::anyhow!("{}", e.to_string().replacen("--seeds", "--beside", 1)))?,
        None => Vec::new(),
    };
    if let Some(s) = beside.iter().find(|s| seeds.contains(s)) {
        bail!("--beside: seed {s} is in --seeds too");
    }
    let all: Vec<u64> = seeds.iter().chain(&beside).copied().collect();
    let setup = check_up_args(&a.up)?;
    if !(a.seed_timeout.is_finite() && a.seed_timeout > 0.0) {
        bail!("--seed-timeout {}: want minutes above 0", a.seed_timeout);
    }
    let deadline = Duration::from_secs_f64(a.seed_timeout * 60.0);
    let jobs = a
        .jobs
        .map_or_else(
            || std::thread::available_parallelism().map_or(1, NonZeroUsize::get),
            NonZeroUsize::get,
        )
        .min(all.len());
    let out = crate::play::named_folder(a.out.as_deref(), "sweep", "sweep.json")?;
    let exe = std::env::current_exe().context("finding the gannet binary")?;

    let pb = if a.quiet {
        ProgressBar::hidden()
    } else {
        let pb = ProgressBar::new(all.len() as u64);
        pb.set_style(
            ProgressStyle::with_template(
                "sweep [{elapsed_precise}] {bar:40} {pos}/{len} seeds, eta {eta} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        pb
    };
    let t0 = Instant::now();
    let jobs_list: Vec<Job> = all
        .iter()
        .map(|&seed| Job {
            seed,
            up: a.up.clone(),
            run: out.join(format!("seed-{seed}")),
            log: out.join(format!("seed-{seed}.log")),
        })
        .collect();
    let pool = Pool {
        bus: a.bus,
        workers: jobs,
        deadline,
    };
    let results = run_jobs(
        &exe,
        &jobs_list,
        pool,
        |j| {
            let report = j.run.join("report.json");
            Ok(match setup {
                SetupArg::Reach => Played::Reach(read(&report)?),
                SetupArg::Land => Played::Land(read(&report)?),
            })
        },
        |k, ok| {
            let seed = all[k];
            pb.set_message(if ok {
                format!("seed {seed} done")
            } else {
                format!("seed {seed} failed")
            });
            pb.inc(1);
        },
    );
    pb.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();

    let mut failed = Vec::new();
    let mut played = Vec::new();
    for (job, result) in jobs_list.iter().zip(&results) {
        match result {
            Ok(p) => played.push((job.seed, p)),
            Err(why) => failed.push(Failed {
                seed: job.seed,
                why: why.clone(),
                log: job.log.display().to_string(),
            }),
        }
    }
    let of = |group: &[u64]| {
        played
            .iter()
            .filter(|(s, _)| group.contains(s))
            .map(|(s, p)| (*s, *p))
            .collect::<Vec<_>>()
    };
    let figures_of = |group: &[u64]| {
        across(
            &of(group)
                .iter()
                .map(|(s, p)| (*s, p.figures()))
                .collect::<Vec<_>>(),
        )
    };
    let report = SweepReport {
        setup: setup.name().into(),
        seeds: seeds.clone(),
        beside: beside.clone(),
        up_args: a.up.clone(),
        bus: a.bus,
        jobs,
        wall_s,
        figures: figures_of(&seeds),
        beside_figures: figures_of(&beside),
        failed,
    };
    // The plot shows the first seeds' curves.
    let first = of(&seeds);
    let runs = match setup {
        SetupArg::Reach => Runs::Reach(
            first
                .iter()
                .filter_map(|(_, p)| match p {
                    Played::Reach(r) => Some(r),
                    Played::Land(_) => None,
                })
                .collect(),
        ),
        SetupArg::Land => Runs::Land(
            first
                .iter()
                .filter_map(|(_, p)| match p {
                    Played::Land(r) => Some(r),
                    Played::Reach(_) => None,
                })
                .collect(),
        ),
    };
    write_sweep(&out, &report, &runs)?;
    print!("{}", table(&report));
    println!(
        "{} seeds, {} at a time, in {:.1} s; sweep.json, sweep.svg and a run folder per seed in {}",
        all.len(),
        jobs,
        wall_s,
        out.display()
    );
    if !report.failed.is_empty() {
        let which: Vec<String> = report.failed.iter().map(|f| f.seed.to_string()).collect();
        bail!(
            "{} of {} seeds failed (seeds {}); their logs are named above",
            report.failed.len(),
            all.len(),
            which.join(", ")
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_ranges_and_single_seeds() {
        assert_eq!(parse_seeds("1-4").unwrap(), vec![1, 2, 3, 4]);
        assert_eq!(parse_seeds("1-2, 9,12-13").unwrap(), vec![1, 2, 9, 12, 13]);
        assert_eq!(parse_seeds("7").unwrap(), vec![7]);
        for (bad, says) in [
            ("3-1", "backwards"),
            ("1-3,2", "twice"),
            ("a", "not a seed"),
            ("", "not a seed"),
            ("1-", "not a seed"),
            ("0-99999", "more than"),
        ] {
            let e = parse_seeds(bad).unwrap_err().to_string();
            assert!(e.contains(says) && e.contains("--seeds"), "{bad}: {e}");
        }
    }

    #[test]
    fn what_the_sweep_sets_itself_is_refused_after_the_dashes() {
        let args = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(check_up_args(&args(&[])).unwrap(), SetupArg::Reach);
        assert_eq!(
            check_up_args(&args(&["--setup", "land", "--goals", "5"])).unwrap(),
            SetupArg::Land
        );
        for (bad, says) in [
            (&["--seed", "3"][..], "--seeds"),
            (&["--out", "x"], "--out"),
            (&["--no-bus"], "--bus"),
            (
                &["--setup", "land", "--noise-sweep", "0:8"],
                "--noise-level",
            ),
            (&["-l", "tcp/127.0.0.1:7447"], "endpoint"),
            (&["--goals", "x"], "`gannet up`'s"),
            (&["--set", "learner.hidden=0"], "hidden"),
        ] {
            let e = format!("{:#}", check_up_args(&args(bad)).unwrap_err());
            assert!(e.contains(says), "{bad:?}: {e}");
        }
    }
}
