//! The viewer channels' messages, made from gannet messages: what a person looks at in
//! Foxglove. The recorder writes them beside the wire channels and `gannet view` serves them
//! live; both call these functions, so the file and the live view show the same thing.

use foxglove::schemas::{
    CircleAnnotation, Color, FrameTransform, FrameTransforms, ImageAnnotations, JointState,
    JointStates, Point2, Quaternion, RawImage, Timestamp, Vector3,
};
use gannet_schema::{CameraFrame, GoalResult, GroundTruth, JointState as Joints, Observation};

use crate::format::{BLOB, CAMERA_FRAME, ERRORS, IMAGE, JOINTS, TARGET_FRAME, TF, WORLD_FRAME};
use crate::wire::Wire;

/// One viewer message, for its channel.
#[derive(Debug, Clone)]
pub enum Viewed {
    Image(RawImage),
    Blob(ImageAnnotations),
    Joints(JointStates),
    Transforms(FrameTransforms),
    /// JSON ([`crate::format::ERRORS_SCHEMA`]).
    Errors(serde_json::Value),
}

impl Viewed {
    /// Its channel's topic.
    pub fn topic(&self) -> &'static str {
        match self {
            Viewed::Image(_) => IMAGE,
            Viewed::Blob(_) => BLOB,
            Viewed::Joints(_) => JOINTS,
            Viewed::Transforms(_) => TF,
            Viewed::Errors(_) => ERRORS,
        }
    }
}

/// Makes the viewer messages of a stream of wire messages: it remembers the camera's size
/// (for the blob) and knows the joints' names.
#[derive(Debug, Clone, Default)]
pub struct Viewer {
    image: Option<(u32, u32)>,
    joint_names: Vec<String>,
    settled_only: bool,
}

impl Viewer {
    pub fn new(joint_names: Vec<String>) -> Self {
        Self {
            image: None,
            joint_names,
            settled_only: false,
        }
    }

    /// Draws the blob of settled observations only (when only settled frames are kept, the
    /// others have no image to be drawn on).
    pub fn settled_only(self, yes: bool) -> Self {
        Self {
            settled_only: yes,
            ..self
        }
    }

    /// What `w`, received on `key`, shows. The blob is drawn from the observation key only
    /// (the settled key repeats its observations), once a frame has told the image's size.
    pub fn view(&mut self, key: &str, w: &Wire) -> Option<Viewed> {
        match w {
            Wire::Frame(f) => {
                self.image = Some((f.width, f.height));
                Some(Viewed::Image(image(f)))
            }
            Wire::Observation(o) => {
                let own = gannet_schema::topic_of(key).is_some_and(|t| t.name == "observation");
                let shown = own && (o.settled || !self.settled_only);
                let (w, h) = self.image.filter(|_| shown)?;
                Some(Viewed::Blob(blob(o, w, h)))
            }
            Wire::Joints(s) => Some(Viewed::Joints(joints(s, &self.joint_names))),
            Wire::Truth(t) => Some(Viewed::Transforms(transforms(t))),
            Wire::Result(r) => Some(Viewed::Errors(errors(r))),
            Wire::Other => None,
        }
    }
}

