//! A take exported as an animated glTF binary: the avatar's own file with the motion added as
//! one animation clip, so that Blender, three.js or any glTF viewer plays it.
//!
//! The clip has a rotation channel (linear interpolation, one key per motion frame) for every
//! node the retargeting drives; the other nodes keep their rest transforms. The avatar's JSON
//! and binary chunk are kept as they are and extended: the keys go at the end of the binary
//! chunk (a new buffer view and accessor each), and any clips the file had stay.

use glam::Quat;
use serde_json::{json, Value};

use crate::glb::{join_glb, split_glb, GlbError};
use crate::model::Avatar;
use crate::retarget::Retarget;
use gesture_model::synth::{pose_quaternions, Pose};

/// glTF's accessor component type for f32.
const FLOAT: u32 = 5126;

/// Why a take could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("the avatar file: {0}")]
    Glb(#[from] GlbError),
    #[error("the avatar's first buffer is an external file ({0}); only self-contained .glb avatars can be exported")]
    ExternalBuffer(String),
    #[error("the motion is empty")]
    EmptyMotion,
    #[error("motion frame {0} is not a finite rotation")]
    BadFrame(usize),
    #[error("the frame rate {0} is not a positive number")]
    BadFrameRate(f32),
}

/// The avatar file `glb` (the bytes `avatar` was loaded from, mapped by `retarget`) with
/// `motion` (model poses at `fps` frames per second) as an animation clip named `clip_name`.
pub fn animated_glb(
    glb: &[u8],
    avatar: &Avatar,
    retarget: &Retarget,
    motion: &[Pose],
    fps: f32,
    clip_name: &str,
) -> Result<Vec<u8>, ExportError> {
    if motion.is_empty() {
        return Err(ExportError::EmptyMotion);
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(ExportError::BadFrameRate(fps));
    }
    let (mut doc, bin) = split_glb(glb)?;
    if let Some(uri) = doc["buffers"][0]["uri"].as_str() {
        let shown: String = uri.chars().take(40).collect();
        return Err(ExportError::ExternalBuffer(shown));
    }
    let mut bin = bin.to_vec();
    // The buffer may be shorter than its chunk (padding); keys go after the buffer's end.
    if let Some(length) = doc["buffers"][0]["byteLength"].as_u64() {
        bin.truncate(length as usize);
    }
    // The nodes the clip drives, and each one's rotation per frame.
    let driven = retarget.driven_nodes();
    let mut keys: Vec<Vec<Quat>> = vec![Vec::with_capacity(motion.len()); driven.len()];
    for (f, pose) in motion.iter().enumerate() {
        if pose.iter().any(|v| !v.is_finite()) {
            return Err(ExportError::BadFrame(f));
        }
        let locals = retarget.pose(avatar, &pose_quaternions(pose));
        for (k, &node) in driven.iter().enumerate() {
            let q = locals[node].rotation;
            // Keep consecutive keys in one hemisphere so linear blending takes the short way.
            let q = match keys[k].last() {
                Some(prev) if prev.dot(q) < 0.0 => -q,
                _ => q,
            };
            keys[k].push(q);
        }
    }

    let times: Vec<f32> = (0..motion.len()).map(|f| f as f32 / fps).collect();
    let mut add_view = |doc: &mut Value, bytes: &[u8]| -> usize {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        push(
            doc,
            "bufferViews",
            json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() }),
        )
    };
    let time_bytes: Vec<u8> = times.iter().flat_map(|t| t.to_le_bytes()).collect();
    let time_view = add_view(&mut doc, &time_bytes);
    let time_accessor = push(
        &mut doc,
        "accessors",
        json!({
            "bufferView": time_view, "componentType": FLOAT, "count": times.len(), "type": "SCALAR",
            "min": [times[0]], "max": [times[times.len() - 1]],
        }),
    );
    let mut channels = Vec::new();
    let mut samplers = Vec::new();
    for (k, &node) in driven.iter().enumerate() {
        let bytes: Vec<u8> = keys[k]
            .iter()
            .flat_map(|q| q.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let view = add_view(&mut doc, &bytes);
        let accessor = push(
            &mut doc,
            "accessors",
            json!({ "bufferView": view, "componentType": FLOAT, "count": keys[k].len(), "type": "VEC4" }),
        );
        samplers
            .push(json!({ "input": time_accessor, "output": accessor, "interpolation": "LINEAR" }));
        channels.push(json!({
            "sampler": samplers.len() - 1,
            "target": { "node": avatar.nodes[node].gltf_index, "path": "rotation" },
        }));
    }
    push(
        &mut doc,
        "animations",
        json!({ "name": clip_name, "channels": channels, "samplers": samplers }),
    );
    // The one buffer now holds the whole binary chunk.
    let buffers = array_mut(&mut doc, "buffers");
    match buffers.first_mut() {
        Some(buffer) => buffer["byteLength"] = json!(bin.len()),
        None => buffers.push(json!({ "byteLength": bin.len() })),
    }
    Ok(join_glb(&doc, &bin)?)
}

/// Appends `value` to the top-level array `key` (made if missing); returns its index.
fn push(doc: &mut Value, key: &str, value: Value) -> usize {
    let array = array_mut(doc, key);
    array.push(value);
    array.len() - 1
}

/// The top-level array `key` of `doc` (an object, as [`split_glb`] checks), made if missing.
fn array_mut<'a>(doc: &'a mut Value, key: &str) -> &'a mut Vec<Value> {
    let slot = &mut doc[key];
    if !slot.is_array() {
        *slot = Value::Array(Vec::new());
    }
    slot.as_array_mut().expect("made an array above")
}
