//! A Setup II run (`gannet up --setup land`): landing on discs of unknown size at τd.
//! One run writes report.json (per goal: index, distance and speed between hand and object
//! at τd) and fig11.svg; `--noise-sweep A:B` runs every noise level from A to B and writes
//! noise.json and fig12.svg.

use std::path::Path;

use anyhow::{bail, Context, Result};

use gannet_experiment::land_report::{
    first_below, goals_until_below, line_fit, table, write_land_run, write_noise_sweep,
};
use gannet_experiment::{LandRecord, LandReport, LandSpec, NoiseLevel, NoiseReport};

use crate::config::ControllerArg;
use crate::noise_unit::quantisation_unit;
use crate::play::{play, How, Run};
use crate::setup::Setup;

/// Start views the noise unit is measured on.
pub const UNIT_SAMPLES: u32 = 400;

/// `A:B` → the integer levels A..=B.
pub fn parse_sweep(s: &str) -> Result<Vec<f64>> {
    let bad = || format!("--noise-sweep {s:?}: want FROM:TO, two whole levels, e.g. 0:8");
    let (a, b) = s.split_once(':').with_context(bad)?;
    let (a, b): (u32, u32) = (
        a.trim().parse().with_context(bad)?,
        b.trim().parse().with_context(bad)?,
    );
    if a > b {
        bail!("{}", bad());
    }
    Ok((a..=b).map(f64::from).collect())
}

/// The run at noise `level` (in units of `unit`).
async fn run_level(
    how: &How,
    setup: &Setup,
    level: f64,
    unit: (f64, f64),
) -> Result<Run<LandRecord>> {
    let mut s = setup.clone();
    s.land_noise = (level * unit.0, level * unit.1);
    let task = s.landing(s.run.goals());
    let message = |r: &LandRecord| {
        Some(format!(
            "last: {:.1} mm, {:.2} mm/tick",
            r.distance_at_tau_m * 1e3,
            r.speed_at_tau_m_per_tick * 1e3
        ))
    };
    let label = format!("noise {level}");
    play(
        how,
        &s,
        s.services(ControllerArg::Learned),
        task,
        &label,
        message,
    )
    .await
}

/// A noise sweep: the levels `FROM:TO`, so many played at once.
#[derive(Debug, Clone, Copy)]
pub struct Sweep<'a> {
    pub levels: &'a str,
    pub jobs: usize,
}

/// Plays every level, `jobs` at a time, each its own run (over Zenoh, its own router on its
/// own port); the records in the order of the levels, each the same as played alone.
async fn play_levels(
    how: &How,
    setup: &Setup,
    levels: &[f64],
    unit: (f64, f64),
    jobs: usize,
) -> Result<Vec<Run<LandRecord>>> {
    let permits = std::sync::Arc::new(tokio::sync::Semaphore::new(jobs.max(1)));
    let mut how = how.clone();
    if !how.quiet && jobs > 1 {
        how.multi = Some(indicatif::MultiProgress::new());
    }
    let mut runs = Vec::new();
    for &level in levels {
        let (how, setup, permits) = (how.clone(), setup.clone(), permits.clone());
        let rt = tokio::runtime::Handle::current();
        runs.push(tokio::task::spawn_blocking(move || {
            rt.block_on(async {
                let _permit = permits.acquire().await?;
                run_level(&how, &setup, level, unit).await
            })
        }));
    }
    let mut played = Vec::new();
    for (r, level) in runs.into_iter().zip(levels) {
        played.push(r.await.with_context(|| format!("noise level {level}"))??);
    }
    Ok(played)
}

