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

/// A run of white pixels in one row: columns `a..=b` of row `v`.
#[derive(Debug, Clone, Copy)]
struct Run {
    v: u32,
    a: u32,
    b: u32,
}

/// The buffers of a blob search, kept between frames (one set per thread).
#[derive(Debug, Default)]
struct Scratch {
    runs: Vec<Run>,
    /// Union-find over the runs: a blob's root is its first run in scan order.
    parent: Vec<u32>,
    /// Per root: pixels, sums of the columns and rows, and whether it touches the border.
    count: Vec<u64>,
    sum_u: Vec<u64>,
    sum_v: Vec<u64>,
    border: Vec<bool>,
    edge: Vec<(f64, f64)>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// Finds the largest 8-connected blob of white pixels (the first in scan order among equals).
///
/// The image is read 64 pixels at a time into runs of white pixels per row; runs that touch
/// (8-connected) between neighbouring rows are joined by union-find, and a blob's pixel count
/// and centroid come from its runs. A frame holding fewer bits than its size says reads as
/// black beyond them.
pub fn find_blob(frame: &CameraFrame) -> Blob {
    SCRATCH.with_borrow_mut(|s| find_blob_with(frame, s))
}

fn find_blob_with(frame: &CameraFrame, s: &mut Scratch) -> Blob {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let bits = &frame.bits;
    s.runs.clear();
    s.parent.clear();
    let mut prev = 0..0;
    for v in 0..h {
        let first = s.runs.len();
        row_runs(bits, v * w, w, |a, b| {
            s.runs.push(Run {
                v: v as u32,
                a: a as u32,
                b: b as u32,
            });
        });
        let here = first..s.runs.len();
        s.parent.extend(here.clone().map(|r| r as u32));
        // Join each run to the runs of the row above it touches (columns a − 1 ..= b + 1).
        let mut p = prev.start;
        for r in here.clone() {
            let run = s.runs[r];
            while p < prev.end && s.runs[p].b + 1 < run.a {
                p += 1;
            }
            let mut q = p;
            while q < prev.end && s.runs[q].a <= run.b + 1 {
                union(&mut s.parent, q, r);
                q += 1;
            }
        }
        prev = here;
    }
    let n = s.runs.len();
    for v in [&mut s.count, &mut s.sum_u, &mut s.sum_v] {
        v.clear();
        v.resize(n, 0);
    }
    s.border.clear();
    s.border.resize(n, false);
    for r in 0..n {
        let root = find(&mut s.parent, r);
        let Run { v, a, b } = s.runs[r];
        let (v, a, b) = (u64::from(v), u64::from(a), u64::from(b));
        let len = b - a + 1;
        s.count[root] += len;
        s.sum_u[root] += (a + b) * len / 2;
        s.sum_v[root] += v * len;
        s.border[root] |= a == 0 || b + 1 == w as u64 || v == 0 || v + 1 == h as u64;
    }
    // Roots in scan order: the first of equal blobs wins.
    let mut best: Option<usize> = None;
    for r in 0..n {
        if s.parent[r] as usize == r && best.is_none_or(|b| s.count[r] > s.count[b]) {
            best = Some(r);
        }
    }
    let Some(id) = best else {
        return Blob {
            visible: false,
            touches_border: false,
            xi: Xi::default(),
            edge: None,
        };
    };
    let c = s.count[id] as f64;
    let border = s.border[id];
    let edge = border
        .then(|| {
            edge_points(bits, w, h, s, id);
            edge_circle(&s.edge, w, h)
        })
        .flatten();
    Blob {
        edge,
        visible: true,
        touches_border: border,
        xi: Xi {
            x_px: s.sum_u[id] as f64 / c + 0.5 - w as f64 / 2.0,
            y_px: s.sum_v[id] as f64 / c + 0.5 - h as f64 / 2.0,
            area_px: c,
        },
    }
}

fn find(parent: &mut [u32], mut r: usize) -> usize {
    while parent[r] as usize != r {
        let up = parent[parent[r] as usize];
        parent[r] = up;
        r = up as usize;
    }
    r
}

/// Joins the blobs of runs `a` and `b`; the root is the earlier run.
fn union(parent: &mut [u32], a: usize, b: usize) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    let (lo, hi) = (ra.min(rb), ra.max(rb));
    parent[hi] = lo as u32;
}

/// The 64 pixels from pixel `pos` on, bit k being pixel pos + k; black beyond the bits.
fn word_at(bits: &[u8], pos: usize) -> u64 {
    let (byte, shift) = (pos / 8, pos % 8);
    let mut buf = [0u8; 16];
    if byte < bits.len() {
        let avail = (bits.len() - byte).min(9);
        buf[..avail].copy_from_slice(&bits[byte..byte + avail]);
    }
    let lo = u64::from_le_bytes([
        buf[0], buf[1], buf[2], buf[3], buf[4], buf[5], buf[6], buf[7],
    ]);
    if shift == 0 {
        lo
    } else {
        (lo >> shift) | (u64::from(buf[8]) << (64 - shift))
    }
}

/// The low `n` bits set (n ≤ 64).
fn low(n: usize) -> u64 {
    if n >= 64 {
        u64::MAX
    } else {
        (1u64 << n) - 1
    }
}

