//! Blob finding on a binary image.

use gannet_schema::{CameraFrame, Header, Observation, Xi};

/// The largest blob of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    pub visible: bool,
    pub touches_border: bool,
    /// Centroid relative to the image centre (pixel centres at +0.5), and area, pixels.
    pub xi: Xi,
}

/// Finds the largest 8-connected blob of white pixels.
pub fn find_blob(frame: &CameraFrame) -> Blob {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let n = w * h;
    let mut seen = vec![false; n];
    let on = |i: usize| {
        frame
            .bits
            .get(i / 8)
            .is_some_and(|b| b & (1 << (i % 8)) != 0)
    };
    let mut best: Option<(u64, f64, f64, bool)> = None;
    let mut stack = Vec::new();
    for start in 0..n {
        // Skip whole empty bytes quickly.
        if start % 8 == 0 && frame.bits.get(start / 8) == Some(&0) && start + 8 <= n {
            continue;
        }
        if seen[start] || !on(start) {
            continue;
        }
        let (mut count, mut su, mut sv, mut border) = (0u64, 0.0, 0.0, false);
        seen[start] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (u, v) = (i % w, i / w);
            count += 1;
            su += u as f64;
            sv += v as f64;
            border |= u == 0 || v == 0 || u + 1 == w || v + 1 == h;
            for dv in -1i64..=1 {
                for du in -1i64..=1 {
                    let (nu, nv) = (u as i64 + du, v as i64 + dv);
                    if nu < 0 || nv < 0 || nu >= w as i64 || nv >= h as i64 {
                        continue;
                    }
                    let j = nv as usize * w + nu as usize;
                    if !seen[j] && on(j) {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        if best.is_none_or(|b| count > b.0) {
            best = Some((count, su, sv, border));
        }
    }
    match best {
        None => Blob {
            visible: false,
            touches_border: false,
            xi: Xi::default(),
        },
        Some((count, su, sv, border)) => {
            let c = count as f64;
            Blob {
                visible: true,
                touches_border: border,
                xi: Xi {
                    x_px: su / c + 0.5 - w as f64 / 2.0,
                    y_px: sv / c + 0.5 - h as f64 / 2.0,
                    area_px: c,
                },
            }
        }
    }
}

/// The observation of a frame.
pub fn observe(frame: &CameraFrame, header: Header) -> Observation {
    let b = find_blob(frame);
    Observation {
        header,
        goal: frame.goal,
        step: frame.step,
        frame: frame.frame,
        settled: frame.settled,
        sim_time_s: frame.sim_time_s,
        joints_rad: frame.joints_rad.clone(),
        visible: b.visible,
        touches_border: b.touches_border,
        xi: b.xi,
        velocities_rad_s: frame.velocities_rad_s.clone(),
        accelerations_rad_s2: frame.accelerations_rad_s2.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(w: u32, h: u32, white: &[(u32, u32)]) -> CameraFrame {
        let mut bits = vec![0u8; CameraFrame::packed_len(w, h)];
        for &(u, v) in white {
            let i = (v * w + u) as usize;
            bits[i / 8] |= 1 << (i % 8);
        }
        CameraFrame {
            header: Header::now(0),
            goal: 0,
            step: 0,
            frame: 0,
            settled: true,
            sim_time_s: 0.0,
            joints_rad: vec![],
            width: w,
            height: h,
            bits,
            velocities_rad_s: vec![],
            accelerations_rad_s2: vec![],
        }
    }

    #[test]
    fn largest_blob_wins_and_centroid_is_relative_to_the_centre() {
        // A 3x2 block at u 4..7, v 5..7 and a lone pixel far away.
        let mut px = vec![(1, 1)];
        for u in 4..7 {
            for v in 5..7 {
                px.push((u, v));
            }
        }
        let b = find_blob(&frame(16, 16, &px));
        assert!(b.visible && !b.touches_border);
        assert_eq!(b.xi.area_px, 6.0);
        // Centre of pixels 4..7 is 5.5 (+0.5 for the pixel centre) minus 8.
        assert!((b.xi.x_px - (5.0 + 0.5 - 8.0)).abs() < 1e-12);
        assert!((b.xi.y_px - (5.5 + 0.5 - 8.0)).abs() < 1e-12);
    }

    #[test]
    fn diagonal_pixels_connect() {
        let b = find_blob(&frame(8, 8, &[(2, 2), (3, 3), (4, 4), (6, 1)]));
        assert_eq!(b.xi.area_px, 3.0);
    }

    #[test]
    fn empty_and_border_cases() {
        assert!(!find_blob(&frame(8, 8, &[])).visible);
        let b = find_blob(&frame(8, 8, &[(0, 3), (1, 3)]));
        assert!(b.visible && b.touches_border);
    }
}
