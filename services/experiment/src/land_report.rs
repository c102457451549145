//! Setup II's report: per-goal distance and speed at τd, the headline figures, the summary
//! table, Fig. 11 (distance and speed at τd against the goal) and, over noise levels, Fig. 12
//! (mean distance at τd against the level) with a straight-line fit.

use crate::{plot, write, ReportError};
use std::path::Path;

use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use crate::landing::LandRecord;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LandReport {
    pub setup: String,
    pub robot: String,
    pub seed: u64,
    /// The control period (the paper's "tick"), seconds.
    pub tick_s: f64,
    pub ticks_to_contact: u32,
    /// The noise level of the run (1 = the camera's own quantisation noise at mid-range).
    pub noise_level: f64,
    /// The first goal (1-based) from which on every goal ends below 1 mm at τd, if any.
    pub goals_until_below_1mm: Option<u32>,
    /// The first goal (1-based) that ends below 1 mm at τd, if any (the paper's "after only
    /// a few trials").
    #[serde(default)]
    pub first_goal_below_1mm: Option<u32>,
    pub wall_s: f64,
    pub goals: Vec<LandRecord>,
    /// What the plant refused (a run over the bus; none in lockstep).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant_refused: Option<gannet_schema::Refused>,
}

/// The first goal (1-based) from which every later goal lands within `tol_m`.
pub fn goals_until_below(records: &[LandRecord], tol_m: f64) -> Option<u32> {
    match records.iter().rposition(|r| !(r.distance_at_tau_m < tol_m)) {
        None if !records.is_empty() => Some(1),
        Some(i) if i + 1 < records.len() => Some(i as u32 + 2),
        _ => None,
    }
}

/// The first goal (1-based) that lands within `tol_m`.
pub fn first_below(records: &[LandRecord], tol_m: f64) -> Option<u32> {
    records
        .iter()
        .position(|r| r.distance_at_tau_m < tol_m)
        .map(|i| i as u32 + 1)
}

/// How far the hand ends beside the object's centre (in the disc's plane) and off its plane
/// (up or down), metres.
pub fn sideways_and_depth(r: &LandRecord) -> (f64, f64) {
    let [x, y, z] = r.offset_at_tau_m;
    (x.hypot(y), z.abs())
}

/// A goal overshoots when the hand ends past the object, below the disc's plane.
pub fn overshoots(r: &LandRecord) -> bool {
    r.offset_at_tau_m[2] < 0.0
}

/// Mean and largest distance at τd per block of goals, the mean split into beside the
/// centre and off the plane, mean and largest speed, and overshoots.
pub fn table(records: &[LandRecord], block: usize) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>9} | {:>12} {:>12} | {:>11} {:>11} | {:>14} {:>14} | {:>5}",
        "goals", "mean dist", "max dist", "beside", "off plane", "mean speed", "max speed", "over"
    );
    for (k, chunk) in records.chunks(block.max(1)).enumerate() {
        let n = chunk.len() as f64;
        let d: Vec<f64> = chunk.iter().map(|r| r.distance_at_tau_m * 1e3).collect();
        let v: Vec<f64> = chunk
            .iter()
            .map(|r| r.speed_at_tau_m_per_tick * 1e3)
            .collect();
        let max = |x: &[f64]| x.iter().copied().fold(0.0, f64::max);
        let (beside, off) = chunk
            .iter()
            .map(sideways_and_depth)
            .fold((0.0, 0.0), |a, b| {
                (a.0 + b.0 * 1e3 / n, a.1 + b.1 * 1e3 / n)
            });
        let _ = writeln!(
            s,
            "{:>4}-{:<4} | {:>9.2} mm {:>9.2} mm | {:>8.2} mm {:>8.2} mm | {:>8.3} mm/tick {:>8.3} mm/tick | {:>5}",
            k * block + 1,
            k * block + chunk.len(),
            d.iter().sum::<f64>() / n,
            max(&d),
            beside,
            off,
            v.iter().sum::<f64>() / n,
            max(&v),
            chunk.iter().filter(|r| overshoots(r)).count()
        );
    }
    s
}

