//! The run file: everything a run is made of, typed and documented (`gannet config print`
//! writes it with its defaults and a comment on every setting).
//!
//! Settings every setup shares sit in a section per service (`[controller]`, `[learner]`,
//! `[vision]`); a setup's own sit under its name, one table per role (`[reach.learner]`,
//! `[land.controller]`, …). Values are range-checked as they are parsed ([`crate::checked`]),
//! so an error names the setting and its line. A few settings people change from the
//! command line override the file (`gannet up --goals`, `--seed`, …), and any other with
//! `--set section.key=value`.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::checked::{
    Capacity, Count, Fraction, Hidden, NonNegative, Number, Patience, Positive, Ratio, Size,
    Threads,
};

/// The commented run file with every default (what `gannet config print` prints).
pub const TEMPLATE: &str = include_str!("run.toml");

/// Which task a run plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SetupArg {
    /// Setup I: reach a chosen view of the object, look and move.
    #[default]
    Reach,
    /// Setup II: land on objects of unknown size at a chosen time, by time-to-contact.
    Land,
}

impl SetupArg {
    pub fn name(self) -> &'static str {
        match self {
            Self::Reach => "reach",
            Self::Land => "land",
        }
    }
}

/// Which controller drives the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ControllerArg {
    /// The learned network (the product).
    #[default]
    Learned,
    /// True kinematics and camera on the measured observation: the floor perception allows
    /// (Setup I only).
    Oracle,
    /// A peer: uncalibrated visual servoing, the image Jacobian estimated on line by
    /// Broyden's update (Setup I only; settings in `reach.broyden`).
    Broyden,
    /// A peer: image-based visual servoing with the calibrated model (URDF, camera mount,
    /// focal length, the disc's size), as ViSP's vpServo (Setup I only; settings in
    /// `reach.ibvs`).
    Ibvs,
}

impl ControllerArg {
    /// Its name in the run file, on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Learned => "learned",
            Self::Oracle => "oracle",
            Self::Broyden => "broyden",
            Self::Ibvs => "ibvs",
        }
    }
}

/// How the reaching network sees the object's area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AreaArg {
    /// ξA as it is (the paper).
    Raw,
    /// 1/√ξA, linear in depth.
    #[default]
    InvSqrt,
}

/// How a retrain optimises the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OptimizerArg {
    /// Polak–Ribière conjugate gradient with Powell restarts (the paper).
    #[default]
    Cg,
    /// L-BFGS.
    Lbfgs,
}

/// A whole run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunFile {
    pub setup: SetupArg,
    pub seed: u64,
    /// Goals to play; by default 1200 reaching, 200 landing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goals: Option<Count>,
    /// Seconds without progress (no new observation or truth) after which the experiment
    /// stops, says who the loop waits on, writes the report of the goals played and exits
    /// non-zero ("inf": never).
    pub stall_timeout_s: Patience,
    pub robot: RobotSection,
    pub controller: ControllerSection,
    pub learner: LearnerSection,
    pub vision: VisionSection,
    pub reach: Reach,
    pub land: Land,
}