/// `gannet up` for Setup II: one run at the run file's noise level, or a sweep of levels.
pub async fn up(how: &How, setup: &Setup, sweep: Option<Sweep<'_>>, out: &Path) -> Result<()> {
    let jobs = sweep.map_or(1, |s| s.jobs);
    let sweep = sweep.map(|s| parse_sweep(s.levels)).transpose()?;
    let unit = quantisation_unit(setup, UNIT_SAMPLES)?;
    println!(
        "noise unit (quantisation at mid-range): centroid {:.4} px, area {:.4} %",
        unit.0,
        unit.1 * 100.0
    );
    let Some(sweep) = sweep else {
        let level = setup.run.land.experiment.noise_level.get();
        let run = run_level(how, setup, level, unit).await?;
        let (wall_s, refused) = (run.wall_s, run.plant_refused);
        finish(out, setup, level, run.records.clone(), wall_s, refused)?;
        return run.check(out);
    };
    let mut levels = Vec::new();
    for (l, run) in sweep
        .iter()
        .copied()
        .zip(play_levels(how, setup, &sweep, unit, jobs).await?)
    {
        run.check(out)?;
        let records = run.records;
        let lv = NoiseLevel::of(l, &records);
        println!(
            "noise level {l}: mean distance at τd {:.2} mm (σ {:.2} mm), {} overshoots, mean speed {:.3} mm/tick",
            lv.mean_distance_m * 1e3,
            lv.std_distance_m * 1e3,
            lv.overshoots,
            lv.mean_speed_m_per_tick * 1e3
        );
        levels.push(lv);
    }
    let pts: Vec<(f64, f64)> = levels
        .iter()
        .filter(|l| l.level <= 7.0)
        .map(|l| (l.level, l.mean_distance_m))
        .collect();
    let report = NoiseReport {
        robot: setup.robot.clone(),
        seed: setup.seed,
        goals_per_level: setup.run.goals(),
        unit_centroid_px: unit.0,
        unit_area_frac: unit.1,
        linear_fit_0_7: line_fit(&pts),
        levels,
    };
    write_noise_sweep(out, &report)?;
    if let Some(([b, k], rms)) = report.linear_fit_0_7 {
        println!(
            "levels 0–7: distance ≈ {:.2} mm + {:.2} mm × level, RMS residual {:.2} mm",
            b * 1e3,
            k * 1e3,
            rms * 1e3
        );
    }
    println!("noise.json and fig12.svg in {}", out.display());
    Ok(())
}

/// Writes a landing run's report.json and fig11.svg and prints its table.
pub fn finish(
    out: &Path,
    setup: &Setup,
    noise_level: f64,
    records: Vec<LandRecord>,
    wall_s: f64,
    plant_refused: Option<gannet_schema::Refused>,
) -> Result<()> {
    let report = LandReport {
        setup: "land".into(),
        robot: setup.robot.clone(),
        seed: setup.seed,
        tick_s: setup.profile.camera.period_s,
        ticks_to_contact: LandSpec::default().ticks,
        noise_level,
        goals_until_below_1mm: goals_until_below(&records, 1e-3),
        first_goal_below_1mm: first_below(&records, 1e-3),
        wall_s,
        goals: records,
        plant_refused,
    };
    write_land_run(out, &report)?;
    println!("{}", table(&report.goals, 10));
    crate::reaching::print_refused(plant_refused);
    match report.first_goal_below_1mm {
        Some(g) => println!("the first goal within 1 mm at τd is goal {g}"),
        None => println!("no goal lands within 1 mm at τd"),
    }
    match report.goals_until_below_1mm {
        Some(g) => println!("every goal from goal {g} on lands within 1 mm at τd"),
        None => println!("the last goal does not land within 1 mm at τd"),
    }
    println!(
        "{} landing goals in {wall_s:.1} s; run folder {}",
        report.goals.len(),
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweeps_parse_or_say_what_is_wrong() {
        assert_eq!(parse_sweep("0:8").unwrap().len(), 9);
        assert_eq!(parse_sweep(" 2:2").unwrap(), vec![2.0]);
        for bad in ["8:0", "0-8", "a:3", "1.5:3", ""] {
            let e = parse_sweep(bad).unwrap_err().to_string();
            assert!(
                e.contains("--noise-sweep") && e.contains("FROM:TO"),
                "{bad}: {e}"
            );
        }
    }
}
