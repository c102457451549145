//! `gannet view`: a Foxglove WebSocket server (the `foxglove` crate) that subscribes to the
//! bus and serves the viewer channels live: the camera image with the blob, the joints, the
//! camera's and target's poses, each goal's errors, the same messages a recording's viewer
//! channels hold (`gannet_recording::view`). Foxglove, desktop or web, connects to it as
//! to any Foxglove WebSocket server; `deploy/foxglove-layout.json` sets up the panels.

use std::sync::{Arc, Mutex};

use anyhow::{anyhow, bail, Context, Result};
use foxglove::schemas::{FrameTransforms, ImageAnnotations, JointStates, RawImage};
use foxglove::{Channel, ChannelBuilder, RawChannel, WebSocketServer};

use gannet_bus::raw::{self, RawSubscriber};
use gannet_recording::format;
use gannet_recording::view::{sim_ns, Viewed, Viewer};
use gannet_recording::wire::{decode_wire, type_of};

use crate::procs::ServiceArgs;
use crate::setup::Setup;

#[derive(Debug, Clone, clap::Args)]
pub struct ViewArgs {
    /// Where the WebSocket server listens (HOST:PORT); Foxglove opens ws://HOST:PORT.
    #[arg(long, default_value = "127.0.0.1:8765", value_name = "HOST:PORT")]
    pub listen: String,
    /// Key expression to watch.
    #[arg(long, default_value = "gannet/**")]
    pub keyexpr: String,
    /// The bus, and the run watched (its robot names the joints).
    #[command(flatten)]
    pub args: ServiceArgs,
}

/// The viewer channels of one server.
struct Channels {
    image: Channel<RawImage>,
    blob: Channel<ImageAnnotations>,
    joints: Channel<JointStates>,
    tf: Channel<FrameTransforms>,
    errors: Arc<RawChannel>,
}

impl Channels {
    fn new(ctx: &Arc<foxglove::Context>) -> Result<Self> {
        let errors = ChannelBuilder::new(format::ERRORS)
            .context(ctx)
            .message_encoding("json")
            .schema(foxglove::Schema::new(
                "gannet.GoalErrors",
                "jsonschema",
                format::ERRORS_SCHEMA.as_bytes().to_vec(),
            ))
            .build_raw()
            .map_err(|e| anyhow!("the errors channel: {e}"))?;
        Ok(Self {
            image: ChannelBuilder::new(format::IMAGE).context(ctx).build(),
            blob: ChannelBuilder::new(format::BLOB).context(ctx).build(),
            joints: ChannelBuilder::new(format::JOINTS).context(ctx).build(),
            tf: ChannelBuilder::new(format::TF).context(ctx).build(),
            errors,
        })
    }

    fn log(&self, v: &Viewed, ns: u64) {
        match v {
            Viewed::Image(m) => self.image.log_with_time(m, ns),
            Viewed::Blob(m) => self.blob.log_with_time(m, ns),
            Viewed::Joints(m) => self.joints.log_with_time(m, ns),
            Viewed::Transforms(m) => self.tf.log_with_time(m, ns),
            Viewed::Errors(j) => self.errors.log_with_meta(
                j.to_string().as_bytes(),
                foxglove::PartialMetadata::with_log_time(ns),
            ),
        }
    }
}

/// A live server: drop it to stop.
pub struct Live {
    server: foxglove::WebSocketServerHandle,
    _sub: RawSubscriber,
    /// The channels live as long as their context.
    _ctx: Arc<foxglove::Context>,
}

impl std::fmt::Debug for Live {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Live")
            .field("port", &self.server.port())
            .finish_non_exhaustive()
    }
}

impl Live {
    /// The port it listens on.
    pub fn port(&self) -> u16 {
        self.server.port()
    }

    pub fn stop(self) {
        let _ = self.server.stop();
    }
}

/// Serves `keyexpr` of `session` on `listen` (HOST:PORT).
pub async fn serve(
    session: &zenoh::Session,
    keyexpr: &str,
    listen: &str,
    joint_names: Vec<String>,
) -> Result<Live> {
    let (host, port) = crate::procs::host_port("--listen", listen)?;
    let ctx = foxglove::Context::new();
    let channels = Channels::new(&ctx)?;
    let server = WebSocketServer::new()
        .name("gannet")
        .context(&ctx)
        .bind(host, port)
        .start()
        .await
        .map_err(|e| anyhow!("starting the Foxglove server on {listen}: {e}"))?;
    let state = Mutex::new((Viewer::new(joint_names), 0u64));
    let sub = raw::subscribe(session, keyexpr, move |s| {
        let Some(ty) = type_of(&s.key, s.schema.as_deref()) else {
            return;
        };
        let Ok(wire) = decode_wire(&ty, &s.bytes) else {
            return;
        };
        let Ok(mut st) = state.lock() else {
            return;
        };
        let (viewer, clock) = &mut *st;
        if let Some(t) = wire.sim_time_s() {
            *clock = (*clock).max(sim_ns(t));
        }
        let ns = wire.sim_time_s().map_or(*clock, sim_ns);
        if let Some(v) = viewer.view(&s.key, &wire) {
            channels.log(&v, ns);
        }
    })
    .await
    .with_context(|| format!("subscribing to {keyexpr}"))?;
    Ok(Live {
        server,
        _sub: sub,
        _ctx: ctx,
    })
}

/// `gannet view`: serves until Ctrl-C or SIGTERM.
pub async fn view(a: ViewArgs) -> Result<()> {
    let run = crate::procs::run_file_of(&a.args)?;
    let names = Setup::load(&run)
        .map(|s| s.joint_names())
        .unwrap_or_default();
    if a.keyexpr.is_empty() {
        bail!("--keyexpr is empty");
    }
    let session = zenoh::open(a.args.zenoh.options().to_config()?)
        .await
        .map_err(|e| anyhow!("opening a Zenoh session: {e}"))?;
    let live = serve(&session, &a.keyexpr, &a.listen, names).await?;
    let reach = match gannet_bus::exposure::exposure(&format!("tcp/{}", a.listen)) {
        gannet_bus::exposure::Exposure::Open { .. } => "other hosts can connect",
        _ => "this machine only",
    };
    eprintln!(
        "Foxglove server on ws://{} ({reach}), showing {}: in Foxglove, Open connection, \
         Foxglove WebSocket, this address; Ctrl-C to stop",
        a.listen, a.keyexpr
    );
    crate::procs::interrupted().await;
    live.stop();
    session.close().await.ok();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_layout_shows_every_viewer_channel() {
        let layout: serde_json::Value =
            serde_json::from_str(include_str!("../../../deploy/foxglove-layout.json")).unwrap();
        let text = layout.to_string();
        for topic in [
            format::IMAGE,
            format::BLOB,
            format::TF,
            format::ERRORS,
            format::JOINTS,
        ] {
            assert!(text.contains(&format!("\"{topic}")), "{topic}");
        }
    }
}
