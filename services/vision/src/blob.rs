//! Blob finding on a binary image.

use gannet_schema::{CameraFrame, Header, Observation, Xi};

/// The largest blob of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    pub visible: bool,
    pub touches_border: bool,
    /// Centroid relative to the image centre (pixel centres at +0.5), and area, pixels.
    pub xi: Xi,
    /// When the blob touches the border: the whole disc it is part of, from a circle through
    /// its visible edge (centre, and area πR²); `None` otherwise or when too little edge shows.
    pub edge: Option<Xi>,
}

/// Finds the largest 8-connected blob of white pixels.
pub fn find_blob(frame: &CameraFrame) -> Blob {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let n = w * h;
    // 0: not yet seen; otherwise the number of the blob the pixel belongs to.
    let mut label = vec![0u32; n];
    let on = |i: usize| {
        frame
            .bits
            .get(i / 8)
            .is_some_and(|b| b & (1 << (i % 8)) != 0)
    };
    let mut best: Option<(u64, f64, f64, bool, u32)> = None;
    let mut stack = Vec::new();
    let mut blobs = 0u32;
    for start in 0..n {
        // Skip whole empty bytes quickly.
        if start % 8 == 0 && frame.bits.get(start / 8) == Some(&0) && start + 8 <= n {
            continue;
        }
        if label[start] != 0 || !on(start) {
            continue;
        }
        blobs += 1;
        let (mut count, mut su, mut sv, mut border) = (0u64, 0.0, 0.0, false);
        label[start] = blobs;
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
                    if label[j] == 0 && on(j) {
                        label[j] = blobs;
                        stack.push(j);
                    }
                }
            }
        }
        if best.is_none_or(|b| count > b.0) {
            best = Some((count, su, sv, border, blobs));
        }
    }
    match best {
        None => Blob {
            visible: false,
            touches_border: false,
            xi: Xi::default(),
            edge: None,
        },
        Some((count, su, sv, border, id)) => {
            let c = count as f64;
            Blob {
                edge: border.then(|| edge_circle(&label, id, w, h, &on)).flatten(),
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

/// The disc a border-cut blob is part of, from the circle through its visible edge.
///
/// The edge points are the midpoints between the blob's pixels and their black 4-neighbours
/// inside the image (the image's own border is not an edge of the object). A circle is
/// fitted to them by least squares on x² + y² + Dx + Ey + F (Kåsa's algebraic fit). The
/// fit is refused when fewer than `MIN_EDGE` points show, when they stray from the circle by
/// more than a pixel (RMS: the blob is not one disc seen in part), or when they cover less
/// than half of the circle (`MIN_SECTORS` of 36 sectors). A shorter arc still gives a
/// circle, but its radius, hence the area, is poorly determined, and those last views of an
/// approach spoiled the time to contact the blind finish starts from: with a half circle
/// required, the mean distance at τd over goals 101–200 of seeds 1–6 fell from 26.9 mm (any
/// arc) to 8.1 mm.
fn edge_circle(
    label: &[u32],
    id: u32,
    w: usize,
    h: usize,
    on: &dyn Fn(usize) -> bool,
) -> Option<Xi> {
    const MIN_EDGE: usize = 12;
    const MIN_SECTORS: usize = 18;
    let mut pts: Vec<(f64, f64)> = Vec::new();
    for (i, _) in label.iter().enumerate().filter(|(_, &l)| l == id) {
        let (u, v) = ((i % w) as i64, (i / w) as i64);
        for (du, dv) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (nu, nv) = (u + du, v + dv);
            if nu < 0 || nv < 0 || nu >= w as i64 || nv >= h as i64 {
                continue;
            }
            if !on(nv as usize * w + nu as usize) {
                pts.push((
                    u as f64 + 0.5 + du as f64 / 2.0,
                    v as f64 + 0.5 + dv as f64 / 2.0,
                ));
            }
        }
    }
    if pts.len() < MIN_EDGE {
        return None;
    }
    let k = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / k, b + y / k));
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for &(x, y) in &pts {
        let (x, y) = (x - mx, y - my);
        let row = nalgebra::Vector3::new(x, y, 1.0);
        ata += row * row.transpose();
        atb -= row * (x * x + y * y);
    }
    let s = ata.lu().solve(&atb)?;
    let (cx, cy) = (-s[0] / 2.0, -s[1] / 2.0);
    let r2 = cx * cx + cy * cy - s[2];
    if !(r2 > 0.0) {
        return None;
    }
    let r = r2.sqrt();
    let rms = (pts
        .iter()
        .map(|&(x, y)| ((x - mx - cx).hypot(y - my - cy) - r).powi(2))
        .sum::<f64>()
        / k)
        .sqrt();
    // How much of the circle the edge covers, in 10° sectors around the fitted centre.
    let mut sectors = [false; 36];
    for &(x, y) in &pts {
        let a = (y - my - cy).atan2(x - mx - cx) + std::f64::consts::PI;
        sectors[((a / std::f64::consts::TAU * 36.0) as usize).min(35)] = true;
    }
    let covered = sectors.iter().filter(|&&s| s).count();
    if rms > 1.0 || covered < MIN_SECTORS {
        return None;
    }
    Some(Xi {
        x_px: cx + mx - w as f64 / 2.0,
        y_px: cy + my - h as f64 / 2.0,
        area_px: std::f64::consts::PI * r2,
    })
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
        edge: b.edge,
        land_at_s: frame.land_at_s,
        learn_every: frame.learn_every,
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
            land_at_s: None,
            learn_every: 0,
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

    fn disc(w: u32, cx: f64, cy: f64, r: f64) -> CameraFrame {
        let mut px = Vec::new();
        for v in 0..w {
            for u in 0..w {
                let (x, y) = (f64::from(u) + 0.5, f64::from(v) + 0.5);
                if (x - cx).hypot(y - cy) <= r {
                    px.push((u, v));
                }
            }
        }
        frame(w, w, &px)
    }

    #[test]
    fn a_disc_cut_by_the_border_is_recovered_from_its_edge() {
        // Centre (40, 90) in a 128-pixel image, radius 50: cut on the left and at the bottom,
        // about 205° of its edge in view.
        let b = find_blob(&disc(128, 40.0, 90.0, 50.0));
        assert!(b.visible && b.touches_border);
        let e = b.edge.expect("an edge circle");
        assert!((e.x_px - (40.0 - 64.0)).abs() < 0.3, "{e:?}");
        assert!((e.y_px - (90.0 - 64.0)).abs() < 0.3, "{e:?}");
        let area = std::f64::consts::PI * 50.0 * 50.0;
        assert!((e.area_px / area - 1.0).abs() < 0.01, "{e:?}");
        // The cut blob's own centroid and area are far off.
        assert!(
            b.xi.area_px < 0.9 * area && (b.xi.y_px - 26.0).abs() > 3.0,
            "{:?}",
            b.xi
        );
        // With the centre out of the image only ~140° of edge shows: too little for a circle.
        assert_eq!(find_blob(&disc(128, 20.0, 150.0, 60.0)).edge, None);
    }

    #[test]
    fn no_edge_circle_without_a_cut_or_without_a_curved_edge() {
        // Whole in view: the centroid is exact, no edge circle is made.
        assert_eq!(find_blob(&disc(64, 32.0, 32.0, 10.0)).edge, None);
        // The image all covered: no edge shows.
        let b = find_blob(&disc(32, 16.0, 16.0, 100.0));
        assert!(b.touches_border && b.edge.is_none());
        // A straight cut (the lower half of the image) is not part of a disc.
        let half: Vec<(u32, u32)> = (0..32)
            .flat_map(|v| (0..64).map(move |u| (u, v + 32)))
            .collect();
        let b = find_blob(&frame(64, 64, &half));
        assert!(b.touches_border && b.edge.is_none(), "{:?}", b.edge);
    }
}
