//! gannet-bus: the only crate that touches Zenoh directly for the services.
//!
//! - [`ZenohOptions`]: a Zenoh `Config` from the usual options (config file, mode, connect,
//!   listen, multicast scouting), and the loopback configurations `gannet up` and tests use.
//! - [`Bus`]: one service's Zenoh session with its robot's [`Keys`]: typed publishers that
//!   stamp a header and an encoding on every put, typed subscribers that decode, count and log
//!   bad payloads and go on, and the service's liveliness token.
//! - [`Shutdown`]: the signal every service's `run` loop selects on; [`throttle`]: warnings
//!   that repeat print once a period, with a count of those held back.
//!
//! A stream that must not lose data across a restart or a short disconnect (observations, on
//! their way to the learner) uses Zenoh's advanced publisher and subscriber (zenoh-ext): the
//! publisher keeps its last samples in a cache and announces its sequence numbers by
//! heartbeat; the subscriber asks the cache for history when it starts, recovers gaps it
//! sees, and counts what it could not recover ([`Bus::cached_publisher`],
//! [`Bus::subscribe_recovering`]).

pub mod exposure;
pub mod raw;
pub mod throttle;

use std::marker::PhantomData;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use thiserror::Error;
use tokio::sync::{mpsc, watch};
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh_ext::{
    AdvancedPublisherBuilderExt, AdvancedSubscriberBuilderExt, CacheConfig, HistoryConfig,
    MissDetectionConfig, RecoveryConfig,
};

use gannet_schema::{decode, encode, Header, KeyError, Keys, Message};

