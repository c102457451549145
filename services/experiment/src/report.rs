//! The run's report: per-goal records, the headline figures, the summary table, and the run
//! folder (`report.json`, `goals.csv`, `fig8.svg`).

use crate::{plot, write, ReportError};
use std::path::Path;

use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use crate::score::GoalRecord;
use gannet_schema::World;

/// Wall-clock figures: the only part of a report that differs between runs of one seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    pub wall_s: f64,
    /// Commands executed over the run.
    pub steps: u64,
    pub steps_per_s: f64,
    /// Camera frames over the run (each one a frame and an observation on the bus).
    #[serde(default)]
    pub frames: u64,
}

/// The oracle's errors: the floor that perception allows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Floor {
    pub goals: usize,
    /// Mean error after steps 1, 2, 3.
    pub mean_error_after_step_m: [f64; 3],
}

/// The figures an issue asks for, computed from the records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figures {
    /// Mean error after steps 1, 2, 3 over goals 701–800 (1-based), where there are such goals.
    pub mean_error_701_800_m: Option<[f64; 3]>,
    /// Median steps until the error is below 0.5 cm over goals 11–50; a goal that never gets
    /// there counts as max_steps + 1.
    pub median_steps_to_5mm_11_50: Option<f64>,
    /// Mean error after step 2 over goals 851–900 (after the camera turned at 800).
    pub mean_error_step2_851_900_m: Option<f64>,
    /// The largest angle between the optical axis and straight down in any frame of the
    /// run's moves, degrees, and the goal (1-based) it was seen in.
    #[serde(default)]
    pub max_camera_tilt: Option<(f64, u32)>,
    /// The changes of the world the learner found, as the goals' records show them.
    #[serde(default)]
    pub changes_found: Vec<ChangeFound>,
    /// The goals (1-based) whose records first show each surprise the learner did not take
    /// for a change (new ground: no turned camera explained it).
    #[serde(default)]
    pub new_ground_at: Vec<u32>,
}

/// A change of the world the learner found: it forgot the samples of the world before.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChangeFound {
    /// The first goal (1-based) whose record shows it: the first that ended with weights
    /// that had forgotten the world before.
    pub seen_at_goal: u32,
    /// The first goal (1-based) whose samples the learner kept.
    pub world_from_goal: u32,
    /// The changes the learner had found by then (one more than the change before, unless
    /// the records missed one).
    pub changes: u32,
}

/// Wherever a count the learner keeps (`count` of a record's [`World`]) rises from one
/// record to the next: the record, and the count before and at it. A learner that started
/// afresh counts from 0 again.
fn rises(goals: &[GoalRecord], count: impl Fn(&World) -> u32) -> Vec<(&GoalRecord, u32, u32)> {
    let mut seen = 0;
    let mut out = Vec::new();
    for g in goals {
        let n = count(&g.learner_world);
        if n > seen {
            out.push((g, seen, n));
        }
        seen = n;
    }
    out
}

/// The goals (1-based) where the learner's count of surprises taken for new ground rises
/// from one record to the next, once for each surprise it rose by.
pub fn new_ground_at(goals: &[GoalRecord]) -> Vec<u32> {
    rises(goals, |w| w.new_ground)
        .into_iter()
        .flat_map(|(g, before, n)| (before..n).map(move |_| g.index + 1))
        .collect()
}

/// The changes of the world the records show, in order: wherever the learner's count of
/// changes rises from one record to the next.
pub fn changes_found(goals: &[GoalRecord]) -> Vec<ChangeFound> {
    rises(goals, |w| w.changes)
        .into_iter()
        .map(|(g, _, changes)| ChangeFound {
            seen_at_goal: g.index + 1,
            world_from_goal: g.learner_world.from_goal + 1,
            changes,
        })
        .collect()
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub robot: String,
    pub controller: String,
    pub seed: u64,
    pub rotate_camera_at: u32,
    pub rotate_camera_deg: f64,
    pub max_steps: u32,
    pub goals: Vec<GoalRecord>,
    pub figures: Figures,
    pub oracle: Option<Floor>,
    /// What the plant refused (a run over the bus; none in lockstep, where nothing else
    /// reaches it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant_refused: Option<gannet_schema::Refused>,
    pub timing: Timing,
}

