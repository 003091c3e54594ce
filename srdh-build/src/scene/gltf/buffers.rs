//! The file's buffers and the accessor reads over them, every element
//! bounds-checked here rather than by the crate's reader; buffer URIs
//! (`data:` or a relative, percent-encoded path) resolved.

use super::{GltfError, PrimitiveProblem};
use crate::scene::SceneError;
use base64::Engine as _;
use std::path::Path;

/// What an accessor is read as.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Element {
    /// `POSITION`: VEC3 of f32.
    Position,
    /// `indices`: SCALAR of u8, u16 or u32.
    Index,
}

impl Element {
    fn role(self) -> &'static str {
        match self {
            Element::Position => "POSITION",
            Element::Index => "indices",
        }
    }
}

/// The file's buffers, each read when an accessor first needs it.
pub(super) struct Buffers<'a> {
    pub(super) base_dir: Option<&'a Path>,
    /// The GLB's binary chunk, until buffer `Bin` takes it.
    pub(super) blob: Option<Vec<u8>>,
    pub(super) data: Vec<Option<Vec<u8>>>,
}

impl Buffers<'_> {
    /// Read every element of `accessor` as `element`, each element's bytes
    /// decoded by `decode`, sparse substitutions applied.
    pub(super) fn read<T>(
        &mut self,
        accessor: &::gltf::Accessor<'_>,
        element: Element,
        path: &Path,
        problem: &dyn Fn(PrimitiveProblem) -> SceneError,
        decode: impl Fn(&[u8]) -> T,
    ) -> Result<Vec<T>, SceneError> {
        let refuse = |reason: String| {
            problem(PrimitiveProblem::Accessor {
                accessor: accessor.index(),
                role: element.role(),
                reason,
            })
        };
        use ::gltf::accessor::{DataType, Dimensions};
        let size = match (element, accessor.dimensions(), accessor.data_type()) {
            (Element::Position, Dimensions::Vec3, DataType::F32) if !accessor.normalized() => 12,
            (Element::Index, Dimensions::Scalar, DataType::U8) => 1,
            (Element::Index, Dimensions::Scalar, DataType::U16) => 2,
            (Element::Index, Dimensions::Scalar, DataType::U32) => 4,
            (_, dimensions, data_type) => {
                let expected = match element {
                    Element::Position => "VEC3 of FLOAT, not normalized",
                    Element::Index => "SCALAR of UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
                };
                return Err(refuse(format!(
                    "holds {dimensions:?} of {data_type:?}{}, and must hold {expected}",
                    if accessor.normalized() {
                        " (normalized)"
                    } else {
                        ""
                    }
                )));
            }
        };
        // Without a buffer view every element would be zero: no geometry,
        // and a count that no bytes of the file bound.
        let Some(view) = accessor.view() else {
            return Err(refuse(
                "has no bufferView (srdh reads no morph targets)".to_owned(),
            ));
        };
        let mut values: Vec<T> = self
            .elements(&view, accessor.offset(), accessor.count(), size, path)?
            .map_err(&refuse)?
            .map(&decode)
            .collect();
        if let Some(sparse) = accessor.sparse() {
            let index_size = sparse.indices().index_type().size();
            let targets: Vec<usize> = self
                .elements(
                    &sparse.indices().view(),
                    sparse.indices().offset(),
                    sparse.count(),
                    index_size,
                    path,
                )?
                .map_err(|e| refuse(format!("sparse indices: {e}")))?
                .map(|b| unsigned(b) as usize)
                .collect();
            let replacements: Vec<T> = self
                .elements(
                    &sparse.values().view(),
                    sparse.values().offset(),
                    sparse.count(),
                    size,
                    path,
                )?
                .map_err(|e| refuse(format!("sparse values: {e}")))?
                .map(&decode)
                .collect();
            let count = values.len();
            for (target, value) in targets.into_iter().zip(replacements) {
                let slot = values
                    .get_mut(target)
                    .ok_or_else(|| refuse(format!("a sparse index {target} is past its {count} elements")))?;
                *slot = value;
            }
        }
        Ok(values)
    }

    /// The `count` elements of `size` bytes, `stride` apart, from byte
    /// `offset` of `view`, each checked to lie in the view and the view in
    /// its buffer. The outer error is the buffer's (it cannot be read), the
    /// inner one the accessor's.
    #[allow(clippy::type_complexity)]
    fn elements<'s>(
        &'s mut self,
        view: &::gltf::buffer::View<'_>,
        offset: usize,
        count: usize,
        size: usize,
        path: &Path,
    ) -> Result<Result<impl Iterator<Item = &'s [u8]> + 's, String>, SceneError> {
        let buffer = view.buffer();
        let data = self.load(&buffer).map_err(|source| SceneError::Gltf {
            path: path.to_owned(),
            source,
        })?;
        let stride = view.stride().unwrap_or(size);
        let view_bytes = view
            .offset()
            .checked_add(view.length())
            .and_then(|end| data.get(view.offset()..end));
        let Some(view_bytes) = view_bytes else {
            return Ok(Err(format!(
                "its buffer view {} (bytes {}, {} long) lies outside buffer {} ({} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                buffer.index(),
                data.len()
            )));
        };
        if stride < size {
            return Ok(Err(format!(
                "its buffer view {} has a stride of {stride} bytes, less than an element's {size}",
                view.index()
            )));
        }
        let end = match count.checked_sub(1) {
            None => Some(offset),
            Some(last) => last
                .checked_mul(stride)
                .and_then(|n| n.checked_add(offset))
                .and_then(|n| n.checked_add(size)),
        };
        match end {
            Some(end) if end <= view_bytes.len() => {
                Ok(Ok((0..count).map(move |i| &view_bytes[offset + i * stride..][..size])))
            }
            _ => Ok(Err(format!(
                "{count} elements of {size} bytes, {stride} apart from byte {offset}, do not fit its buffer view {} ({} bytes)",
                view.index(),
                view_bytes.len()
            ))),
        }
    }

    /// The bytes of `buffer` (its first `byteLength`), read on first use.
    fn load(&mut self, buffer: &::gltf::Buffer<'_>) -> Result<&[u8], GltfError> {
        let index = buffer.index();
        let fail = |reason: String| GltfError::Buffer {
            buffer: index,
            reason,
        };
        if self.data.get(index).is_some_and(Option::is_none) {
            let mut bytes = match buffer.source() {
                ::gltf::buffer::Source::Bin => self.blob.take().ok_or_else(|| {
                    fail("refers to the GLB binary chunk, which the file does not have".to_owned())
                })?,
                ::gltf::buffer::Source::Uri(uri) => self.read_uri(index, uri)?,
            };
            if bytes.len() < buffer.length() {
                return Err(fail(format!(
                    "has {} bytes, fewer than its byteLength {}",
                    bytes.len(),
                    buffer.length()
                )));
            }
            bytes.truncate(buffer.length());
            self.data[index] = Some(bytes);
        }
        Ok(self.data.get(index).and_then(Option::as_deref).unwrap_or(&[]))
    }

    /// The bytes a buffer's URI names: a base64 `data:` URI, or a file
    /// relative to the glTF's directory.
    fn read_uri(&self, buffer: usize, uri: &str) -> Result<Vec<u8>, GltfError> {
        let fail = |reason: String| GltfError::Buffer { buffer, reason };
        if let Some(data) = uri.strip_prefix("data:") {
            let Some((_media_type, payload)) = data.split_once(";base64,") else {
                return Err(fail("a data: URI that is not base64".to_owned()));
            };
            return base64::engine::general_purpose::STANDARD
                .decode(payload)
                .map_err(|e| fail(format!("a data: URI whose base64 does not decode: {e}")));
        }
        if let Some(scheme) = uri_scheme(uri) {
            return Err(fail(format!(
                "the URI scheme {scheme}: is not supported (only relative paths and data: URIs are)"
            )));
        }
        let relative = percent_decode(uri).ok_or_else(|| {
            fail(format!(
                "the URI {uri:?} has a malformed %-escape or is not UTF-8 once decoded"
            ))
        })?;
        let Some(base_dir) = self.base_dir else {
            return Err(fail(format!(
                "refers to the file {relative:?}, and the glTF was given without a directory"
            )));
        };
        let file = base_dir.join(relative);
        let read = crate::input::check_regular_file(&file).and_then(|()| std::fs::read(&file));
        read.map_err(|source| GltfError::BufferRead {
            buffer,
            path: file,
            source,
        })
    }
}

