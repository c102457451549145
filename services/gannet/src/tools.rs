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
    let ty = match schema
        .and_then(|s| s.strip_prefix("gannet."))
        .and_then(|s| s.split('.').next())
    {
        Some(t) => t.to_string(),
        None => match key.rsplit('/').next() {
            Some("goal") => "Goal".into(),
            Some("state") => "JointState".into(),
            Some("frame") => "CameraFrame".into(),
            Some("truth") => "GroundTruth".into(),
            Some("observation") => "Observation".into(),
            Some("command") => "JointCommand".into(),
            Some("weights") => "Weights".into(),
            Some("result") => "GoalResult".into(),
            _ => return Err("no gannet encoding and no known topic".into()),
        },
    };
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
    let session = zenoh::open(a.zenoh.options().to_config()?)
        .await
        .map_err(|e| anyhow!("{e}"))?;
    let sub = session
        .declare_subscriber(a.keyexpr.clone())
        .await
        .map_err(|e| anyhow!("subscribing to {}: {e}", a.keyexpr))?;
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

#[derive(Debug, Clone, clap::Args)]
pub struct HzArgs {
    /// Key expression to watch.
    pub keyexpr: String,
    /// Seconds between reports.
    #[arg(long, default_value_t = 1.0)]
    pub window: f64,
    /// Stop after this many seconds.
    #[arg(long)]
    pub duration: Option<f64>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// `gannet hz`: messages per second and bytes per message, per key, like `ros2 topic hz`.
pub async fn hz(a: HzArgs) -> Result<()> {
    if !(a.window > 0.0) {
        anyhow::bail!("--window must be positive");
    }
    let session = zenoh::open(a.zenoh.options().to_config()?)
        .await
        .map_err(|e| anyhow!("{e}"))?;
    let sub = session
        .declare_subscriber(a.keyexpr.clone())
        .await
        .map_err(|e| anyhow!("subscribing to {}: {e}", a.keyexpr))?;
    let start = Instant::now();
    let mut tick = tokio::time::interval(Duration::from_secs_f64(a.window));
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
                if a.duration.is_some_and(|d| start.elapsed().as_secs_f64() >= d) {
                    break;
                }
            }
            _ = tokio::signal::ctrl_c() => break,
        }
    }
    session.close().await.map_err(|e| anyhow!("{e}"))?;
    Ok(())
}