#[derive(Debug, Error)]
pub enum BusError {
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error("zenoh config: {0}")]
    Config(String),
    #[error(transparent)]
    Key(#[from] KeyError),
    #[error(transparent)]
    Encode(#[from] gannet_schema::EncodeError),
}

fn zerr(e: impl std::fmt::Display) -> BusError {
    BusError::Zenoh(e.to_string())
}

/// Zenoh's usual options, as the Zenoh examples take them.
#[derive(Debug, Clone, Default)]
pub struct ZenohOptions {
    /// A Zenoh configuration file (json5); `ZENOH_CONFIG` is read when unset.
    pub config: Option<PathBuf>,
    /// A Zenoh configuration as json5 text, taken instead of any file.
    pub inline: Option<String>,
    /// `peer`, `client` or `router`.
    pub mode: Option<String>,
    pub connect: Vec<String>,
    pub listen: Vec<String>,
    pub no_multicast_scouting: bool,
}

impl ZenohOptions {
    /// A client of a router on this machine at `port`, no scouting.
    pub fn loopback_client(port: u16) -> Self {
        Self {
            mode: Some("client".into()),
            connect: vec![format!("tcp/127.0.0.1:{port}")],
            no_multicast_scouting: true,
            ..Self::default()
        }
    }

    /// A router listening on this machine at `port`, no scouting.
    pub fn loopback_router(port: u16) -> Self {
        Self {
            mode: Some("router".into()),
            listen: vec![format!("tcp/127.0.0.1:{port}")],
            no_multicast_scouting: true,
            ..Self::default()
        }
    }

    pub fn to_config(&self) -> Result<zenoh::Config, BusError> {
        let cfgerr =
            |what: &str, e: &dyn std::fmt::Display| BusError::Config(format!("{what}: {e}"));
        let mut c = match (&self.inline, &self.config) {
            (Some(text), _) => zenoh::Config::from_json5(text)
                .map_err(|e| cfgerr("the run's Zenoh configuration", &e))?,
            (None, Some(p)) => {
                zenoh::Config::from_file(p).map_err(|e| cfgerr(&p.display().to_string(), &e))?
            }
            (None, None) => match std::env::var_os("ZENOH_CONFIG") {
                Some(p) => zenoh::Config::from_file(&p)
                    .map_err(|e| cfgerr(&format!("ZENOH_CONFIG={}", p.to_string_lossy()), &e))?,
                None => zenoh::Config::default(),
            },
        };
        if let Some(m) = &self.mode {
            if !["peer", "client", "router"].contains(&m.as_str()) {
                return Err(BusError::Config(format!(
                    "mode {m:?}: want peer, client or router"
                )));
            }
            c.insert_json5("mode", &format!("{m:?}"))
                .map_err(|e| cfgerr("mode", &e))?;
        }
        let list = |v: &[String]| {
            format!(
                "[{}]",
                v.iter()
                    .map(|s| format!("{s:?}"))
                    .collect::<Vec<_>>()
                    .join(",")
            )
        };
        if !self.connect.is_empty() {
            c.insert_json5("connect/endpoints", &list(&self.connect))
                .map_err(|e| cfgerr("connect", &e))?;
            if self.config.is_none() && self.inline.is_none() {
                // A client started before its router waits for it (30 s) instead of failing
                // at once, so the processes of a run can start in any order.
                c.insert_json5(
                    "connect/timeout_ms",
                    "{ router: -1, peer: -1, client: 30000 }",
                )
                .map_err(|e| cfgerr("connect", &e))?;
            }
        }
        if !self.listen.is_empty() {
            c.insert_json5("listen/endpoints", &list(&self.listen))
                .map_err(|e| cfgerr("listen", &e))?;
        }
        if self.config.is_none()
            && self.inline.is_none()
            && matches!(self.mode.as_deref(), Some("peer" | "router"))
        {
            // Peers linked to each other directly, found through a router: gossip goes every
            // hop, so that a peer that restarts finds all the others again (with one hop it
            // could miss some, and their caches' history with them).
            c.insert_json5("scouting/gossip/multihop", "true")
                .map_err(|e| cfgerr("scouting", &e))?;
        }
        if self.no_multicast_scouting {
            c.insert_json5("scouting/multicast/enabled", "false")
                .map_err(|e| cfgerr("scouting", &e))?;
        }
        // Services stamp their own headers; keep Zenoh's timestamps off.
        Ok(c)
    }
}

/// A free TCP port on 127.0.0.1 (bound and released at once).
pub fn free_port() -> std::io::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

/// One service's session on the bus.
#[derive(Debug, Clone)]
pub struct Bus {
    session: zenoh::Session,
    keys: Keys,
    service: &'static str,
    seq: Arc<AtomicU64>,
}

impl Bus {
    /// Opens a session for `service` of `robot`.
    pub async fn open(
        opts: &ZenohOptions,
        robot: &str,
        service: &'static str,
    ) -> Result<Self, BusError> {
        let keys = Keys::new(robot)?;
        let session = zenoh::open(opts.to_config()?).await.map_err(zerr)?;
        Ok(Self {
            session,
            keys,
            service,
            seq: Arc::new(AtomicU64::new(0)),
        })
    }

    pub fn keys(&self) -> &Keys {
        &self.keys
    }
    pub fn service(&self) -> &'static str {
        self.service
    }
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// The next header of this service.
    pub fn header(&self) -> Header {
        Header::now(self.seq.fetch_add(1, Ordering::Relaxed))
    }

    /// A reliable, blocking publisher of `M` on `key`.
    pub async fn publisher<M: Message>(&self, key: &str) -> Result<Publisher<M>, BusError> {
        let p = self
            .session
            .declare_publisher(key.to_string())
            .congestion_control(CongestionControl::Block)
            .encoding(Encoding::APPLICATION_OCTET_STREAM.with_schema(M::encoding_schema()))
            .await
            .map_err(zerr)?;
        Ok(Publisher {
            inner: Inner::Plain(p),
            _m: PhantomData,
        })
    }

    /// A reliable, blocking publisher of `M` on `key` that keeps its last `cache` messages for
    /// subscribers made by [`Bus::subscribe_recovering`]: one that starts (or restarts) late
    /// gets them as history, one that misses some (a short disconnect) learns it from the
    /// heartbeat and gets them back.
    pub async fn cached_publisher<M: Message>(
        &self,
        key: &str,
        cache: usize,
    ) -> Result<Publisher<M>, BusError> {
        let p = self
            .session
            .declare_publisher(key.to_string())
            .congestion_control(CongestionControl::Block)
            .encoding(Encoding::APPLICATION_OCTET_STREAM.with_schema(M::encoding_schema()))
            .cache(CacheConfig::default().max_samples(cache.max(1)))
            .sample_miss_detection(MissDetectionConfig::default().sporadic_heartbeat(HEARTBEAT))
            .publisher_detection()
            .await
            .map_err(zerr)?;
        Ok(Publisher {
            inner: Inner::Cached(p),
            _m: PhantomData,
        })
    }

    /// A subscriber of `M` on `key`. Payloads that do not decode are counted, logged and
    /// dropped; the subscriber goes on.
    pub async fn subscribe<M: Message + Send + 'static>(
        &self,
        key: &str,
    ) -> Result<Subscriber<M>, BusError> {
        let (tx, rx) = mpsc::unbounded_channel();
        let bad = Arc::new(Bad::default());
        let bad2 = bad.clone();
        let service = self.service;
        let sub = self
            .session
            .declare_subscriber(key.to_string())
            .callback(move |sample| deliver(&tx, &bad2, service, &sample))
            .await
            .map_err(zerr)?;
        Ok(Subscriber {
            rx,
            bad,
            missed: Arc::default(),
            _sub: Sub::Plain { _sub: sub },
        })
    }

    /// A subscriber of `M` on `key` that gets the history of [`Bus::cached_publisher`]s when it
    /// starts (and of any that appear later), in order, and recovers messages it missed from
    /// their caches. Messages that could not be recovered are counted
    /// ([`Subscriber::missed`]) and logged.
    pub async fn subscribe_recovering<M: Message + Send + 'static>(
        &self,
        key: &str,
    ) -> Result<Subscriber<M>, BusError> {
        self.advanced(key, true).await
    }

    /// A subscriber of `M` on `key` that takes each [`Bus::cached_publisher`]'s messages in
    /// order and recovers those it missed (a short disconnect, a router restart) from its
    /// cache before it goes on; no history when it starts (a service that needs the past asks
    /// for it, [`Bus::history`]). Messages that could not be recovered are counted
    /// ([`Subscriber::missed`]) and logged.
    pub async fn subscribe_ordered<M: Message + Send + 'static>(
        &self,
        key: &str,
    ) -> Result<Subscriber<M>, BusError> {
        self.advanced(key, false).await
    }

    async fn advanced<M: Message + Send + 'static>(
        &self,
        key: &str,
        history: bool,
    ) -> Result<Subscriber<M>, BusError> {
        let (tx, rx) = mpsc::unbounded_channel();
        let bad = Arc::new(Bad::default());
        let missed = Arc::new(AtomicU64::new(0));
        let (bad2, missed2) = (bad.clone(), missed.clone());
        let service = self.service;
        let builder = self
            .session
            .declare_subscriber(key.to_string())
            .recovery(RecoveryConfig::default().heartbeat())
            .subscriber_detection()
            .callback(move |sample| deliver(&tx, &bad2, service, &sample));
        // History once, at the start. Not `detect_late_publishers`: in zenoh-ext 1.10 a
        // publisher found that way has its live samples delivered before its history
        // arrives, and the history is then dropped as old (seen as whole goals lost by a
        // restarted learner, in about two runs of three of tests/faults.rs).
        let sub = if history {
            builder.history(HistoryConfig::default()).await
        } else {
            builder.await
        }
        .map_err(zerr)?;
        let ke = key.to_string();
        let listener = sub
            .sample_miss_listener()
            .callback(move |miss| {
                let n = missed2.fetch_add(u64::from(miss.nb()), Ordering::Relaxed)
                    + u64::from(miss.nb());
                tracing::warn!(
                    service,
                    key = %ke,
                    source = ?miss.source(),
                    missed = miss.nb(),
                    total = n,
                    "messages lost for good (gone from the publisher's cache)"
                );
            })
            .await
            .map_err(zerr)?;
        Ok(Subscriber {
            rx,
            bad,
            missed,
            _sub: Sub::Recovering {
                _sub: sub,
                _misses: listener,
            },
        })
    }

    /// Answers queries on `key` with the latest message handed to [`Latest::set`], so a
    /// service that starts late gets it at once instead of waiting for the next put.
    pub async fn latest<M: Message>(&self, key: &str) -> Result<Latest<M>, BusError> {
        let slot: Arc<std::sync::Mutex<Option<Vec<u8>>>> = Arc::default();
        let slot2 = slot.clone();
        let ke = key.to_string();
        let q = self
            .session
            .declare_queryable(key.to_string())
            .callback(move |query| {
                let latest = slot2.lock().ok().and_then(|g| g.clone());
                if let Some(bytes) = latest {
                    let ke = ke.clone();
                    // The reply is sent from Zenoh's own thread: `wait` does not block on I/O.
                    use zenoh::Wait;
                    if let Err(e) = query
                        .reply(ke, bytes)
                        .encoding(
                            Encoding::APPLICATION_OCTET_STREAM.with_schema(M::encoding_schema()),
                        )
                        .wait()
                    {
                        tracing::warn!("could not answer a query for the latest message: {e}");
                    }
                }
            })
            .await
            .map_err(zerr)?;
        Ok(Latest {
            slot,
            _q: q,
            _m: PhantomData,
        })
    }

    /// Asks the queryables on `key` for their latest message (decoded; bad replies are
    /// logged and skipped).
    pub async fn query<M: Message>(
        &self,
        key: &str,
        timeout: std::time::Duration,
    ) -> Result<Vec<M>, BusError> {
        let replies = self
            .session
            .get(key.to_string())
            .timeout(timeout)
            .await
            .map_err(zerr)?;
        Ok(decode_replies(key, replies).await)
    }

    /// Watches the liveliness token `key` (for instance `Keys::alive("learner")`, or a
    /// wildcard): `true` when it appears (or already exists), `false` when it goes.
    pub async fn presence(&self, key: &str) -> Result<Presence, BusError> {
        let (tx, rx) = mpsc::unbounded_channel();
        let sub = self
            .session
            .liveliness()
            .declare_subscriber(key.to_string())
            .history(true)
            .callback(move |sample| {
                let put = sample.kind() == zenoh::sample::SampleKind::Put;
                let _ = tx.send((sample.key_expr().as_str().to_string(), put));
            })
            .await
            .map_err(zerr)?;
        Ok(Presence { rx, _sub: sub })
    }

    /// What the [`Bus::cached_publisher`]s of `key` hold now, every message of their caches
    /// (or each cache's `newest` ones), decoded (bad ones are logged and skipped), in no
    /// particular order. A service that needs the past (a restarted one, or one that waited
    /// too long, see [`Reask`]) asks for it after subscribing, so that history and live
    /// messages overlap rather than leave a gap, and drops what it has already seen.
    pub async fn history<M: Message>(
        &self,
        key: &str,
        newest: Option<u32>,
        timeout: std::time::Duration,
    ) -> Result<Vec<M>, BusError> {
        let selector = match newest {
            Some(n) => format!("{key}/@adv/pub/**?_max={n}"),
            None => format!("{key}/@adv/pub/**"),
        };
        let replies = self
            .session
            .get(selector)
            .consolidation(zenoh::query::ConsolidationMode::None)
            .accept_replies(zenoh::query::ReplyKeyExpr::Any)
            .timeout(timeout)
            .await
            .map_err(zerr)?;
        Ok(decode_replies(key, replies).await)
    }

    /// Declares `gannet/<robot>/alive/<service>`; dropped when the returned token is.
    pub async fn alive(&self) -> Result<zenoh::liveliness::LivelinessToken, BusError> {
        self.session
            .liveliness()
            .declare_token(self.keys.alive(self.service))
            .await
            .map_err(zerr)
    }

    pub async fn close(self) -> Result<(), BusError> {
        self.session.close().await.map_err(zerr)
    }
}

