//! Encoding and decoding: postcard, a header first, typed errors, golden bytes.

use serde::{de::DeserializeOwned, Serialize};
use thiserror::Error;

use crate::messages::*;
use crate::SCHEMA_VERSION;

/// Why a payload is not a valid message.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DecodeError {
    #[error("{ty}: payload ends early ({len} bytes)")]
    Truncated { ty: &'static str, len: usize },
    #[error("{ty}: {extra} trailing bytes after the message")]
    TrailingBytes { ty: &'static str, extra: usize },
    #[error("{ty}: schema version {found}, this build speaks {expected}")]
    UnknownVersion {
        ty: &'static str,
        found: u16,
        expected: u16,
    },
    #[error("{ty}: field `{field}` out of range: {detail}")]
    OutOfRange {
        ty: &'static str,
        field: &'static str,
        detail: String,
    },
    #[error("{ty}: malformed payload: {detail}")]
    Malformed { ty: &'static str, detail: String },
}

/// A message type of the loop.
pub trait Message: Serialize + DeserializeOwned {
    /// The type's name, as written in the Zenoh encoding.
    const TYPE: &'static str;
    fn header(&self) -> &Header;
    /// Checks the decoded values; the default accepts everything.
    fn validate(&self) -> Result<(), DecodeError> {
        Ok(())
    }
    /// The schema part of the Zenoh encoding of every put: `gannet.<Type>.v<version>`.
    fn encoding_schema() -> String {
        format!("gannet.{}.v{}", Self::TYPE, SCHEMA_VERSION)
    }
}

/// Encodes a message. Encoding a plain struct into a Vec cannot fail.
pub fn encode<M: Message>(msg: &M) -> Result<Vec<u8>, EncodeError> {
    postcard::to_stdvec(msg).map_err(|e| EncodeError {
        ty: M::TYPE,
        detail: e.to_string(),
    })
}

/// Why a message could not be encoded (it is not sent: an empty payload would be refused by
/// every receiver, and taken for a lost message).
#[derive(Debug, Error, Clone, PartialEq)]
#[error("encoding a {ty}: {detail}")]
pub struct EncodeError {
    pub ty: &'static str,
    pub detail: String,
}

fn map_err(ty: &'static str, len: usize, e: postcard::Error) -> DecodeError {
    match e {
        postcard::Error::DeserializeUnexpectedEnd => DecodeError::Truncated { ty, len },
        other => DecodeError::Malformed {
            ty,
            detail: other.to_string(),
        },
    }
}

/// Reads only the header of a payload of any message type (for monitors).
pub fn decode_header(bytes: &[u8]) -> Result<Header, DecodeError> {
    let (h, _) = postcard::take_from_bytes::<Header>(bytes)
        .map_err(|e| map_err("Header", bytes.len(), e))?;
    if h.version != SCHEMA_VERSION {
        return Err(DecodeError::UnknownVersion {
            ty: "Header",
            found: h.version,
            expected: SCHEMA_VERSION,
        });
    }
    Ok(h)
}

/// Decodes a message: header first (version checked before anything else is read), then the
/// whole message, which must use every byte, then [`Message::validate`].
pub fn decode<M: Message>(bytes: &[u8]) -> Result<M, DecodeError> {
    let (header, _) =
        postcard::take_from_bytes::<Header>(bytes).map_err(|e| map_err(M::TYPE, bytes.len(), e))?;
    if header.version != SCHEMA_VERSION {
        return Err(DecodeError::UnknownVersion {
            ty: M::TYPE,
            found: header.version,
            expected: SCHEMA_VERSION,
        });
    }
    let (msg, rest) =
        postcard::take_from_bytes::<M>(bytes).map_err(|e| map_err(M::TYPE, bytes.len(), e))?;
    if !rest.is_empty() {
        return Err(DecodeError::TrailingBytes {
            ty: M::TYPE,
            extra: rest.len(),
        });
    }
    msg.validate()?;
    Ok(msg)
}

fn out_of_range(ty: &'static str, field: &'static str, detail: String) -> DecodeError {
    DecodeError::OutOfRange { ty, field, detail }
}

fn finite(ty: &'static str, field: &'static str, v: &[f64]) -> Result<(), DecodeError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(out_of_range(ty, field, format!("value {i} is {}", v[i]))),
        None => Ok(()),
    }
}

