//! Many seeds of one setup (`gannet sweep`): each seed's headline figures, across seeds their
//! mean, median and worst (with the seed of the worst), `sweep.json`, the table, and
//! `sweep.svg` — every seed's learning curve in one plot, as the median with the band from
//! the best seed to the worst.
//!
//! Every figure here is an error, a distance, a speed or a count of goals or steps: lower is
//! better, so the worst is the largest.

use std::path::Path;

use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use crate::report::{mean, median, range, Report};
use crate::score::GoalRecord;
use crate::{plot, write, LandReport, ReportError};

/// One figure over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    pub name: String,
    pub unit: String,
    /// Each seed's value, in the order of the seeds; `None` where the seed's run has no such
    /// figure (too few goals, or never reached, see the name).
    pub per_seed: Vec<(u64, Option<f64>)>,
    /// Over the seeds that have a value.
    pub mean: Option<f64>,
    pub median: Option<f64>,
    pub worst: Option<f64>,
    pub worst_seed: Option<u64>,
    /// The seeds without a value.
    pub missing: Vec<u64>,
}

impl Figure {
    /// The figure `name` from each seed's value.
    pub fn new(name: &str, unit: &str, per_seed: Vec<(u64, Option<f64>)>) -> Self {
        let present: Vec<(u64, f64)> = per_seed
            .iter()
            .filter_map(|&(s, v)| v.map(|v| (s, v)))
            .collect();
        let worst = present
            .iter()
            .copied()
            .reduce(|a, b| if b.1 > a.1 { b } else { a });
        Self {
            name: name.into(),
            unit: unit.into(),
            mean: mean(present.iter().map(|p| p.1)),
            median: median(present.iter().map(|p| p.1).collect()),
            worst: worst.map(|w| w.1),
            worst_seed: worst.map(|w| w.0),
            missing: per_seed
                .iter()
                .filter(|p| p.1.is_none())
                .map(|p| p.0)
                .collect(),
            per_seed,
        }
    }
}

/// One run's figures: each a name, a unit and a value (none where the run has no such
/// figure).
pub type RunFigures = Vec<(String, &'static str, Option<f64>)>;

/// A seed that did not give a report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failed {
    pub seed: u64,
    pub why: String,
    /// The seed's log.
    pub log: String,
}

/// `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepReport {
    /// "reach" or "land".
    pub setup: String,
    pub seeds: Vec<u64>,
    /// Seeds reported beside (`--beside`), their figures apart.
    #[serde(default)]
    pub beside: Vec<u64>,
    /// What every seed's `gannet up` was given besides its seed and run folder.
    pub up_args: Vec<String>,
    /// Over Zenoh (`gannet up`), or in lockstep (`--no-bus`): the same records either way.
    pub bus: bool,
    pub jobs: usize,
    pub wall_s: f64,
    pub figures: Vec<Figure>,
    #[serde(default)]
    pub beside_figures: Vec<Figure>,
    pub failed: Vec<Failed>,
}

/// Goals a network must be within the paper's accuracy over to be said to work, and that
/// accuracy after step 2.
const WORKS_OVER: usize = 10;
const WORKS_BELOW_M: f64 = 0.005;

/// The first goal (1-based) by which the network works, if one before goal `before` + 1
/// (0-based `before`) does: the median error after step 2 over it and the goals just before
/// it ([`WORKS_OVER`] in all) is under 5 mm.
pub fn works_from(goals: &[GoalRecord], before: u32) -> Option<u32> {
    range(goals, 1, before).windows(WORKS_OVER).find_map(|w| {
        let m = median(w.iter().map(|g| g.error_after(2)).collect())?;
        (m < WORKS_BELOW_M).then(|| w[WORKS_OVER - 1].index + 1)
    })
}

