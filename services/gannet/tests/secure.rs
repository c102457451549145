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

    // Two of ours: the plant publishes a frame, vision (which reads frames) hears it.
    let plant = open(client(&ours, "plant", &at)).await.unwrap();
    let vision = open(client(&ours, "vision", &at)).await.unwrap();
    let sub = vision
        .declare_subscriber("gannet/test/plant/frame")
        .await
        .unwrap();
    let mut heard = None;
    for _ in 0..50 {
        plant.put("gannet/test/plant/frame", "hello").await.unwrap();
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

/// While `gannet up --secure` plays, a client holding the vision certificate puts weights and
/// commands and the monitor puts a goal and weights: the router's access policy drops them all
/// (the services never see them: nothing is refused, and the records are the undisturbed
/// run's). The vision identity cannot even subscribe to the weights, which the monitor reads.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn forged_messages_under_the_access_policy_never_reach_the_loop() {
    use common::{report, spawn_logged, wait, Kill};
    use gannet_schema::{encode, CommandKind, Goal, GoalResult, JointCommand, Weights};
    const GOALS: u32 = 40;
    const SEED: u64 = 5;
    let dir = scratch("acl");
    let certs = dir.join("certs");
    gannet::certs::make(&certs, &[], 1, false).unwrap();
    let port = free_port().unwrap();
    let (out, log) = (dir.join("run"), dir.join("up.log"));
    let listen = format!("tls/127.0.0.1:{port}");
    let mut up = Kill(vec![spawn_logged(
        &[
            "up".as_ref(),
            "--quiet".as_ref(),
            "--seed".as_ref(),
            SEED.to_string().as_ref(),
            "--goals".as_ref(),
            GOALS.to_string().as_ref(),
            "--secure".as_ref(),
            certs.as_os_str(),
            "-l".as_ref(),
            listen.as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
        &log,
    )]);
    let at = [format!("tls/localhost:{port}")];
    // The run's router may take a moment to listen.
    let as_ = |id: &str| {
        let v = client(&certs, id, &at);
        async move {
            let mut c = to_config(&v).unwrap();
            c.insert_json5(
                "connect/timeout_ms",
                "{ router: 30000, peer: 30000, client: 30000 }",
            )
            .unwrap();
            zenoh::open(c).await.unwrap()
        }
    };
    let (monitor, forger) = (as_("monitor").await, as_("vision").await);
    let keys = gannet_schema::Keys::new("oscar6").unwrap();
    let results = monitor.declare_subscriber(keys.result()).await.unwrap();
    let weights = monitor.declare_subscriber(keys.weights()).await.unwrap();
    let goals = monitor.declare_subscriber(keys.goal()).await.unwrap();
    let peeked = forger.declare_subscriber(keys.weights()).await.unwrap();
    let decode = |s: &zenoh::sample::Sample| s.payload().to_bytes().to_vec();
    let (mut w, mut g): (Option<Weights>, Option<Goal>) = (None, None);
    let deadline = tokio::time::Instant::now() + Duration::from_secs(120);
    loop {
        tokio::select! {
            r = results.recv_async() => {
                let r: GoalResult = gannet_schema::decode(&decode(&r.unwrap())).unwrap();
                if r.index >= 6 && w.is_some() && g.is_some() {
                    break;
                }
            }
            s = weights.recv_async() => w = gannet_schema::decode(&decode(&s.unwrap())).ok(),
            s = goals.recv_async() => g = gannet_schema::decode(&decode(&s.unwrap())).ok(),
            _ = tokio::time::sleep_until(deadline) => panic!("the secure run never got to goal 6"),
        }
    }
    let (w, g) = (w.unwrap(), g.unwrap());
    // The learner has published weights by now (the monitor has them); the vision identity,
    // which does not read them, was never given them.
    assert!(
        peeked.try_recv().ok().flatten().is_none(),
        "the vision identity read the weights"
    );
    // Newer weights of the same learner and epoch, which the controller would take.
    let mut forged = w.clone();
    forged.version += 1000;
    let cmd = JointCommand {
        header: w.header,
        goal: g.index,
        step: 1,
        kind: CommandKind::DeltaPosition,
        values: vec![0.3, -0.3, 0.3],
    };
    let mut next = g.clone();
    next.index += 1;
    for _ in 0..20 {
        forger
            .put(keys.weights(), encode(&forged).unwrap())
            .await
            .unwrap();
        forger
            .put(keys.command(), encode(&cmd).unwrap())
            .await
            .unwrap();
        monitor
            .put(keys.weights(), encode(&forged).unwrap())
            .await
            .unwrap();
        monitor
            .put(keys.goal(), encode(&next).unwrap())
            .await
            .unwrap();
        monitor
            .put(keys.command(), encode(&cmd).unwrap())
            .await
            .unwrap();
    }
    let status = wait(&mut up.0[0], Duration::from_secs(300), "the secure run");
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(status.success(), "the run finished; log:\n{text}");
    let got = report(&out);
    let want = serde_json::to_value(common::reach_lockstep(SEED, GOALS)).unwrap();
    assert!(
        got["goals"] == want,
        "the records equal the undisturbed run's; log:\n{text}"
    );
    for refusal in ["refused weights", "plant refused", "refused an observation"] {
        assert!(
            !text.contains(refusal),
            "{refusal:?}: a forged message got through; log:\n{text}"
        );
    }
    std::fs::remove_dir_all(dir).ok();
}

/// Setup II over mutual TLS with the access policy: the records of lockstep.
#[test]
fn landing_over_mtls_plays_the_lockstep_records() {
    let dir = scratch("mtls-land");
    let certs = dir.join("certs");
    gannet::certs::make(&certs, &[], 1, false).unwrap();
    let out = dir.join("run");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args([
            "up", "--setup", "land", "--quiet", "--seed", "2", "--goals", "8", "--secure",
        ])
        .arg(&certs)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let got = common::report(&out);
    let want = serde_json::to_value(common::land_lockstep(2, 8)).unwrap();
    assert!(got["goals"] == want, "{}", got["goals"]);
    std::fs::remove_dir_all(dir).ok();
}

/// The five services and the router as processes, each with the configuration `gannet certs`
/// wrote for it (mutual TLS, the access policy): the records of lockstep.
#[test]
fn five_processes_over_mtls_play_the_lockstep_records() {
    use common::{reach_lockstep, records, spawn, wait, Kill};
    let dir = scratch("mtls-procs");
    let certs = dir.join("certs");
    let port = free_port().unwrap();
    gannet::certs::deployment(&certs, &[], ("localhost", port), 1, false).unwrap();
    let config = |id: &str| certs.join(format!("{id}.json5")).display().to_string();
    let run = ["--seed", "3"];
    let mut kids = Kill(vec![spawn(&[
        "router",
        "--zenoh-config",
        &config("router"),
    ])]);
    for svc in ["plant", "vision", "controller", "learner"] {
        let c = config(svc);
        let mut a = vec![svc, "--zenoh-config", &c];
        a.extend(run);
        kids.0.push(spawn(&a));
    }
    let out = dir.join("run");
    let c = config("experiment");
    let mut a = vec![
        "experiment",
        "--goals",
        "10",
        "--quiet",
        "--zenoh-config",
        &c,
        "--out",
    ];
    a.push(out.to_str().unwrap());
    a.extend(run);
    let mut exp = spawn(&a);
    let status = wait(&mut exp, Duration::from_secs(120), "the experiment");
    assert!(status.success());
    drop(kids);
    assert_eq!(records(&out), reach_lockstep(3, 10));
    std::fs::remove_dir_all(dir).ok();
}

/// The shipped `deploy/secure/local.toml`, with certificates made for a free port in place of
/// `deploy/secure/certs/`: `gannet launch` plays lockstep's records over mutual TLS.
#[test]
fn the_shipped_secure_launch_file_plays_the_lockstep_records() {
    use common::{reach_lockstep, records, root, wait, Kill};
    let dir = scratch("mtls-launch");
    let certs = dir.join("certs");
    let port = free_port().unwrap();
    gannet::certs::deployment(&certs, &[], ("localhost", port), 1, false).unwrap();
    let shipped = std::fs::read_to_string(root().join("deploy/secure/local.toml")).unwrap();
    assert!(shipped.contains("deploy/secure/certs/"));
    let launch = dir.join("secure.toml");
    std::fs::write(
        &launch,
        shipped.replace("deploy/secure/certs/", &format!("{}/", certs.display())),
    )
    .unwrap();
    let out = dir.join("run");
    let mut run = Kill(vec![common::spawn_with(
        std::process::Command::new(env!("CARGO_BIN_EXE_gannet"))
            .arg("launch")
            .arg(&launch)
            .args(["--seed", "3", "--goals", "10", "--out"])
            .arg(&out),
    )]);
    assert!(wait(&mut run.0[0], Duration::from_secs(180), "the secure launch").success());
    assert_eq!(records(&out), reach_lockstep(3, 10));
    std::fs::remove_dir_all(dir).ok();
}