macro_rules! message {
    ($t:ident, |$m:ident| $body:block) => {
        impl Message for $t {
            const TYPE: &'static str = stringify!($t);
            fn header(&self) -> &Header {
                &self.header
            }
            fn validate(&self) -> Result<(), DecodeError> {
                let $m = self;
                $body
            }
        }
    };
}

message!(Goal, |m| {
    finite("Goal", "desired", &m.desired.to_array())?;
    // A landing goal has no ξd; its duration must make sense instead.
    if let Some(l) = &m.landing {
        if !(l.duration_s > 0.0) || !l.duration_s.is_finite() {
            return Err(out_of_range(
                "Goal",
                "landing.duration_s",
                "must be > 0".into(),
            ));
        }
    } else if m.desired.area_px <= 0.0 {
        return Err(out_of_range(
            "Goal",
            "desired.area_px",
            "must be > 0".into(),
        ));
    }
    if let Some(s) = &m.scene {
        finite("Goal", "scene.start_joints_rad", &s.start_joints_rad)?;
        if !(s.target.radius_m > 0.0) {
            return Err(out_of_range(
                "Goal",
                "scene.target.radius_m",
                "must be > 0".into(),
            ));
        }
    }
    Ok(())
});
message!(JointState, |m| {
    finite("JointState", "position_rad", &m.position_rad)
});
message!(CameraFrame, |m| {
    let want = CameraFrame::packed_len(m.width, m.height);
    if m.bits.len() != want {
        return Err(out_of_range(
            "CameraFrame",
            "bits",
            format!(
                "{} bytes for {}x{} pixels, want {want}",
                m.bits.len(),
                m.width,
                m.height
            ),
        ));
    }
    finite("CameraFrame", "joints_rad", &m.joints_rad)?;
    finite("CameraFrame", "velocities_rad_s", &m.velocities_rad_s)?;
    finite("CameraFrame", "land_at_s", m.land_at_s.as_slice())?;
    finite(
        "CameraFrame",
        "accelerations_rad_s2",
        &m.accelerations_rad_s2,
    )
});
message!(GroundTruth, |m| {
    finite("GroundTruth", "hand_in_world_m", &m.hand_in_world_m)
});
message!(Observation, |m| {
    finite("Observation", "xi", &m.xi.to_array())?;
    finite("Observation", "joints_rad", &m.joints_rad)?;
    finite("Observation", "velocities_rad_s", &m.velocities_rad_s)?;
    finite("Observation", "land_at_s", m.land_at_s.as_slice())?;
    finite(
        "Observation",
        "accelerations_rad_s2",
        &m.accelerations_rad_s2,
    )
});
message!(JointCommand, |m| {
    finite("JointCommand", "values", &m.values)
});
message!(Weights, |m| {
    if m.trained_through_frame.is_some() && m.trained_through_goal.is_none() {
        return Err(out_of_range(
            "Weights",
            "trained_through_frame",
            "a frame of no goal (trained_through_goal is None)".into(),
        ));
    }
    let w = m.world;
    if w.changes == 0 && w.from_goal != 0 {
        return Err(out_of_range(
            "Weights",
            "world.from_goal",
            format!("{}, but no change was found", w.from_goal),
        ));
    }
    if w.from_goal > 0 && m.trained_through_goal.is_none_or(|g| w.from_goal > g) {
        return Err(out_of_range(
            "Weights",
            "world.from_goal",
            format!(
                "{}, after the goals trained through ({:?})",
                w.from_goal, m.trained_through_goal
            ),
        ));
    }
    if let Some(n) = &m.net {
        let sizes: Vec<usize> = n.layer_sizes.iter().map(|&s| s as usize).collect();
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(out_of_range(
                "Weights",
                "net.layer_sizes",
                format!("{sizes:?}"),
            ));
        }
        let want: usize = sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum();
        if n.params.len() != want {
            return Err(out_of_range(
                "Weights",
                "net.params",
                format!(
                    "{} values for layers {sizes:?}, want {want}",
                    n.params.len()
                ),
            ));
        }
        let (i, o) = (sizes[0], sizes[sizes.len() - 1]);
        if n.input_mean.len() != i || n.input_scale.len() != i {
            return Err(out_of_range(
                "Weights",
                "net.input_mean",
                format!("want {i} values"),
            ));
        }
        if n.output_mean.len() != o || n.output_scale.len() != o {
            return Err(out_of_range(
                "Weights",
                "net.output_mean",
                format!("want {o} values"),
            ));
        }
        if let Some(&d) = n.difference_inputs.iter().find(|&&d| d as usize >= i) {
            return Err(out_of_range(
                "Weights",
                "net.difference_inputs",
                format!("input {d} of {i}"),
            ));
        }
        finite("Weights", "net.params", &n.params)?;
        finite("Weights", "net.input_scale", &n.input_scale)?;
        finite("Weights", "net.output_scale", &n.output_scale)?;
    }
    finite("Weights", "step_limit_rad", &m.step_limit_rad)?;
    finite("Weights", "setpoint_limit", &m.setpoint_limit)
});
message!(GoalResult, |m| {
    finite("GoalResult", "errors_m", &m.errors_m)
});

