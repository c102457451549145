//! Mutual TLS: a router of a deployment's authority takes clients that hold one of its
//! certificates, and no other: neither a client without a certificate nor one whose
//! certificate another authority signed gets a session. Certificates are made at test time.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use common::scratch;
use gannet::secure::{client, router, to_config};
use gannet_bus::free_port;

/// Opens a session with `v`, giving up after a few seconds.
async fn open(v: serde_json::Value) -> Result<zenoh::Session, String> {
    let mut c = to_config(&v).map_err(|e| e.to_string())?;
    c.insert_json5(
        "connect/timeout_ms",
        "{ router: 3000, peer: 3000, client: 3000 }",
    )
    .unwrap();
    c.insert_json5("connect/exit_on_failure", "true").unwrap();
    tokio::time::timeout(Duration::from_secs(20), zenoh::open(c))
        .await
        .map_err(|_| "no answer".to_string())?
        .map_err(|e| e.to_string())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_clients_of_the_deployments_authority_connect() {
    let dir = scratch("mtls");
    let (ours, theirs) = (dir.join("ours"), dir.join("theirs"));
    gannet::certs::make(&ours, &[], 1, false).unwrap();
    gannet::certs::make(&theirs, &[], 1, false).unwrap();
    let port = free_port().unwrap();
    let _router = open(router(&ours, &[format!("tls/127.0.0.1:{port}")]))
        .await
        .unwrap();
    let at = [format!("tls/localhost:{port}")];

    // Two of ours: one publishes, the other hears it.
    let plant = open(client(&ours, "plant", &at)).await.unwrap();
    let vision = open(client(&ours, "vision", &at)).await.unwrap();
    let sub = vision.declare_subscriber("gannet/test/mtls").await.unwrap();
    let mut heard = None;
    for _ in 0..50 {
        plant.put("gannet/test/mtls", "hello").await.unwrap();
        if let Ok(Ok(s)) = tokio::time::timeout(Duration::from_millis(200), sub.recv_async()).await
        {
            heard = Some(s.payload().try_to_string().unwrap().to_string());
            break;
        }
    }
    assert_eq!(
        heard.as_deref(),
        Some("hello"),
        "a put crosses the mTLS router"
    );

    // No certificate: the router asks for one and the handshake fails.
    let mut bare = client(&ours, "plant", &at);
    let tls = bare["transport"]["link"]["tls"].as_object_mut().unwrap();
    tls.remove("connect_certificate");
    tls.remove("connect_private_key");
    tls.insert("enable_mtls".into(), false.into());
    assert!(
        open(bare).await.is_err(),
        "a client without a certificate connects"
    );

    // A certificate of another authority: refused by the router.
    let mut other = client(&theirs, "plant", &at);
    other["transport"]["link"]["tls"]["root_ca_certificate"] =
        serde_json::json!(gannet::certs::files(&ours, "ca").0.display().to_string());
    assert!(
        open(other).await.is_err(),
        "a client of another authority connects"
    );

    // And one that trusts another authority does not take our router for its own.
    assert!(
        open(client(&theirs, "plant", &at)).await.is_err(),
        "a client connects to a router of another authority"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn certs_are_made_once_with_private_keys_kept_private() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = scratch("certs");
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_gannet"))
            .args(["certs", "--out"])
            .arg(&dir)
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run(&["--hosts", "host-a,10.0.0.7"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for id in std::iter::once("ca").chain(gannet::certs::identities()) {
        let (cert, key) = gannet::certs::files(&dir, id);
        let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&key), 0o600, "{}", key.display());
        assert_eq!(mode(&cert), 0o644, "{}", cert.display());
        assert!(std::fs::read_to_string(&cert)
            .unwrap()
            .starts_with("-----BEGIN CERTIFICATE-----"));
    }
    let before = std::fs::read(dir.join("router.key")).unwrap();
    // Again: refused, naming the folder, nothing touched.
    let out = run(&[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && err.contains("--force")
            && err.contains(&dir.display().to_string()),
        "{err}"
    );
    assert_eq!(std::fs::read(dir.join("router.key")).unwrap(), before);
    // With --force: new keys.
    assert!(run(&["--force"]).status.success());
    assert_ne!(std::fs::read(dir.join("router.key")).unwrap(), before);
    std::fs::remove_dir_all(dir).ok();
}
