//! The glTF loader's tests, with a small writer of test documents.

use super::*;
use base64::Engine as _;
use serde_json::{json, Value};

/// A glTF document being written: buffer 0's bytes, its views and the
/// accessors over them.
#[derive(Default)]
struct Doc {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Doc {
    /// A view of `bytes`, appended to the buffer at a 4-byte boundary.
    fn view(&mut self, bytes: &[u8]) -> usize {
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        self.views
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
        self.views.len() - 1
    }

    fn accessor(&mut self, accessor: Value) -> usize {
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    fn positions(&mut self, points: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = points.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessor(json!({
            "bufferView": view, "componentType": 5126, "count": points.len(), "type": "VEC3",
            "min": [0, 0, 0], "max": [1, 1, 1],
        }))
    }

    /// An index accessor of `component` (5121 u8, 5123 u16, 5125 u32).
    fn indices(&mut self, component: u32, indices: &[u32]) -> usize {
        let bytes: Vec<u8> = match component {
            5121 => indices.iter().map(|&i| i as u8).collect(),
            5123 => indices.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect(),
            _ => indices.iter().flat_map(|&i| i.to_le_bytes()).collect(),
        };
        let view = self.view(&bytes);
        self.accessor(json!({
            "bufferView": view, "componentType": component, "count": indices.len(), "type": "SCALAR",
        }))
    }

    /// The document: `rest` (nodes, meshes, scenes, …) with the
    /// buffer, views and accessors; the buffer's `uri` if given.
    fn json(&self, rest: &Value, uri: Option<&str>) -> String {
        let mut buffer = json!({"byteLength": self.bin.len()});
        if let Some(uri) = uri {
            buffer["uri"] = json!(uri);
        }
        let mut root = json!({
            "asset": {"version": "2.0"},
            "buffers": [buffer],
            "bufferViews": self.views,
            "accessors": self.accessors,
        });
        for (key, value) in rest.as_object().unwrap() {
            root[key] = value.clone();
        }
        root.to_string()
    }

    fn glb(&self, rest: &Value) -> Vec<u8> {
        glb_bytes(&self.json(rest, None), &self.bin).unwrap()
    }
}

fn load(bytes: &[u8]) -> Result<Vec<Triangle>, SceneError> {
    parse_gltf(bytes, None, "t.glb")
}

fn gltf_error(bytes: &[u8]) -> GltfError {
    match load(bytes) {
        Err(SceneError::Gltf { source, .. }) => source,
        other => panic!("expected a glTF error, got {other:?}"),
    }
}

const SQUARE: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];

/// A scene of two meshes under a translated root: one indexed (a list
/// and a strip), one a non-indexed fan; a third mesh sits in another
/// scene.
fn hierarchy() -> (Doc, Value) {
    let mut doc = Doc::default();
    let square = doc.positions(&SQUARE);
    let list = doc.indices(5123, &[0, 1, 2, 2, 1, 3]);
    let strip = doc.indices(5121, &[0, 1, 2, 3]);
    let fan = doc.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]);
    let s = 0.5f32.sqrt();
    let rest = json!({
        "scene": 1,
        "scenes": [{"nodes": [3]}, {"nodes": [0]}],
        "nodes": [
            {"translation": [10, 0, 0], "children": [1, 2]},
            // Scale 2, then a quarter turn about z: (x, y, z) -> (-2y, 2x, 2z).
            {"rotation": [0, 0, s, s], "scale": [2, 2, 2], "mesh": 0},
            // Column-major: (x, y, z) -> (y, x, z + 5).
            {"matrix": [0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 5, 1], "mesh": 1},
            {"mesh": 2},
        ],
        "meshes": [
            {"name": "square", "primitives": [
                {"attributes": {"POSITION": square}, "indices": list},
                {"attributes": {"POSITION": square}, "indices": strip, "mode": 5},
            ]},
            {"primitives": [{"attributes": {"POSITION": fan}, "mode": 6}]},
            {"primitives": [{"attributes": {"POSITION": square}, "indices": list}]},
        ],
    });
    (doc, rest)
}

