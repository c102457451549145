//! `gannet up --setup land`: Setup II, landing on discs of unknown size at τd, in lockstep.
//! Writes report.json (per goal: index, distance and speed between hand and object at τd)
//! and prints a summary table.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use gannet_experiment::LandRecord;

use crate::lockstep;
use crate::setup::Setup;
use crate::up::UpArgs;

#[derive(Debug, Serialize)]
struct LandReport<'a> {
    setup: &'static str,
    robot: &'a str,
    seed: u64,
    tick_s: f64,
    ticks_to_contact: u32,
    /// The first goal (1-based) from which on every goal ends below 1 mm at τd, if any.
    goals_until_below_1mm: Option<u32>,
    wall_s: f64,
    goals: &'a [LandRecord],
}

/// The first goal from which every later goal lands within `tol_m`.
pub fn goals_until_below(records: &[LandRecord], tol_m: f64) -> Option<u32> {
    let last_bad = records.iter().rposition(|r| !(r.distance_at_tau_m < tol_m));
    match last_bad {
        None if !records.is_empty() => Some(1),
        None => None,
        Some(i) if i + 1 < records.len() => Some(i as u32 + 2),
        Some(_) => None,
    }
}

pub fn up_land(a: &UpArgs, setup: &Setup, out: &Path) -> Result<()> {
    if !a.no_bus {
        eprintln!("note: --setup land runs in lockstep, without the bus, so far");
    }
    let pb = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(u64::from(a.goals))
    };
    pb.set_style(
        ProgressStyle::with_template(
            "    land [{elapsed_precise}] {bar:40} {pos}/{len} goals, eta {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let t0 = Instant::now();
    let records = lockstep::run_land(setup, a.goals, |r| {
        pb.set_message(format!(
            "last: {:.1} mm, {:.2} mm/tick",
            r.distance_at_tau_m * 1e3,
            r.speed_at_tau_m_per_tick * 1e3
        ));
        pb.inc(1);
    })?;
    pb.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();
    let report = LandReport {
        setup: "land",
        robot: &setup.robot,
        seed: setup.seed,
        tick_s: setup.profile.camera.period_s,
        ticks_to_contact: gannet_experiment::LandSpec::default().ticks,
        goals_until_below_1mm: goals_until_below(&records, 1e-3),
        wall_s,
        goals: &records,
    };
    let path = out.join("report.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", path.display()))?;
    println!("{}", table(&records, 10));
    match report.goals_until_below_1mm {
        Some(g) => println!("every goal from goal {g} on lands within 1 mm at τd"),
        None => println!("the last goal does not land within 1 mm at τd"),
    }
    println!(
        "{} landing goals in {wall_s:.1} s; run folder {}",
        records.len(),
        out.display()
    );
    Ok(())
}

/// Mean and largest distance and speed at τd per block of goals.
pub fn table(records: &[LandRecord], block: usize) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>9} | {:>12} {:>12} | {:>14} {:>14}",
        "goals", "mean dist", "max dist", "mean speed", "max speed"
    );
    for (k, chunk) in records.chunks(block.max(1)).enumerate() {
        let n = chunk.len() as f64;
        let d: Vec<f64> = chunk.iter().map(|r| r.distance_at_tau_m * 1e3).collect();
        let v: Vec<f64> = chunk
            .iter()
            .map(|r| r.speed_at_tau_m_per_tick * 1e3)
            .collect();
        let max = |x: &[f64]| x.iter().copied().fold(0.0, f64::max);
        let _ = writeln!(
            s,
            "{:>4}-{:<4} | {:>9.2} mm {:>9.2} mm | {:>8.3} mm/tick {:>8.3} mm/tick",
            k * block + 1,
            k * block + chunk.len(),
            d.iter().sum::<f64>() / n,
            max(&d),
            v.iter().sum::<f64>() / n,
            max(&v)
        );
    }
    s
}