pub(crate) fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

pub(crate) fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

/// Goals numbered `first..=last` (1-based, as in the paper's figures).
pub(crate) fn range(goals: &[GoalRecord], first: u32, last: u32) -> Vec<&GoalRecord> {
    goals
        .iter()
        .filter(|g| g.index + 1 >= first && g.index < last)
        .collect()
}

/// Mean error after steps 1, 2, 3 over `goals`.
pub fn mean_errors(goals: &[&GoalRecord]) -> Option<[f64; 3]> {
    let m = |n| mean(goals.iter().map(|g| g.error_after(n)));
    Some([m(1)?, m(2)?, m(3)?])
}

pub fn steps_to(g: &GoalRecord, tol_m: f64, max_steps: u32) -> f64 {
    g.steps_to(tol_m)
        .map_or(f64::from(max_steps + 1), |s| s as f64)
}

pub fn figures(goals: &[GoalRecord], max_steps: u32) -> Figures {
    let full = |a: u32, b: u32| {
        let r = range(goals, a, b);
        (r.len() == (b - a + 1) as usize).then_some(r)
    };
    Figures {
        mean_error_701_800_m: full(701, 800).and_then(|r| mean_errors(&r)),
        median_steps_to_5mm_11_50: full(11, 50)
            .and_then(|r| median(r.iter().map(|g| steps_to(g, 0.005, max_steps)).collect())),
        mean_error_step2_851_900_m: full(851, 900)
            .and_then(|r| mean(r.iter().map(|g| g.error_after(2)))),
        max_camera_tilt: goals
            .iter()
            .map(|g| (g.max_tilt_deg, g.index + 1))
            .max_by(|a, b| a.0.total_cmp(&b.0)),
        changes_found: changes_found(goals),
        new_ground_at: new_ground_at(goals),
    }
}

/// The summary table: per block of `block` goals, mean error after steps 1–3, median steps to
/// 0.5 cm, goals reached and lost; then the oracle's floor.
pub fn summary_table(r: &Report, block: usize) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "{:>11} | {:>9} {:>9} {:>9} | {:>10} | {:>7} {:>5}\n",
        "goals", "step 1", "step 2", "step 3", "steps<5mm", "reached", "lost"
    ));
    s.push_str(&format!("{}\n", "-".repeat(73)));
    let mm = |m: f64| format!("{:.3} mm", m * 1000.0);
    for chunk in r.goals.chunks(block.max(1)) {
        let refs: Vec<&GoalRecord> = chunk.iter().collect();
        let Some(e) = mean_errors(&refs) else {
            continue;
        };
        let med = median(
            chunk
                .iter()
                .map(|g| steps_to(g, 0.005, r.max_steps))
                .collect(),
        )
        .unwrap_or(f64::NAN);
        let reached = chunk
            .iter()
            .filter(|g| g.end == gannet_schema::EndReason::Reached)
            .count();
        let lost = chunk
            .iter()
            .filter(|g| g.end == gannet_schema::EndReason::Lost)
            .count();
        let rot = if chunk.iter().any(|g| g.camera_rotation_deg != 0.0) {
            "*"
        } else {
            " "
        };
        s.push_str(&format!(
            "{:>5}-{:<5}{}| {:>9} {:>9} {:>9} | {:>10} | {:>7} {:>5}\n",
            chunk[0].index + 1,
            chunk[chunk.len() - 1].index + 1,
            rot,
            mm(e[0]),
            mm(e[1]),
            mm(e[2]),
            med,
            reached,
            lost
        ));
    }
    if let Some(f) = &r.oracle {
        let e = f.mean_error_after_step_m;
        s.push_str(&format!(
            "{:>11} | {:>9} {:>9} {:>9} |   (oracle over {} goals: the floor perception allows)\n",
            "oracle",
            mm(e[0]),
            mm(e[1]),
            mm(e[2]),
            f.goals
        ));
    }
    if let Some((tilt, goal)) = r.figures.max_camera_tilt {
        s.push_str(&format!(
            "camera tilt during moves: up to {tilt:.3}° (goal {goal})\n"
        ));
    }
    if r.goals.iter().any(|g| g.camera_rotation_deg != 0.0) {
        s.push_str(&format!(
            "* camera turned by {}° from goal {} on\n",
            r.rotate_camera_deg,
            r.rotate_camera_at + 1
        ));
    }
    for c in &r.figures.changes_found {
        s.push_str(&format!(
            "the learner found a change: from goal {} on, its network learns from goal {} on only\n",
            c.seen_at_goal, c.world_from_goal
        ));
    }
    if !r.figures.new_ground_at.is_empty() {
        let at: Vec<String> = r.figures.new_ground_at.iter().map(u32::to_string).collect();
        s.push_str(&format!(
            "the learner took {} surprise(s) for new ground, not a change (no turned camera explained them), seen at goal {}\n",
            at.len(),
            at.join(", ")
        ));
    }
    s
}

