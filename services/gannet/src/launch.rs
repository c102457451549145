//! `gannet launch FILE`: starts the processes a launch file names, prefixes their logs with
//! their names, restarts one that dies (with backoff, saying so), and stops them all on
//! Ctrl-C (or SIGTERM) or when the experiment finishes.
//!
//! A launch file (TOML) has `common`, arguments appended to every process whose `common` is
//! not false, and `[[process]]` tables with `name` and `args` (a gannet command line). The
//! process whose first argument is `experiment` ends the launch when it exits (not when it
//! is killed: then it is restarted as the others are). Every process that keeps state is
//! given a state directory in the run folder, so a restarted one resumes.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use serde::Deserialize;

#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct LaunchFile {
    #[serde(default)]
    pub common: Vec<String>,
    pub process: Vec<Process>,
}

#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Process {
    pub name: String,
    pub args: Vec<String>,
    #[serde(default = "yes")]
    pub common: bool,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, clap::Args)]
pub struct LaunchArgs {
    /// The launch file (TOML), e.g. deploy/local.toml.
    pub file: PathBuf,
    /// Overrides the seed of every service process.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Overrides the experiment's number of goals.
    #[arg(long)]
    pub goals: Option<u32>,
    /// The run folder: the experiment's report, and the state of the processes that keep
    /// one under state/ (default: the experiment's --out, else runs/<UTC date-time>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Sets `flag` to `value` in `args`: replaces its value where it is given, appends it where not.
pub fn set_flag(args: &mut Vec<String>, flag: &str, value: String) {
    match args.iter().position(|a| a == flag) {
        Some(i) if i + 1 < args.len() => args[i + 1] = value,
        _ => {
            args.push(flag.to_string());
            args.push(value);
        }
    }
}

impl LaunchFile {
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let f: Self = toml::from_str(&text)
            .with_context(|| format!("{}: not a valid launch file", path.display()))?;
        if f.process.is_empty() {
            bail!("{}: names no [[process]]", path.display());
        }
        if let Some(p) = f.process.iter().find(|p| p.args.is_empty()) {
            bail!("{}: process {:?} has no args", path.display(), p.name);
        }
        Ok(f)
    }

    /// The run folder: `--out`, else the experiment's own `--out`, else a new one under
    /// runs/.
    pub fn run_folder(&self, a: &LaunchArgs) -> PathBuf {
        let given = self.process.iter().find_map(|p| {
            let i = p.args.iter().position(|x| x == "--out")?;
            p.args.get(i + 1).map(PathBuf::from)
        });
        a.out
            .clone()
            .or(given)
            .unwrap_or_else(crate::play::default_run_folder)
    }

    /// The command line of every process, with the overrides applied. The experiment writes
    /// into `out`; the services that keep state (plant, learner, experiment) keep it in
    /// `out/state/<process name>` unless their args name a `--state-dir`, so a process the
    /// launch restarts resumes where it was. A recorder (`record`) without an `--out` writes
    /// `out/run.mcap`.
    pub fn command_lines(&self, a: &LaunchArgs, out: &Path) -> Vec<(String, Vec<String>, bool)> {
        self.process
            .iter()
            .map(|p| {
                let mut args = p.args.clone();
                let experiment = args[0] == "experiment";
                if p.common {
                    args.extend(self.common.iter().cloned());
                    if let Some(s) = a.seed {
                        set_flag(&mut args, "--seed", s.to_string());
                    }
                }
                if experiment {
                    if let Some(g) = a.goals {
                        set_flag(&mut args, "--goals", g.to_string());
                    }
                    set_flag(&mut args, "--out", out.display().to_string());
                }
                if args[0] == "record" && !args.iter().any(|x| x == "--out") {
                    set_flag(
                        &mut args,
                        "--out",
                        out.join("run.mcap").display().to_string(),
                    );
                }
                let keeps = ["plant", "learner", "experiment"].contains(&args[0].as_str());
                if keeps && !args.iter().any(|x| x == "--state-dir") {
                    let dir = out.join("state").join(&p.name);
                    set_flag(&mut args, "--state-dir", dir.display().to_string());
                }
                (p.name.clone(), args, experiment)
            })
            .collect()
    }
}

fn spawn(name: &str, args: &[String]) -> Result<Child> {
    let exe = std::env::current_exe().context("finding the gannet executable")?;
    let mut child = Command::new(exe)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("starting {name}"))?;
    for (pipe, err) in [
        (
            child
                .stdout
                .take()
                .map(|p| Box::new(p) as Box<dyn std::io::Read + Send>),
            false,
        ),
        (
            child
                .stderr
                .take()
                .map(|p| Box::new(p) as Box<dyn std::io::Read + Send>),
            true,
        ),
    ] {
        let Some(pipe) = pipe else { continue };
        let name = name.to_string();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                if err {
                    eprintln!("[{name}] {line}");
                } else {
                    println!("[{name}] {line}");
                }
            }
        });
    }
    Ok(child)
}

struct Running {
    name: String,
    args: Vec<String>,
    experiment: bool,
    child: Child,
    restarts: u32,
    restart_at: Option<Instant>,
}

/// How long the processes have to stop after SIGTERM before they are killed.
const STOP_GRACE: Duration = Duration::from_secs(5);

