//! `gannet bench loop`: how fast the loop runs in each deployment, beside the floor the
//! transport allows.
//!
//! It plays the same goals (same seed) in lockstep without a bus (the compute alone), over
//! Zenoh in one process (`gannet up`), as five processes on loopback (`gannet launch`:
//! peers found through a router), and, where root and `ip` allow, with the learner in another network
//! namespace (see [`crate::netns`]); and it measures a Zenoh ping-pong between two processes,
//! through a router and between two peers linked directly, with the payload sizes of the
//! loop's critical path (command, camera frame, observation), on loopback and across the
//! namespaces. A step's transport overhead is its time in a deployment less its time in
//! lockstep; it is set beside three half-trips (command → plant, frame → vision, observation
//! → controller).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;

use gannet_bus::{free_port, ZenohOptions};
use gannet_schema::{encode, Header, JointCommand};

use crate::config::{ControllerArg, RunArgs};
use crate::launch::{set_flag, LaunchFile};
use crate::netns::TwoHosts;
use crate::procs::ZenohArgs;

#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchCommand,
}

#[derive(Debug, Clone, clap::Subcommand)]
pub enum BenchCommand {
    /// Loop steps per second: lockstep, one process, five processes, two namespaces, beside
    /// a Zenoh ping-pong between two processes (through a router, and peer to peer).
    Loop(LoopArgs),
    /// The compute the loop waits on: a cost-and-gradient of Setup I's network, a retrain,
    /// an inference and a blob search, each as min and median over repeats.
    Train(crate::bench_train::TrainArgs),
    /// The far end of the ping-pong: answers every message on gannet/bench/ping with the same
    /// bytes on gannet/bench/pong, until Ctrl-C.
    Pong(ZenohArgs),
    /// Round trips to a `gannet bench pong`; prints their p50 and p99 as JSON.
    Ping {
        #[command(flatten)]
        zenoh: ZenohArgs,
        /// Payload bytes.
        #[arg(long, default_value_t = 64)]
        size: usize,
        /// Messages sent back to back per round trip.
        #[arg(long, default_value_t = 1)]
        burst: usize,
        /// Round trips measured (a tenth more go first as warm-up).
        #[arg(long, default_value_t = 2000)]
        count: usize,
    },
}