impl Default for RunFile {
    fn default() -> Self {
        Self {
            setup: SetupArg::Reach,
            seed: 1,
            goals: None,
            stall_timeout_s: Patience::new(60.0).unwrap_or_else(|_| unreachable!()),
            robot: RobotSection::default(),
            controller: ControllerSection::default(),
            learner: LearnerSection::default(),
            vision: VisionSection::default(),
            reach: Reach::default(),
            land: Land::default(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotSection {
    /// A built-in arm's name, or a URDF's path (relative to the run file).
    pub urdf: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile: Option<PathBuf>,
    pub profile_dirs: Vec<PathBuf>,
}

impl Default for RobotSection {
    fn default() -> Self {
        Self {
            urdf: gannet_sim::builtin::DEFAULT_ROBOT.into(),
            profile: None,
            profile_dirs: Vec::new(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerSection {
    pub policy: ControllerArg,
    pub learner_grace_s: NonNegative,
    pub learner_stall_s: Patience,
}

impl Default for ControllerSection {
    fn default() -> Self {
        Self {
            policy: ControllerArg::Learned,
            learner_grace_s: nn(5.0),
            learner_stall_s: Patience::new(30.0).unwrap_or_else(|_| unreachable!()),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnerSection {
    pub hidden: Hidden,
    pub train_iters: u64,
    pub optimizer: OptimizerArg,
    pub lbfgs_memory: Count,
    pub threads: Threads,
}

impl Default for LearnerSection {
    fn default() -> Self {
        Self {
            hidden: Hidden::new(40).unwrap_or_else(|_| unreachable!()),
            train_iters: 25,
            optimizer: OptimizerArg::Cg,
            lbfgs_memory: Count::new(7).unwrap_or_else(|_| unreachable!()),
            threads: Threads::new(2).unwrap_or_else(|_| unreachable!()),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VisionSection {
    pub observation_cache: Capacity,
}

impl Default for VisionSection {
    fn default() -> Self {
        Self {
            observation_cache: capacity(50_000),
        }
    }
}

/// Setup I.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Reach {
    pub area_feature: AreaArg,
    pub controller: ReachController,
    pub learner: ReachLearner,
    pub experiment: ReachExperiment,
    pub broyden: ReachBroyden,
    pub ibvs: ReachIbvs,
}

/// The Broyden peer's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachBroyden {
    pub gain: Positive,
    pub damping: NonNegative,
    pub max_step_rad: Positive,
    pub explore_rad: Positive,
    pub rate: Fraction,
    pub learn_above_rad: NonNegative,
}

impl Default for ReachBroyden {
    fn default() -> Self {
        Self {
            gain: pos(0.9),
            damping: nn(0.0),
            max_step_rad: pos(0.4),
            explore_rad: pos(0.05),
            rate: Fraction::new(0.3).unwrap_or_else(|_| unreachable!()),
            learn_above_rad: nn(0.01),
        }
    }
}

/// The IBVS peer's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachIbvs {
    pub gain: Positive,
    pub damping: NonNegative,
    pub max_step_rad: Positive,
    pub interaction: InteractionArg,
}

impl Default for ReachIbvs {
    fn default() -> Self {
        Self {
            gain: pos(0.8),
            damping: nn(0.0),
            max_step_rad: pos(0.35),
            interaction: InteractionArg::Current,
        }
    }
}

/// Where the IBVS peer takes its interaction matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InteractionArg {
    #[default]
    Current,
    Desired,
    Mean,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachController {
    pub explore_rad: Positive,
}

impl Default for ReachController {
    fn default() -> Self {
        Self {
            explore_rad: pos(0.05),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachLearner {
    pub line_curvature: Fraction,
    pub plain_network: bool,
    pub step_min_rad: Positive,
    pub step_growth: Positive,
    pub step_max_rad: Positive,
    pub setpoint_growth: Positive,
    pub bins_xi: Count,
    pub bins_area: Count,
    pub bins_joint: Count,
    pub bins_end: u32,
    pub max_samples: Capacity,
    pub pairs_per_goal: Capacity,
    pub train_samples: Capacity,
    pub surprise: NonNegative,
    pub surprise_median: NonNegative,
    pub surprise_median_alone: NonNegative,
    pub surprise_turned: Ratio,
    pub askew_deg: NonNegative,
    pub askew_lasting_deg: NonNegative,
    pub turned_ratio: Ratio,
    pub turned_ratio_loose: Ratio,
    pub turned_map_deg: NonNegative,
    pub after_change_goals: u32,
    pub after_change_iters: Count,
    pub fine_after_change_goals: u32,
    pub min_spread: Ratio,
    pub weight_decay: NonNegative,
    pub decay_samples: NonNegative,
    pub late_decay: NonNegative,
    pub late_decay_samples: NonNegative,
}

impl Default for ReachLearner {
    fn default() -> Self {
        Self {
            line_curvature: Fraction::new(0.4).unwrap_or_else(|_| unreachable!()),
            plain_network: false,
            step_min_rad: pos(0.05),
            step_growth: pos(1.5),
            step_max_rad: pos(1.0),
            setpoint_growth: pos(1.5),
            bins_xi: count(8),
            bins_area: count(8),
            bins_joint: count(8),
            bins_end: 8,
            max_samples: capacity(30_000),
            pairs_per_goal: capacity(600),
            train_samples: capacity(2500),
            surprise: nn(30.0),
            surprise_median: nn(60.0),
            surprise_median_alone: nn(0.0),
            surprise_turned: Ratio::new(0.5).unwrap_or_else(|_| unreachable!()),
            askew_deg: nn(30.0),
            askew_lasting_deg: nn(15.0),
            turned_ratio: Ratio::new(0.4).unwrap_or_else(|_| unreachable!()),
            turned_ratio_loose: Ratio::new(0.5).unwrap_or_else(|_| unreachable!()),
            turned_map_deg: nn(30.0),
            after_change_goals: 0,
            after_change_iters: count(25),
            fine_after_change_goals: 100,
            min_spread: Ratio::new(0.01).unwrap_or_else(|_| unreachable!()),
            weight_decay: nn(1e-4),
            decay_samples: nn(1000.0),
            late_decay: nn(3e-5),
            late_decay_samples: nn(4000.0),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachExperiment {
    pub max_steps: Count,
    pub rotate_camera_at: u32,
    pub rotate_camera_deg: f64,
    pub oracle_goals: u32,
    pub noise_px: NonNegative,
    pub noise_area: NonNegative,
}

impl Default for ReachExperiment {
    fn default() -> Self {
        Self {
            max_steps: count(5),
            rotate_camera_at: 800,
            rotate_camera_deg: 45.0,
            oracle_goals: 100,
            noise_px: nn(0.0),
            noise_area: nn(0.0),
        }
    }
}

/// Setup II.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Land {
    pub window: Size,
    pub order: Size,
    pub learn_every: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub learn_within: Option<u32>,
    pub controller: LandController,
    pub learner: LandLearner,
    pub experiment: LandExperiment,
}

impl Default for Land {
    fn default() -> Self {
        Self {
            window: size(3),
            order: size(2),
            learn_every: 10,
            learn_within: None,
            controller: LandController::default(),
            learner: LandLearner::default(),
            experiment: LandExperiment::default(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LandController {
    pub gain: Fraction,
    pub brake: f64,
    pub brake_ahead: NonNegative,
    pub finish_ticks: u32,
    pub end_memory: Positive,
    pub end_frames: usize,
    pub explore_rad_s2: f64,
    pub explore_hold_ticks: f64,
}

impl Default for LandController {
    fn default() -> Self {
        Self {
            gain: Fraction::new(1.0).unwrap_or_else(|_| unreachable!()),
            brake: 0.2,
            brake_ahead: nn(1.5),
            finish_ticks: 5,
            end_memory: pos(5.0),
            end_frames: 10,
            explore_rad_s2: 3.0,
            explore_hold_ticks: 5.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LandLearner {
    pub smooth: usize,
    pub smooth_clean: usize,
    pub clean_above: Number,
    pub train_iters_clean: u64,
    pub within_work: u64,
    pub line_curvature: Fraction,
    pub weight_decay: NonNegative,
    pub decay_samples: NonNegative,
    pub relabel: NonNegative,
    pub bins_now: Count,
    pub bins_after: Count,
    pub bins_joint: Count,
}

impl Default for LandLearner {
    fn default() -> Self {
        Self {
            smooth: 3,
            smooth_clean: 2,
            clean_above: Number::new(1.75).unwrap_or_else(|_| unreachable!()),
            train_iters_clean: 80,
            within_work: 10_000,
            line_curvature: Fraction::new(0.1).unwrap_or_else(|_| unreachable!()),
            weight_decay: nn(1e-4),
            decay_samples: nn(1000.0),
            relabel: nn(2.0),
            bins_now: count(8),
            bins_after: count(8),
            bins_joint: count(8),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LandExperiment {
    pub noise_level: NonNegative,
}

impl Default for LandExperiment {
    fn default() -> Self {
        Self {
            noise_level: nn(0.0),
        }
    }
}

fn nn(v: f64) -> NonNegative {
    NonNegative::new(v).unwrap_or_else(|_| unreachable!())
}
fn pos(v: f64) -> Positive {
    Positive::new(v).unwrap_or_else(|_| unreachable!())
}
fn count(v: u32) -> Count {
    Count::new(v).unwrap_or_else(|_| unreachable!())
}
fn size(v: usize) -> Size {
    Size::new(v).unwrap_or_else(|_| unreachable!())
}
fn capacity(v: usize) -> Capacity {
    Capacity::new(v).unwrap_or_else(|_| unreachable!())
}

impl RunFile {
    /// Goals to play: as set, else the setup's default.
    pub fn goals(&self) -> u32 {
        self.goals.map(Count::get).unwrap_or(match self.setup {
            SetupArg::Reach => 1200,
            SetupArg::Land => 200,
        })
    }

    /// The run file at `path` (the defaults without one), with `sets` (`section.key=value`)
    /// applied over it. A relative URDF or profile path in the file is taken relative to the
    /// file's folder.
    pub fn load(path: Option<&Path>, sets: &[String]) -> Result<Self> {
        let (text, name) = match path {
            Some(p) => (
                std::fs::read_to_string(p)
                    .with_context(|| format!("reading the run file {}", p.display()))?,
                p.display().to_string(),
            ),
            None => (String::new(), "the defaults".to_string()),
        };
        let mut run = Self::from_text(&text, &name, sets)?;
        if let Some(dir) = path.and_then(Path::parent) {
            run.rebase(dir);
        }
        run.check()?;
        Ok(run)
    }

    /// The run file `text` (called `name` in errors), with `sets` applied over it; paths in
    /// it are taken as they are.
    pub fn from_text(text: &str, name: &str, sets: &[String]) -> Result<Self> {
        let mut run: Self =
            toml::from_str(text).with_context(|| format!("{name}: not a valid run file"))?;
        if !sets.is_empty() {
            let mut table: toml::Table = toml::from_str(text)?;
            for s in sets {
                set(&mut table, s)?;
            }
            let merged = toml::to_string(&table)?;
            run = toml::from_str(&merged)
                .with_context(|| format!("{name} with --set {}", sets.join(" --set ")))?;
        }
        run.check()?;
        Ok(run)
    }

    /// Paths in the file are relative to its folder.
    fn rebase(&mut self, dir: &Path) {
        let r = &mut self.robot;
        if matches!(
            gannet_sim::RobotSource::parse(&r.urdf),
            Ok(gannet_sim::RobotSource::File(_))
        ) && Path::new(&r.urdf).is_relative()
        {
            r.urdf = dir.join(&r.urdf).display().to_string();
        }
        if let Some(p) = r.profile.as_mut().filter(|p| p.is_relative()) {
            *p = dir.join(&*p);
        }
        for d in r.profile_dirs.iter_mut().filter(|d| d.is_relative()) {
            *d = dir.join(&*d);
        }
    }

    /// What no single value can say.
    pub fn check(&self) -> Result<()> {
        if self.land.window.get() <= self.land.order.get() {
            bail!(
                "land.window ({}) must be more than land.order ({})",
                self.land.window.get(),
                self.land.order.get()
            );
        }
        let deg = self.reach.experiment.rotate_camera_deg;
        if deg.is_nan() || deg.abs() > 360.0 {
            bail!("reach.experiment.rotate_camera_deg {deg}: want an angle within ±360");
        }
        let policy = self.controller.policy;
        if self.setup == SetupArg::Land && policy != ControllerArg::Learned {
            bail!(
                "controller.policy = {}: Setup II (land) has only the learned controller",
                policy.name()
            );
        }
        Ok(())
    }

    /// The file as `gannet config print` writes it for `setup`: every setting with its
    /// default and what it does.
    pub fn template(setup: SetupArg) -> String {
        TEMPLATE.replacen(
            "setup = \"reach\"",
            &format!("setup = \"{}\"", setup.name()),
            1,
        )
    }
}

/// The flags that say which run: the run file, `--set`, and the settings every process of a
/// run shares and people change from the command line.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RunArgs {
    /// The run file (TOML); `gannet config print` writes one with every default.
    #[arg(long = "config", short = 'c', value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Any setting of the run file, e.g. `--set learner.hidden=60` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Which task: reach (Setup I) or land (Setup II).
    #[arg(long, value_enum)]
    pub setup: Option<SetupArg>,
    /// Seed of the run: the same seed gives the same report.
    #[arg(long)]
    pub seed: Option<u64>,
    /// The arm: a built-in name (oscar6) or a URDF's path.
    #[arg(long, value_name = "NAME|URDF")]
    pub robot: Option<String>,
    /// The robot profile (default: beside the URDF, in [robot] profile_dirs, or built in).
    #[arg(long, value_name = "FILE")]
    pub profile: Option<PathBuf>,
}

impl RunArgs {
    /// The run file with these flags over it.
    pub fn run_file(&self) -> Result<RunFile> {
        let mut run = RunFile::load(self.config.as_deref(), &self.set)?;
        if let Some(s) = self.setup {
            run.setup = s;
        }
        if let Some(s) = self.seed {
            run.seed = s;
        }
        if let Some(r) = &self.robot {
            run.robot.urdf = r.clone();
        }
        if let Some(p) = &self.profile {
            run.robot.profile = Some(p.clone());
        }
        run.check()?;
        Ok(run)
    }
}

/// Applies `section.key=value` to `table`; the value is read as TOML (a bare word as a
/// string).
fn set(table: &mut toml::Table, s: &str) -> Result<()> {
    let (key, value) = s
        .split_once('=')
        .with_context(|| format!("--set {s:?}: want section.key=value"))?;
    let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.trim().to_string()));
    let parts: Vec<&str> = key.trim().split('.').collect();
    let (last, path) = parts
        .split_last()
        .with_context(|| format!("--set {s:?}: no key"))?;
    let mut t = table;
    for p in path {
        t = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()))
            .as_table_mut()
            .with_context(|| format!("--set {s:?}: {p} is a value, not a section"))?;
    }
    t.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_template_is_the_defaults_and_names_every_setting() {
        let parsed: RunFile = toml::from_str(TEMPLATE).unwrap();
        assert_eq!(parsed, RunFile::default());
        // Every setting the type has appears in the template (uncommented).
        fn keys(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
            for (k, v) in t {
                let k = format!("{prefix}{k}");
                match v {
                    toml::Value::Table(t) => keys(t, &format!("{k}."), out),
                    _ => out.push(k),
                }
            }
        }
        let (mut want, mut have) = (Vec::new(), Vec::new());
        keys(
            &toml::Table::try_from(RunFile::default()).unwrap(),
            "",
            &mut want,
        );
        keys(&toml::from_str(TEMPLATE).unwrap(), "", &mut have);
        want.sort();
        have.sort();
        assert_eq!(want, have);
        let land: RunFile = toml::from_str(&RunFile::template(SetupArg::Land)).unwrap();
        assert_eq!(land.setup, SetupArg::Land);
        assert_eq!(land.goals(), 200);
    }

    #[test]
    fn sets_override_and_errors_name_the_setting() {
        let r = RunFile::load(
            None,
            &[
                "learner.hidden=12".into(),
                "setup=land".into(),
                "land.learn_within = 3".into(),
            ],
        )
        .unwrap();
        assert_eq!(r.learner.hidden.get(), 12);
        assert_eq!(r.setup, SetupArg::Land);
        assert_eq!(r.land.learn_within, Some(3));
        let e = format!(
            "{:#}",
            RunFile::load(None, &["learner.hidden=0".into()]).unwrap_err()
        );
        assert!(e.contains("hidden") && e.contains("want 1 to 10000"), "{e}");
        let e = format!(
            "{:#}",
            RunFile::load(None, &["learner.hiden=3".into()]).unwrap_err()
        );
        assert!(e.contains("hiden"), "{e}");
        let e = format!(
            "{:#}",
            RunFile::load(None, &["land.order=3".into()]).unwrap_err()
        );
        assert!(e.contains("land.window") && e.contains("land.order"), "{e}");
        let e = format!(
            "{:#}",
            RunFile::load(
                None,
                &["setup=land".into(), "controller.policy=oracle".into()]
            )
            .unwrap_err()
        );
        assert!(e.contains("only the learned"), "{e}");
    }

    #[test]
    fn paths_in_a_file_are_relative_to_it() {
        let dir = std::env::temp_dir().join(format!("gannet-run-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("run.toml");
        std::fs::write(
            &f,
            "[robot]\nurdf = \"arms/arm.urdf\"\nprofile_dirs = [\"profiles\"]\n",
        )
        .unwrap();
        let r = RunFile::load(Some(&f), &[]).unwrap();
        assert_eq!(
            r.robot.urdf,
            dir.join("arms/arm.urdf").display().to_string()
        );
        assert_eq!(r.robot.profile_dirs, [dir.join("profiles")]);
        // A built-in name stays a name.
        std::fs::write(&f, "[robot]\nurdf = \"oscar6\"\n").unwrap();
        assert_eq!(RunFile::load(Some(&f), &[]).unwrap().robot.urdf, "oscar6");
        std::fs::remove_dir_all(&dir).ok();
    }
}