/// Calls `emit(a, b)` for each run of white pixels `a..=b` of the row of `w` pixels that
/// starts at pixel `start`, left to right.
fn row_runs(bits: &[u8], start: usize, w: usize, mut emit: impl FnMut(usize, usize)) {
    let mut open: Option<usize> = None;
    let mut u = 0;
    while u < w {
        let n = (w - u).min(64);
        let x = word_at(bits, start + u) & low(n);
        let mut k = 0;
        while k < n {
            let rest = x >> k;
            match open {
                None => {
                    let zeros = rest.trailing_zeros() as usize;
                    if zeros >= n - k {
                        break;
                    }
                    k += zeros;
                    open = Some(u + k);
                }
                Some(a) => {
                    let ones = (!rest).trailing_zeros() as usize;
                    if ones >= n - k {
                        break;
                    }
                    k += ones;
                    emit(a, u + k - 1);
                    open = None;
                }
            }
        }
        u += n;
    }
    if let Some(a) = open {
        emit(a, w - 1);
    }
}

/// The edge points of blob `id` into `s.edge`: the midpoints between its pixels and their
/// black 4-neighbours inside the image (the image's own border is not an edge of the object),
/// pixel by pixel in scan order, each pixel's right, left, lower and upper neighbour in turn.
fn edge_points(bits: &[u8], w: usize, h: usize, s: &mut Scratch, id: usize) {
    s.edge.clear();
    for r in 0..s.runs.len() {
        if find(&mut s.parent, r) != id {
            continue;
        }
        let Run { v, a, b } = s.runs[r];
        let (v, a, b) = (v as usize, a as usize, b as usize);
        let mut u0 = a;
        while u0 <= b {
            let n = (b - u0 + 1).min(64);
            let m = low(n);
            let below = if v + 1 < h {
                !word_at(bits, (v + 1) * w + u0) & m
            } else {
                0
            };
            let above = if v > 0 {
                !word_at(bits, (v - 1) * w + u0) & m
            } else {
                0
            };
            let mut ends = 0;
            if a > 0 && a == u0 {
                ends |= 1;
            }
            if b + 1 < w && b - u0 < 64 {
                ends |= 1 << (b - u0);
            }
            let mut any = below | above | ends;
            while any != 0 {
                let k = any.trailing_zeros() as usize;
                any &= any - 1;
                let u = u0 + k;
                let mut push = |du: i64, dv: i64| {
                    s.edge.push((
                        u as f64 + 0.5 + du as f64 / 2.0,
                        v as f64 + 0.5 + dv as f64 / 2.0,
                    ));
                };
                if u == b && b + 1 < w {
                    push(1, 0);
                }
                if u == a && a > 0 {
                    push(-1, 0);
                }
                if below >> k & 1 == 1 {
                    push(0, 1);
                }
                if above >> k & 1 == 1 {
                    push(0, -1);
                }
            }
            u0 += n;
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
fn edge_circle(pts: &[(f64, f64)], w: usize, h: usize) -> Option<Xi> {
    const MIN_EDGE: usize = 12;
    const MIN_SECTORS: usize = 18;
    if pts.len() < MIN_EDGE {
        return None;
    }
    let k = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / k, b + y / k));
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for &(x, y) in pts {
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
    for &(x, y) in pts {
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
mod reference {
    use gannet_schema::{CameraFrame, Xi};

    use super::Blob;

    /// The flood fill gannet used before the run-based search: the reference it must equal.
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

    /// The old scan's edge points (pixel by pixel over the labels), fitted by the same circle
    /// fit as the run-based search: what the two must agree on is the points and their order.
    fn edge_circle(
        label: &[u32],
        id: u32,
        w: usize,
        h: usize,
        on: &dyn Fn(usize) -> bool,
    ) -> Option<Xi> {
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
        super::edge_circle(&pts, w, h)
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

    /// Seeded frames of every kind: discs inside and cut by the border, speckle, widths
    /// that are not whole bytes or words, and frames shorter than their size.
    #[test]
    fn the_run_search_equals_the_flood_fill_bit_for_bit() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut unit = move || (next() >> 11) as f64 / (1u64 << 53) as f64;
        let mut frames = Vec::new();
        for (w, h) in [(256, 256), (100, 77), (64, 64), (13, 9), (130, 3)] {
            for _ in 0..40 {
                let (cx, cy) = (unit() * 1.4 - 0.2, unit() * 1.4 - 0.2);
                let r = unit() * 0.6 * f64::from(w.min(h));
                let speckle = unit() < 0.3;
                let mut px = Vec::new();
                for v in 0..h {
                    for u in 0..w {
                        let (x, y) = (f64::from(u) + 0.5, f64::from(v) + 0.5);
                        let inside = (x - cx * f64::from(w)).hypot(y - cy * f64::from(h)) <= r;
                        if inside != (speckle && unit() < 0.05) {
                            px.push((u, v));
                        }
                    }
                }
                frames.push(frame(w, h, &px));
            }
        }
        let mut short = disc(64, 20.0, 30.0, 25.0);
        short.bits.truncate(300);
        frames.push(short);
        for (k, f) in frames.iter().enumerate() {
            assert_eq!(find_blob(f), reference::find_blob(f), "frame {k}");
        }
        assert!(frames.iter().any(|f| find_blob(f).edge.is_some()));
    }
}
