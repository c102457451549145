//! Two hosts for real: two network namespaces joined by a veth pair, the router, plant,
//! vision, controller and experiment in one, the learner in the other, connected only by TCP
//! through the router. The run learns, equals the in-thread run of its seed, survives its
//! link going down for a moment without losing an observation, and `gannet echo` on host A
//! sees the weights versions advance; the same over mutual TLS with the access policy.
//! Needs root and `ip`; skips with a message elsewhere.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

use common::{reach_lockstep, records, root, spawn_with, wait, Kill};
use gannet::bench::{two_host_loop, Link};
use gannet::netns::TwoHosts;
use gannet_experiment::report::mean_errors;

const GOALS: u32 = 100;

const SEED: &str = "9";

#[test]
fn the_learner_on_another_host_teaches_the_controller() {
    learner_on_another_host(false);
}

#[test]
fn the_learner_on_another_host_teaches_the_controller_over_mutual_tls() {
    learner_on_another_host(true);
}

fn learner_on_another_host(secure: bool) {
    if let Some(why) = TwoHosts::unavailable() {
        eprintln!("skipped: {why}");
        return;
    }
    let tag = if secure { "mtls" } else { "tcp" };
    // Distinct namespaces per test: the two tests of this file may run at once.
    let hosts = TwoHosts::create(std::process::id() * 2 + u32::from(secure)).unwrap();
    let bin = Path::new(env!("CARGO_BIN_EXE_gannet"));
    let dir = std::env::temp_dir().join(format!("gannet-two-hosts-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let endpoint = format!("tcp/{}:7447", hosts.addr_a);
    let certs = dir.join("certs");
    let link = if secure {
        let made = std::process::Command::new(bin)
            .args([
                "certs",
                "--router",
                &format!("{}:7447", hosts.addr_a),
                "--out",
            ])
            .arg(&certs)
            .output()
            .unwrap();
        assert!(
            made.status.success(),
            "{}",
            String::from_utf8_lossy(&made.stderr)
        );
        Link::Secure(&certs)
    } else {
        Link::Plain(&endpoint)
    };
    let state = dir.join("learner");
    let mut kids = Kill(
        two_host_loop(
            bin,
            &hosts,
            &link,
            &["--seed", SEED],
            &[],
            &["--state-dir", state.to_str().unwrap()],
        )
        .unwrap(),
    );
    // A tool on host A watches the weights as they reach the controller's host.
    let weights_log = dir.join("weights.jsonl");
    let mut echo = TwoHosts::command(&hosts.a, bin);
    echo.args(["echo", "gannet/oscar6/learner/weights", "--json"])
        .args(link.client_args("monitor"))
        .stdout(std::fs::File::create(&weights_log).unwrap())
        .stderr(Stdio::inherit())
        .current_dir(root());
    kids.0.push(echo.spawn().unwrap());
    let out = dir.join("run");
    let mut exp = TwoHosts::command(&hosts.a, bin);
    exp.args(["experiment", "--quiet", "--seed", SEED, "--goals"])
        .arg(GOALS.to_string())
        .args(link.client_args("experiment"))
        .arg("--out")
        .arg(&out);
    let mut exp = Kill(vec![spawn_with(&mut exp)]);
    // Mid-run (a tenth of the goals learned), the link goes down for two seconds.
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&weights_log).map_or(0, |t| t.lines().count())
        < GOALS as usize / 10
    {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no weights reached host A in 120 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let flapped = exp.0[0].try_wait().unwrap().is_none();
    hosts.set_link_b(false).unwrap();
    std::thread::sleep(Duration::from_secs(2));
    hosts.set_link_b(true).unwrap();
    assert!(wait(&mut exp.0[0], Duration::from_secs(240), "the experiment").success());
    assert!(
        flapped,
        "the run ended before the link went down; make it longer"
    );
    std::thread::sleep(Duration::from_millis(1500)); // the learner saves its last retrain
    drop(kids);

    // The weights reached host A, version after version.
    let versions: Vec<u64> = std::fs::read_to_string(&weights_log)
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            assert_eq!(v["type"], "Weights", "{l}");
            v["message"]["version"].as_u64().unwrap()
        })
        .collect();
    assert!(
        versions.len() as u32 >= GOALS / 2 && versions.windows(2).all(|w| w[0] < w[1]),
        "weights versions seen on host A: {versions:?}"
    );
    // The run is the in-thread run of the same seed: nothing was lost on the way, and it
    // learns as `gannet up` does.
    let two_hosts = records(&out);
    let direct = reach_lockstep(SEED.parse().unwrap(), GOALS);
    assert_eq!(two_hosts, direct);
    let early = mean_errors(&two_hosts[..20].iter().collect::<Vec<_>>()).unwrap();
    let late = mean_errors(&two_hosts[80..].iter().collect::<Vec<_>>()).unwrap();
    assert!(
        late[1] < early[1] / 3.0 && late[1] < 2e-3,
        "error after step 2: goals 1–20 {:.2} mm, 81–100 {:.2} mm",
        early[1] * 1e3,
        late[1] * 1e3
    );
    let (_, s) = gannet_learner::store::load(&state).unwrap().unwrap();
    assert_eq!((s.missed_frames, s.missed_goals), (0, 0));
    assert!(s.trained_through_goal >= Some(GOALS - 3));
    std::fs::remove_dir_all(&dir).ok();
}