/// When a service that waits on its inputs asks their caches again ([`Bus::history`]): at
/// its start, and whenever nothing came for [`Reask::EVERY`]. Whatever was lost on the way (a
/// restarted publisher or subscriber, a short disconnect, a router restart) comes back so; the
/// service drops what it has already taken.
#[derive(Debug)]
pub struct Reask {
    next: tokio::time::Instant,
}

impl Default for Reask {
    fn default() -> Self {
        Self::new()
    }
}

impl Reask {
    /// Quiet this long (wall time, no input taken), a waiting service asks again. The loop
    /// answers within milliseconds when all is well; a retrain it waits for takes well under
    /// this.
    pub const EVERY: std::time::Duration = std::time::Duration::from_millis(1000);
    /// How long one re-ask waits for replies.
    pub const TIMEOUT: std::time::Duration = std::time::Duration::from_millis(1000);

    /// Due after a quiet [`Reask::EVERY`] (a service asks once before its loop, so that
    /// what it missed comes before the live messages waiting for it).
    pub fn new() -> Self {
        Self {
            next: tokio::time::Instant::now() + Self::EVERY,
        }
    }
    /// Resolves when it is time to ask.
    pub async fn due(&self) {
        tokio::time::sleep_until(self.next).await;
    }
    /// Asked: the next ask after another quiet [`Reask::EVERY`].
    pub fn asked(&mut self) {
        self.next = tokio::time::Instant::now() + Self::EVERY;
    }
    /// An input was taken: the quiet starts again.
    pub fn progressed(&mut self) {
        self.asked();
    }
}