/// A Setup I run's figures, in mm and steps: the errors after steps 1–3 over goals 701–800,
/// the median steps to 0.5 cm over goals 11–50, the error after step 2 over goals 851–900
/// (the README's figure for the default turn),
/// and, where the camera turned at goal T + 1 (`rotate_camera_at` = T), the error after step
/// 2 over goals T + 11 … T + 100 (while it recovers) and T + 40 … T + 90 (once it should
/// have); the goal the network works from before the turn ([`works_from`]), the changes the
/// learner found before goal T + 1, how many turned goals ended before one found after it
/// showed and how many turned goals it forgot (none: the turn was not found, or the run never
/// turned), and how many goals before the turn the learner still kept at goal T + 90 (none:
/// the run is shorter); and the goals lost.
pub fn reach_figures(r: &Report) -> RunFigures {
    let f = &r.figures;
    let mm = |v: Option<f64>| v.map(|v| v * 1e3);
    let step = |n: usize| mm(f.mean_error_701_800_m.map(|e| e[n]));
    let turn = r.rotate_camera_at;
    let step2 = |a: u32, b: u32| {
        let goals = range(&r.goals, a, b);
        let whole = goals.len() == (b - a + 1) as usize;
        mm(whole
            .then(|| mean(goals.iter().map(|g| g.error_after(2))))
            .flatten())
    };
    let changes = &f.changes_found;
    let before = changes
        .iter()
        .filter(|c| c.seen_at_goal <= turn + 1)
        .count();
    // The first change shown after the turn, and how many turned goals the world it keeps
    // forgot with the old (it starts after the first turned goal, 1-based T + 1).
    let after = changes.iter().find(|c| c.seen_at_goal > turn + 1);
    let found = after.map(|c| f64::from(c.seen_at_goal - turn - 1));
    let new_forgotten = after.map(|c| f64::from(c.world_from_goal.saturating_sub(turn + 1)));
    // The goals before the turn whose samples the learner still kept at goal T + 90 (all T
    // of them if it found no change; none where the run is shorter).
    let kept_at = turn + 90;
    let old_kept = range(&r.goals, kept_at, kept_at)
        .first()
        .map(|g| f64::from(turn.saturating_sub(g.learner_world.from_goal)));
    let lost = r
        .goals
        .iter()
        .filter(|g| g.end == gannet_schema::EndReason::Lost)
        .count();
    vec![
        ("step 1, goals 701-800".into(), "mm", step(0)),
        ("step 2, goals 701-800".into(), "mm", step(1)),
        ("step 3, goals 701-800".into(), "mm", step(2)),
        (
            "steps to 0.5 cm, goals 11-50 (median)".into(),
            "steps",
            f.median_steps_to_5mm_11_50,
        ),
        (
            "step 2, goals 851-900".into(),
            "mm",
            mm(f.mean_error_step2_851_900_m),
        ),
        (
            format!("step 2, goals {}-{} (turned)", turn + 11, turn + 100),
            "mm",
            step2(turn + 11, turn + 100),
        ),
        (
            format!("step 2, goals {}-{} (turned)", turn + 40, turn + 90),
            "mm",
            step2(turn + 40, turn + 90),
        ),
        (
            "network under 5 mm (median of 10) from goal".into(),
            "goal",
            works_from(&r.goals, turn).map(f64::from),
        ),
        (
            "changes found before the turn".into(),
            "changes",
            Some(before as f64),
        ),
        (
            "turned goals until the turn is found".into(),
            "goals",
            found,
        ),
        (
            format!("goals before the turn kept at goal {kept_at}"),
            "goals",
            old_kept,
        ),
        (
            "turned goals the found world forgets".into(),
            "goals",
            new_forgotten,
        ),
        (
            "surprises taken for new ground".into(),
            "pairs",
            Some(f.new_ground_at.len() as f64),
        ),
        ("goals lost".into(), "goals", Some(lost as f64)),
    ]
}

/// A Setup II run's figures: the first goal under 1 mm at τd (none if no goal was), and the
/// mean distance and speed at τd over all goals and over goals 101 on.
pub fn land_figures(r: &LandReport) -> RunFigures {
    let d = |from: usize| mean(r.goals.iter().skip(from).map(|g| g.distance_at_tau_m * 1e3));
    let v = |from: usize| {
        mean(
            r.goals
                .iter()
                .skip(from)
                .map(|g| g.speed_at_tau_m_per_tick * 1e3),
        )
    };
    let n = r.goals.len();
    let late = if n > 100 {
        format!("goals 101-{n}")
    } else {
        "goals 101 on".into()
    };
    vec![
        (
            "first goal under 1 mm at τd".into(),
            "goal",
            r.first_goal_below_1mm.map(f64::from),
        ),
        (format!("mean distance at τd, goals 1-{n}"), "mm", d(0)),
        (
            format!("mean distance at τd, {late}"),
            "mm",
            (n > 100).then(|| d(100)).flatten(),
        ),
        (
            format!("mean speed at τd, {late}"),
            "mm/tick",
            (n > 100).then(|| v(100)).flatten(),
        ),
    ]
}