/// A simulated time, seconds, as a Foxglove timestamp (and in nanoseconds, the log time).
pub fn stamp(sim_time_s: f64) -> Timestamp {
    let ns = sim_ns(sim_time_s);
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// A simulated time as nanoseconds (0 for a negative or non-finite time).
pub fn sim_ns(sim_time_s: f64) -> u64 {
    if sim_time_s.is_finite() && sim_time_s > 0.0 {
        (sim_time_s * 1e9).round() as u64
    } else {
        0
    }
}

/// The camera's binary image as an 8-bit grey image: the object white on black.
pub fn image(f: &CameraFrame) -> RawImage {
    let n = f.width as usize * f.height as usize;
    // Eight pixels a byte, least significant bit first: each byte spreads into eight.
    let mut data = vec![0u8; n.div_ceil(8) * 8];
    for (out, &b) in data.chunks_exact_mut(8).zip(&f.bits) {
        for (k, px) in out.iter_mut().enumerate() {
            *px = 0u8.wrapping_sub((b >> k) & 1);
        }
    }
    data.truncate(n);
    RawImage {
        timestamp: Some(stamp(f.sim_time_s)),
        frame_id: CAMERA_FRAME.into(),
        width: f.width,
        height: f.height,
        encoding: "mono8".into(),
        step: f.width,
        data: data.into(),
    }
}

const GREEN: Color = Color {
    r: 0.1,
    g: 0.9,
    b: 0.2,
    a: 1.0,
};
const ORANGE: Color = Color {
    r: 1.0,
    g: 0.55,
    b: 0.0,
    a: 1.0,
};

fn circle(at: Timestamp, (u, v): (f64, f64), area_px: f64, colour: Color) -> CircleAnnotation {
    CircleAnnotation {
        timestamp: Some(at),
        position: Some(Point2 { x: u, y: v }),
        diameter: 2.0 * (area_px.max(0.0) / std::f64::consts::PI).sqrt(),
        thickness: 2.0,
        fill_color: None,
        outline_color: Some(colour),
        metadata: Vec::new(),
    }
}

/// What vision found, over an image of `width` × `height`: the blob as the circle of its
/// centroid and area (green), and a cut blob's whole disc from its edge (orange). Nothing
/// when the object is not in view.
pub fn blob(o: &Observation, width: u32, height: u32) -> ImageAnnotations {
    let at = stamp(o.sim_time_s);
    let (cu, cv) = (f64::from(width) / 2.0, f64::from(height) / 2.0);
    let mut circles = Vec::new();
    if o.visible {
        circles.push(circle(
            at,
            (cu + o.xi.x_px, cv + o.xi.y_px),
            o.xi.area_px,
            GREEN,
        ));
        if let Some(e) = o.edge {
            circles.push(circle(at, (cu + e.x_px, cv + e.y_px), e.area_px, ORANGE));
        }
    }
    ImageAnnotations {
        timestamp: Some(at),
        circles,
        points: Vec::new(),
        texts: Vec::new(),
        metadata: Vec::new(),
    }
}

/// The joints by name (`names` from the robot, else joint_1, joint_2, …).
pub fn joints(s: &Joints, names: &[String]) -> JointStates {
    JointStates {
        timestamp: Some(stamp(s.sim_time_s)),
        joints: s
            .position_rad
            .iter()
            .enumerate()
            .map(|(i, &q)| JointState {
                name: names
                    .get(i)
                    .cloned()
                    .unwrap_or_else(|| format!("joint_{}", i + 1)),
                position: Some(q),
                velocity: s.velocity_rad_s.get(i).copied(),
                acceleration: None,
                effort: None,
            })
            .collect(),
    }
}

/// The camera's and the target's poses in the world: the camera at the hand's optical centre
/// looking straight down (its z axis, the optical axis, along the world's −z), the target at
/// the disc's centre.
pub fn transforms(t: &GroundTruth) -> FrameTransforms {
    let at = stamp(t.sim_time_s);
    let v = |p: [f64; 3]| Vector3 {
        x: p[0],
        y: p[1],
        z: p[2],
    };
    FrameTransforms {
        transforms: vec![
            FrameTransform {
                timestamp: Some(at),
                parent_frame_id: WORLD_FRAME.into(),
                child_frame_id: CAMERA_FRAME.into(),
                translation: Some(v(t.hand_in_world_m)),
                // Half a turn about x: the camera's z points down.
                rotation: Some(Quaternion {
                    x: 1.0,
                    y: 0.0,
                    z: 0.0,
                    w: 0.0,
                }),
            },
            FrameTransform {
                timestamp: Some(at),
                parent_frame_id: WORLD_FRAME.into(),
                child_frame_id: TARGET_FRAME.into(),
                translation: Some(v(t.target.centre_in_world_m)),
                rotation: Some(Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                }),
            },
        ],
    }
}

/// A goal's errors as one plottable JSON object ([`crate::format::ERRORS_SCHEMA`]).
pub fn errors(r: &GoalResult) -> serde_json::Value {
    let mm: Vec<f64> = r.errors_m.iter().map(|e| e * 1e3).collect();
    serde_json::json!({
        "goal": r.index,
        "steps": r.steps,
        "final_mm": mm.last().copied(),
        "error_mm": mm,
        "end": format!("{:?}", r.end),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use gannet_schema::{EndReason, Header, Xi};

    fn frame() -> CameraFrame {
        // 4 × 2 pixels, pixels 1 and 6 lit.
        CameraFrame {
            header: Header::now(0),
            goal: 0,
            step: 0,
            frame: 0,
            settled: true,
            sim_time_s: 1.5,
            joints_rad: vec![0.0; 6],
            width: 4,
            height: 2,
            bits: vec![0b0100_0010],
            velocities_rad_s: vec![0.0; 6],
            accelerations_rad_s2: vec![0.0; 6],
            land_at_s: None,
            learn_every: 0,
        }
    }

    #[test]
    fn an_image_has_one_byte_a_pixel_the_object_white() {
        let i = image(&frame());
        assert_eq!((i.width, i.height, i.step), (4, 2, 4));
        assert_eq!(i.encoding, "mono8");
        assert_eq!(&i.data[..], &[0, 255, 0, 0, 0, 0, 255, 0]);
        assert_eq!(i.timestamp.unwrap().total_nanos(), 1_500_000_000);
    }

    #[test]
    fn the_blob_is_drawn_about_the_image_centre_at_its_area() {
        let o = Observation {
            header: Header::now(0),
            goal: 0,
            step: 0,
            frame: 0,
            settled: true,
            sim_time_s: 0.0,
            joints_rad: vec![],
            visible: true,
            touches_border: false,
            xi: Xi {
                x_px: 10.0,
                y_px: -5.0,
                area_px: std::f64::consts::PI * 49.0,
            },
            velocities_rad_s: vec![],
            accelerations_rad_s2: vec![],
            edge: None,
            land_at_s: None,
            learn_every: 0,
        };
        let a = blob(&o, 100, 80);
        assert_eq!(a.circles.len(), 1);
        let c = &a.circles[0];
        assert_eq!(c.position, Some(Point2 { x: 60.0, y: 35.0 }));
        assert!((c.diameter - 14.0).abs() < 1e-9);
        let unseen = Observation {
            visible: false,
            ..o
        };
        assert!(blob(&unseen, 100, 80).circles.is_empty());
    }

    #[test]
    fn errors_are_in_millimetres_with_the_last_apart() {
        let r = GoalResult {
            header: Header::now(0),
            index: 7,
            steps: 2,
            errors_m: vec![0.01, 0.0002],
            end: EndReason::Reached,
        };
        let v = errors(&r);
        assert_eq!(v["goal"], 7);
        assert!((v["final_mm"].as_f64().unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(v["error_mm"].as_array().unwrap().len(), 2);
        assert_eq!(v["end"], "Reached");
    }
}