/// How often a cached publisher tells its subscribers its last sequence number (only when it
/// changed), so that they notice a lost tail.
const HEARTBEAT: std::time::Duration = std::time::Duration::from_millis(250);

/// Every reply to a query, decoded; bad payloads and error replies are logged and skipped.
async fn decode_replies<M: Message>(
    key: &str,
    replies: zenoh::handlers::FifoChannelHandler<zenoh::query::Reply>,
) -> Vec<M> {
    let mut out = Vec::new();
    while let Ok(r) = replies.recv_async().await {
        match r.result() {
            Ok(sample) => match decode::<M>(&sample.payload().to_bytes()) {
                Ok(m) => out.push(m),
                Err(e) => tracing::warn!(key, "dropped a reply: {e}"),
            },
            // A cache that does not answer in time (its service stopped): the waiter asks
            // again, and says so once it gives up.
            Err(e) => tracing::debug!(
                key,
                "query error: {}",
                String::from_utf8_lossy(&e.payload().to_bytes())
            ),
        }
    }
    out
}

/// Payloads a subscriber could not decode: counted, and logged at most once a period.
#[derive(Debug, Default)]
struct Bad {
    count: AtomicU64,
    log: throttle::Throttle,
}

/// Decodes one sample for a subscriber; counts and logs what does not decode.
fn deliver<M: Message>(
    tx: &mpsc::UnboundedSender<M>,
    bad: &Bad,
    service: &str,
    sample: &zenoh::sample::Sample,
) {
    match decode::<M>(&sample.payload().to_bytes()) {
        Ok(m) => {
            let _ = tx.send(m);
        }
        Err(e) => {
            let n = bad.count.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(held) = bad.log.check(std::time::Instant::now()) {
                tracing::warn!(
                    service,
                    key = %sample.key_expr(),
                    bad = n,
                    held_back = held,
                    "dropped a payload: {e}"
                );
            }
        }
    }
}

