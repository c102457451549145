//! The controllers side by side (`gannet compare`): the same seeds and scenes run with each
//! controller, clean and under camera noise; per controller and condition the Setup I
//! figures across seeds ([`crate::sweep::reach_figures`]), one table with a column per
//! controller, `compare.json`, and `compare.svg` — the error after step 2 along the run, the
//! median over the seeds, one line per controller, one panel per condition.

use std::fmt::Write;
use std::path::Path;

use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use crate::report::Report;
use crate::sweep::{band, seed_ranges, Failed, Figure};
use crate::{plot, write, ReportError};

/// One controller in one condition, across the seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Column {
    pub controller: String,
    pub condition: String,
    pub figures: Vec<Figure>,
}

/// A failed run: which controller and condition, and the seed's failure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailedRun {
    pub controller: String,
    pub condition: String,
    pub failed: Failed,
}

/// `compare.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareReport {
    pub robot: String,
    pub seeds: Vec<u64>,
    pub controllers: Vec<String>,
    /// The conditions, in order ("clean", then the noise).
    pub conditions: Vec<String>,
    /// The `gannet up` arguments every run was given.
    pub up_args: Vec<String>,
    pub jobs: usize,
    pub wall_s: f64,
    pub columns: Vec<Column>,
    pub failed: Vec<FailedRun>,
}

impl CompareReport {
    /// The column of `controller` in `condition`.
    pub fn column(&self, controller: &str, condition: &str) -> Option<&Column> {
        self.columns
            .iter()
            .find(|c| c.controller == controller && c.condition == condition)
    }
}

fn num(v: Option<f64>) -> String {
    match v {
        Some(v) if v.fract() == 0.0 && v.abs() < 1e9 => format!("{v:.0}"),
        Some(v) if v.abs() >= 100.0 => format!("{v:.0}"),
        Some(v) if v.abs() >= 10.0 => format!("{v:.1}"),
        Some(v) => format!("{v:.3}"),
        None => "—".into(),
    }
}

/// The table: a block per condition, a row per figure, a column per controller, each cell
/// the median over the seeds and, in brackets, the worst.
pub fn compare_table(r: &CompareReport) -> String {
    let mut s = String::new();
    let cell = |f: &Figure| match f.median {
        Some(_) => format!("{} ({})", num(f.median), num(f.worst)),
        None => "—".into(),
    };
    let names: Vec<(String, String)> = r
        .columns
        .first()
        .map(|c| {
            c.figures
                .iter()
                .map(|f| (f.name.clone(), f.unit.clone()))
                .collect()
        })
        .unwrap_or_default();
    let width = names
        .iter()
        .map(|(n, u)| n.chars().count() + u.len() + 3)
        .max()
        .unwrap_or(10)
        .max(30);
    for condition in &r.conditions {
        let _ = write!(
            s,
            "{:<width$}",
            format!(
                "{condition}: median (worst), seeds {}",
                seed_ranges(&r.seeds)
            )
        );
        for c in &r.controllers {
            let _ = write!(s, " {c:>16}");
        }
        s.push('\n');
        for (k, (name, unit)) in names.iter().enumerate() {
            let _ = write!(s, "{:<width$}", format!("{name} ({unit})"));
            for c in &r.controllers {
                let v = r
                    .column(c, condition)
                    .and_then(|col| col.figures.get(k))
                    .map_or_else(|| "—".into(), cell);
                let _ = write!(s, " {v:>16}");
            }
            s.push('\n');
        }
        s.push('\n');
    }
    for f in &r.failed {
        let _ = writeln!(
            s,
            "{} ({}), seed {} failed: {} (log {})",
            f.controller, f.condition, f.failed.seed, f.failed.why, f.failed.log
        );
    }
    s
}

/// The runs a panel of the plot shows: per controller, its seeds' reports.
pub type Lines<'a> = Vec<(String, Vec<&'a Report>)>;

/// Writes `compare.json` and `compare.svg` into `dir`; `panels` holds, per condition, its
/// lines.
pub fn write_compare(
    dir: &Path,
    r: &CompareReport,
    panels: &[(String, Lines<'_>)],
) -> Result<(), ReportError> {
    write(&dir.join("compare.json"), serde_json::to_string_pretty(r)?)?;
    let title = format!(
        "gannet compare, {}, seeds {}: error after step 2, 20-goal mean, median over the seeds",
        r.robot,
        seed_ranges(&r.seeds)
    );
    plot(&dir.join("compare.svg"), |p| draw(p, &title, panels))
}

fn draw(
    path: &Path,
    title: &str,
    panels: &[(String, Lines<'_>)],
) -> Result<(), Box<dyn std::error::Error>> {
    const FLOOR: f64 = 0.001;
    let root = SVGBackend::new(path, (1200, 460)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 18))?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for ((condition, lines), area) in panels.iter().zip(&areas) {
        let curves: Vec<(String, Vec<(u32, f64)>)> = lines
            .iter()
            .map(|(name, runs)| {
                let per_seed: Vec<Vec<f64>> = runs
                    .iter()
                    .map(|r| r.goals.iter().map(|g| g.error_after(2) * 100.0).collect())
                    .collect();
                let rows = band(&per_seed, 20);
                (
                    name.clone(),
                    rows.iter().map(|r| (r.0, r.1.max(FLOOR))).collect(),
                )
            })
            .collect();
        let goals = curves
            .iter()
            .map(|(_, c)| c.len() as u32)
            .max()
            .unwrap_or(2);
        let top = curves
            .iter()
            .flat_map(|(_, c)| c.iter().map(|p| p.1))
            .fold(FLOOR * 10.0, f64::max)
            * 1.5;
        let mut chart = ChartBuilder::on(area)
            .caption(condition, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(55)
            .build_cartesian_2d(1..goals.max(2), (FLOOR..top).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("goal")
            .y_desc("error after step 2 (cm)")
            .y_label_formatter(&|v| format!("{v}"))
            .draw()?;
        for (k, (name, c)) in curves.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(c.iter().copied(), colour.stroke_width(2)))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn column(controller: &str, condition: &str, v: [f64; 2]) -> Column {
        Column {
            controller: controller.into(),
            condition: condition.into(),
            figures: vec![Figure::new(
                "step 2, goals 701-800",
                "mm",
                vec![(1, Some(v[0])), (2, Some(v[1]))],
            )],
        }
    }

    #[test]
    fn the_table_has_a_column_per_controller_and_a_block_per_condition() {
        let r = CompareReport {
            robot: "oscar6".into(),
            seeds: vec![1, 2],
            controllers: vec!["learned".into(), "broyden".into()],
            conditions: vec!["clean".into(), "noise".into()],
            up_args: vec![],
            jobs: 2,
            wall_s: 1.0,
            columns: vec![
                column("learned", "clean", [0.2, 0.3]),
                column("broyden", "clean", [5.0, 7.0]),
                column("learned", "noise", [0.4, 0.5]),
            ],
            failed: vec![],
        };
        let t = compare_table(&r);
        let lines: Vec<&str> = t.lines().collect();
        assert!(
            lines[0].starts_with("clean") && lines[0].contains("broyden"),
            "{t}"
        );
        // The median of two seeds is their mean; the worst the larger.
        assert!(
            lines[1].contains("0.250 (0.300)") && lines[1].contains("6 (7)"),
            "{t}"
        );
        // A controller with no column in a condition shows a dash.
        let noise = lines.iter().position(|l| l.starts_with("noise")).unwrap();
        assert!(lines[noise + 1].contains("0.450 (0.500)"), "{t}");
        assert!(lines[noise + 1].trim_end().ends_with('—'), "{t}");
    }
}
