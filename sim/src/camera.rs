//! The eye-in-hand pinhole camera and its thresholded binary image of a disc on the table.
//!
//! Each pixel is white when at least half of it sees the disc. Pixels whose footprint on the
//! table is clearly inside or outside the disc are decided from their centre; the pixels on
//! the disc's edge are supersampled, so area and centroid behave like a real thresholded camera.

use nalgebra::{Isometry3, Point3, Vector3};

use gannet_schema::Disc;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub width: u32,
    pub height: u32,
    pub focal_px: f64,
    /// Samples per pixel side on the disc's edge.
    pub supersample: u32,
}

/// Per-frame observation noise, applied to the image of the disc: a shift of its image (pixels)
/// and a scale of its radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderNoise {
    pub du_px: f64,
    pub dv_px: f64,
    pub radius_scale: f64,
}

impl Default for RenderNoise {
    fn default() -> Self {
        Self {
            du_px: 0.0,
            dv_px: 0.0,
            radius_scale: 1.0,
        }
    }
}

impl Camera {
    pub fn new(width: u32, height: u32, focal_px: f64) -> Self {
        Self {
            width,
            height,
            focal_px,
            supersample: 8,
        }
    }

    fn centre(&self) -> (f64, f64) {
        (self.width as f64 / 2.0, self.height as f64 / 2.0)
    }

    /// Ray direction (camera frame) through image point (u, v), pixel coordinates.
    fn ray(&self, u: f64, v: f64) -> Vector3<f64> {
        let (cx, cy) = self.centre();
        Vector3::new((u - cx) / self.focal_px, (v - cy) / self.focal_px, 1.0)
    }

