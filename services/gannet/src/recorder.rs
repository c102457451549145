//! The recorder as the binary attaches it to a session, for `gannet record` and `gannet up
//! --record` alike: what to keep, the subscriber that hands each payload to a thread of its
//! own (which decodes, compresses and writes, beside the loop), and the summary's table.

use std::sync::mpsc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{anyhow, Context, Result};

use gannet_bus::raw::{self, RawSample, RawSubscriber};
use gannet_recording::{Recorder, RecorderOptions, Summary};

use crate::setup::Setup;

/// What to keep, for `gannet record` and `gannet up --record` alike.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RecordOptions {
    /// Keep only the camera frames the arm had settled on (the frames are most of a
    /// recording's size; every other message is kept).
    #[arg(long)]
    pub settled_frames_only: bool,
    /// Leave out the viewer channels (image, blob, joints, transforms, errors): the wire
    /// channels alone replay the run.
    #[arg(long)]
    pub no_viewer: bool,
}

impl RecordOptions {
    /// The recorder's options for a run of `setup`, recording `keyexpr`.
    pub fn recorder(&self, keyexpr: &str, setup: Option<&Setup>) -> RecorderOptions {
        RecorderOptions {
            keyexpr: keyexpr.to_string(),
            settled_frames_only: self.settled_frames_only,
            no_viewer: self.no_viewer,
            run_file: setup.and_then(|s| toml::to_string(&s.run).ok()),
            joint_names: setup.map(Setup::joint_names).unwrap_or_default(),
        }
    }
}

/// A recorder attached to a session: the subscriber, and the thread that writes.
#[derive(Debug)]
pub struct Attached {
    sub: RawSubscriber,
    tx: mpsc::Sender<Option<(RawSample, u64)>>,
    writer: std::thread::JoinHandle<Result<Summary>>,
    last: std::sync::Arc<std::sync::Mutex<Instant>>,
}

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Starts recording `keyexpr` on `session` into `recorder`.
pub async fn attach(
    session: &zenoh::Session,
    keyexpr: &str,
    mut recorder: Recorder,
) -> Result<Attached> {
    let (tx, rx) = mpsc::channel::<Option<(RawSample, u64)>>();
    let writer = std::thread::Builder::new()
        .name("recorder".into())
        .spawn(move || {
            while let Ok(Some((s, at))) = rx.recv() {
                recorder.put(&s.key, s.schema.as_deref(), &s.bytes, at)?;
            }
            Ok(recorder.finish()?)
        })
        .context("starting the recorder's thread")?;
    let last = std::sync::Arc::new(std::sync::Mutex::new(Instant::now()));
    let (tx2, last2) = (tx.clone(), last.clone());
    let sub = raw::subscribe(session, keyexpr, move |s| {
        if let Ok(mut l) = last2.lock() {
            *l = Instant::now();
        }
        let _ = tx2.send(Some((s, wall_ns())));
    })
    .await
    .with_context(|| format!("subscribing to {keyexpr}"))?;
    Ok(Attached {
        sub,
        tx,
        writer,
        last,
    })
}

/// How long the bus must be quiet before a recorder that is told to stop stops, and the
/// longest it waits for that.
const QUIET: Duration = Duration::from_millis(300);
const QUIET_AT_MOST: Duration = Duration::from_secs(3);

impl Attached {
    /// Takes what is still on its way (until the keys are quiet, within a deadline), then
    /// closes the file and returns its summary.
    pub async fn finish(self) -> Result<Summary> {
        let t0 = Instant::now();
        loop {
            let quiet = self.last.lock().map_or(QUIET, |l| l.elapsed());
            if quiet >= QUIET || t0.elapsed() >= QUIET_AT_MOST {
                break;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        let missed = self.sub.missed();
        drop(self.sub);
        let _ = self.tx.send(None);
        let mut summary = tokio::task::spawn_blocking(move || self.writer.join())
            .await
            .map_err(|e| anyhow!("the recorder's thread: {e}"))?
            .map_err(|_| anyhow!("the recorder's thread panicked"))??;
        if missed > 0 {
            summary
                .refused
                .insert("lost for good before it could be recovered", missed);
        }
        Ok(summary)
    }
}

/// The summary as a table: messages per channel, the size, what was left out.
pub fn table(s: &Summary) -> String {
    let mut out = format!(
        "{}: {:.1} MB, {:.0} s of simulated time\n",
        s.path.display(),
        s.bytes as f64 / 1e6,
        s.sim_span_s
    );
    let width = s.messages.keys().map(String::len).max().unwrap_or(0);
    for (topic, n) in &s.messages {
        out.push_str(&format!("  {topic:<width$}  {n:>9}\n"));
    }
    if s.unsettled_frames_left_out > 0 {
        out.push_str(&format!(
            "  camera frames left out while the arm moved: {}\n",
            s.unsettled_frames_left_out
        ));
    }
    for (why, n) in &s.refused {
        out.push_str(&format!("  not recorded ({why}): {n}\n"));
    }
    out
}