/// The figures over the seeds, from each seed's figures (in the order of the seeds; every
/// seed's list names the same figures in the same order).
pub fn across(per_seed: &[(u64, RunFigures)]) -> Vec<Figure> {
    let Some((_, first)) = per_seed.first() else {
        return Vec::new();
    };
    first
        .iter()
        .enumerate()
        .map(|(k, (name, unit, _))| {
            let values = per_seed
                .iter()
                .map(|(s, f)| (*s, f.get(k).and_then(|x| x.2)))
                .collect();
            Figure::new(name, unit, values)
        })
        .collect()
}

/// The table: per figure its median, mean and worst (seed), then each seed's value; the
/// seeds beside, if any, in a table of their own.
pub fn table(r: &SweepReport) -> String {
    use std::fmt::Write;
    let mut s = figures_table(&r.seeds, &r.figures);
    if !r.beside.is_empty() {
        let _ = writeln!(s, "\nbeside, seeds {}:", seed_ranges(&r.beside));
        s.push_str(&figures_table(&r.beside, &r.beside_figures));
    }
    for f in &r.failed {
        let _ = writeln!(s, "seed {} failed: {} (log {})", f.seed, f.why, f.log);
    }
    s
}

fn figures_table(seeds: &[u64], figures: &[Figure]) -> String {
    use std::fmt::Write;
    let num = |v: Option<f64>| match v {
        Some(v) if v.fract() == 0.0 && v.abs() < 1e9 => format!("{v:.0}"),
        Some(v) if v.abs() >= 10.0 => format!("{v:.1}"),
        Some(v) => format!("{v:.3}"),
        None => "—".into(),
    };
    let width = figures
        .iter()
        .map(|f| f.name.chars().count() + f.unit.len() + 3)
        .max()
        .unwrap_or(10);
    let mut s = String::new();
    let _ = write!(
        s,
        "{:<width$} {:>8} {:>8} {:>14} |",
        "figure", "median", "mean", "worst (seed)"
    );
    for seed in seeds {
        let _ = write!(s, " {:>7}", format!("s{seed}"));
    }
    s.push('\n');
    for f in figures {
        let name = format!("{} ({})", f.name, f.unit);
        let worst = match (f.worst, f.worst_seed) {
            (Some(w), Some(seed)) => format!("{} (s{seed})", num(Some(w))),
            _ => "—".into(),
        };
        let _ = write!(
            s,
            "{:<width$} {:>8} {:>8} {:>14} |",
            name,
            num(f.median),
            num(f.mean),
            worst
        );
        for (_, v) in &f.per_seed {
            let _ = write!(s, " {:>7}", num(*v));
        }
        if !f.missing.is_empty() {
            let seeds: Vec<String> = f.missing.iter().map(|s| format!("s{s}")).collect();
            let _ = write!(s, "  (none: {})", seeds.join(" "));
        }
        s.push('\n');
    }
    s
}

/// Per goal (1-based, from goal 1), the median and the band (lowest, highest) over `curves`
/// (one per seed) of the trailing mean over `window` goals.
pub fn band(curves: &[Vec<f64>], window: usize) -> Vec<(u32, f64, f64, f64)> {
    let smooth: Vec<Vec<f64>> = curves
        .iter()
        .map(|c| {
            (0..c.len())
                .map(|i| {
                    let w = &c[i.saturating_sub(window.max(1) - 1)..=i];
                    w.iter().sum::<f64>() / w.len() as f64
                })
                .collect()
        })
        .collect();
    let goals = smooth.iter().map(Vec::len).max().unwrap_or(0);
    (0..goals)
        .filter_map(|i| {
            let at: Vec<f64> = smooth.iter().filter_map(|c| c.get(i).copied()).collect();
            let lo = at.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = at.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            Some((i as u32 + 1, median(at)?, lo, hi))
        })
        .collect()
}