#[cfg(test)]
mod tests {
    use super::*;

    /// The bytes of `m`, which every test message has.
    fn enc<M: Message>(m: &M) -> Vec<u8> {
        encode(m).unwrap()
    }

    fn header() -> Header {
        Header {
            version: SCHEMA_VERSION,
            seq: 300,
            stamp_ns: 5,
        }
    }

    fn command() -> JointCommand {
        JointCommand {
            header: header(),
            goal: 2,
            step: 1,
            kind: CommandKind::DeltaPosition,
            values: vec![0.5, -1.0],
        }
    }

    #[test]
    fn golden_bytes_of_a_command() {
        let bytes = enc(&command());
        let want: Vec<u8> = [
            vec![10, 0xac, 0x02, 5], // header: version 10, seq 300 (varint), stamp 5
            vec![2, 1, 0],           // goal, step, kind DeltaPosition
            vec![2],                 // two values
            0.5f64.to_le_bytes().to_vec(),
            (-1.0f64).to_le_bytes().to_vec(),
        ]
        .concat();
        assert_eq!(bytes, want);
    }

    #[test]
    fn golden_bytes_of_an_acceleration_command() {
        let mut c = command();
        c.kind = CommandKind::Acceleration;
        let bytes = enc(&c);
        assert_eq!(
            bytes[4..7],
            [2, 1, 1],
            "goal, step, kind Acceleration (variant 1)"
        );
        assert_eq!(decode::<JointCommand>(&bytes).unwrap(), c);
    }

    fn observation() -> Observation {
        Observation {
            header: header(),
            goal: 1,
            step: 0,
            frame: 3,
            settled: true,
            sim_time_s: 0.0,
            joints_rad: vec![],
            visible: true,
            touches_border: false,
            xi: Xi {
                x_px: 1.0,
                y_px: 0.0,
                area_px: 2.0,
            },
            velocities_rad_s: vec![0.25],
            accelerations_rad_s2: vec![],
            edge: Some(Xi {
                x_px: -1.0,
                y_px: 0.5,
                area_px: 4.0,
            }),
            land_at_s: Some(2.5),
            learn_every: 10,
        }
    }

    fn weights() -> Weights {
        Weights {
            header: header(),
            version: 7,
            trained_through_goal: Some(3),
            trained_through_frame: Some(20),
            samples: 10,
            net: Some(NetParams {
                layer_sizes: vec![2, 1],
                difference_inputs: vec![1],
                input_mean: vec![0.0; 2],
                input_scale: vec![1.0; 2],
                output_mean: vec![0.0],
                output_scale: vec![1.0],
                params: vec![0.1, 0.2, 0.3],
            }),
            step_limit_rad: vec![0.1],
            setpoint_limit: vec![10.0, 10.0, 0.01],
            cost: 0.5,
            observations: 7,
            missed_frames: 2,
            missed_goals: 0,
            epoch: 7,
            world: World {
                changes: 1,
                from_goal: 2,
                new_ground: 3,
            },
        }
    }

    #[test]
    fn weights_end_with_the_world() {
        let bytes = enc(&weights());
        assert_eq!(bytes[bytes.len() - 3..], [1, 2, 3]);
        assert_eq!(decode::<Weights>(&bytes).unwrap(), weights());
    }

