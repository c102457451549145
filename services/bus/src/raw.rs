//! Payloads as bytes, for the tools that carry messages without reading them: the recorder
//! subscribes to whole key expressions, the replay puts recorded payloads back on their keys.
//! They use the same advanced publisher and subscriber as the services' streams, so a replay
//! reaches a learner as vision's stream would, and a recorder started before the loop misses
//! nothing.

use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh_ext::{
    AdvancedPublisherBuilderExt, AdvancedSubscriberBuilderExt, CacheConfig, HistoryConfig,
    MissDetectionConfig, RecoveryConfig,
};

use crate::{zerr, BusError, HEARTBEAT};

/// One payload received, with its key and its encoding's schema (`gannet.<Type>.v<N>`).
#[derive(Debug, Clone, PartialEq)]
pub struct RawSample {
    pub key: String,
    pub schema: Option<String>,
    pub bytes: Vec<u8>,
}

/// A subscriber of raw payloads; each goes to `deliver` as it comes.
pub struct RawSubscriber {
    _sub: zenoh_ext::AdvancedSubscriber<()>,
    _misses: zenoh_ext::SampleMissListener<()>,
    missed: std::sync::Arc<std::sync::atomic::AtomicU64>,
}

impl std::fmt::Debug for RawSubscriber {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RawSubscriber")
            .field("missed", &self.missed())
            .finish_non_exhaustive()
    }
}

impl RawSubscriber {
    /// Messages of cached publishers lost for good (gone from their caches before they could
    /// be recovered).
    pub fn missed(&self) -> u64 {
        self.missed.load(std::sync::atomic::Ordering::Relaxed)
    }
}

/// Subscribes to `keyexpr`: every sample, with the history the cached publishers hold when it
/// starts and recovery of what it misses, in order per publisher.
pub async fn subscribe(
    session: &zenoh::Session,
    keyexpr: &str,
    deliver: impl Fn(RawSample) + Send + Sync + 'static,
) -> Result<RawSubscriber, BusError> {
    let sub = session
        .declare_subscriber(keyexpr.to_string())
        .recovery(RecoveryConfig::default().heartbeat())
        .history(HistoryConfig::default())
        .callback(move |s| {
            deliver(RawSample {
                key: s.key_expr().as_str().to_string(),
                schema: s
                    .encoding()
                    .schema()
                    .map(|b| String::from_utf8_lossy(b).into_owned()),
                bytes: s.payload().to_bytes().into_owned(),
            })
        })
        .await
        .map_err(zerr)?;
    let missed = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let missed2 = missed.clone();
    let ke = keyexpr.to_string();
    let misses = sub
        .sample_miss_listener()
        .callback(move |miss| {
            missed2.fetch_add(u64::from(miss.nb()), std::sync::atomic::Ordering::Relaxed);
            tracing::warn!(key = %ke, source = ?miss.source(), missed = miss.nb(),
                "messages lost for good (gone from the publisher's cache)");
        })
        .await
        .map_err(zerr)?;
    Ok(RawSubscriber {
        _sub: sub,
        _misses: misses,
        missed,
    })
}

/// A reliable, blocking publisher of payloads with `schema` on `key`, keeping its last `cache`
/// for subscribers that come late or miss some, as [`crate::Bus::cached_publisher`].
pub struct RawPublisher(zenoh_ext::AdvancedPublisher<'static>);

impl std::fmt::Debug for RawPublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("RawPublisher")
            .field(&self.0.key_expr().as_str())
            .finish()
    }
}

impl RawPublisher {
    pub async fn new(
        session: &zenoh::Session,
        key: &str,
        schema: &str,
        cache: usize,
    ) -> Result<Self, BusError> {
        let p = session
            .declare_publisher(key.to_string())
            .congestion_control(CongestionControl::Block)
            .encoding(Encoding::APPLICATION_OCTET_STREAM.with_schema(schema.to_string()))
            .cache(CacheConfig::default().max_samples(cache.max(1)))
            .sample_miss_detection(MissDetectionConfig::default().sporadic_heartbeat(HEARTBEAT))
            .publisher_detection()
            .await
            .map_err(zerr)?;
        Ok(Self(p))
    }

    /// Whether a subscriber of its key exists.
    pub async fn matched(&self) -> bool {
        self.0.matching_status().await.is_ok_and(|m| m.matching())
    }

    pub async fn put(&self, bytes: &[u8]) -> Result<(), BusError> {
        self.0.put(bytes.to_vec()).await.map_err(zerr)
    }
}