/// The world-space triangles of [`hierarchy`], worked out by hand.
fn hierarchy_expected() -> Vec<[[f32; 3]; 3]> {
    let first = |[x, y, z]: [f32; 3]| [10.0 - 2.0 * y, 2.0 * x, 2.0 * z];
    let second = |[x, y, z]: [f32; 3]| [y + 10.0, x, z + 5.0];
    let p = SQUARE;
    let f = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    let mut expected = Vec::new();
    // The list, then the strip: (0, 1, 2), then (1, 3, 2) (odd: last two swapped).
    for t in [[0, 1, 2], [2, 1, 3], [0, 1, 2], [1, 3, 2]] {
        expected.push(t.map(|i| first(p[i])));
    }
    // The fan: (1, 2, 0), (2, 3, 0).
    for t in [[1, 2, 0], [2, 3, 0]] {
        expected.push(t.map(|i| second(f[i])));
    }
    expected
}

fn assert_close(got: &[Triangle], expected: &[[[f32; 3]; 3]]) {
    assert_eq!(got.len(), expected.len(), "{got:?}");
    for (g, e) in got.iter().zip(expected) {
        let close =
            g.v.iter()
                .flatten()
                .zip(e.iter().flatten())
                .all(|(a, b)| (a - b).abs() < 1e-5);
        assert!(close, "got {:?}, expected {e:?}", g.v);
    }
}

#[test]
fn the_default_scene_is_placed_in_world_space() {
    let (doc, rest) = hierarchy();
    assert_close(&load(&doc.glb(&rest)).unwrap(), &hierarchy_expected());
    // Without a default scene, the first: the third mesh, untransformed.
    let mut first = rest.clone();
    first.as_object_mut().unwrap().remove("scene");
    let got = load(&doc.glb(&first)).unwrap();
    assert_close(
        &got,
        &[
            [SQUARE[0], SQUARE[1], SQUARE[2]],
            [SQUARE[2], SQUARE[1], SQUARE[3]],
        ],
    );
}

#[test]
fn a_gltf_reads_external_and_data_uri_buffers() {
    let (doc, rest) = hierarchy();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("the data.bin"), &doc.bin).unwrap();
    let path = dir.path().join("scene.gltf");
    std::fs::write(&path, doc.json(&rest, Some("the%20data.bin"))).unwrap();
    assert_close(&load_gltf(&path).unwrap(), &hierarchy_expected());
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&doc.bin)
    );
    let json = doc.json(&rest, Some(&uri));
    assert_close(&load(json.as_bytes()).unwrap(), &hierarchy_expected());
    // Without a directory an external file cannot be found.
    let err = gltf_error(doc.json(&rest, Some("the%20data.bin")).as_bytes());
    assert!(err.to_string().contains("without a directory"), "{err}");
    // A missing file names itself.
    std::fs::remove_file(dir.path().join("the data.bin")).unwrap();
    let err = load_gltf(&path).unwrap_err();
    let text = err.to_string();
    assert!(
        matches!(
            err,
            SceneError::Gltf {
                source: GltfError::BufferRead { buffer: 0, .. },
                ..
            }
        ),
        "{text}"
    );
    assert!(
        text.contains("scene.gltf: buffer 0: cannot read") && text.contains("the data.bin"),
        "{text}"
    );
    for (uri, needle) in [
        ("http://example.com/b.bin", "scheme http"),
        ("data:application/octet-stream,abc", "not base64"),
        ("data:;base64,@@@@", "does not decode"),
        ("bad%zz.bin", "malformed %-escape"),
        ("bad%ff.bin", "not UTF-8"),
    ] {
        let err = gltf_error(doc.json(&rest, Some(uri)).as_bytes());
        assert!(matches!(err, GltfError::Buffer { buffer: 0, .. }), "{uri}: {err}");
        assert!(err.to_string().contains(needle), "{uri}: {err}");
    }
}