/// The shipped `deploy/secure/remote-learner/` files as they are, but for where the
/// certificates live: `gannet launch host-a.toml` in one namespace and `host-b.toml` in the
/// other, certificates made for host A's address. The run equals lockstep's, and host B's
/// launch stops its learner on SIGTERM.
#[test]
fn the_shipped_remote_learner_launch_files_run_on_two_hosts() {
    if let Some(why) = TwoHosts::unavailable() {
        eprintln!("skipped: {why}");
        return;
    }
    const GOALS: u32 = 30;
    let hosts = TwoHosts::create(std::process::id() * 2 + 7).unwrap();
    let bin = Path::new(env!("CARGO_BIN_EXE_gannet"));
    let dir = std::env::temp_dir().join(format!("gannet-shipped-hosts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let certs = dir.join("certs");
    gannet::certs::deployment(&certs, &[], (&hosts.addr_a, 7447), 1, false).unwrap();
    // Each host's launch file, pointed at the certificates made here.
    let file = |host: &str| {
        let shipped = std::fs::read_to_string(
            root().join(format!("deploy/secure/remote-learner/{host}.toml")),
        )
        .unwrap();
        assert!(shipped.contains("deploy/secure/certs/"), "{host}.toml");
        let path = dir.join(format!("{host}.toml"));
        std::fs::write(
            &path,
            shipped.replace("deploy/secure/certs/", &format!("{}/", certs.display())),
        )
        .unwrap();
        path
    };
    let (file_a, file_b) = (file("host-a"), file("host-b"));
    let mut b = TwoHosts::command(&hosts.b, bin);
    b.arg("launch")
        .arg(&file_b)
        .args(["--seed", SEED])
        .current_dir(&dir) // its learner-state/ is made here
        .stdout(Stdio::null())
        .stderr(Stdio::inherit());
    let mut host_b = Kill(vec![b.spawn().unwrap()]);
    let out = dir.join("run");
    let mut a = TwoHosts::command(&hosts.a, bin);
    a.arg("launch")
        .arg(&file_a)
        .args(["--seed", SEED, "--goals", &GOALS.to_string(), "--out"])
        .arg(&out);
    let mut host_a = Kill(vec![spawn_with(&mut a)]);
    assert!(wait(
        &mut host_a.0[0],
        Duration::from_secs(240),
        "host A's launch"
    )
    .success());
    // SIGTERM to host B's launch stops it and its learner.
    let pid = host_b.0[0].id().to_string();
    assert!(std::process::Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    assert!(wait(&mut host_b.0[0], Duration::from_secs(30), "host B's launch").success());
    host_b.0.clear();
    let learners = std::process::Command::new("ip")
        .args(["netns", "pids", &hosts.b])
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&learners.stdout).trim().is_empty(),
        "processes left in host B: {}",
        String::from_utf8_lossy(&learners.stdout)
    );
    assert_eq!(records(&out), reach_lockstep(SEED.parse().unwrap(), GOALS));
    let (_, s) = gannet_learner::store::load(&dir.join("learner-state"))
        .unwrap()
        .unwrap();
    assert!(s.trained_through_goal >= Some(GOALS - 3));
    std::fs::remove_dir_all(&dir).ok();
}
