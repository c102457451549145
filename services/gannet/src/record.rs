//! `gannet record`: one more Zenoh client that writes what it receives into a gannet
//! recording (MCAP, `gannet-recording`), through [`crate::recorder`].

use std::path::PathBuf;

use anyhow::{anyhow, Context, Result};

use gannet_recording::Recorder;

use crate::procs::ServiceArgs;
use crate::recorder::{attach, table, RecordOptions};
use crate::setup::Setup;

#[derive(Debug, Clone, clap::Args)]
pub struct RecordArgs {
    /// Key expression to record.
    #[arg(default_value = "gannet/**")]
    pub keyexpr: String,
    /// The recording to write (MCAP); an existing file is not overwritten.
    #[arg(long, value_name = "FILE.mcap")]
    pub out: PathBuf,
    #[command(flatten)]
    pub opts: RecordOptions,
    /// Stop when the experiment leaves the bus (after it was seen), as well as on Ctrl-C or
    /// SIGTERM.
    #[arg(long)]
    pub until_experiment_ends: bool,
    /// The bus, and the run recorded (its run file goes into the recording, for `gannet
    /// learn --from`; its robot names the joints).
    #[command(flatten)]
    pub args: ServiceArgs,
}

/// `gannet record`: records until Ctrl-C, SIGTERM, or (with --until-experiment-ends) the
/// experiment's leaving.
pub async fn record(a: RecordArgs) -> Result<()> {
    let run = crate::procs::run_file_of(&a.args)?;
    let setup = Setup::load(&run).ok();
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let recorder = Recorder::create(&a.out, a.opts.recorder(&a.keyexpr, setup.as_ref()))?;
    let session = zenoh::open(a.args.zenoh.options().to_config()?)
        .await
        .map_err(|e| anyhow!("opening a Zenoh session: {e}"))?;
    let attached = attach(&session, &a.keyexpr, recorder).await?;
    eprintln!(
        "recording {} into {} (Ctrl-C to stop)",
        a.keyexpr,
        a.out.display()
    );
    let alive = session
        .liveliness()
        .declare_subscriber("gannet/*/alive/experiment")
        .history(true)
        .await
        .map_err(|e| anyhow!("watching the experiment's liveliness: {e}"))?;
    let mut seen = false;
    let stop = crate::procs::interrupted();
    tokio::pin!(stop);
    loop {
        tokio::select! {
            _ = &mut stop => break,
            s = alive.recv_async(), if a.until_experiment_ends => match s {
                Ok(s) if s.kind() == zenoh::sample::SampleKind::Put => seen = true,
                Ok(_) if seen => break,
                Ok(_) => {}
                Err(_) => break,
            },
        }
    }
    let summary = attached.finish().await?;
    print!("{}", table(&summary));
    session.close().await.ok();
    Ok(())
}
