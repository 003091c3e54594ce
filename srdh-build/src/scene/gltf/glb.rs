//! The project's own GLB writer, for tools and tests that write a scene.

/// The bytes of a GLB file holding `json` (the glTF JSON) and `bin` (the
/// binary chunk, which a buffer without a `uri` refers to; none if empty),
/// laid out as the glTF 2.0 specification fixes: a 12-byte header, then
/// each chunk with its 8-byte header, padded to four bytes (the JSON with
/// spaces, the binary chunk with zeros). For tools and tests that write a
/// scene; `None` when the file would exceed the format's 4 GiB.
#[must_use]
pub fn glb_bytes(json: &str, bin: &[u8]) -> Option<Vec<u8>> {
    let padded = |len: usize| len.checked_add(3).map(|n| n & !3);
    let json_len = padded(json.len())?;
    let bin_len = padded(bin.len())?;
    let total = 12 + 8 + json_len + if bin.is_empty() { 0 } else { 8 + bin_len };
    let total32 = u32::try_from(total).ok()?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json.as_bytes());
    out.resize(20 + json_len, b' ');
    if !bin.is_empty() {
        out.extend_from_slice(&(bin_len as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(bin);
        out.resize(total, 0);
    }
    Some(out)
}
