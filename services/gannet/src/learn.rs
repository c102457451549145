//! `gannet learn --from FILE.mcap`: a learner fed the observations of a recording, without a
//! bus: offline learning from what a run gathered. With the recorded run's settings it makes
//! the run's own weights, version for version, and says so; with others (`--set`, `--config`)
//! it is a new learner tried on the same samples.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};

use gannet_learner::{store, Learner};
use gannet_recording::Recording;
use gannet_schema::{decode, Observation, Weights};

use crate::config::{ControllerArg, RunFile};
use crate::setup::Setup;

#[derive(Debug, Clone, clap::Args)]
pub struct LearnArgs {
    /// The recording to learn from (`gannet record`, `gannet up --record`).
    #[arg(long, value_name = "FILE.mcap")]
    pub from: PathBuf,
    /// Where this learner keeps its state (bins and weights, as `gannet learner
    /// --state-dir`); it must not hold a learner's state already.
    #[arg(long, value_name = "DIR")]
    pub state_dir: PathBuf,
    /// A run file in place of the one the recording holds.
    #[arg(long = "config", short = 'c', value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Any setting over the run file, e.g. `--set learner.hidden=60` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Fail unless every weights version equals the recording's, bit for bit.
    #[arg(long)]
    pub check: bool,
}

/// Weights with what differs between two learners of the same samples left out: the header
/// (sequence and wall-clock stamp) and the incarnation's epoch.
pub fn content(w: &Weights) -> Weights {
    let mut w = w.clone();
    w.header = gannet_schema::Header {
        version: w.header.version,
        seq: 0,
        stamp_ns: 0,
    };
    w.epoch = 0;
    w
}

/// What the learner publishes on taking `o`, in order, as the learner service does: the
/// weights of a goal `o` ends, of learning within a goal, of goals closed as missed.
pub fn take(learner: &mut Learner, o: Observation) -> Vec<Weights> {
    let mut out = Vec::new();
    if let Some((goal, frames)) = learner.on_observation(o) {
        out.push(learner.learn(goal, &frames).0);
    }
    if learner.within_due().is_some() {
        if let Some((w, _)) = learner.learn_within() {
            out.push(w);
        }
    }
    if let Some(w) = learner.close_missing() {
        out.push(w);
    }
    out
}

/// How the weights made compare with the recording's.
#[derive(Debug, Clone, PartialEq)]
pub struct Agreement {
    pub made: usize,
    pub recorded: usize,
    /// Versions equal in everything but header and epoch, counted from the first.
    pub identical: usize,
    /// The first version that differs (or is missing on one side).
    pub first_difference: Option<u64>,
}

pub fn agreement(made: &[Weights], recorded: &[Weights]) -> Agreement {
    let identical = made
        .iter()
        .zip(recorded)
        .take_while(|(a, b)| content(a) == content(b))
        .count();
    let first_difference = (identical < made.len().max(recorded.len())).then(|| {
        made.get(identical)
            .or(recorded.get(identical))
            .map_or(0, |w| w.version)
    });
    Agreement {
        made: made.len(),
        recorded: recorded.len(),
        identical,
        first_difference,
    }
}

pub fn learn(a: LearnArgs) -> Result<()> {
    let rec = Recording::open(&a.from)?;
    let run = match (&a.config, rec.run_file()) {
        (Some(p), _) => RunFile::load(Some(p), &a.set)?,
        (None, Some(text)) => {
            RunFile::from_text(text, &format!("{}'s run file", a.from.display()), &a.set)?
        }
        (None, None) => bail!(
            "{}: the recording holds no run file (`gannet record` was not given the run's \
             flags); give the run's file with --config",
            a.from.display()
        ),
    };
    let setup = Setup::load(&run)?;
    if store::load(&a.state_dir)
        .with_context(|| format!("reading {}", a.state_dir.display()))?
        .is_some()
    {
        bail!(
            "{} holds a learner's state already; give a new --state-dir",
            a.state_dir.display()
        );
    }
    let cfg = setup.services(ControllerArg::Learned).learner;
    let id = cfg.identity(&setup.robot);
    let mut learner = Learner::new(cfg, None).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut observations = Vec::new();
    let mut recorded = Vec::new();
    let mut undecodable = 0u64;
    for m in rec.wire(None)? {
        let topic = gannet_schema::topic_of(&m.key).map(|t| t.name);
        match (m.ty.as_str(), topic) {
            ("Observation", Some("observation")) => match decode::<Observation>(&m.data) {
                Ok(o) => observations.push(o),
                Err(_) => undecodable += 1,
            },
            ("Weights", _) => match decode::<Weights>(&m.data) {
                Ok(w) => recorded.push(w),
                Err(_) => undecodable += 1,
            },
            _ => {}
        }
    }
    if observations.is_empty() {
        bail!(
            "{}: no observations on a vision/observation key to learn from",
            a.from.display()
        );
    }
    let pb = crate::play::bar(observations.len() as u32, false, "learn");
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>10} [{elapsed_precise}] {bar:40} {pos}/{len} observations, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let mut made = Vec::new();
    let n = observations.len();
    for o in observations {
        made.extend(take(&mut learner, o));
        pb.inc(1);
    }
    pb.finish_and_clear();
    std::fs::create_dir_all(&a.state_dir)
        .with_context(|| format!("creating {}", a.state_dir.display()))?;
    store::save(&a.state_dir, &id, &learner.state)
        .with_context(|| format!("saving the learner's state in {}", a.state_dir.display()))?;
    let g = agreement(&made, &recorded);
    println!(
        "{n} observations learned in {:.1} s: {} weights versions (the recording holds {}); \
         state in {}",
        t0.elapsed().as_secs_f64(),
        g.made,
        g.recorded,
        a.state_dir.display()
    );
    if undecodable > 0 {
        println!("{undecodable} recorded payloads did not decode and were left out");
    }
    match g.first_difference {
        None => println!(
            "every version equals the recording's, bit for bit ({} of {})",
            g.identical, g.recorded
        ),
        Some(v) => println!(
            "versions 1 to {} equal the recording's; version {v} is the first that differs",
            g.identical
        ),
    }
    if a.check && g.first_difference.is_some() {
        bail!(
            "--check: the weights differ from the recording's from version {}",
            g.first_difference.unwrap_or(0)
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(version: u64, cost: f64, epoch: u64) -> Weights {
        Weights {
            header: gannet_schema::Header::now(version),
            version,
            trained_through_goal: Some(version as u32),
            trained_through_frame: None,
            samples: 10,
            net: None,
            step_limit_rad: vec![0.1],
            setpoint_limit: vec![1.0],
            cost,
            observations: 5,
            missed_frames: 0,
            missed_goals: 0,
            epoch,
            world: Default::default(),
        }
    }

    #[test]
    fn weights_agree_but_for_header_and_epoch_and_the_first_difference_is_named() {
        let rec = [w(1, 0.5, 7), w(2, 0.25, 7), w(3, 0.125, 7)];
        let same = [w(1, 0.5, 9), w(2, 0.25, 9), w(3, 0.125, 9)];
        let g = agreement(&same, &rec);
        assert_eq!((g.identical, g.first_difference), (3, None));
        let other = [w(1, 0.5, 9), w(2, 0.3, 9), w(3, 0.125, 9)];
        assert_eq!(agreement(&other, &rec).first_difference, Some(2));
        let short = [w(1, 0.5, 9)];
        let g = agreement(&short, &rec);
        assert_eq!((g.identical, g.first_difference), (1, Some(2)));
    }
}
