//! A short landing run (Setup II, lockstep) learns: the distance at τd falls by far from the
//! first goals (random accelerations, then a young network) to the later ones, the arm
//! arrives nearly at rest, and the same seed gives the same records.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::land_lockstep;

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn a_short_landing_run_learns() {
    let records = land_lockstep(1, 60);
    assert_eq!(records.len(), 60);
    let early = mean(records[..10].iter().map(|r| r.distance_at_tau_m));
    let late = mean(records[40..].iter().map(|r| r.distance_at_tau_m));
    assert!(
        late < early / 4.0,
        "distance at τd: goals 1–10 {:.1} mm, 41–60 {:.1} mm",
        early * 1e3,
        late * 1e3
    );
    let speed = mean(records[40..].iter().map(|r| r.speed_at_tau_m_per_tick));
    assert!(
        speed < 1e-3,
        "speed at τd over goals 41–60: {:.2} mm/tick",
        speed * 1e3
    );
    for r in &records {
        assert!(
            (0.01..=0.05).contains(&r.radius_m),
            "disc radius {}",
            r.radius_m
        );
    }
    assert_eq!(land_lockstep(1, 12), records[..12]);
}