/// A panel of the sweep's plot: its title, its y axis (log scale, from `floor`), and each
/// seed's per-goal values.
struct Panel {
    title: String,
    y: &'static str,
    floor: f64,
    curves: Vec<Vec<f64>>,
    /// A line across the panel (a tolerance), if any.
    mark: Option<f64>,
}

/// Setup I's panels: the error (cm) after steps 1, 2, 3 per goal, a 20-goal trailing mean.
fn reach_panels(runs: &[&Report]) -> Vec<Panel> {
    (1..=3)
        .map(|step| Panel {
            title: format!("error after step {step}, 20-goal mean"),
            y: "error (cm)",
            floor: 0.001,
            curves: runs
                .iter()
                .map(|r| {
                    r.goals
                        .iter()
                        .map(|g| g.error_after(step) * 100.0)
                        .collect()
                })
                .collect(),
            mark: Some(0.5),
        })
        .collect()
}

/// Setup II's panels: distance (mm) and speed (mm/tick) at τd per goal, a 10-goal trailing
/// mean.
fn land_panels(runs: &[&LandReport]) -> Vec<Panel> {
    let curves = |f: fn(&crate::LandRecord) -> f64| {
        runs.iter()
            .map(|r| r.goals.iter().map(f).collect())
            .collect()
    };
    vec![
        Panel {
            title: "distance at τd, 10-goal mean".into(),
            y: "distance (mm)",
            floor: 0.01,
            curves: curves(|g| g.distance_at_tau_m * 1e3),
            mark: Some(1.0),
        },
        Panel {
            title: "speed at τd, 10-goal mean".into(),
            y: "speed (mm/tick)",
            floor: 0.001,
            curves: curves(|g| g.speed_at_tau_m_per_tick * 1e3),
            mark: Some(1.0),
        },
    ]
}

