//! Monitoring tools that watch the same keys as the services: `gannet echo` and `gannet hz`.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use serde_json::{json, Value};

use gannet_schema::{
    decode, CameraFrame, Goal, GoalResult, GroundTruth, JointCommand, JointState, Message,
    Observation, Weights,
};

use crate::procs::ZenohArgs;

/// Decodes a payload by the type its encoding names (`gannet.<Type>.v<version>`); without
/// an encoding, by the type its key's topic carries.
pub fn decode_any(
    schema: Option<&str>,
    key: &str,
    bytes: &[u8],
) -> Result<(&'static str, Value), String> {
    fn one<M: Message>(bytes: &[u8]) -> Result<(&'static str, Value), String> {
        let m: M = decode(bytes).map_err(|e| e.to_string())?;
        serde_json::to_value(&m)
            .map(|v| (M::TYPE, v))
            .map_err(|e| e.to_string())
    }
    let ty = gannet_recording::wire::type_of(key, schema)
        .ok_or("no gannet encoding and no known topic")?;
    match ty.as_str() {
        "Goal" => one::<Goal>(bytes),
        "JointState" => one::<JointState>(bytes),
        "CameraFrame" => one::<CameraFrame>(bytes),
        "GroundTruth" => one::<GroundTruth>(bytes),
        "Observation" => one::<Observation>(bytes),
        "JointCommand" => one::<JointCommand>(bytes),
        "Weights" => one::<Weights>(bytes),
        "GoalResult" => one::<GoalResult>(bytes),
        other => Err(format!("unknown gannet type {other:?}")),
    }
}

/// The received samples of a subscriber.
type Samples = zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>;

/// A session of a monitoring tool, subscribed to `keyexpr`.
async fn watch(
    z: &ZenohArgs,
    keyexpr: &str,
) -> Result<(zenoh::Session, zenoh::pubsub::Subscriber<Samples>)> {
    let session = zenoh::open(z.options().to_config()?)
        .await
        .map_err(|e| anyhow!("opening a Zenoh session: {e}"))?;
    let sub = session
        .declare_subscriber(keyexpr.to_string())
        .await
        .map_err(|e| anyhow!("subscribing to {keyexpr}: {e}"))?;
    Ok((session, sub))
}

