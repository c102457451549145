//! gannet: a robot arm with a camera in its hand learns, from nothing and on line, how to move
//! so that what it sees ends up where it wants it in the image.

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "gannet",
    version,
    about = "A self-learning eye-in-hand arm over Zenoh: `gannet up` runs the whole loop in one process; the service commands run one service each, for a loop of many processes or hosts."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the whole loop (plant, vision, controller, learner, experiment) in one process,
    /// each service with its own Zenoh session, and write a run folder.
    Up(gannet::up::UpArgs),
    /// Run many seeds (`gannet up` each, in lockstep unless --bus, several at once) and write
    /// each seed's headline figures with their median, mean and worst across seeds
    /// (sweep.json), the table, and every seed's learning curve in one plot (sweep.svg).
    Sweep(gannet::sweep::SweepArgs),
    /// Setup I's controllers side by side: the learned one, its peers (broyden: uncalibrated
    /// visual servoing; ibvs: image-based visual servoing with the calibrated model) and the
    /// oracle's floor, on the same seeds and scenes, clean and under camera noise; writes
    /// compare.json, the table, and the error curves in one plot (compare.svg).
    Compare(gannet::compare::CompareArgs),
    /// Check an arm and its profile before a run: the chain and the joints' roles and limits,
    /// how many start poses the profile's box gives (the rest counted by cause), and whether
    /// the wrist can hold the camera's axis down at the hand's speed; says what to change.
    Check(gannet::robot_check::CheckArgs),
    /// Make a development certificate authority and a certificate per identity (router,
    /// plant, vision, controller, learner, experiment, monitor) for mutual TLS: deploy/secure/.
    Certs(gannet::certs::CertsArgs),
    #[command(flatten)]
    Service(gannet::procs::ServiceCommand),
    /// Zenoh's router, for services in more than one process or on more than one host
    /// (upstream zenohd works too). It listens on tcp/127.0.0.1:7447, this machine only,
    /// unless told otherwise (-l, --zenoh-config), and says at start who can reach it.
    Router(gannet::procs::ZenohArgs),
    /// Start the processes of a launch file (deploy/local.toml), restart any that dies, stop
    /// them all when the experiment finishes or on Ctrl-C.
    Launch(gannet::launch::LaunchArgs),
    /// Print every gannet message on matching keys, decoded (--json: one object a line).
    Echo(gannet::tools::EchoArgs),
    /// Record the bus into an MCAP file: every gannet message as its wire bytes on a
    /// channel per key, and viewer channels for Foxglove (camera image, blob, joints,
    /// transforms, errors); until Ctrl-C, SIGTERM or --until-experiment-ends.
    Record(gannet::record::RecordArgs),
    /// Put a recording's messages back on the bus, on their keys, paced by their simulated
    /// times (--rate) or as fast as possible: e.g. `--keys observation` feeds a learner.
    Replay(gannet::replay::ReplayArgs),
    /// A learner fed a recording's observations, without a bus (offline learning): with the
    /// recorded run's settings it makes the run's own weights, and says whether they are.
    Learn(gannet::learn::LearnArgs),
    /// A live view in Foxglove: a Foxglove WebSocket server (default ws://127.0.0.1:8765)
    /// serving the camera image with the blob, the joints, the camera's and target's poses
    /// and each goal's errors from the bus; deploy/foxglove-layout.json sets up the panels.
    View(gannet::view::ViewArgs),
    /// Message rates per key, like `ros2 topic hz`.
    Hz(gannet::tools::HzArgs),
    /// A live view: services alive, rate and latency per key, weights, latest goals.
    Monitor(gannet::tools::MonitorArgs),
    /// The run file: `gannet config print [--setup land]` writes every setting with its
    /// default and what it does.
    #[command(subcommand)]
    Config(ConfigCommand),
    /// Benchmarks: `gannet bench loop` (loop steps per second in each deployment, beside a
    /// Zenoh ping-pong).
    Bench(gannet::bench::BenchArgs),
}

#[derive(Debug, Subcommand)]
enum ConfigCommand {
    /// Print the run file with every default, commented (redirect it to a file to edit).
    Print {
        /// The setup the file starts with.
        #[arg(long, value_enum, default_value_t = gannet::config::SetupArg::Reach)]
        setup: gannet::config::SetupArg,
    },
}

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
                // A service that asks a stopped one's cache again (each second, see
                // `Reask`) times out; zenoh warns of each such query, gannet says once.
                tracing_subscriber::EnvFilter::new(
                    "warn,zenoh::net::routing::dispatcher::queries=error",
                )
            }),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    match cli.command {
        Command::Up(a) => rt.block_on(gannet::up::up(a)),
        Command::Router(z) => rt.block_on(gannet::procs::run_router(z)),
        Command::Service(s) => rt.block_on(gannet::procs::run_service(s)),
        Command::Launch(a) => gannet::launch::launch(a),
        Command::Sweep(a) => gannet::sweep::sweep(a),
        Command::Compare(a) => gannet::compare::compare(a),
        Command::Check(a) => gannet::robot_check::check(a),
        Command::Certs(a) => gannet::certs::certs(a),
        Command::Echo(a) => rt.block_on(gannet::tools::echo(a)),
        Command::Record(a) => rt.block_on(gannet::record::record(a)),
        Command::Replay(a) => rt.block_on(gannet::replay::replay(a)),
        Command::Learn(a) => gannet::learn::learn(a),
        Command::View(a) => rt.block_on(gannet::view::view(a)),
        Command::Hz(a) => rt.block_on(gannet::tools::hz(a)),
        Command::Monitor(a) => rt.block_on(gannet::tools::monitor(a)),
        Command::Config(ConfigCommand::Print { setup }) => {
            print!("{}", gannet::config::RunFile::template(setup));
            Ok(())
        }
        Command::Bench(a) => rt.block_on(gannet::bench::bench(a)),
    }
}