/// Writes report.json and fig11.svg into `dir`.
pub fn write_land_run(dir: &Path, r: &LandReport) -> Result<(), ReportError> {
    write(&dir.join("report.json"), serde_json::to_string_pretty(r)?)?;
    plot(&dir.join("fig11.svg"), |p| fig11(p, r))
}

/// A pane of Fig. 11: its label and what it plots of a goal.
type Pane = (&'static str, fn(&LandRecord) -> f64);

/// The paper's Fig. 11: distance (cm) and speed (cm/tick) between hand and object at τd,
/// against the goal.
pub fn fig11(path: &Path, r: &LandReport) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (1200, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!(
            "gannet {}: landing at τd, noise level {}, seed {}",
            r.robot, r.noise_level, r.seed
        ),
        ("sans-serif", 20),
    )?;
    let panes = root.split_evenly((1, 2));
    let n = r.goals.len() as u32 + 1;
    let series: [Pane; 2] = [
        ("distance at τd (cm)", |g| g.distance_at_tau_m * 100.0),
        ("speed at τd (cm/tick)", |g| {
            g.speed_at_tau_m_per_tick * 100.0
        }),
    ];
    for (pane, (label, value)) in panes.iter().zip(series.iter()) {
        let mut chart = ChartBuilder::on(pane)
            .caption(*label, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(1u32..n, (0.001f64..100.0).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("goal")
            .y_label_formatter(&|v| format!("{v}"))
            .draw()?;
        chart.draw_series(r.goals.iter().map(|g| {
            Circle::new(
                (g.index + 1, value(g).clamp(0.001, 100.0)),
                2,
                BLUE.filled(),
            )
        }))?;
        chart.draw_series(LineSeries::new([(1, 0.1), (n, 0.1)], RED.stroke_width(1)))?;
    }
    root.present()?;
    Ok(())
}

/// One noise level of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseLevel {
    pub level: f64,
    pub mean_distance_m: f64,
    pub std_distance_m: f64,
    pub overshoots: usize,
    pub mean_speed_m_per_tick: f64,
}

impl NoiseLevel {
    pub fn of(level: f64, records: &[LandRecord]) -> Self {
        let n = records.len().max(1) as f64;
        let d: Vec<f64> = records.iter().map(|r| r.distance_at_tau_m).collect();
        let mean = d.iter().sum::<f64>() / n;
        let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        Self {
            level,
            mean_distance_m: mean,
            std_distance_m: var.sqrt(),
            overshoots: records.iter().filter(|r| overshoots(r)).count(),
            mean_speed_m_per_tick: records
                .iter()
                .map(|r| r.speed_at_tau_m_per_tick)
                .sum::<f64>()
                / n,
        }
    }
}

/// noise.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseReport {
    pub robot: String,
    pub seed: u64,
    pub goals_per_level: u32,
    /// One noise unit: the observation error the camera's own quantisation causes at
    /// mid-range (standard deviation of the centroid, pixels, and of the area, relative).
    pub unit_centroid_px: f64,
    pub unit_area_frac: f64,
    pub levels: Vec<NoiseLevel>,
    /// Least-squares line of the mean distance against the level over levels 0–7:
    /// [intercept m, slope m per level], and the RMS residual, metres.
    pub linear_fit_0_7: Option<([f64; 2], f64)>,
}

