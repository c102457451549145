//! The Zenoh configurations of a deployment over mutual TLS: a router that accepts only
//! clients holding a certificate of the deployment's authority, and a client per identity of
//! [`crate::certs`]. The certificates' paths are written as given (relative ones are taken
//! from the working directory of the process that reads the configuration).

use std::path::Path;

use serde_json::{json, Value};

use crate::certs::files;

/// The TLS settings of `identity`, whose files are in `certs`: it proves who it is with its
/// certificate, and trusts only the authority's.
fn tls(certs: &Path, identity: &str, listen: bool) -> Value {
    let (ca, _) = files(certs, "ca");
    let (cert, key) = files(certs, identity);
    let s = |p: &Path| p.display().to_string();
    let mut t = json!({
        "root_ca_certificate": s(&ca),
        "enable_mtls": true,
        "connect_certificate": s(&cert),
        "connect_private_key": s(&key),
        "verify_name_on_connect": true,
    });
    if listen {
        t["listen_certificate"] = json!(s(&cert));
        t["listen_private_key"] = json!(s(&key));
    }
    t
}

/// The router of a secure deployment: listens on `listen` (tls/… endpoints), mutual TLS.
pub fn router(certs: &Path, listen: &[String]) -> Value {
    json!({
        "mode": "router",
        "listen": { "endpoints": listen },
        "scouting": { "multicast": { "enabled": false } },
        "transport": { "link": { "tls": tls(certs, "router", true) } },
    })
}

/// A client of a secure deployment's router at `connect`, as `identity`.
pub fn client(certs: &Path, identity: &str, connect: &[String]) -> Value {
    json!({
        "mode": "client",
        "connect": { "endpoints": connect },
        "scouting": { "multicast": { "enabled": false } },
        "transport": { "link": { "tls": tls(certs, identity, false) } },
    })
}

/// A configuration as Zenoh takes it.
pub fn to_config(v: &Value) -> anyhow::Result<zenoh::Config> {
    zenoh::Config::from_json5(&v.to_string()).map_err(|e| anyhow::anyhow!("{e}"))
}