    #[test]
    fn golden_bytes_of_an_observation() {
        let obs = observation();
        let want: Vec<u8> = [
            vec![10, 0xac, 0x02, 5, 1, 0, 3, 1],
            0.0f64.to_le_bytes().to_vec(),
            vec![0, 1, 0],
            1.0f64.to_le_bytes().to_vec(),
            0.0f64.to_le_bytes().to_vec(),
            2.0f64.to_le_bytes().to_vec(),
            vec![1], // one velocity
            0.25f64.to_le_bytes().to_vec(),
            vec![0], // no accelerations
            vec![1], // an edge circle
            (-1.0f64).to_le_bytes().to_vec(),
            0.5f64.to_le_bytes().to_vec(),
            4.0f64.to_le_bytes().to_vec(),
            vec![1], // a landing time
            2.5f64.to_le_bytes().to_vec(),
            vec![10], // learned within every 10 frames
        ]
        .concat();
        assert_eq!(enc(&obs), want);
        assert_eq!(decode::<Observation>(&want).unwrap(), obs);
    }

    #[test]
    fn any_header_reads_alone() {
        let h = decode_header(&enc(&command())).unwrap();
        assert_eq!(h, header());
        assert!(decode_header(&[1]).is_err());
    }

    #[test]
    fn round_trips() {
        let c = command();
        assert_eq!(decode::<JointCommand>(&enc(&c)).unwrap(), c);
        let w = weights();
        assert_eq!(decode::<Weights>(&enc(&w)).unwrap(), w);
        let f = CameraFrame {
            header: header(),
            goal: 0,
            step: 0,
            frame: 0,
            settled: false,
            sim_time_s: 1.5,
            joints_rad: vec![0.1; 6],
            width: 3,
            height: 3,
            bits: vec![0b0000_0001, 1],
            velocities_rad_s: vec![0.0; 6],
            accelerations_rad_s2: vec![-2.0; 6],
            land_at_s: Some(4.0),
            learn_every: 10,
        };
        let back = decode::<CameraFrame>(&enc(&f)).unwrap();
        assert!(back.pixel(0, 0) && back.pixel(2, 2) && !back.pixel(1, 0));
    }

    #[test]
    fn truncated_and_trailing_bytes_are_rejected() {
        let bytes = enc(&command());
        for cut in 0..bytes.len() {
            assert!(
                matches!(
                    decode::<JointCommand>(&bytes[..cut]),
                    Err(DecodeError::Truncated { .. })
                ),
                "cut at {cut}"
            );
        }
        let mut long = bytes.clone();
        long.push(0);
        assert_eq!(
            decode::<JointCommand>(&long),
            Err(DecodeError::TrailingBytes {
                ty: "JointCommand",
                extra: 1
            })
        );
    }

    #[test]
    fn unknown_version_is_rejected_before_the_body() {
        let mut bytes = enc(&command());
        bytes[0] = 11;
        bytes.truncate(4); // the header alone: the body is not even there
        assert!(matches!(
            decode::<JointCommand>(&bytes),
            Err(DecodeError::UnknownVersion { found: 11, .. })
        ));
    }

    #[test]
    fn out_of_range_values_are_rejected() {
        let mut c = command();
        c.values[1] = f64::NAN;
        assert!(matches!(
            decode::<JointCommand>(&enc(&c)),
            Err(DecodeError::OutOfRange {
                field: "values",
                ..
            })
        ));
        let f = CameraFrame {
            header: header(),
            goal: 0,
            step: 0,
            frame: 0,
            settled: false,
            sim_time_s: 0.0,
            joints_rad: vec![],
            width: 16,
            height: 16,
            bits: vec![0; 3],
            velocities_rad_s: vec![],
            accelerations_rad_s2: vec![],
            land_at_s: None,
            learn_every: 0,
        };
        assert!(matches!(
            decode::<CameraFrame>(&enc(&f)),
            Err(DecodeError::OutOfRange { field: "bits", .. })
        ));
        let f = CameraFrame {
            bits: vec![0; CameraFrame::packed_len(16, 16)],
            land_at_s: Some(f64::INFINITY),
            learn_every: 0,
            ..f
        };
        assert!(matches!(
            decode::<CameraFrame>(&enc(&f)),
            Err(DecodeError::OutOfRange {
                field: "land_at_s",
                ..
            })
        ));
    }