/// Least-squares line through (x, y): ([intercept, slope], RMS residual).
pub fn line_fit(points: &[(f64, f64)]) -> Option<([f64; 2], f64)> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let (mx, my) = (
        points.iter().map(|p| p.0).sum::<f64>() / n,
        points.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx == 0.0 {
        return None;
    }
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let slope = sxy / sxx;
    let b = my - slope * mx;
    let rms = (points
        .iter()
        .map(|p| (p.1 - b - slope * p.0).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    Some(([b, slope], rms))
}

/// Writes noise.json and fig12.svg into `dir`.
pub fn write_noise_sweep(dir: &Path, r: &NoiseReport) -> Result<(), ReportError> {
    write(&dir.join("noise.json"), serde_json::to_string_pretty(r)?)?;
    plot(&dir.join("fig12.svg"), |p| fig12(p, r))
}

/// The paper's Fig. 12: mean distance at τd against the noise level, with the line fitted
/// over levels 0–7.
pub fn fig12(path: &Path, r: &NoiseReport) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (800, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let top = r
        .levels
        .iter()
        .map(|l| (l.mean_distance_m + l.std_distance_m) * 100.0)
        .fold(0.1, f64::max)
        * 1.1;
    let last = r.levels.iter().map(|l| l.level).fold(1.0, f64::max);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "gannet {}: distance at τd against noise, {} goals a level, seed {}",
                r.robot, r.goals_per_level, r.seed
            ),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.5f64..last + 0.5, 0.0f64..top)?;
    chart
        .configure_mesh()
        .x_desc("noise level l")
        .y_desc("mean distance at τd (cm)")
        .draw()?;
    chart.draw_series(r.levels.iter().map(|l| {
        let (x, m, s) = (l.level, l.mean_distance_m * 100.0, l.std_distance_m * 100.0);
        PathElement::new(
            vec![(x, (m - s).max(0.0)), (x, m + s)],
            BLACK.stroke_width(1),
        )
    }))?;
    chart.draw_series(
        r.levels
            .iter()
            .map(|l| Circle::new((l.level, l.mean_distance_m * 100.0), 4, BLUE.filled())),
    )?;
    if let Some(([b, k], _)) = r.linear_fit_0_7 {
        chart.draw_series(LineSeries::new(
            [(0.0, b * 100.0), (7.0, (b + 7.0 * k) * 100.0)],
            RED.stroke_width(1),
        ))?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use gannet_schema::EndReason;

    fn rec(index: u32, d: f64, z: f64) -> LandRecord {
        LandRecord {
            index,
            distance_at_tau_m: d,
            offset_at_tau_m: [0.0, 0.0, z],
            speed_at_tau_m_per_tick: 0.0,
            radius_m: 0.02,
            end: EndReason::Time,
        }
    }

    #[test]
    fn goals_until_below_counts_from_the_last_miss() {
        let r: Vec<LandRecord> = [0.3, 0.002, 0.0005, 0.002, 0.0004, 0.0003]
            .iter()
            .enumerate()
            .map(|(i, &d)| rec(i as u32, d, d))
            .collect();
        assert_eq!(goals_until_below(&r, 1e-3), Some(5));
        assert_eq!(goals_until_below(&r[..4], 1e-3), None);
        assert_eq!(goals_until_below(&r[4..], 1e-3), Some(1));
        assert_eq!(goals_until_below(&[], 1e-3), None);
        assert_eq!(first_below(&r, 1e-3), Some(3));
        assert_eq!(first_below(&r[..2], 1e-3), None);
    }

    #[test]
    fn the_table_splits_the_miss_into_beside_and_off_the_plane() {
        let mut a = rec(0, 0.005, -0.004);
        a.offset_at_tau_m = [0.003, 0.0, -0.004];
        let mut b = rec(1, 0.001, 0.0);
        b.offset_at_tau_m = [0.0, -0.001, 0.0];
        let (side, off) = sideways_and_depth(&a);
        assert!((side - 0.003).abs() < 1e-12 && (off - 0.004).abs() < 1e-12);
        let t = table(&[a, b], 10);
        let row = t.lines().nth(1).unwrap();
        // Means: 3.00 mm distance, 2.00 mm beside, 2.00 mm off the plane; one overshoot.
        assert!(row.contains("3.00 mm") && row.contains("2.00 mm"), "{t}");
        assert!(t.lines().next().unwrap().contains("beside"), "{t}");
        assert!(row.trim_end().ends_with('1'), "{t}");
    }

    #[test]
    fn noise_levels_and_the_line_fit() {
        let l = NoiseLevel::of(3.0, &[rec(0, 0.01, -0.01), rec(1, 0.03, 0.03)]);
        assert!(
            (l.mean_distance_m - 0.02).abs() < 1e-12 && (l.std_distance_m - 0.01).abs() < 1e-12
        );
        assert_eq!(l.overshoots, 1);
        let pts: Vec<(f64, f64)> = (0..8)
            .map(|k| (f64::from(k), 0.001 + 0.002 * f64::from(k)))
            .collect();
        let ([b, k], rms) = line_fit(&pts).unwrap();
        assert!((b - 0.001).abs() < 1e-12 && (k - 0.002).abs() < 1e-12 && rms < 1e-12);
    }
}
