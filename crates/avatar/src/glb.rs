//! glTF binary (`.glb`, `.vrm`) containers: the JSON document and the binary chunk, apart
//! and joined again. What the `gltf` crate does not keep (extensions such as VRM's humanoid)
//! is read from the JSON here, and the export extends a file through it.

use serde_json::Value;

const GLB_MAGIC: u32 = 0x4654_6C67;
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// Why a glTF binary could not be taken apart or put together.
#[derive(Debug, thiserror::Error)]
pub enum GlbError {
    #[error("not a glTF binary: {0}")]
    NotGlb(String),
    #[error("its JSON chunk does not parse: {0}")]
    Json(#[from] serde_json::Error),
    #[error("it would exceed the glTF binary's 4 GiB limit")]
    TooLarge,
}

fn read_u32(bytes: &[u8], at: usize) -> Option<u32> {
    bytes
        .get(at..at + 4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The JSON document (an object) and the binary chunk of a glTF binary (empty if it has
/// none).
pub fn split_glb(glb: &[u8]) -> Result<(Value, &[u8]), GlbError> {
    let bad = |why: &str| GlbError::NotGlb(why.to_string());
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
    Ok((doc, bin_chunk.unwrap_or_default()))
}

/// A glTF binary of `doc` and `bin`, both chunks padded to four bytes.
pub fn join_glb(doc: &Value, bin: &[u8]) -> Result<Vec<u8>, GlbError> {
    let mut json_bytes = serde_json::to_vec(doc)?;
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let total32 = u32::try_from(total).map_err(|_| GlbError::TooLarge)?;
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