#[test]
fn points_and_lines_are_refused_naming_the_mesh_and_primitive() {
    for (mode, name) in [(0, "POINTS"), (1, "LINES"), (2, "LINE_LOOP"), (3, "LINE_STRIP")] {
        let mut doc = Doc::default();
        let p = doc.positions(&SQUARE);
        let rest = json!({
            "scenes": [{"nodes": [0, 1]}],
            "nodes": [{"mesh": 0}, {"mesh": 1}],
            "meshes": [
                {"primitives": [{"attributes": {"POSITION": p}, "indices": doc.indices(5125, &[0, 1, 2])}]},
                {"name": "wire", "primitives": [
                    {"attributes": {"POSITION": p}, "indices": doc.indices(5125, &[0, 1, 2])},
                    {"attributes": {"POSITION": p}, "mode": mode},
                ]},
            ],
        });
        let err = gltf_error(&doc.glb(&rest));
        assert!(
            matches!(
                &err,
                GltfError::Primitive {
                    at: PrimitiveAt { node: 1, mesh: 1, primitive: 1, .. },
                    problem: PrimitiveProblem::NotTriangles { mode },
                } if *mode == name
            ),
            "{err}"
        );
        assert!(
            err.to_string().starts_with(&format!(
                "mesh 1 (\"wire\"), primitive 1 (placed by node 1): its mode is {name}"
            )),
            "{err}"
        );
    }
}

#[test]
fn broken_primitives_say_which_and_why() {
    let problem = |doc: &Doc, primitive: Value| {
        let rest = json!({
            "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [primitive]}],
        });
        match gltf_error(&doc.glb(&rest)) {
            GltfError::Primitive { problem, .. } => problem,
            other => panic!("{other}"),
        }
    };
    let mut doc = Doc::default();
    let p = doc.positions(&SQUARE);
    let far = doc.indices(5123, &[0, 1, 2, 3, 1, 7]);
    assert_eq!(
        problem(&doc, json!({"attributes": {"POSITION": p}, "indices": far})),
        PrimitiveProblem::IndexOutOfRange {
            triangle: 1,
            index: 7,
            vertices: 4
        }
    );
    let four = doc.indices(5121, &[0, 1, 2, 3]);
    assert_eq!(
        problem(&doc, json!({"attributes": {"POSITION": p}, "indices": four})),
        PrimitiveProblem::PartialTriangle { count: 4 }
    );
    assert_eq!(
        problem(&doc, json!({"attributes": {"POSITION": p}, "mode": 4})),
        PrimitiveProblem::PartialTriangle { count: 4 }
    );
    // The crate's validation already refuses a primitive without positions.
    let rest = json!({
        "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"NORMAL": p}}]}],
    });
    let err = gltf_error(&doc.glb(&rest));
    assert!(
        err.to_string().contains("POSITION") && matches!(err, GltfError::Parse { .. }),
        "{err}"
    );
    // Accessors of the wrong type, past their view, without one.
    let vec2 = doc.accessor(json!({
        "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC2", "min": [0, 0, 0], "max": [1, 1, 1],
    }));
    let long = doc.accessor(json!({
        "bufferView": 0, "componentType": 5126, "count": 5, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1],
    }));
    let offset = doc.accessor(json!({
        "bufferView": 0, "byteOffset": 4, "componentType": 5126, "count": 4, "type": "VEC3",
        "min": [0, 0, 0], "max": [1, 1, 1],
    }));
    let float_indices =
        doc.accessor(json!({"bufferView": 0, "componentType": 5126, "count": 3, "type": "SCALAR"}));
    for (primitive, needle) in [
        (
            json!({"attributes": {"POSITION": vec2}}),
            "must hold VEC3 of FLOAT",
        ),
        (
            json!({"attributes": {"POSITION": long}}),
            "do not fit its buffer view 0",
        ),
        (json!({"attributes": {"POSITION": offset}}), "from byte 4"),
        (
            json!({"attributes": {"POSITION": p}, "indices": float_indices}),
            "must hold SCALAR of UNSIGNED",
        ),
    ] {
        let got = problem(&doc, primitive.clone());
        assert!(
            matches!(got, PrimitiveProblem::Accessor { .. }),
            "{primitive}: {got}"
        );
        assert!(got.to_string().contains(needle), "{primitive}: {got}");
    }
    // A view past the end of its buffer.
    let mut short = Doc::default();
    let p = short.positions(&SQUARE);
    short.views[0]["byteLength"] = json!(60);
    let got = problem(&short, json!({"attributes": {"POSITION": p}}));
    assert!(got.to_string().contains("lies outside buffer 0"), "{got}");
}