/// The plot's runs: Setup I's reports or Setup II's.
#[derive(Debug)]
pub enum Runs<'a> {
    Reach(Vec<&'a Report>),
    Land(Vec<&'a LandReport>),
}

/// Writes `sweep.json` and `sweep.svg` into `dir`.
pub fn write_sweep(dir: &Path, r: &SweepReport, runs: &Runs<'_>) -> Result<(), ReportError> {
    write(&dir.join("sweep.json"), serde_json::to_string_pretty(r)?)?;
    let (panels, window) = match runs {
        Runs::Reach(v) => (reach_panels(v), 20),
        Runs::Land(v) => (land_panels(v), 10),
    };
    let title = format!(
        "gannet sweep, setup {}, seeds {}: median (line) and best to worst seed (band)",
        r.setup,
        seed_ranges(&r.seeds)
    );
    plot(&dir.join("sweep.svg"), |p| draw(p, &title, &panels, window))
}

/// Seeds as runs of consecutive ones: 1-8,12.
pub fn seed_ranges(seeds: &[u64]) -> String {
    let mut parts: Vec<(u64, u64)> = Vec::new();
    for &s in seeds {
        match parts.last_mut() {
            Some((_, b)) if s == *b + 1 => *b = s,
            _ => parts.push((s, s)),
        }
    }
    parts
        .iter()
        .map(|&(a, b)| {
            if a == b {
                a.to_string()
            } else {
                format!("{a}-{b}")
            }
        })
        .collect::<Vec<_>>()
        .join(",")
}

fn draw(
    path: &Path,
    title: &str,
    panels: &[Panel],
    window: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let root =
        SVGBackend::new(path, (1200, 420 * panels.len().div_ceil(2) as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 18))?;
    let areas = root.split_evenly((panels.len().div_ceil(2), panels.len().min(2)));
    for (panel, area) in panels.iter().zip(&areas) {
        let rows = band(&panel.curves, window);
        let goals = rows.len() as u32;
        let clamp = |v: f64| v.max(panel.floor);
        let top = rows.iter().map(|r| r.3).fold(panel.floor * 10.0, f64::max) * 1.5;
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(55)
            .build_cartesian_2d(1..goals.max(2), (panel.floor..top).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("goal")
            .y_desc(panel.y)
            .y_label_formatter(&|v| format!("{v}"))
            .draw()?;
        let band_area: Vec<(u32, f64)> = rows
            .iter()
            .map(|r| (r.0, clamp(r.3)))
            .chain(rows.iter().rev().map(|r| (r.0, clamp(r.2))))
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(
            band_area,
            BLUE.mix(0.2).filled(),
        )))?;
        chart.draw_series(LineSeries::new(
            rows.iter().map(|r| (r.0, clamp(r.1))),
            BLACK.stroke_width(2),
        ))?;
        if let Some(m) = panel.mark {
            chart.draw_series(LineSeries::new(
                [(1, m), (goals.max(2), m)],
                RED.stroke_width(1),
            ))?;
        }
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worst_is_the_largest_and_names_its_seed() {
        let f = Figure::new(
            "x",
            "mm",
            vec![(1, Some(2.0)), (2, Some(5.0)), (3, None), (4, Some(1.0))],
        );
        assert_eq!(f.worst, Some(5.0));
        assert_eq!(f.worst_seed, Some(2));
        assert_eq!(f.median, Some(2.0));
        assert_eq!(f.mean, Some(8.0 / 3.0));
        assert_eq!(f.missing, vec![3]);
        let even = Figure::new("x", "mm", vec![(1, Some(1.0)), (2, Some(4.0))]);
        assert_eq!(even.median, Some(2.5));
        let none = Figure::new("x", "mm", vec![(1, None)]);
        assert_eq!(
            (none.worst, none.worst_seed, none.median),
            (None, None, None)
        );
    }

    #[test]
    fn seeds_read_as_ranges() {
        assert_eq!(seed_ranges(&[1, 2, 3, 5, 7, 8]), "1-3,5,7-8");
        assert_eq!(seed_ranges(&[4]), "4");
        assert_eq!(seed_ranges(&[]), "");
    }

    #[test]
    fn figures_across_seeds_keep_the_seeds_order() {
        let a = vec![("f".to_string(), "mm", Some(3.0))];
        let b = vec![("f".to_string(), "mm", Some(1.0))];
        let f = across(&[(9, a), (2, b)]);
        assert_eq!(f[0].per_seed, vec![(9, Some(3.0)), (2, Some(1.0))]);
        assert_eq!(f[0].worst_seed, Some(9));
    }

    /// The value of the figure `name` among `f` (`None`: no such figure).
    fn figure(f: &RunFigures, name: &str) -> Option<Option<f64>> {
        f.iter().find(|x| x.0 == name).map(|x| x.2)
    }

    #[test]
    fn a_turn_at_goal_60_is_scored_over_the_goals_after_it() {
        use crate::report::{figures, Timing};
        use crate::GoalRecord;
        use gannet_schema::World;
        let goals: Vec<GoalRecord> = (0..160)
            .map(|i| GoalRecord {
                index: i,
                // 1 mm after step 2 on goals 71–160 (indices 70…), 3 mm on 100–150.
                errors_m: vec![0.01, if (99..150).contains(&i) { 0.003 } else { 0.001 }],
                steps: 2,
                end: if i == 5 {
                    gannet_schema::EndReason::Lost
                } else {
                    gannet_schema::EndReason::Reached
                },
                start_error_m: 0.1,
                camera_rotation_deg: 0.0,
                frames: 1,
                max_tilt_deg: 0.0,
                // A change found before the turn (its records from goal 30 on), and the
                // turn found after goals 61 and 62 (its records from goal 63 on), with a
                // surprise taken for new ground on the way.
                learner_world: match i {
                    0..29 => World::default(),
                    29..62 => World {
                        changes: 1,
                        from_goal: 27,
                        new_ground: 0,
                    },
                    // Kept from goal 59 (1-based): goals 59 and 60 are of the old world.
                    _ => World {
                        changes: 2,
                        from_goal: 58,
                        new_ground: 1,
                    },
                },
            })
            .collect();
        let r = Report {
            robot: "r".into(),
            controller: "learned".into(),
            seed: 1,
            rotate_camera_at: 60,
            rotate_camera_deg: 45.0,
            max_steps: 10,
            figures: figures(&goals, 10),
            goals,
            oracle: None,
            plant_refused: None,
            timing: Timing {
                wall_s: 1.0,
                steps: 0,
                steps_per_s: 0.0,
                frames: 0,
            },
        };
        let f = reach_figures(&r);
        let get = |name: &str| figure(&f, name);
        assert_eq!(get("step 2, goals 701-800"), Some(None), "too few goals");
        let recovering = get("step 2, goals 71-160 (turned)").flatten().unwrap();
        assert!(
            (recovering - (51.0 * 3.0 + 39.0) / 90.0).abs() < 1e-9,
            "{recovering}"
        );
        let recovered = get("step 2, goals 100-150 (turned)").flatten().unwrap();
        assert!((recovered - 3.0).abs() < 1e-9, "{recovered}");
        assert_eq!(get("goals lost"), Some(Some(1.0)));
        assert_eq!(get("changes found before the turn"), Some(Some(1.0)));
        assert_eq!(get("turned goals until the turn is found"), Some(Some(2.0)));
        assert_eq!(
            get("goals before the turn kept at goal 150"),
            Some(Some(2.0))
        );
        assert_eq!(get("turned goals the found world forgets"), Some(Some(0.0)));
        assert_eq!(get("surprises taken for new ground"), Some(Some(1.0)));
        // A world kept from goal 64 on forgets the first three turned goals (61-63).
        let mut late = r.clone();
        late.figures.changes_found[1].world_from_goal = 64;
        for g in &mut late.goals[62..] {
            g.learner_world.from_goal = 63;
        }
        let f = reach_figures(&late);
        let get = |name: &str| figure(&f, name);
        assert_eq!(
            get("goals before the turn kept at goal 150"),
            Some(Some(0.0))
        );
        assert_eq!(get("turned goals the found world forgets"), Some(Some(3.0)));
        // A run too short to reach goal T + 90 has no such figure.
        let mut short = r.clone();
        short.goals.truncate(149);
        let f = reach_figures(&short);
        let get = |name: &str| figure(&f, name);
        assert_eq!(get("goals before the turn kept at goal 150"), Some(None));
        // Without the change after the turn, the turn is not found.
        let mut r = r;
        r.figures.changes_found.pop();
        let f = reach_figures(&r);
        let get = |name: &str| figure(&f, name);
        assert_eq!(get("turned goals until the turn is found"), Some(None));
        assert_eq!(get("turned goals the found world forgets"), Some(None));
        assert_eq!(get("changes found before the turn"), Some(Some(1.0)));
    }

    #[test]
    fn a_network_works_from_the_goal_whose_last_ten_have_a_median_under_5_mm() {
        // 10 mm after step 2 on goals 1–15, 1 mm from goal 16 on.
        let goals: Vec<GoalRecord> = (0..40)
            .map(|i| GoalRecord {
                index: i,
                errors_m: vec![0.02, if i < 15 { 0.01 } else { 0.001 }],
                steps: 2,
                end: gannet_schema::EndReason::Reached,
                start_error_m: 0.1,
                camera_rotation_deg: 0.0,
                frames: 1,
                max_tilt_deg: 0.0,
                learner_world: Default::default(),
            })
            .collect();
        // Goals 12–21 are the first ten with six under 5 mm (five give a median of 5.5 mm).
        assert_eq!(works_from(&goals, 40), Some(21));
        assert_eq!(works_from(&goals, 21), Some(21));
        assert_eq!(
            works_from(&goals, 20),
            None,
            "only goals before the turn count"
        );
    }

    #[test]
    fn the_band_is_the_median_and_the_range_of_the_trailing_means() {
        let curves = vec![vec![1.0, 3.0, 5.0], vec![2.0, 2.0, 2.0], vec![0.0, 0.0]];
        let b = band(&curves, 2);
        // Goal 2: trailing means 2, 2, 0; goal 3 only two seeds have: 4, 2.
        assert_eq!(b[0], (1, 1.0, 0.0, 2.0));
        assert_eq!(b[1], (2, 2.0, 0.0, 2.0));
        assert_eq!(b[2], (3, 3.0, 2.0, 4.0));
    }
}