#[derive(Debug, Clone, clap::Args)]
pub struct LoopArgs {
    /// Goals per deployment.
    #[arg(long, default_value_t = 100)]
    pub goals: u32,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Which controller drives the loop: the learned network (the product; its learner trains
    /// after every goal on the second core), or the oracle (no waiting on weights: the loop's
    /// own pace).
    #[arg(long, value_enum, default_value_t = ControllerArg::Learned)]
    pub controller: ControllerArg,
    /// Round trips per ping-pong payload size.
    #[arg(long, default_value_t = 2000)]
    pub pings: usize,
    /// Skip the two-namespace deployment even where it could run.
    #[arg(long)]
    pub no_netns: bool,
    /// Where the runs and bench-loop.json go (default runs/bench-<timestamp>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// One deployment's pace.
#[derive(Debug, Clone, Serialize)]
pub struct Pace {
    pub deployment: String,
    pub steps: u64,
    pub frames: u64,
    pub wall_s: f64,
    pub steps_per_s: f64,
}

/// Round-trip times of one payload size, microseconds.
#[derive(Debug, Clone, Serialize)]
pub struct PingPong {
    pub link: String,
    pub payload_bytes: usize,
    /// Messages sent back to back per round trip (the round trip ends with the last answer).
    pub burst: usize,
    pub rtt_p50_us: f64,
    pub rtt_p99_us: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct LoopBench {
    pub goals: u32,
    pub seed: u64,
    pub controller: String,
    pub paces: Vec<Pace>,
    pub pings: Vec<PingPong>,
    /// Deployments that were skipped, and why.
    pub skipped: Vec<String>,
}

const PING: &str = "gannet/bench/ping";
const PONG: &str = "gannet/bench/pong";

/// `gannet bench pong`.
pub async fn pong(z: ZenohArgs) -> Result<()> {
    let session = zenoh::open(z.options().to_config()?)
        .await
        .map_err(|e| anyhow!("opening the pong session: {e}"))?;
    let publisher = session
        .declare_publisher(PONG)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
        .map_err(|e| anyhow!("{e}"))?;
    let sub = session
        .declare_subscriber(PING)
        .await
        .map_err(|e| anyhow!("{e}"))?;
    while let Ok(s) = sub.recv_async().await {
        publisher
            .put(s.payload().clone())
            .await
            .map_err(|e| anyhow!("{e}"))?;
    }
    Ok(())
}

/// Round trips of `burst` back-to-back `size`-byte payloads to a `gannet bench pong` over
/// `opts`.
async fn ping(
    opts: &ZenohOptions,
    link: &str,
    size: usize,
    burst: usize,
    n: usize,
) -> Result<PingPong> {
    let burst = burst.max(1);
    let session = zenoh::open(opts.to_config()?)
        .await
        .map_err(|e| anyhow!("opening the ping session: {e}"))?;
    let publisher = session
        .declare_publisher(PING)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
        .map_err(|e| anyhow!("{e}"))?;
    let sub = session
        .declare_subscriber(PONG)
        .await
        .map_err(|e| anyhow!("{e}"))?;
    let payload = vec![0x5a_u8; size];
    // Until the pong answers (it may still be starting), then a warm-up.
    let t0 = Instant::now();
    loop {
        publisher
            .put(payload.clone())
            .await
            .map_err(|e| anyhow!("{e}"))?;
        match tokio::time::timeout(Duration::from_millis(200), sub.recv_async()).await {
            Ok(Ok(_)) => break,
            _ if t0.elapsed() > Duration::from_secs(30) => {
                bail!("no answer from `gannet bench pong` over {link} in 30 s")
            }
            _ => {}
        }
    }
    while tokio::time::timeout(Duration::from_millis(100), sub.recv_async())
        .await
        .is_ok()
    {} // late answers of the first tries
    let mut rtt = Vec::with_capacity(n);
    for i in 0..n + n / 10 {
        let t = Instant::now();
        for _ in 0..burst {
            publisher
                .put(payload.clone())
                .await
                .map_err(|e| anyhow!("{e}"))?;
        }
        for _ in 0..burst {
            tokio::time::timeout(Duration::from_secs(5), sub.recv_async())
                .await
                .map_err(|_| anyhow!("a ping over {link} got no answer in 5 s"))?
                .map_err(|e| anyhow!("{e}"))?;
        }
        if i >= n / 10 {
            rtt.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    session.close().await.map_err(|e| anyhow!("{e}"))?;
    rtt.sort_by(f64::total_cmp);
    let q = |p: f64| rtt[((rtt.len() - 1) as f64 * p).round() as usize];
    Ok(PingPong {
        link: link.into(),
        payload_bytes: size,
        burst,
        rtt_p50_us: q(0.5),
        rtt_p99_us: q(0.99),
    })
}

/// Children killed when dropped.
struct Kids(Vec<Child>);

impl Drop for Kids {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn quiet(mut c: Command) -> Command {
    c.stdout(Stdio::null()).stderr(Stdio::inherit());
    c
}

/// The pace of a finished run from its report.
fn pace(deployment: &str, run: &Path) -> Result<Pace> {
    let p = run.join("report.json");
    let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))?;
    let t = &v["timing"];
    let (Some(steps), Some(wall_s)) = (t["steps"].as_u64(), t["wall_s"].as_f64()) else {
        bail!("{}: no timing.steps / timing.wall_s", p.display());
    };
    Ok(Pace {
        deployment: deployment.into(),
        steps,
        frames: t["frames"].as_u64().unwrap_or(0),
        wall_s,
        steps_per_s: steps as f64 / wall_s.max(1e-9),
    })
}

fn run_to_end(mut c: Command, what: &str) -> Result<()> {
    let s = c.status().with_context(|| format!("starting {what}"))?;
    if !s.success() {
        bail!("{what} failed: {s}");
    }
    Ok(())
}

/// Ping-pong between this process and a `gannet bench pong` child through a router child,
/// each started by `start` (which puts them where they belong).
async fn ping_pong(
    link: &str,
    mut start: impl FnMut(&[&str]) -> Command,
    router_listen: &str,
    pong_connect: &str,
    ping_opts: &ZenohOptions,
    sizes: &[(usize, usize)],
    n: usize,
) -> Result<Vec<PingPong>> {
    let mut kids = Kids(Vec::new());
    kids.0.push(
        quiet(start(&[
            "router",
            "-l",
            router_listen,
            "--no-multicast-scouting",
        ]))
        .spawn()?,
    );
    kids.0.push(
        quiet(start(&[
            "bench",
            "pong",
            "--mode",
            "client",
            "-e",
            pong_connect,
            "--no-multicast-scouting",
        ]))
        .spawn()?,
    );
    let mut out = Vec::new();
    for &(size, burst) in sizes {
        out.push(ping(ping_opts, link, size, burst, n).await?);
    }
    Ok(out)
}

/// Ping-pong between this process and a `gannet bench pong` child, both Zenoh peers linked
/// directly on loopback (no router), as the local launch files' services are.
async fn peer_ping_pong(exe: &Path, sizes: &[(usize, usize)], n: usize) -> Result<Vec<PingPong>> {
    let ep = format!("tcp/127.0.0.1:{}", free_port()?);
    let mut pong = Command::new(exe);
    pong.args([
        "bench",
        "pong",
        "--mode",
        "peer",
        "-l",
        &ep,
        "--no-multicast-scouting",
    ]);
    let _kids = Kids(vec![quiet(pong).spawn()?]);
    let opts = ZenohOptions {
        mode: Some("peer".into()),
        connect: vec![ep],
        no_multicast_scouting: true,
        ..ZenohOptions::default()
    };
    let mut out = Vec::new();
    for &(size, burst) in sizes {
        out.push(ping(&opts, PEERS, size, burst, n).await?);
    }
    Ok(out)
}

/// The ping-pong link of two peers on loopback.
const PEERS: &str = "loopback, peers";

/// Payload sizes of the critical path: a command, a camera frame, an observation.
fn payload_sizes(seed: u64) -> Result<[usize; 3]> {
    let run = RunArgs {
        seed: Some(seed),
        ..RunArgs::default()
    };
    let setup = crate::setup::Setup::load(&run.run_file()?)?;
    let frame = setup.sample_frame()?;
    let cmd = JointCommand {
        header: Header::now(0),
        goal: 0,
        step: 1,
        kind: gannet_schema::CommandKind::DeltaPosition,
        values: vec![0.0; setup.reach.outputs()],
    };
    let obs = gannet_vision::observe(&frame, Header::now(0));
    Ok([
        encode(&cmd)?.len(),
        encode(&frame)?.len(),
        encode(&obs)?.len(),
    ])
}

/// `gannet bench loop`.
pub async fn bench_loop(a: LoopArgs) -> Result<()> {
    let exe = std::env::current_exe().context("finding the gannet binary")?;
    let out = crate::play::named_folder(a.out.as_deref(), "bench", "bench-loop.json")?;
    let ctl = a.controller.name();
    // The other controllers' loops keep every process (weights still flow) but do not
    // train, so that what is left is the loop's own compute and its transport.
    let levers: &[&str] = match a.controller {
        ControllerArg::Learned => &[],
        _ => &["--set", "learner.train_iters=0"],
    };
    let gannet = |args: &[&str]| {
        let mut c = Command::new(&exe);
        c.args(args);
        c
    };
    let mut paces = Vec::new();
    let mut skipped = Vec::new();

    let sizes = payload_sizes(a.seed)?;

    let up = |label: &str, dir: &Path, extra: &[String]| {
        one_process(&exe, &a, levers, label, dir, extra)
    };
    paces.push(up(
        "lockstep, no bus",
        &out.join("lockstep"),
        &["--no-bus".into()],
    )?);
    // A step films its move: this many frames go to vision before the settled one.
    let burst = (paces[0].frames as f64 / paces[0].steps.max(1) as f64).round() as usize;
    let sizes = [
        (sizes[0], 1),
        (sizes[1], 1),
        (sizes[2], 1),
        (sizes[1], burst.max(1)),
    ];
    eprintln!("bench: ping-pong on loopback ...");
    let port = free_port()?;
    let ep = format!("tcp/127.0.0.1:{port}");
    let mut pings = ping_pong(
        "loopback",
        gannet,
        &ep,
        &ep,
        &ZenohOptions::loopback_client(port),
        &sizes,
        a.pings,
    )
    .await?;

    eprintln!("bench: ping-pong peer to peer ...");
    pings.extend(peer_ping_pong(&exe, &sizes, a.pings).await?);

    paces.push(up("one process", &out.join("one-process"), &[])?);
    // The same with a recorder attached (`--record`: run.mcap with the viewer channels).
    paces.push(up(
        "one process, recorded",
        &out.join("one-process-recorded"),
        &["--record".into()],
    )?);
    // The same over mutual TLS with the access policy, certificates made for the bench.
    let certs = out.join("certs");
    crate::certs::make(&certs, &[], 1, true)?;
    paces.push(up(
        "one process, mTLS + ACL",
        &out.join("one-process-mtls"),
        &["--secure".into(), certs.display().to_string()],
    )?);

    paces.push(five_processes(&exe, &a, levers, &out, false)?);
    paces.push(five_processes(&exe, &a, levers, &out, true)?);

    match (a.no_netns, TwoHosts::unavailable()) {
        (true, _) => skipped.push("two namespaces: --no-netns".to_string()),
        (false, Some(why)) => skipped.push(format!("two namespaces: {why}")),
        (false, None) => {
            let (p, pace) = two_namespaces(&exe, &a, levers, &sizes, &out.join("two-namespaces"))?;
            pings.extend(p);
            paces.push(pace);
        }
    }

    let report = LoopBench {
        goals: a.goals,
        seed: a.seed,
        controller: ctl.into(),
        paces,
        pings,
        skipped,
    };
    let json = out.join("bench-loop.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", json.display()))?;
    println!("{}", table(&report));
    println!("written: {}", json.display());
    Ok(())
}

/// The loop in one process (`gannet up`), or in lockstep without a bus.
fn one_process(
    exe: &Path,
    a: &LoopArgs,
    levers: &[&str],
    label: &str,
    dir: &Path,
    extra: &[String],
) -> Result<Pace> {
    eprintln!("bench: {label} ...");
    let (goals, seed) = (a.goals.to_string(), a.seed.to_string());
    let mut c = Command::new(exe);
    c.args([
        "up",
        "--set",
        "reach.experiment.oracle_goals=0",
        "--quiet",
        "--out",
    ])
    .arg(dir)
    .args(["--goals", &goals, "--seed", &seed])
    .args(["--controller", a.controller.name()])
    .args(levers)
    .args(extra);
    run_to_end(quiet(c), &format!("gannet up ({label})"))?;
    pace(label, dir)
}

/// The loop as five processes and a router (`gannet launch`).
fn five_processes(
    exe: &Path,
    a: &LoopArgs,
    levers: &[&str],
    out: &Path,
    secure: bool,
) -> Result<Pace> {
    let label = if secure {
        "five processes, mTLS + ACL"
    } else {
        "five processes"
    };
    eprintln!("bench: {label} ...");
    let dir = out.join(if secure {
        "five-processes-mtls"
    } else {
        "five-processes"
    });
    let launch = five_process_launch(out, a.controller, levers, secure)?;
    let mut c = Command::new(exe);
    c.arg("launch")
        .arg(&launch)
        .args([
            "--goals",
            &a.goals.to_string(),
            "--seed",
            &a.seed.to_string(),
            "--out",
        ])
        .arg(&dir);
    run_to_end(quiet(c), "gannet launch")?;
    pace(label, &dir)
}

/// The loop with the learner in another network namespace, and a ping-pong across the link.
fn two_namespaces(
    exe: &Path,
    a: &LoopArgs,
    levers: &[&str],
    sizes: &[(usize, usize)],
    dir: &Path,
) -> Result<(Vec<PingPong>, Pace)> {
    eprintln!("bench: two namespaces ...");
    let (goals, seed) = (a.goals.to_string(), a.seed.to_string());
    let hosts = TwoHosts::create(std::process::id())?;
    let pings = netns_ping_pong(exe, &hosts, a.pings, sizes)?;
    let ep = format!("tcp/{}:7447", hosts.addr_a);
    let mut each = vec!["--seed", seed.as_str()];
    each.extend(levers);
    let ctl = a.controller.name();
    let _kids = Kids(two_host_loop(
        exe,
        &hosts,
        &Link::Plain(&ep),
        &each,
        &["--controller", ctl],
        &[],
    )?);
    let mut exp = TwoHosts::command(&hosts.a, exe);
    exp.args(["experiment", "--quiet", "--goals", &goals])
        .args(&each)
        .args(client_args(&ep))
        .arg("--out")
        .arg(dir);
    run_to_end(quiet(exp), "the experiment in host A")?;
    Ok((pings, pace("two namespaces", dir)?))
}

/// deploy/local.toml on a free port, the controller as asked, `levers` for every service,
/// written into `dir`.
fn five_process_launch(
    dir: &Path,
    controller: ControllerArg,
    levers: &[&str],
    secure: bool,
) -> Result<PathBuf> {
    let port = free_port()?;
    let text = if secure {
        // The shipped secure deployment, with certificates made for the bench's port.
        let certs = dir.join("certs-five");
        crate::certs::deployment(&certs, &[], ("localhost", port), 1, true)?;
        include_str!("../../../deploy/secure/local.toml")
            .replace("deploy/secure/certs/", &format!("{}/", certs.display()))
    } else {
        include_str!("../../../deploy/local.toml").replace("7447", &port.to_string())
    };
    let mut f: LaunchFile =
        toml::from_str(&text).context("parsing the shipped deploy/local.toml")?;
    f.common.extend(levers.iter().map(|s| s.to_string()));
    for p in &mut f.process {
        if p.args.first().map(String::as_str) == Some("controller") {
            set_flag(&mut p.args, "--controller", controller.name().into());
        }
    }
    let path = dir.join(if secure { "secure.toml" } else { "local.toml" });
    std::fs::write(&path, toml::to_string(&f)?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// A ping-pong across the link: the router and the ping in host A, the pong in host B (the
/// root namespace, where this process runs, cannot reach them), so each half-trip crosses the
/// link as the learner's messages do.
fn netns_ping_pong(
    exe: &Path,
    hosts: &TwoHosts,
    n: usize,
    sizes: &[(usize, usize)],
) -> Result<Vec<PingPong>> {
    let ep = format!("tcp/{}:7448", hosts.addr_a);
    let in_ns = |ns: &str, args: &[&str]| {
        let mut c = TwoHosts::command(ns, exe);
        c.args(args).args(client_args(&ep));
        c
    };
    let mut router = TwoHosts::command(&hosts.a, exe);
    router.args(["router", "-l", &ep, "--no-multicast-scouting"]);
    let _kids = Kids(vec![
        quiet(router).spawn()?,
        quiet(in_ns(&hosts.b, &["bench", "pong"])).spawn()?,
    ]);
    let mut out = Vec::new();
    for (size, burst) in sizes {
        let (s, b, n) = (size.to_string(), burst.to_string(), n.to_string());
        let o = in_ns(
            &hosts.a,
            &["bench", "ping", "--size", &s, "--burst", &b, "--count", &n],
        )
        .stderr(Stdio::inherit())
        .output()
        .context("running the ping in host A")?;
        if !o.status.success() {
            bail!("the ping in host A failed: {}", o.status);
        }
        let mut p: PingPong = serde_json::from_slice::<PingPongJson>(&o.stdout)
            .context("reading the ping's figures")?
            .into();
        p.link = "two namespaces".into();
        out.push(p);
    }
    Ok(out)
}

/// What `gannet bench ping` prints.
#[derive(Debug, serde::Deserialize, Serialize)]
struct PingPongJson {
    payload_bytes: usize,
    burst: usize,
    rtt_p50_us: f64,
    rtt_p99_us: f64,
}

impl From<PingPongJson> for PingPong {
    fn from(p: PingPongJson) -> Self {
        Self {
            link: String::new(),
            payload_bytes: p.payload_bytes,
            burst: p.burst,
            rtt_p50_us: p.rtt_p50_us,
            rtt_p99_us: p.rtt_p99_us,
        }
    }
}

/// `gannet bench ...`.
pub async fn bench(a: BenchArgs) -> Result<()> {
    match a.what {
        BenchCommand::Loop(l) => bench_loop(l).await,
        BenchCommand::Train(t) => crate::bench_train::bench_train(t),
        BenchCommand::Pong(z) => pong(z).await,
        BenchCommand::Ping {
            zenoh,
            size,
            burst,
            count,
        } => ping_command(zenoh, size, burst, count).await,
    }
}

/// `gannet bench ping`: round trips to a `gannet bench pong`, figures as JSON on stdout.
pub async fn ping_command(z: ZenohArgs, size: usize, burst: usize, count: usize) -> Result<()> {
    let p = ping(&z.options(), "ping", size, burst, count.max(10)).await?;
    println!(
        "{}",
        serde_json::to_string(&PingPongJson {
            payload_bytes: p.payload_bytes,
            burst: p.burst,
            rtt_p50_us: p.rtt_p50_us,
            rtt_p99_us: p.rtt_p99_us,
        })?
    );
    Ok(())
}

/// Starts the router, plant, vision and controller (`controller_args` added) in host A and
/// the learner (`learner_args` added) in host B, all clients of the router at `ep` in A, each
/// service with `common` (the seed, the levers). The experiment is the caller's: it ends the
/// run.
pub fn two_host_loop(
    exe: &Path,
    hosts: &TwoHosts,
    link: &Link,
    common: &[&str],
    controller_args: &[&str],
    learner_args: &[&str],
) -> Result<Vec<Child>> {
    let mut kids = Vec::new();
    let mut router = TwoHosts::command(&hosts.a, exe);
    router.arg("router").args(link.router_args());
    kids.push(quiet(router).spawn()?);
    for (ns, svc, extra) in [
        (&hosts.a, "plant", &[][..]),
        (&hosts.a, "vision", &[]),
        (&hosts.a, "controller", controller_args),
        (&hosts.b, "learner", learner_args),
    ] {
        let mut c = TwoHosts::command(ns, exe);
        c.arg(svc)
            .args(link.client_args(svc))
            .args(common)
            .args(extra);
        kids.push(quiet(c).spawn()?);
    }
    Ok(kids)
}

/// How the processes of a loop reach its router: plain TCP at an endpoint, or mutual TLS with
/// the configurations `gannet certs` wrote into a folder (one per identity).
#[derive(Debug, Clone, Copy)]
pub enum Link<'a> {
    Plain(&'a str),
    Secure(&'a Path),
}

impl Link<'_> {
    /// The router's Zenoh options.
    pub fn router_args(&self) -> Vec<String> {
        match self {
            Link::Plain(ep) => vec![
                "-l".into(),
                ep.to_string(),
                "--no-multicast-scouting".into(),
            ],
            Link::Secure(dir) => self.config(dir, "router"),
        }
    }

    /// The Zenoh options of `identity`, a client of the router.
    pub fn client_args(&self, identity: &str) -> Vec<String> {
        match self {
            Link::Plain(ep) => client_args(ep).iter().map(|s| s.to_string()).collect(),
            Link::Secure(dir) => self.config(dir, identity),
        }
    }

    fn config(&self, dir: &Path, identity: &str) -> Vec<String> {
        vec![
            "--zenoh-config".into(),
            dir.join(format!("{identity}.json5")).display().to_string(),
        ]
    }
}

/// Zenoh options of a client of the router at `ep`.
pub fn client_args(ep: &str) -> [&str; 5] {
    ["--mode", "client", "-e", ep, "--no-multicast-scouting"]
}

/// The bench's table.
pub fn table(r: &LoopBench) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "gannet bench loop: {} goals, seed {}, {} controller",
        r.goals, r.seed, r.controller
    );
    let _ = writeln!(
        s,
        "{:<24} {:>7} {:>8} {:>9} {:>9} {:>12} {:>14}",
        "deployment", "steps", "wall s", "steps/s", "ms/step", "vs 1 process", "overhead ms"
    );
    let one = r
        .paces
        .iter()
        .find(|p| p.deployment == "one process")
        .map(|p| p.wall_s / p.steps.max(1) as f64);
    // Lockstep is the floor only when nothing trains (the oracle's loop): with the learned
    // controller it trains in series with the loop, which the deployments do in parallel.
    let bare = r
        .paces
        .iter()
        .filter(|_| r.controller == "oracle")
        .find(|p| p.deployment.starts_with("lockstep"))
        .map(|p| p.wall_s / p.steps.max(1) as f64);
    for p in &r.paces {
        let per = p.wall_s / p.steps.max(1) as f64;
        let _ = writeln!(
            s,
            "{:<24} {:>7} {:>8.1} {:>9.1} {:>9.2} {:>12} {:>14}",
            p.deployment,
            p.steps,
            p.wall_s,
            p.steps_per_s,
            per * 1e3,
            one.map(|o| format!("{:.2}x", per / o)).unwrap_or_default(),
            bare.map(|b| format!("{:+.2}", (per - b) * 1e3))
                .unwrap_or_default(),
        );
    }
    let _ = writeln!(
        s,
        "\n{:<16} {:>9} {:>6} {:>12} {:>12}",
        "ping-pong", "bytes", "burst", "rtt p50 µs", "rtt p99 µs"
    );
    for p in &r.pings {
        let _ = writeln!(
            s,
            "{:<16} {:>9} {:>6} {:>12.0} {:>12.0}",
            p.link, p.payload_bytes, p.burst, p.rtt_p50_us, p.rtt_p99_us
        );
    }
    for link in ["loopback", PEERS, "two namespaces"] {
        let pings: Vec<&PingPong> = r.pings.iter().filter(|p| p.link == link).collect();
        if let [cmd, frame, obs, frames] = pings[..] {
            let _ = writeln!(
                s,
                "three half-trips on {link} (command, frame, observation): {:.3} ms; with the \
                 step's {} frames as one burst: {:.3} ms",
                (cmd.rtt_p50_us + frame.rtt_p50_us + obs.rtt_p50_us) / 2e3,
                frames.burst,
                (cmd.rtt_p50_us + frames.rtt_p50_us + obs.rtt_p50_us) / 2e3,
            );
        }
    }
    if r.controller == "oracle" {
        let _ = writeln!(
            s,
            "overhead: a step's time less its time in lockstep (same goals, nothing trains)"
        );
    }
    for k in &r.skipped {
        let _ = writeln!(s, "skipped: {k}");
    }
    s
}