    /// Projects a camera-frame point to pixel coordinates; `None` behind the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        if p.z <= 1e-9 {
            return None;
        }
        let (cx, cy) = self.centre();
        Some((
            cx + self.focal_px * p.x / p.z,
            cy + self.focal_px * p.y / p.z,
        ))
    }

    /// The pixel box (u0, v0, u1, v1, exclusive ends) the disc of centre `c` and radius `r`
    /// covers, from points around its rim, padded; `None` when part of the rim is behind the
    /// camera or the box is empty.
    fn rim_box(
        &self,
        cam_from_world: &Isometry3<f64>,
        c: &Point3<f64>,
        r: f64,
    ) -> Option<(u32, u32, u32, u32)> {
        let (mut u0, mut v0, mut u1, mut v1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for k in 0..32 {
            let a = k as f64 / 32.0 * std::f64::consts::TAU;
            let rim = c + Vector3::new(r * a.cos(), r * a.sin(), 0.0);
            let (u, v) = self.project(&(cam_from_world * rim))?;
            u0 = u0.min(u);
            v0 = v0.min(v);
            u1 = u1.max(u);
            v1 = v1.max(v);
        }
        let pad = 2.0;
        let iu0 = ((u0 - pad).floor().max(0.0)) as u32;
        let iv0 = ((v0 - pad).floor().max(0.0)) as u32;
        let iu1 = ((u1 + pad).ceil().min(self.width as f64)) as u32;
        let iv1 = ((v1 + pad).ceil().min(self.height as f64)) as u32;
        (iu0 < iu1 && iv0 < iv1).then_some((iu0, iv0, iu1, iv1))
    }

    /// Renders `disc` (lying flat in the horizontal plane through its centre) seen from
    /// `world_from_camera` into row-major bits, least significant bit first.
    pub fn render(
        &self,
        world_from_camera: &Isometry3<f64>,
        disc: &Disc,
        noise: &RenderNoise,
    ) -> Vec<u8> {
        let (w, h) = (self.width, self.height);
        let mut bits = vec![0u8; gannet_schema::CameraFrame::packed_len(w, h)];
        let cam_from_world = world_from_camera.inverse();
        let c = Point3::from(disc.centre_in_world_m);
        let depth = (cam_from_world * c).z;
        if depth <= 1e-6 {
            return bits;
        }
        // Noise: shift the disc along the image axes by the given pixels at its depth.
        let shift = world_from_camera.rotation
            * Vector3::new(
                noise.du_px * depth / self.focal_px,
                noise.dv_px * depth / self.focal_px,
                0.0,
            );
        let c = c + Vector3::new(shift.x, shift.y, 0.0);
        let r = disc.radius_m * noise.radius_scale;
        let plane_z = c.z;
        let Some((iu0, iv0, iu1, iv1)) = self.rim_box(&cam_from_world, &c, r) else {
            return bits;
        };
        let origin = Point3::from(world_from_camera.translation.vector);
        let rot = world_from_camera.rotation;
        // Where the ray through (u, v) meets the disc's plane, relative to the disc's centre.
        let hit = |u: f64, v: f64| -> Option<f64> {
            let d = rot * self.ray(u, v);
            if d.z.abs() < 1e-12 {
                return None;
            }
            let s = (plane_z - origin.z) / d.z;
            if s <= 0.0 {
                return None;
            }
            let p = origin + d * s;
            Some(((p.x - c.x).powi(2) + (p.y - c.y).powi(2)).sqrt())
        };
        // Size of a pixel's footprint on the table, with a margin for tilt.
        let foot = depth / self.focal_px * 1.5;
        let n = self.supersample.max(1);
        let need = (n * n).div_ceil(2);
        for v in iv0..iv1 {
            for u in iu0..iu1 {
                let Some(dist) = hit(u as f64 + 0.5, v as f64 + 0.5) else {
                    continue;
                };
                let on = if dist < r - foot {
                    true
                } else if dist > r + foot {
                    false
                } else {
                    let mut count = 0;
                    for sv in 0..n {
                        for su in 0..n {
                            let fu = u as f64 + (su as f64 + 0.5) / n as f64;
                            let fv = v as f64 + (sv as f64 + 0.5) / n as f64;
                            if hit(fu, fv).is_some_and(|d| d < r) {
                                count += 1;
                            }
                        }
                    }
                    count >= need
                };
                if on {
                    let i = (v * w + u) as usize;
                    bits[i / 8] |= 1 << (i % 8);
                }
            }
        }
        bits
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn looking_down(x: f64, y: f64, height: f64) -> Isometry3<f64> {
        // Camera +z points down the world -z; camera x along world x, y along world -y.
        Isometry3::from_parts(
            Translation3::new(x, y, height),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        )
    }

    fn blob(cam: &Camera, bits: &[u8]) -> (f64, f64, f64) {
        let (mut n, mut su, mut sv) = (0.0, 0.0, 0.0);
        for v in 0..cam.height {
            for u in 0..cam.width {
                let i = (v * cam.width + u) as usize;
                if bits[i / 8] & (1 << (i % 8)) != 0 {
                    n += 1.0;
                    su += u as f64 + 0.5;
                    sv += v as f64 + 0.5;
                }
            }
        }
        (
            n,
            su / n - cam.width as f64 / 2.0,
            sv / n - cam.height as f64 / 2.0,
        )
    }

    #[test]
    fn rendered_area_is_within_one_percent_of_pi_r2_f_over_d_squared() {
        let cam = Camera::new(256, 256, 256.0);
        let disc = Disc {
            centre_in_world_m: [0.0, 0.0, 0.0],
            radius_m: 0.02,
        };
        // Discs of 17 px radius and more: below that, pixel quantisation alone exceeds 1%.
        for d in [0.1, 0.15, 0.2, 0.25, 0.3] {
            let bits = cam.render(
                &looking_down(0.003, -0.002, d),
                &disc,
                &RenderNoise::default(),
            );
            let (area, _, _) = blob(&cam, &bits);
            let want = std::f64::consts::PI * (0.02 * 256.0 / d).powi(2);
            assert!((area / want - 1.0).abs() < 0.01, "d {d}: {area} vs {want}");
        }
    }

    #[test]
    fn centroid_moves_by_sub_pixel_amounts() {
        let cam = Camera::new(128, 128, 128.0);
        let disc = Disc {
            centre_in_world_m: [0.0, 0.0, 0.0],
            radius_m: 0.03,
        };
        // At 0.2 m one pixel is 0.2/128 m; move the camera by a quarter pixel at a time.
        let px = 0.2 / 128.0;
        let mut last = None;
        for k in 0..8 {
            let bits = cam.render(
                &looking_down(k as f64 * px / 4.0, 0.0, 0.2),
                &disc,
                &RenderNoise::default(),
            );
            let (_, cu, cv) = blob(&cam, &bits);
            // The camera moves +x, so the disc moves -u in the image by k/4 px.
            assert!((cu + k as f64 / 4.0).abs() < 0.1, "k {k}: {cu}");
            assert!(cv.abs() < 0.1);
            if let Some(l) = last {
                assert!(cu < l);
            }
            last = Some(cu);
        }
    }

    #[test]
    fn noise_shifts_the_image() {
        let cam = Camera::new(128, 128, 128.0);
        let disc = Disc {
            centre_in_world_m: [0.0, 0.0, 0.0],
            radius_m: 0.03,
        };
        let noise = RenderNoise {
            du_px: 2.0,
            dv_px: -1.0,
            radius_scale: 1.1,
        };
        let (a0, ..) = blob(
            &cam,
            &cam.render(&looking_down(0.0, 0.0, 0.2), &disc, &RenderNoise::default()),
        );
        let (a, cu, cv) = blob(
            &cam,
            &cam.render(&looking_down(0.0, 0.0, 0.2), &disc, &noise),
        );
        assert!(
            (cu - 2.0).abs() < 0.1 && (cv + 1.0).abs() < 0.1,
            "{cu} {cv}"
        );
        assert!((a / a0 - 1.21).abs() < 0.02);
    }
}
