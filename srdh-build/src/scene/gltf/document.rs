//! The document check: parse and validate the JSON or GLB, refusing the
//! required extensions srdh does not read, before the crate's validation
//! can trip over what it does not check.

use super::GltfError;

/// Required extensions that change only how a surface looks, never where it
/// is: a file that requires one still loads.
const APPEARANCE_EXTENSIONS: [&str; 4] = ["KHR_materials_", "KHR_texture_", "EXT_texture_", "MSFT_texture_"];

/// Parse and validate the document; refuse the required extensions srdh
/// does not read.
pub(super) fn parse_document(bytes: &[u8]) -> Result<::gltf::Gltf, GltfError> {
    let parse = |e: ::gltf::Error| GltfError::Parse {
        message: e.to_string(),
    };
    // The crate subtracts the 12-byte header from the length the header
    // gives without checking it first.
    if bytes.starts_with(b"glTF") {
        let Some(length) = bytes.get(8..12).and_then(|b| <[u8; 4]>::try_from(b).ok()) else {
            return Err(GltfError::Parse {
                message: format!("a GLB header is 12 bytes, and the file has {}", bytes.len()),
            });
        };
        let length = u32::from_le_bytes(length);
        if length < 12 {
            return Err(GltfError::Parse {
                message: format!("the GLB header gives a length of {length} bytes, less than its own 12"),
            });
        }
    }
    let ::gltf::Gltf { document, blob } =
        ::gltf::Gltf::from_slice_without_validation(bytes).map_err(parse)?;
    let mut json = document.into_json();
    if let Some(name) = json
        .extensions_required
        .iter()
        .find(|name| !appearance_only(name))
    {
        return Err(GltfError::RequiredExtension { name: name.clone() });
    }
    // The crate's validation refuses every required extension it was not
    // built to parse; those left only change how surfaces look.
    json.extensions_required.clear();
    // Its validation looks up each POSITION accessor before it has checked
    // that the accessor exists.
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if let Some(index) = primitive
                .attributes
                .values()
                .find(|i| i.value() >= json.accessors.len())
            {
                return Err(GltfError::Parse {
                    message: format!(
                        "meshes[{m}].primitives[{p}].attributes: accessor {} does not exist ({} accessors)",
                        index.value(),
                        json.accessors.len()
                    ),
                });
            }
        }
    }
    let document = ::gltf::Document::from_json(json).map_err(parse)?;
    Ok(::gltf::Gltf { document, blob })
}

fn appearance_only(extension: &str) -> bool {
    extension == "KHR_lights_punctual" || APPEARANCE_EXTENSIONS.iter().any(|p| extension.starts_with(p))
}