/// A little-endian unsigned integer of 1, 2 or 4 bytes (the index types).
pub(super) fn unsigned(bytes: &[u8]) -> u32 {
    match bytes {
        [b] => u32::from(*b),
        [b0, b1] => u32::from(u16::from_le_bytes([*b0, *b1])),
        _ => u32::from_le_bytes(le4(bytes)),
    }
}

/// The first four bytes of `bytes` (callers pass at least four).
pub(super) fn le4(bytes: &[u8]) -> [u8; 4] {
    [bytes[0], bytes[1], bytes[2], bytes[3]]
}

/// The scheme of an absolute URI (`http` of `http://…`), or `None` for a
/// relative reference: RFC 3986's `ALPHA *( ALPHA / DIGIT / "+" / "-" /
/// "." )` before the first `:`.
fn uri_scheme(uri: &str) -> Option<&str> {
    let (scheme, _) = uri.split_once(':')?;
    let mut chars = scheme.chars();
    let first = chars.next()?;
    (first.is_ascii_alphabetic() && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.')))
        .then_some(scheme)
}

/// `text` with each `%XX` replaced by the byte it encodes; `None` for a
/// malformed escape or a result that is not UTF-8.
fn percent_decode(text: &str) -> Option<String> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3)?;
            if !hex.iter().all(u8::is_ascii_hexdigit) {
                return None;
            }
            out.push(u8::from_str_radix(std::str::from_utf8(hex).ok()?, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}