#[test]
fn sparse_positions_replace_their_elements() {
    let mut doc = Doc::default();
    let base = doc.positions(&SQUARE[..3]);
    let indices = doc.view(&[2]);
    let values = doc.view(
        &[5.0f32, 6.0, 7.0]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect::<Vec<_>>(),
    );
    doc.accessors[base]["sparse"] = json!({
        "count": 1,
        "indices": {"bufferView": indices, "componentType": 5121},
        "values": {"bufferView": values},
    });
    let rest = json!({
        "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": base}}]}],
    });
    let got = load(&doc.glb(&rest)).unwrap();
    assert_eq!(got[0].v, [SQUARE[0], SQUARE[1], [5.0, 6.0, 7.0]]);
    // A sparse index past the accessor's elements.
    let far = doc.view(&[3]);
    doc.accessors[base]["sparse"]["indices"]["bufferView"] = json!(far);
    let err = gltf_error(&doc.glb(&rest));
    assert!(
        err.to_string().contains("sparse index 3 is past its 3 elements"),
        "{err}"
    );
}

#[test]
fn hierarchies_that_are_not_trees_are_refused() {
    let mut doc = Doc::default();
    let p = doc.positions(&SQUARE[..3]);
    let meshes = json!([{"primitives": [{"attributes": {"POSITION": p}}]}]);
    for (nodes, roots) in [
        (
            json!([{"children": [1]}, {"children": [0], "mesh": 0}]),
            json!([0]),
        ),
        (
            json!([{"children": [2]}, {"children": [2]}, {"mesh": 0}]),
            json!([0, 1]),
        ),
        (json!([{"mesh": 0}]), json!([0, 0])),
    ] {
        let rest = json!({"scenes": [{"nodes": roots}], "nodes": nodes, "meshes": meshes});
        let err = gltf_error(&doc.glb(&rest));
        assert!(
            matches!(err, GltfError::NodeRepeated { scene: 0, .. }),
            "{nodes}: {err}"
        );
    }
    // A deep chain is fine (no recursion).
    let depth = 10_000;
    let mut chain: Vec<Value> = (1..depth).map(|i| json!({"children": [i]})).collect();
    chain.push(json!({"mesh": 0, "translation": [1, 2, 3]}));
    let rest = json!({"scenes": [{"nodes": [0]}], "nodes": chain, "meshes": meshes});
    assert_eq!(load(&doc.glb(&rest)).unwrap()[0].v[0], [1.0, 2.0, 3.0]);
}

