//! A payload received on a key, decoded as far as a recorder or a viewer needs it: which
//! gannet type it is, its simulated time, and the message itself where a viewer draws it.

use gannet_schema::{
    decode, CameraFrame, Goal, GoalResult, GroundTruth, JointCommand, JointState, Message,
    Observation, Weights,
};

use crate::format::parse_wire_schema;

/// The gannet type of a payload: the one its encoding's schema names, else the one its key's
/// topic carries.
pub fn type_of(key: &str, schema: Option<&str>) -> Option<String> {
    match schema.and_then(parse_wire_schema) {
        Some((t, _)) => Some(t.to_string()),
        None => gannet_schema::topic_of(key).map(|t| t.ty.to_string()),
    }
}

/// A decoded payload.
#[derive(Debug, Clone)]
pub enum Wire {
    Frame(Box<CameraFrame>),
    Observation(Box<Observation>),
    Joints(Box<JointState>),
    Truth(Box<GroundTruth>),
    Result(Box<GoalResult>),
    /// A valid message that carries no simulated time and is not drawn.
    Other,
}

/// Why a payload is not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    UnknownType,
    Undecodable,
}

impl Refusal {
    pub fn reason(self) -> &'static str {
        match self {
            Refusal::UnknownType => "not a gannet message type",
            Refusal::Undecodable => "does not decode as its type",
        }
    }
}

fn valid<M: Message>(bytes: &[u8]) -> Result<Wire, Refusal> {
    decode::<M>(bytes)
        .map(|_| Wire::Other)
        .map_err(|_| Refusal::Undecodable)
}

/// Decodes a payload of gannet type `ty`.
pub fn decode_wire(ty: &str, bytes: &[u8]) -> Result<Wire, Refusal> {
    let bad = |_| Refusal::Undecodable;
    match ty {
        "CameraFrame" => decode::<CameraFrame>(bytes)
            .map(|f| Wire::Frame(Box::new(f)))
            .map_err(bad),
        "Observation" => decode::<Observation>(bytes)
            .map(|o| Wire::Observation(Box::new(o)))
            .map_err(bad),
        "JointState" => decode::<JointState>(bytes)
            .map(|s| Wire::Joints(Box::new(s)))
            .map_err(bad),
        "GroundTruth" => decode::<GroundTruth>(bytes)
            .map(|t| Wire::Truth(Box::new(t)))
            .map_err(bad),
        "GoalResult" => decode::<GoalResult>(bytes)
            .map(|r| Wire::Result(Box::new(r)))
            .map_err(bad),
        "Goal" => valid::<Goal>(bytes),
        "JointCommand" => valid::<JointCommand>(bytes),
        "Weights" => valid::<Weights>(bytes),
        _ => Err(Refusal::UnknownType),
    }
}

impl Wire {
    /// The message's own simulated time, seconds, where it carries one.
    pub fn sim_time_s(&self) -> Option<f64> {
        match self {
            Wire::Frame(f) => Some(f.sim_time_s),
            Wire::Observation(o) => Some(o.sim_time_s),
            Wire::Joints(s) => Some(s.sim_time_s),
            Wire::Truth(t) => Some(t.sim_time_s),
            Wire::Result(_) | Wire::Other => None,
        }
    }
}
