//! A take exported as an animated glTF binary: the avatar's own file with the motion added as
//! one animation clip, so that Blender, three.js or any glTF viewer plays it.
//!
//! The clip has a rotation channel (linear interpolation, one key per motion frame) for every
//! node the retargeting drives; the other nodes keep their rest transforms. The avatar's JSON
//! and binary chunk are kept as they are and extended: the keys go at the end of the binary
//! chunk (a new buffer view and accessor each), and any clips the file had stay.

use glam::Quat;
use serde_json::{json, Value};

use crate::model::Avatar;
use crate::retarget::Retarget;
use gesture_model::synth::{pose_quaternions, Pose};

const GLB_MAGIC: u32 = 0x4654_6C67;
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;
/// glTF's accessor component type for f32.
const FLOAT: u32 = 5126;

/// Why a take could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("the avatar is not a glTF binary: {0}")]
    NotGlb(String),
    #[error("the avatar's JSON chunk does not parse: {0}")]
    Json(#[from] serde_json::Error),
    #[error("the avatar's first buffer is an external file ({0}); only self-contained .glb avatars can be exported")]
    ExternalBuffer(String),
    #[error("the motion is empty")]
    EmptyMotion,
    #[error("motion frame {0} is not a finite rotation")]
    BadFrame(usize),
    #[error("the frame rate {0} is not a positive number")]
    BadFrameRate(f32),
    #[error("the export would exceed the glTF binary's 4 GiB limit")]
    TooLarge,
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
    let (mut doc, mut bin) = split_glb(glb)?;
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
    join_glb(&doc, &bin)
}

/// Appends `value` to the top-level array `key` (made if missing); returns its index.
fn push(doc: &mut Value, key: &str, value: Value) -> usize {
    let array = array_mut(doc, key);
    array.push(value);
    array.len() - 1
}

/// The top-level array `key` of `doc` (an object, checked by [`split_glb`]), made if missing.
fn array_mut<'a>(doc: &'a mut Value, key: &str) -> &'a mut Vec<Value> {
    let slot = &mut doc[key];
    if !slot.is_array() {
        *slot = Value::Array(Vec::new());
    }
    slot.as_array_mut().expect("made an array above")
}

fn read_u32(bytes: &[u8], at: usize) -> Option<u32> {
    bytes
        .get(at..at + 4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The JSON document and the binary chunk of a glTF binary (an empty one if it has none).
fn split_glb(glb: &[u8]) -> Result<(Value, Vec<u8>), ExportError> {
    let bad = |why: &str| ExportError::NotGlb(why.to_string());
    if read_u32(glb, 0) != Some(GLB_MAGIC) {
        return Err(bad("no glTF magic"));
    }
    let total = read_u32(glb, 8).ok_or_else(|| bad("truncated header"))? as usize;
    let end = total.min(glb.len());
    let (mut json_chunk, mut bin_chunk) = (None, None);
    let mut at = 12;
    while at + 8 <= end {
        let length = read_u32(glb, at).ok_or_else(|| bad("truncated chunk"))? as usize;
        let kind = read_u32(glb, at + 4).ok_or_else(|| bad("truncated chunk"))?;
        let data = glb
            .get(at + 8..at + 8 + length)
            .ok_or_else(|| bad("a chunk runs past the end of the file"))?;
        match kind {
            CHUNK_JSON if json_chunk.is_none() => json_chunk = Some(data),
            CHUNK_BIN if bin_chunk.is_none() => bin_chunk = Some(data),
            _ => {}
        }
        at += 8 + length;
    }
    let doc: Value = serde_json::from_slice(json_chunk.ok_or_else(|| bad("no JSON chunk"))?)?;
    if !doc.is_object() {
        return Err(bad("its JSON is not an object"));
    }
    if let Some(uri) = doc["buffers"][0]["uri"].as_str() {
        let shown: String = uri.chars().take(40).collect();
        return Err(ExportError::ExternalBuffer(shown));
    }
    let mut bin = bin_chunk.unwrap_or_default().to_vec();
    // The buffer may be shorter than its chunk (padding); keys go after the buffer's end.
    if let Some(length) = doc["buffers"][0]["byteLength"].as_u64() {
        bin.truncate(length as usize);
    }
    Ok((doc, bin))
}

/// A glTF binary of `doc` and `bin`, both chunks padded to four bytes.
fn join_glb(doc: &Value, bin: &[u8]) -> Result<Vec<u8>, ExportError> {
    let mut json_bytes = serde_json::to_vec(doc)?;
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let total32 = u32::try_from(total).map_err(|_| ExportError::TooLarge)?;
    let mut out = Vec::with_capacity(total);
    for word in [GLB_MAGIC, 2, total32, json_bytes.len() as u32, CHUNK_JSON] {
        out.extend_from_slice(&word.to_le_bytes());
    }
    out.extend_from_slice(&json_bytes);
    for word in [bin.len() as u32, CHUNK_BIN] {
        out.extend_from_slice(&word.to_le_bytes());
    }
    out.extend_from_slice(&bin);
    Ok(out)
}
