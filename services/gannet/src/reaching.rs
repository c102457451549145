//! A Setup I run (reaching): the learned controller's goals, the oracle's floor beside them,
//! report.json, goals.csv, fig8.svg and the summary table.

use gannet_schema::Refused;
use std::path::Path;

use anyhow::Result;

use gannet_experiment::report::{figures, mean_errors, summary_table, write_run_folder};
use gannet_experiment::{Floor, GoalRecord, Report, Timing};

use crate::config::ControllerArg;
use crate::play::{play, How, Run};
use crate::setup::Setup;

/// What the bar shows: the mean errors after steps 1–3 over the last 50 goals, every 10 goals.
fn recent() -> impl FnMut(&GoalRecord) -> Option<String> {
    let mut recs: Vec<GoalRecord> = Vec::new();
    move |r| {
        recs.push(r.clone());
        if r.index % 10 != 0 {
            return None;
        }
        let last: Vec<&GoalRecord> = recs.iter().rev().take(50).collect();
        mean_errors(&last).map(|e| {
            format!(
                "last 50: {:.2} / {:.2} / {:.2} mm",
                e[0] * 1e3,
                e[1] * 1e3,
                e[2] * 1e3
            )
        })
    }
}

/// Plays `goals` goals with `which` controller; the learner keeps its state in the run folder.
async fn play_with(
    how: &How,
    setup: &Setup,
    which: ControllerArg,
    goals: u32,
    out: &Path,
) -> Result<Run<GoalRecord>> {
    let label = which.name();
    let mut services = setup.services(which);
    if which == ControllerArg::Learned && !how.no_bus {
        services.state_dir = Some(out.join(format!("{label}-learner")));
    }
    let e = &setup.run.reach.experiment;
    let task = setup.experiment(goals, e.rotate_camera_at, e.rotate_camera_deg);
    play(how, setup, services, task, label, recent()).await
}

/// `gannet up` for Setup I.
pub async fn up(how: &How, setup: &Setup, out: &Path) -> Result<()> {
    let which = setup.run.controller.policy;
    let e = &setup.run.reach.experiment;
    let run = play_with(how, setup, which, setup.run.goals(), out).await?;
    let records = &run.records;
    let floor = |o: &[GoalRecord]| {
        let refs: Vec<&GoalRecord> = o.iter().collect();
        mean_errors(&refs).map(|e| Floor {
            goals: o.len(),
            mean_error_after_step_m: e,
        })
    };
    let oracle = match which {
        ControllerArg::Oracle => floor(records),
        _ if e.oracle_goals > 0 && run.stalled.is_none() => {
            let n = e.oracle_goals.min(e.rotate_camera_at.max(1));
            // The oracle's floor is not part of the recording.
            let how = How {
                record: None,
                ..how.clone()
            };
            floor(
                &play_with(&how, setup, ControllerArg::Oracle, n, out)
                    .await?
                    .records,
            )
        }
        _ => None,
    };
    let refused = run.plant_refused;
    finish(
        out,
        setup,
        which.name(),
        run.records.clone(),
        oracle,
        run.wall_s,
        refused,
    )?;
    run.check(out)
}

/// Builds the report of a run, writes the run folder and prints the summary.
pub fn finish(
    out: &Path,
    setup: &Setup,
    label: &str,
    records: Vec<GoalRecord>,
    oracle: Option<Floor>,
    wall_s: f64,
    plant_refused: Option<Refused>,
) -> Result<()> {
    let steps: u64 = records.iter().map(|r| u64::from(r.steps)).sum();
    let frames: u64 = records.iter().map(|r| u64::from(r.frames)).sum();
    let e = &setup.run.reach.experiment;
    let report = Report {
        robot: setup.robot.clone(),
        controller: label.into(),
        seed: setup.seed,
        rotate_camera_at: e.rotate_camera_at,
        rotate_camera_deg: e.rotate_camera_deg,
        max_steps: setup.spec.max_steps,
        figures: figures(&records, setup.spec.max_steps),
        goals: records,
        oracle,
        plant_refused,
        timing: Timing {
            wall_s,
            steps,
            steps_per_s: steps as f64 / wall_s.max(1e-9),
            frames,
        },
    };
    write_run_folder(out, &report)?;
    println!("{}", summary_table(&report, 100));
    print_refused(plant_refused);
    let f = &report.figures;
    if let Some(e) = f.mean_error_701_800_m {
        println!(
            "goals 701-800: mean error after step 1 {:.2} mm, step 2 {:.3} mm, step 3 {:.3} mm",
            e[0] * 1e3,
            e[1] * 1e3,
            e[2] * 1e3
        );
    }
    if let Some(m) = f.median_steps_to_5mm_11_50 {
        println!("goals 11-50: median steps to 0.5 cm {m}");
    }
    if let Some(e) = f.mean_error_step2_851_900_m {
        println!(
            "goals 851-900 (camera turned): mean error after step 2 {:.3} mm",
            e * 1e3
        );
    }
    println!(
        "{} goals, {} steps in {:.1} s ({:.1} steps/s); run folder {}",
        report.goals.len(),
        steps,
        wall_s,
        report.timing.steps_per_s,
        out.display()
    );
    Ok(())
}

/// Says what the plant refused, when it refused anything.
pub fn print_refused(r: Option<Refused>) {
    if let Some(r) = r.filter(|r| r.total() > 0) {
        println!(
            "the plant refused {} commands or goals: {} not the next, {} of the wrong kind, \
             {} of the wrong length, {} beyond its envelope",
            r.total(),
            r.not_next,
            r.wrong_kind,
            r.wrong_length,
            r.envelope
        );
    }
}