/// Publishes messages of one type.
pub struct Publisher<M> {
    inner: Inner,
    _m: PhantomData<fn(M)>,
}

enum Inner {
    Plain(zenoh::pubsub::Publisher<'static>),
    Cached(zenoh_ext::AdvancedPublisher<'static>),
}

impl<M> std::fmt::Debug for Publisher<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (kind, key) = match &self.inner {
            Inner::Plain(p) => ("plain", p.key_expr().as_str()),
            Inner::Cached(p) => ("cached", p.key_expr().as_str()),
        };
        f.debug_struct("Publisher")
            .field("kind", &kind)
            .field("key", &key)
            .finish()
    }
}

impl<M: Message> Publisher<M> {
    pub async fn put(&self, msg: &M) -> Result<(), BusError> {
        match &self.inner {
            Inner::Plain(p) => p.put(encode(msg)?).await.map_err(zerr),
            Inner::Cached(p) => p.put(encode(msg)?).await.map_err(zerr),
        }
    }
}

/// The latest message of one type, served to queries (see [`Bus::latest`]).
#[derive(Debug)]
pub struct Latest<M> {
    slot: Arc<std::sync::Mutex<Option<Vec<u8>>>>,
    _q: zenoh::query::Queryable<()>,
    _m: PhantomData<fn(M)>,
}

impl<M: Message> Latest<M> {
    /// Serves `msg` from now on; one that cannot be encoded is refused (the last one stays).
    pub fn set(&self, msg: &M) -> Result<(), BusError> {
        let bytes = encode(msg)?;
        if let Ok(mut g) = self.slot.lock() {
            *g = Some(bytes);
        }
        Ok(())
    }
}

/// Receives decoded messages of one type.
pub struct Subscriber<M> {
    rx: mpsc::UnboundedReceiver<M>,
    bad: Arc<Bad>,
    missed: Arc<AtomicU64>,
    _sub: Sub,
}

/// Held for its `Drop`, which undeclares the subscription.
enum Sub {
    Plain {
        _sub: zenoh::pubsub::Subscriber<()>,
    },
    Recovering {
        _sub: zenoh_ext::AdvancedSubscriber<()>,
        _misses: zenoh_ext::SampleMissListener<()>,
    },
}