/// Stops every process: SIGTERM first, so each can finish what it holds (a recorder writes
/// the end of its file), then a kill for any still running after [`STOP_GRACE`].
fn stop_all(procs: &mut [Running]) {
    for p in procs.iter_mut() {
        if matches!(p.child.try_wait(), Ok(None)) {
            let _ = Command::new("kill")
                .args(["-TERM", &p.child.id().to_string()])
                .status();
        }
    }
    let t0 = Instant::now();
    while t0.elapsed() < STOP_GRACE
        && procs
            .iter_mut()
            .any(|p| matches!(p.child.try_wait(), Ok(None)))
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    for p in procs.iter_mut() {
        if matches!(p.child.try_wait(), Ok(None)) {
            eprintln!(
                "[launch] {} did not stop within {} s of SIGTERM; killing it",
                p.name,
                STOP_GRACE.as_secs()
            );
            let _ = p.child.kill();
        }
        let _ = p.child.wait();
    }
}

/// Runs a launch file to the end of its experiment (or Ctrl-C).
pub fn launch(a: LaunchArgs) -> Result<()> {
    let file = LaunchFile::load(&a.file)?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        std::thread::spawn(move || {
            if let Ok(rt) = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
            {
                rt.block_on(crate::procs::interrupted());
                stop.store(true, Ordering::SeqCst);
            }
        });
    }
    let out = file.run_folder(&a);
    if out.join("state").exists() {
        bail!(
            "{} holds the state of an earlier launch; give another --out or move it away",
            out.join("state").display()
        );
    }
    let mut procs = Vec::new();
    for (i, (name, args, experiment)) in file.command_lines(&a, &out).into_iter().enumerate() {
        if i == 1 {
            // Give the first process (the router, as a rule) a moment to listen.
            std::thread::sleep(Duration::from_millis(300));
        }
        let child = spawn(&name, &args)?;
        procs.push(Running {
            name,
            args,
            experiment,
            child,
            restarts: 0,
            restart_at: None,
        });
    }
    let mut result: Option<ExitStatus> = None;
    while !stop.load(Ordering::SeqCst) && result.is_none() {
        for p in procs.iter_mut() {
            if let Some(at) = p.restart_at {
                if Instant::now() >= at {
                    p.child = spawn(&p.name, &p.args)?;
                    p.restart_at = None;
                }
                continue;
            }
            if let Some(status) = p.child.try_wait()? {
                // The experiment's own exit ends the launch; killed by a signal, it is
                // restarted like any other (and resumes from its state).
                if p.experiment && status.code().is_some() {
                    result = Some(status);
                    break;
                }
                p.restarts += 1;
                let backoff = Duration::from_millis(500 * 2u64.pow(p.restarts.min(5)));
                eprintln!(
                    "[launch] {} exited ({status}); restarting in {:.1} s (restart {})",
                    p.name,
                    backoff.as_secs_f64(),
                    p.restarts
                );
                p.restart_at = Some(Instant::now() + backoff);
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    stop_all(&mut procs);
    match result {
        Some(s) if s.success() => Ok(()),
        None if !procs.iter().any(|p| p.experiment) => Ok(()), // a host without an experiment
        Some(s) => bail!("the experiment ended with {s}"),
        None => bail!("stopped before the experiment finished"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_replace_or_append() {
        let mut a = vec!["x".to_string(), "--seed".into(), "1".into()];
        set_flag(&mut a, "--seed", "9".into());
        set_flag(&mut a, "--goals", "3".into());
        assert_eq!(a, vec!["x", "--seed", "9", "--goals", "3"]);
    }

    #[test]
    fn the_remote_learner_launch_files_load() {
        let d =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/remote-learner");
        let a = LaunchFile::load(&d.join("host-a.toml")).unwrap();
        assert!(a.process.iter().any(|p| p.args[0] == "experiment"));
        assert!(!a.process.iter().any(|p| p.args[0] == "learner"));
        let b = LaunchFile::load(&d.join("host-b.toml")).unwrap();
        assert_eq!(b.process.len(), 1);
        assert_eq!(b.process[0].args[0], "learner");
        for f in ["host-a-client.json5", "host-b-client.json5"] {
            let o = gannet_bus::ZenohOptions {
                config: Some(d.join(f)),
                ..Default::default()
            };
            o.to_config().unwrap_or_else(|e| panic!("{f}: {e}"));
        }
    }

    #[test]
    fn the_shipped_launch_file_loads() {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/local.toml");
        let f = LaunchFile::load(&p).unwrap();
        let a = LaunchArgs {
            file: p,
            seed: Some(4),
            goals: Some(7),
            out: Some("/tmp/x".into()),
        };
        let lines = f.command_lines(&a, &f.run_folder(&a));
        assert_eq!(lines.len(), 6);
        let (_, router, _) = &lines[0];
        assert!(!router.contains(&"--seed".to_string()));
        let (_, exp, is_exp) = &lines[5];
        assert!(*is_exp);
        let s = exp.join(" ");
        assert!(
            s.contains("--goals 7") && s.contains("--seed 4") && s.contains("--out /tmp/x"),
            "{s}"
        );
        assert!(!s.contains("--goals 1200"));
        assert!(s.contains("--state-dir /tmp/x/state/experiment"), "{s}");
        for (name, args, _) in &lines[1..5] {
            let keeps = ["plant", "learner"].contains(&name.as_str());
            assert_eq!(
                args.join(" ")
                    .contains(&format!("--state-dir /tmp/x/state/{name}")),
                keeps,
                "{name}: {args:?}"
            );
        }
    }
}