#[derive(Debug, Clone, clap::Args)]
pub struct EchoArgs {
    /// Key expression to watch, e.g. 'gannet/**' or 'gannet/oscar6/vision/observation'.
    pub keyexpr: String,
    /// One JSON object a line: {"key", "type", "message"} (or "error" for a payload that does
    /// not decode), for jq.
    #[arg(long)]
    pub json: bool,
    /// Exit after this many messages.
    #[arg(long)]
    pub count: Option<u64>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// `gannet echo`: every message on matching keys, decoded.
pub async fn echo(a: EchoArgs) -> Result<()> {
    let (session, sub) = watch(&a.zenoh, &a.keyexpr).await?;
    let mut n = 0u64;
    loop {
        let sample = tokio::select! {
            s = sub.recv_async() => match s { Ok(s) => s, Err(_) => break },
            _ = tokio::signal::ctrl_c() => break,
        };
        let key = sample.key_expr().as_str().to_string();
        let schema = sample
            .encoding()
            .schema()
            .map(|s| String::from_utf8_lossy(s).to_string());
        let bytes = sample.payload().to_bytes();
        let line = match decode_any(schema.as_deref(), &key, &bytes) {
            Ok((ty, msg)) if a.json => json!({"key": key, "type": ty, "message": msg}).to_string(),
            Ok((ty, msg)) => format!("{key} {ty} {msg}"),
            Err(e) if a.json => json!({"key": key, "error": e, "bytes": bytes.len()}).to_string(),
            Err(e) => format!("{key} undecodable ({} bytes): {e}", bytes.len()),
        };
        println!("{line}");
        n += 1;
        if a.count.is_some_and(|c| n >= c) {
            break;
        }
    }
    session.close().await.map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// How often a periodic tool reports, and for how long it runs.
#[derive(Debug, Clone, clap::Args)]
pub struct Every {
    /// Seconds between reports.
    #[arg(long, default_value_t = 1.0)]
    pub window: f64,
    /// Stop after this many seconds.
    #[arg(long)]
    pub duration: Option<f64>,
}

impl Every {
    fn check(&self) -> Result<()> {
        if !(self.window > 0.0 && self.window.is_finite()) {
            anyhow::bail!("--window must be a positive, finite number of seconds");
        }
        Ok(())
    }
    fn interval(&self) -> tokio::time::Interval {
        tokio::time::interval(Duration::from_secs_f64(self.window))
    }
    fn over(&self, start: Instant) -> bool {
        self.duration
            .is_some_and(|d| start.elapsed().as_secs_f64() >= d)
    }
}

#[derive(Debug, Clone, clap::Args)]
pub struct HzArgs {
    /// Key expression to watch.
    pub keyexpr: String,
    #[command(flatten)]
    pub every: Every,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// `gannet hz`: messages per second and bytes per message, per key, like `ros2 topic hz`.
pub async fn hz(a: HzArgs) -> Result<()> {
    a.every.check()?;
    let (session, sub) = watch(&a.zenoh, &a.keyexpr).await?;
    let start = Instant::now();
    let mut tick = a.every.interval();
    tick.tick().await;
    let mut counts: BTreeMap<String, (u64, u64)> = BTreeMap::new();
    let mut last = Instant::now();
    loop {
        tokio::select! {
            s = sub.recv_async() => {
                let Ok(s) = s else { break };
                let e = counts.entry(s.key_expr().as_str().to_string()).or_default();
                e.0 += 1;
                e.1 += s.payload().len() as u64;
            }
            _ = tick.tick() => {
                let dt = last.elapsed().as_secs_f64();
                last = Instant::now();
                println!("{:>10.1} s", start.elapsed().as_secs_f64());
                for (k, (n, b)) in &counts {
                    let avg = b.checked_div(*n).unwrap_or(0);
                    println!("  {k:<48} {:>9.1} msg/s {avg:>8} B/msg", *n as f64 / dt);
                }
                counts.values_mut().for_each(|v| *v = (0, 0));
                if a.every.over(start) {
                    break;
                }
            }
            _ = tokio::signal::ctrl_c() => break,
        }
    }
    session.close().await.map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

#[derive(Debug, Clone, clap::Args)]
pub struct MonitorArgs {
    /// The robot to watch (its name in the keys); all robots when not given.
    #[arg(long)]
    pub robot_name: Option<String>,
    #[command(flatten)]
    pub every: Every,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// What `gannet monitor` has seen since its last report.
#[derive(Debug, Default)]
struct View {
    alive: std::collections::BTreeSet<String>,
    counts: BTreeMap<String, u64>,
    latency_ms: BTreeMap<String, Vec<f64>>,
    results: Vec<String>,
    /// Version, arrival, and the learner's observation counts.
    weights: Option<(u64, Instant, u64, u64, u64)>,
    /// The last message of each loop key, to say who a stopped loop waits on.
    watch: gannet_experiment::stall::Watch,
    /// The goal under way (robot, index), and when an observation or truth last came.
    goal: Option<(String, u32)>,
    progress: Option<Instant>,
}

/// Quiet this long, the monitor shows the loop as stalled.
const STALLED_AFTER: Duration = Duration::from_secs(2);

impl View {
    /// One message on `key`.
    fn take(&mut self, key: String, bytes: &[u8]) {
        *self.counts.entry(key.clone()).or_default() += 1;
        if let Ok(h) = gannet_schema::decode_header(bytes) {
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos() as u64)
                .unwrap_or(0);
            let ms = now.saturating_sub(h.stamp_ns) as f64 / 1e6;
            self.latency_ms.entry(key.clone()).or_default().push(ms);
        }
        let topic = gannet_schema::topic_of(&key);
        if topic == Some(&gannet_schema::keys::RESULT) {
            if let Ok(r) = decode::<GoalResult>(bytes) {
                let e: Vec<String> = r
                    .errors_m
                    .iter()
                    .map(|e| format!("{:.2}", e * 1e3))
                    .collect();
                self.results.push(format!(
                    "goal {} {:?} in {} steps, errors [{}] mm",
                    r.index + 1,
                    r.end,
                    r.steps,
                    e.join(", ")
                ));
                if self.results.len() > 3 {
                    self.results.remove(0);
                }
            }
        } else if topic == Some(&gannet_schema::keys::GOAL) {
            if let Ok(g) = decode::<Goal>(bytes) {
                let robot = key.split('/').nth(1).unwrap_or("").to_string();
                self.goal = Some((robot, g.index));
            }
        } else if topic == Some(&gannet_schema::keys::OBSERVATION) {
            if let Ok(o) = decode::<Observation>(bytes) {
                self.watch.on_observation(&o);
                self.progress = Some(Instant::now());
            }
        } else if topic == Some(&gannet_schema::keys::TRUTH) {
            if let Ok(t) = decode::<GroundTruth>(bytes) {
                self.watch.on_truth(&t);
                self.progress = Some(Instant::now());
            }
        } else if topic == Some(&gannet_schema::keys::COMMAND) {
            if let Ok(c) = decode::<JointCommand>(bytes) {
                self.watch.on_command(&c);
            }
        } else if topic == Some(&gannet_schema::keys::WEIGHTS) {
            if let Ok(w) = decode::<Weights>(bytes) {
                let counts = (w.observations, w.missed_frames, w.missed_goals);
                self.weights = Some((w.version, Instant::now(), counts.0, counts.1, counts.2));
            }
        }
    }

    /// A service's liveliness token `key` came (`up`) or went.
    fn on_alive(&mut self, key: String, up: bool) {
        let service = key.rsplit('/').next().unwrap_or("").to_string();
        self.watch.on_alive(&service, up);
        if up {
            self.alive.insert(key);
        } else {
            self.alive.remove(&key);
        }
    }

    /// "STALLED …" with who the loop waits on, when a goal is under way and nothing moved
    /// for [`STALLED_AFTER`].
    fn stalled(&self) -> Option<String> {
        let (robot, goal) = self.goal.as_ref()?;
        let quiet = self.progress?.elapsed();
        let keys = gannet_schema::Keys::new(robot).ok()?;
        (quiet >= STALLED_AFTER).then(|| {
            format!(
                "STALLED for {:.1} s: {}",
                quiet.as_secs_f64(),
                self.watch.waiting_on(&keys, *goal)
            )
        })
    }

    /// The report over the last `dt_s` seconds; the rates start again.
    fn print(&mut self, root: &str, at_s: f64, dt_s: f64) {
        println!("== gannet monitor {root} at {at_s:.1} s");
        let names: Vec<&str> = self
            .alive
            .iter()
            .map(|k| k.rsplit('/').next().unwrap_or(k))
            .collect();
        let names = if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        };
        println!("alive: {names}");
        for (k, n) in &self.counts {
            let l = self
                .latency_ms
                .get_mut(k)
                .map(|v| (percentile(v, 0.5), percentile(v, 0.99)))
                .unwrap_or((f64::NAN, f64::NAN));
            println!(
                "  {k:<44} {:>8.1} msg/s  latency p50 {:>7.2} ms p99 {:>7.2} ms",
                *n as f64 / dt_s,
                l.0,
                l.1
            );
        }
        match self.weights {
            Some((v, t, n, mf, mg)) => println!(
                "weights: version {v}, {:.1} s old; learner took {n} observations, missed {mf} frames and {mg} goals",
                t.elapsed().as_secs_f64()
            ),
            None => println!("weights: none seen"),
        }
        for r in &self.results {
            println!("  {r}");
        }
        if let Some(line) = self.stalled() {
            println!("{line}");
        }
        self.counts.values_mut().for_each(|v| *v = 0);
        self.latency_ms.values_mut().for_each(Vec::clear);
    }
}

/// `gannet monitor`: which services are alive, message rate per key, the latest goal
/// results, the weights' version and age, the latency from each message's header stamp
/// to its arrival here (p50, p99), and, when the loop has stopped, who it waits on.
pub async fn monitor(a: MonitorArgs) -> Result<()> {
    a.every.check()?;
    let root = match &a.robot_name {
        Some(r) => gannet_schema::Keys::new(r)?.everything(),
        None => "gannet/**".to_string(),
    };
    let (session, sub) = watch(&a.zenoh, &root).await?;
    let alive_sub = session
        .liveliness()
        .declare_subscriber(root.clone())
        .history(true)
        .await
        .map_err(|e| anyhow!("{e}"))?;
    let mut view = View::default();
    let start = Instant::now();
    let mut last = Instant::now();
    let mut tick = a.every.interval();
    tick.tick().await;
    loop {
        tokio::select! {
            s = sub.recv_async() => {
                let Ok(s) = s else { break };
                view.take(s.key_expr().as_str().to_string(), &s.payload().to_bytes());
            }
            t = alive_sub.recv_async() => {
                let Ok(t) = t else { break };
                let k = t.key_expr().as_str().to_string();
                view.on_alive(k, t.kind() == zenoh::sample::SampleKind::Put);
            }
            _ = tick.tick() => {
                let dt = last.elapsed().as_secs_f64();
                last = Instant::now();
                view.print(&root, start.elapsed().as_secs_f64(), dt);
                if a.every.over(start) {
                    break;
                }
            }
            _ = tokio::signal::ctrl_c() => break,
        }
    }
    session.close().await.map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_monitor_shows_a_stopped_loop_and_who_it_waits_on() {
        let mut v = View::default();
        let keys = gannet_schema::Keys::new("oscar6").unwrap();
        for s in gannet_schema::SERVICES {
            v.on_alive(keys.alive(s), true);
        }
        let goal = Goal {
            header: gannet_schema::Header::now(0),
            index: 7,
            desired: gannet_schema::Xi {
                x_px: 0.0,
                y_px: 0.0,
                area_px: 500.0,
            },
            tolerance: gannet_schema::Tolerance {
                centroid_px: 0.5,
                area_frac: 0.01,
            },
            max_steps: 5,
            scene: None,
            landing: None,
        };
        v.take(keys.goal(), &gannet_schema::encode(&goal).unwrap());
        assert_eq!(v.stalled(), None, "nothing came yet: not a stall");
        let c = JointCommand {
            header: gannet_schema::Header::now(0),
            goal: 7,
            step: 1,
            kind: gannet_schema::CommandKind::DeltaPosition,
            values: vec![0.0; 3],
        };
        v.take(keys.command(), &gannet_schema::encode(&c).unwrap());
        v.progress = Instant::now().checked_sub(Duration::from_secs(3));
        let line = v.stalled().unwrap();
        assert!(
            line.starts_with("STALLED for 3")
                && line.contains("plant/frame")
                && line.contains("goal 7 step 1"),
            "{line}"
        );
        v.progress = Some(Instant::now());
        assert_eq!(v.stalled(), None);
    }

    #[test]
    fn a_report_window_must_be_a_positive_finite_time() {
        let every = |window| Every {
            window,
            duration: None,
        };
        assert!(every(0.5).check().is_ok());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = every(bad).check().unwrap_err().to_string();
            assert!(e.contains("--window"), "{bad}: {e}");
        }
    }
}