impl<M> std::fmt::Debug for Subscriber<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = match &self._sub {
            Sub::Plain { .. } => "plain",
            Sub::Recovering { .. } => "recovering",
        };
        f.debug_struct("Subscriber")
            .field("kind", &kind)
            .field("undecodable", &self.undecodable())
            .field("missed", &self.missed())
            .finish()
    }
}

impl<M> Subscriber<M> {
    /// The next message; `None` when the session closed.
    pub async fn recv(&mut self) -> Option<M> {
        self.rx.recv().await
    }
    /// Payloads on this key that did not decode.
    pub fn undecodable(&self) -> u64 {
        self.bad.count.load(Ordering::Relaxed)
    }
    /// Messages a recovering subscriber knows it lost for good (0 for a plain one).
    pub fn missed(&self) -> u64 {
        self.missed.load(Ordering::Relaxed)
    }
}

/// Appearances (`true`) and departures (`false`) of a liveliness token, see [`Bus::presence`].
#[derive(Debug)]
pub struct Presence {
    rx: mpsc::UnboundedReceiver<(String, bool)>,
    _sub: zenoh::pubsub::Subscriber<()>,
}

impl Presence {
    /// The next change; `None` when the session closed.
    pub async fn recv(&mut self) -> Option<bool> {
        self.rx.recv().await.map(|(_, p)| p)
    }
    /// The next change with the token's key (for a wildcard, e.g. `gannet/<robot>/alive/*`).
    pub async fn recv_keyed(&mut self) -> Option<(String, bool)> {
        self.rx.recv().await
    }
}

/// The stop signal of a set of services.
#[derive(Debug, Clone)]
pub struct Shutdown(watch::Receiver<bool>);

/// Fires a [`Shutdown`].
#[derive(Debug)]
pub struct ShutdownTrigger(watch::Sender<bool>);

impl ShutdownTrigger {
    pub fn fire(&self) {
        let _ = self.0.send(true);
    }
}

/// A new stop signal and its trigger.
pub fn shutdown() -> (ShutdownTrigger, Shutdown) {
    let (tx, rx) = watch::channel(false);
    (ShutdownTrigger(tx), Shutdown(rx))
}

impl Shutdown {
    /// Resolves once the trigger fires (or is dropped).
    pub async fn wait(&mut self) {
        let _ = self.0.wait_for(|v| *v).await;
    }
    pub fn fired(&self) -> bool {
        *self.0.borrow()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_zenoh_configs_load() {
        let deploy = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy");
        for f in [
            "zenohd.json5",
            "client.json5",
            "remote-learner/host-a-router.json5",
            "remote-learner/host-a-client.json5",
            "remote-learner/host-b-client.json5",
        ] {
            let o = ZenohOptions {
                config: Some(deploy.join(f)),
                ..ZenohOptions::default()
            };
            o.to_config().unwrap_or_else(|e| panic!("{f}: {e}"));
        }
    }

    #[test]
    fn peers_and_routers_gossip_every_hop_unless_a_file_says() {
        let multihop = |mode: &str, config: Option<std::path::PathBuf>| {
            let c = ZenohOptions {
                mode: Some(mode.into()),
                config,
                ..ZenohOptions::default()
            }
            .to_config()
            .unwrap();
            c.get_json("scouting/gossip/multihop").unwrap()
        };
        assert_eq!(multihop("peer", None), "true");
        assert_eq!(multihop("router", None), "true");
        assert_ne!(multihop("client", None), "true");
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/zenohd.json5");
        assert_ne!(
            multihop("router", Some(file)),
            "true",
            "a config file is taken as it is"
        );
    }

    #[test]
    fn bad_options_are_named() {
        let o = ZenohOptions {
            mode: Some("server".into()),
            ..ZenohOptions::default()
        };
        let e = o.to_config().unwrap_err().to_string();
        assert!(
            e.contains("server") && e.contains("peer, client or router"),
            "{e}"
        );
        let o = ZenohOptions {
            config: Some("no/such.json5".into()),
            ..ZenohOptions::default()
        };
        assert!(o
            .to_config()
            .unwrap_err()
            .to_string()
            .contains("no/such.json5"));
    }
}
