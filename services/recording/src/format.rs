//! What a gannet recording is. A reader needs nothing else to find and decode its channels.
//!
//! - The MCAP header's profile is [`PROFILE`].
//! - **Wire channels**: one per key received, the topic being the Zenoh key itself
//!   (`gannet/<robot>/<publisher>/<topic>`), the message encoding [`WIRE_ENCODING`] and a
//!   schema named as the bus's encoding names it, `gannet.<Type>.v<schema version>`
//!   ([`wire_schema_name`]), whose data says which Rust type of `gannet-schema` it is. Each
//!   message is the payload exactly as it was put, so a replay puts the same bytes.
//! - **Viewer channels** in Foxglove's protobuf schemas, made from the wire messages
//!   ([`crate::view`]): [`IMAGE`], [`BLOB`], [`JOINTS`], [`TF`], and [`ERRORS`] (JSON).
//! - Log time is simulated time, in nanoseconds: the `sim_time_s` of a frame, observation,
//!   joint state or ground truth, and for the messages that carry none (goals, commands,
//!   weights, results) the newest simulated time received before them. Publish time is the
//!   wall clock when the recorder received the message.
//! - A metadata record named [`METADATA`] holds the recorder's version, the schema version,
//!   the key expression recorded and, when the run is known, its run file
//!   ([`META_RUN_FILE`]).

use gannet_schema::SCHEMA_VERSION;

/// The MCAP profile of a gannet recording.
pub const PROFILE: &str = "gannet";
/// The message encoding of the wire channels: postcard, as on the bus.
pub const WIRE_ENCODING: &str = "postcard";
/// The schema encoding of the wire channels' schemas.
pub const WIRE_SCHEMA_ENCODING: &str = "gannet";

/// The name of the metadata record.
pub const METADATA: &str = "gannet";
/// Metadata keys.
pub const META_VERSION: &str = "gannet_version";
pub const META_SCHEMA_VERSION: &str = "schema_version";
pub const META_KEYEXPR: &str = "keyexpr";
/// The run file (TOML) of the run recorded, when the recorder knew it.
pub const META_RUN_FILE: &str = "run_file";
/// "all" or "settled": which camera frames were kept.
pub const META_FRAMES: &str = "frames";

/// Viewer channels.
pub const IMAGE: &str = "/camera/image";
pub const BLOB: &str = "/camera/blob";
pub const JOINTS: &str = "/joints";
pub const TF: &str = "/tf";
pub const ERRORS: &str = "/goal/errors";

/// Frame ids of the transforms.
pub const WORLD_FRAME: &str = "world";
pub const CAMERA_FRAME: &str = "camera";
pub const TARGET_FRAME: &str = "target";

/// The schema name of a wire channel carrying `ty`, as the bus's encoding names it.
pub fn wire_schema_name(ty: &str) -> String {
    format!("gannet.{ty}.v{SCHEMA_VERSION}")
}

/// The type a wire schema name names, and its schema version (`gannet.<Type>.v<N>`).
pub fn parse_wire_schema(name: &str) -> Option<(&str, u16)> {
    let rest = name.strip_prefix("gannet.")?;
    let (ty, v) = rest.rsplit_once(".v")?;
    Some((ty, v.parse().ok()?))
}

/// The data of a wire channel's schema: which Rust type decodes it.
pub fn wire_schema_data(ty: &str) -> Vec<u8> {
    format!(
        "postcard encoding of gannet_schema::{ty} (schema version {SCHEMA_VERSION}); \
         decode with gannet_schema::decode::<{ty}>"
    )
    .into_bytes()
}

/// The JSON schema of the [`ERRORS`] channel.
pub const ERRORS_SCHEMA: &str = r#"{
  "title": "gannet.GoalErrors",
  "type": "object",
  "properties": {
    "goal": {"type": "integer", "description": "goal index"},
    "steps": {"type": "integer", "description": "commands the goal took"},
    "error_mm": {"type": "array", "items": {"type": "number"}, "description": "true distance between hand and grasp point after each step, mm"},
    "final_mm": {"type": "number", "description": "the distance after the last step, mm"},
    "end": {"type": "string", "description": "why the goal ended"}
  }
}"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wire_schema_name_reads_back() {
        let n = wire_schema_name("CameraFrame");
        assert_eq!(n, format!("gannet.CameraFrame.v{SCHEMA_VERSION}"));
        assert_eq!(parse_wire_schema(&n), Some(("CameraFrame", SCHEMA_VERSION)));
        assert_eq!(parse_wire_schema("foxglove.RawImage"), None);
        assert_eq!(parse_wire_schema("gannet.Goal.vx"), None);
    }

    #[test]
    fn the_errors_schema_is_json() {
        let v: serde_json::Value = serde_json::from_str(ERRORS_SCHEMA).unwrap();
        assert_eq!(v["type"], "object");
    }
}
