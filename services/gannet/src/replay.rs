//! `gannet replay FILE.mcap`: puts a recording's wire messages back on their keys, as they
//! were put, paced by their simulated times (or as fast as the bus takes them). Each key gets
//! a cached publisher, as its service's, so a learner fed by a replay sees vision's stream.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};

use gannet_bus::raw::RawPublisher;
use gannet_recording::{format, Recording};

use crate::procs::ZenohArgs;

#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// The recording (`gannet record`, `gannet up --record`).
    pub file: PathBuf,
    /// The keys to put back: their last part (observation, goal, frame, …) or whole keys,
    /// comma-separated (default: every key recorded).
    #[arg(long, value_delimiter = ',')]
    pub keys: Vec<String>,
    /// Pace: simulated seconds per wall second.
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// No pacing: each message as soon as the bus takes the one before.
    #[arg(long, conflicts_with = "rate")]
    pub as_fast_as_possible: bool,
    /// Seconds to wait for a subscriber of each key before putting anything (0: do not wait).
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    pub wait_for_subscribers: f64,
    /// Seconds to keep the publishers (and their caches) after the last message, for
    /// subscribers that recover what they missed.
    #[arg(long, default_value_t = 2.0, value_name = "S")]
    pub linger: f64,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// The most messages a key's publisher keeps for late subscribers (frames: their service's
/// own cache).
const MOST_CACHED: usize = 1 << 20;
const FRAMES_CACHED: usize = 512;

pub async fn replay(a: ReplayArgs) -> Result<()> {
    if !(a.rate.is_finite() && a.rate > 0.0) {
        bail!("--rate {}: want a positive number", a.rate);
    }
    for (flag, v) in [
        ("--wait-for-subscribers", a.wait_for_subscribers),
        ("--linger", a.linger),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("{flag} {v}: want seconds, 0 or more");
        }
    }
    let rec = Recording::open(&a.file)?;
    let keep = (!a.keys.is_empty()).then_some(a.keys.as_slice());
    let msgs = rec.wire(keep)?;
    if msgs.is_empty() {
        bail!(
            "{}: no recorded messages on {}",
            a.file.display(),
            if a.keys.is_empty() {
                "any key".to_string()
            } else {
                a.keys.join(", ")
            }
        );
    }
    let mut counts: BTreeMap<&str, (usize, &str)> = BTreeMap::new();
    for m in &msgs {
        counts.entry(&m.key).or_insert((0, &m.ty)).0 += 1;
    }
    let session = zenoh::open(a.zenoh.options().to_config()?)
        .await
        .map_err(|e| anyhow!("opening a Zenoh session: {e}"))?;
    let mut publishers = BTreeMap::new();
    for (key, (n, ty)) in &counts {
        let cache = if *ty == "CameraFrame" {
            FRAMES_CACHED
        } else {
            (*n).min(MOST_CACHED)
        };
        let p = RawPublisher::new(&session, key, &format::wire_schema_name(ty), cache)
            .await
            .with_context(|| format!("declaring a publisher on {key}"))?;
        publishers.insert(key.to_string(), p);
    }
    if a.wait_for_subscribers > 0.0 {
        let deadline = Instant::now() + Duration::from_secs_f64(a.wait_for_subscribers);
        for (key, p) in &publishers {
            while !p.matched().await {
                if Instant::now() >= deadline {
                    eprintln!(
                        "no subscriber of {key} after {} s; replaying anyway (it is cached)",
                        a.wait_for_subscribers
                    );
                    break;
                }
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        }
    }
    let pb = crate::play::bar(msgs.len() as u32, false, "replay");
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>10} [{elapsed_precise}] {bar:40} {pos}/{len} messages, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = Instant::now();
    let first = msgs.iter().map(|m| m.log_time).min().unwrap_or(0);
    let stop = crate::procs::interrupted();
    tokio::pin!(stop);
    let mut put = 0usize;
    for m in &msgs {
        if !a.as_fast_as_possible {
            let due =
                Duration::from_secs_f64(m.log_time.saturating_sub(first) as f64 / 1e9 / a.rate);
            if let Some(wait) = due.checked_sub(t0.elapsed()) {
                tokio::select! {
                    _ = &mut stop => break,
                    _ = tokio::time::sleep(wait) => {}
                }
            }
        }
        let Some(p) = publishers.get(&m.key) else {
            continue;
        };
        p.put(&m.data)
            .await
            .with_context(|| format!("putting on {}", m.key))?;
        put += 1;
        pb.inc(1);
    }
    pb.finish_and_clear();
    tokio::time::sleep(Duration::from_secs_f64(a.linger)).await;
    println!(
        "{put} of {} messages replayed from {} in {:.1} s:",
        msgs.len(),
        a.file.display(),
        t0.elapsed().as_secs_f64()
    );
    for (key, (n, _)) in &counts {
        println!("  {key}  {n}");
    }
    drop(publishers);
    session.close().await.ok();
    Ok(())
}