/// Writes `report.json`, `goals.csv` and `fig8.svg` into `dir`.
pub fn write_run_folder(dir: &Path, r: &Report) -> Result<(), ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    write(&dir.join("report.json"), serde_json::to_string_pretty(r)?)?;
    let mut csv = String::from("index,steps,end,camera_rotation_deg,start_error_m,error_step1_m,error_step2_m,error_step3_m,final_error_m,learner_changes,learner_world_from,learner_new_ground\n");
    for g in &r.goals {
        csv.push_str(&format!(
            "{},{},{:?},{},{},{},{},{},{},{},{},{}\n",
            g.index + 1,
            g.steps,
            g.end,
            g.camera_rotation_deg,
            g.start_error_m,
            g.error_after(1),
            g.error_after(2),
            g.error_after(3),
            g.errors_m.last().copied().unwrap_or(g.start_error_m),
            g.learner_world.changes,
            g.learner_world.from_goal + 1,
            g.learner_world.new_ground
        ));
    }
    write(&dir.join("goals.csv"), csv)?;
    plot(&dir.join("fig8.svg"), |p| fig8(p, r))
}

/// The paper's Fig. 8: error after steps 1, 2, 3 against goal number; top row from scratch,
/// bottom row after the camera turned.
pub fn fig8(path: &Path, r: &Report) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (1200, 720)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!(
            "gannet {} ({}): error after 1, 2, 3 steps, seed {}",
            r.robot, r.controller, r.seed
        ),
        ("sans-serif", 20),
    )?;
    let rows = root.split_evenly((2, 3));
    let split = r.rotate_camera_at;
    let phases: [(Vec<&GoalRecord>, &str); 2] = [
        (
            r.goals.iter().filter(|g| g.index < split).collect(),
            "initial learning",
        ),
        (
            r.goals.iter().filter(|g| g.index >= split).collect(),
            "after the camera turned",
        ),
    ];
    for (row, (goals, label)) in phases.iter().enumerate() {
        for step in 1..=3usize {
            let area = &rows[row * 3 + step - 1];
            let (x0, x1) = match (goals.first(), goals.last()) {
                (Some(a), Some(b)) => (a.index + 1, b.index + 2),
                _ => (0, 1),
            };
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{label}: step {step}"), ("sans-serif", 15))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(50)
                .build_cartesian_2d(x0..x1, (0.001f64..30.0).log_scale())?;
            chart
                .configure_mesh()
                .x_desc("goal")
                .y_desc("error (cm)")
                .y_label_formatter(&|v| format!("{v}"))
                .draw()?;
            chart.draw_series(goals.iter().map(|g| {
                let e = (g.error_after(step) * 100.0).clamp(0.001, 30.0);
                Circle::new((g.index + 1, e), 1, BLUE.filled())
            }))?;
            chart.draw_series(LineSeries::new([(x0, 0.5), (x1, 0.5)], RED.stroke_width(1)))?;
            // Mean over the last 20 goals: the trend behind the scatter.
            let errs: Vec<f64> = goals.iter().map(|g| g.error_after(step) * 100.0).collect();
            let trend = goals.iter().enumerate().map(|(i, g)| {
                let w = &errs[i.saturating_sub(19)..=i];
                let m = w.iter().sum::<f64>() / w.len() as f64;
                (g.index + 1, m.clamp(0.001, 30.0))
            });
            chart.draw_series(LineSeries::new(trend, BLACK.stroke_width(2)))?;
        }
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use gannet_schema::{EndReason, World};

    fn rec(index: u32, errors: &[f64]) -> GoalRecord {
        GoalRecord {
            index,
            errors_m: errors.to_vec(),
            steps: errors.len() as u32,
            end: EndReason::Reached,
            start_error_m: 0.1,
            camera_rotation_deg: 0.0,
            frames: 1,
            max_tilt_deg: 0.0,
            learner_world: World::default(),
        }
    }

    #[test]
    fn a_change_is_where_the_learners_count_rises_and_a_fresh_learner_counts_again() {
        let world = |changes, from_goal| World {
            changes,
            from_goal,
            new_ground: 0,
        };
        let mut goals: Vec<GoalRecord> = (0..8).map(|i| rec(i, &[0.01])).collect();
        for (g, w) in goals.iter_mut().zip([
            world(0, 0),
            world(0, 0),
            world(1, 1),
            world(1, 1),
            // The records missed a change: one entry, the count says two.
            world(3, 3),
            // A learner that started afresh, and then found a change.
            world(0, 0),
            world(1, 5),
            world(1, 5),
        ]) {
            g.learner_world = w;
        }
        let found = |seen_at_goal, world_from_goal, changes| ChangeFound {
            seen_at_goal,
            world_from_goal,
            changes,
        };
        assert_eq!(
            changes_found(&goals),
            vec![found(3, 2, 1), found(5, 4, 3), found(7, 6, 1)]
        );
        assert!(changes_found(&goals[..2]).is_empty());
    }

    #[test]
    fn new_ground_is_where_the_learners_count_rises_and_a_fresh_learner_counts_again() {
        let mut goals: Vec<GoalRecord> = (0..7).map(|i| rec(i, &[0.01])).collect();
        for (g, n) in goals.iter_mut().zip([0, 1, 1, 3, 0, 0, 1]) {
            g.learner_world.new_ground = n;
        }
        // The records missed one: the count rose by two at goal 4.
        assert_eq!(new_ground_at(&goals), vec![2, 4, 4, 7]);
        assert!(new_ground_at(&goals[..1]).is_empty());
    }

    #[test]
    fn error_after_a_finished_goal_is_where_it_rested() {
        let g = rec(0, &[0.01, 0.002]);
        assert_eq!(g.error_after(1), 0.01);
        assert_eq!(g.error_after(3), 0.002);
        assert_eq!(g.steps_to(0.005), Some(2));
        assert_eq!(rec(1, &[]).error_after(1), 0.1);
    }

    #[test]
    fn figures_use_one_based_goal_ranges() {
        let goals: Vec<GoalRecord> = (0..900)
            .map(|i| {
                if (700..800).contains(&i) {
                    rec(i, &[0.004, 0.001, 0.0005])
                } else {
                    rec(i, &[0.02, 0.01, 0.004])
                }
            })
            .collect();
        let f = figures(&goals, 5);
        let e = f.mean_error_701_800_m.unwrap();
        assert!((e[0] - 0.004).abs() < 1e-12 && (e[2] - 0.0005).abs() < 1e-12);
        assert_eq!(f.median_steps_to_5mm_11_50, Some(3.0));
        assert!((f.mean_error_step2_851_900_m.unwrap() - 0.01).abs() < 1e-12);
        assert_eq!(figures(&goals[..100], 5).mean_error_701_800_m, None);
    }
}