#[test]
fn files_that_are_not_gltf_or_not_supported_are_parse_errors() {
    let (doc, rest) = hierarchy();
    let glb = doc.glb(&rest);
    for (bytes, needle) in [
        (b"glTF\x02\0".to_vec(), "a GLB header is 12 bytes"),
        (b"glTF\x02\0\0\0\x04\0\0\0".to_vec(), "less than its own 12"),
        (glb[..glb.len() - 9].to_vec(), "not a valid glTF 2.0 file"),
        (b"{\"asset\": 3}".to_vec(), "not a valid glTF 2.0 file"),
        (b"\xff\xfe".to_vec(), "not a valid glTF 2.0 file"),
    ] {
        let err = gltf_error(&bytes);
        assert!(matches!(err, GltfError::Parse { .. }), "{err}");
        assert!(err.to_string().contains(needle), "{err}");
    }
    // An attribute naming an accessor that does not exist.
    let mut bad = rest.clone();
    bad["meshes"][1]["primitives"][0]["attributes"]["POSITION"] = json!(99);
    let err = gltf_error(&doc.glb(&bad));
    assert!(err.to_string().contains("accessor 99 does not exist"), "{err}");
    // Extensions: geometry ones refused, appearance ones read past.
    let mut draco = rest.clone();
    draco["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
    draco["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    let err = gltf_error(&doc.glb(&draco));
    assert_eq!(
        err.to_string(),
        "requires the extension KHR_draco_mesh_compression, which srdh does not read"
    );
    let mut unlit = rest.clone();
    unlit["extensionsUsed"] = json!(["KHR_materials_unlit", "KHR_texture_basisu"]);
    unlit["extensionsRequired"] = json!(["KHR_materials_unlit", "KHR_texture_basisu"]);
    assert_close(&load(&doc.glb(&unlit)).unwrap(), &hierarchy_expected());
    // No scene, and a scene of nothing.
    let mut none = rest.clone();
    let root = none.as_object_mut().unwrap();
    root.remove("scene");
    root.remove("scenes");
    assert!(matches!(gltf_error(&doc.glb(&none)), GltfError::NoScene));
    let empty = json!({"scenes": [{"nodes": [0]}], "nodes": [{}]});
    assert!(matches!(
        load(&doc.glb(&empty)),
        Err(SceneError::EmptyMesh { .. })
    ));
}

#[test]
fn vertices_pass_the_checks_obj_vertices_do() {
    let mut doc = Doc::default();
    let p = doc.positions(&SQUARE[..3]);
    let scene = |node: Value| {
        json!({
            "scenes": [{"nodes": [0, 1]}], "nodes": [{"mesh": 0}, node],
            "meshes": [{"primitives": [{"attributes": {"POSITION": p}}]}],
        })
    };
    let err = load(&doc.glb(&scene(json!({"mesh": 0, "translation": [3e38, 0, 0]})))).unwrap_err();
    assert!(
        matches!(err, SceneError::VertexOutOfRange { triangle: 1, .. }),
        "{err}"
    );
    // Scales whose product leaves single precision.
    let mut nested = scene(json!({"scale": [3e38, 3e38, 1], "children": [2]}));
    let child = json!({"mesh": 0, "scale": [3e38, 3e38, 1]});
    nested["nodes"].as_array_mut().unwrap().push(child);
    let err = load(&doc.glb(&nested)).unwrap_err();
    assert!(
        matches!(err, SceneError::NonFiniteVertex { triangle: 1, .. }),
        "{err}"
    );
    let err = gltf_error(&doc.glb(&scene(json!({"mesh": 0, "rotation": [0, 0, 0, 0]}))));
    assert!(matches!(err, GltfError::Node { node: 1, .. }), "{err}");
}

#[test]
fn glb_chunks_are_padded_to_four_bytes() {
    let bytes = glb_bytes("{}", &[1, 2, 3, 4, 5]).unwrap();
    assert_eq!(bytes.len(), 12 + 8 + 4 + 8 + 8);
    assert_eq!(&bytes[..12], b"glTF\x02\0\0\0\x28\0\0\0");
    assert_eq!(&bytes[12..24], b"\x04\0\0\0JSON{}  ");
    assert_eq!(&bytes[24..40], b"\x08\0\0\0BIN\0\x01\x02\x03\x04\x05\0\0\0");
    assert_eq!(glb_bytes("{}", &[]).unwrap().len(), 24);
}