    #[test]
    fn a_landing_time_must_be_finite_and_a_frame_trained_through_belongs_to_a_goal() {
        let obs = Observation {
            land_at_s: Some(f64::NAN),
            learn_every: 0,
            ..observation()
        };
        assert!(matches!(
            decode::<Observation>(&enc(&obs)),
            Err(DecodeError::OutOfRange {
                field: "land_at_s",
                ..
            })
        ));
        let w = Weights {
            trained_through_goal: None,
            ..weights()
        };
        assert!(matches!(
            decode::<Weights>(&enc(&w)),
            Err(DecodeError::OutOfRange {
                field: "trained_through_frame",
                ..
            })
        ));
        let w = Weights {
            trained_through_goal: Some(3),
            ..w
        };
        assert_eq!(decode::<Weights>(&enc(&w)).unwrap(), w);
    }

    #[test]
    fn a_world_is_refused_that_began_after_the_goals_trained_on_or_without_a_change() {
        for (changes, from_goal) in [(1, 4), (0, 2)] {
            let w = Weights {
                world: World {
                    changes,
                    from_goal,
                    new_ground: 0,
                },
                ..weights()
            };
            assert!(
                matches!(
                    decode::<Weights>(&enc(&w)),
                    Err(DecodeError::OutOfRange {
                        field: "world.from_goal",
                        ..
                    })
                ),
                "{changes} changes, the world from goal {from_goal}"
            );
        }
        // The world may begin at the last goal trained through.
        let w = Weights {
            world: World {
                changes: 1,
                from_goal: 3,
                new_ground: 0,
            },
            ..weights()
        };
        assert_eq!(decode::<Weights>(&enc(&w)).unwrap(), w);
    }

    #[test]
    fn garbage_never_panics() {
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        for len in 0..200 {
            let bytes: Vec<u8> = (0..len)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    x as u8
                })
                .collect();
            let _ = decode::<Weights>(&bytes);
            let _ = decode::<Goal>(&bytes);
            let _ = decode::<CameraFrame>(&bytes);
        }
    }

    #[test]
    fn goal_verdict() {
        let goal = Goal {
            header: header(),
            index: 0,
            desired: Xi {
                x_px: 0.0,
                y_px: 0.0,
                area_px: 1000.0,
            },
            tolerance: Tolerance {
                centroid_px: 0.5,
                area_frac: 0.01,
            },
            max_steps: 3,
            scene: None,
            landing: None,
        };
        let mut obs = Observation {
            header: header(),
            goal: 0,
            step: 1,
            frame: 0,
            settled: true,
            sim_time_s: 0.0,
            joints_rad: vec![],
            visible: true,
            touches_border: false,
            xi: Xi {
                x_px: 0.4,
                y_px: -0.4,
                area_px: 1009.0,
            },
            velocities_rad_s: vec![],
            accelerations_rad_s2: vec![],
            edge: None,
            land_at_s: None,
            learn_every: 0,
        };
        assert_eq!(goal.verdict(&obs), Some(EndReason::Reached));
        obs.xi.area_px = 1020.0;
        assert_eq!(goal.verdict(&obs), None);
        obs.step = 3;
        assert_eq!(goal.verdict(&obs), Some(EndReason::MaxSteps));
        obs.visible = false;
        assert_eq!(goal.verdict(&obs), Some(EndReason::Lost));
        // A landing goal ends when its time is up, not on ξd; it round-trips.
        let mut land = goal.clone();
        land.landing = Some(Landing {
            duration_s: 2.0,
            learn_every: 10,
        });
        land.max_steps = 50;
        obs.visible = true;
        obs.xi = land.desired;
        obs.step = 49;
        assert_eq!(land.verdict(&obs), None);
        obs.visible = false;
        assert_eq!(land.verdict(&obs), None, "flown blind to the end");
        obs.step = 50;
        assert_eq!(land.verdict(&obs), Some(EndReason::Time));
        assert_eq!(decode::<Goal>(&enc(&land)).unwrap(), land);
        land.desired.area_px = 0.0;
        assert_eq!(decode::<Goal>(&enc(&land)).unwrap(), land, "no ξd needed");
        land.landing = Some(Landing {
            duration_s: -1.0,
            learn_every: 0,
        });
        assert!(matches!(
            decode::<Goal>(&enc(&land)),
            Err(DecodeError::OutOfRange {
                field: "landing.duration_s",
                ..
            })
        ));
    }
}
