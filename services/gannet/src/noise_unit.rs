//! The noise unit of Setup II: l = 1 is the standard deviation of the observation error that
//! the camera's own quantisation causes at mid-range, measured here on the landing goals'
//! start views (the camera 15–30 cm above discs of 1–5 cm radius, 256×256 pixels, f = 256 px
//! for OSCAR-6): the observed ξ of each start frame against the disc's exact projection.

use anyhow::{anyhow, Result};
use nalgebra::Point3;

use gannet_plant::Out;
use gannet_schema::Header;
use gannet_vision::observe;

use crate::setup::Setup;

/// One noise unit: (centroid σ in pixels, per image axis; area σ, relative).
pub fn quantisation_unit(setup: &Setup, samples: u32) -> Result<(f64, f64)> {
    let mut maker = setup.land_maker();
    let mut plant = setup.plant();
    let f = setup.profile.camera.focal_px;
    let (mut dc, mut da) = (Vec::new(), Vec::new());
    for i in 0..samples {
        let goal = maker.next(i)?;
        let scene = goal
            .scene
            .as_ref()
            .ok_or_else(|| anyhow!("a landing goal without a scene"))?;
        let frame = plant
            .on_goal(&goal)?
            .into_iter()
            .find_map(|o| match o {
                Out::Frame(fr) => Some(fr),
                _ => None,
            })
            .ok_or_else(|| anyhow!("no frame at the start of goal {i}"))?;
        let obs = observe(&frame, Header::now(0));
        if !obs.visible || obs.touches_border {
            continue;
        }
        let cam = plant.sim.model.world_from_camera(&frame.joints_rad, 0.0);
        let p = cam.inverse() * Point3::from(scene.target.centre_in_world_m);
        let r_px = f * scene.target.radius_m / p.z;
        dc.push(obs.xi.x_px - f * p.x / p.z);
        dc.push(obs.xi.y_px - f * p.y / p.z);
        da.push(obs.xi.area_px / (std::f64::consts::PI * r_px * r_px) - 1.0);
    }
    let std = |v: &[f64]| {
        let n = v.len().max(1) as f64;
        let m = v.iter().sum::<f64>() / n;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt()
    };
    if dc.is_empty() {
        return Err(anyhow!("no clean start view to measure the noise unit on"));
    }
    Ok((std(&dc), std(&da)))
}
