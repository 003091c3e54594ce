//! The scene loader's tests: descriptions, cameras and lights, OBJ parsing
//! and its errors, and files loaded relative to their description.

use super::description::dvec;
use super::*;

const GOOD: &str = r#"
mesh = "mesh.obj"
[camera]
eye = [0, 1, 3.5]
target = [0.0, 1.0, 0.0]
up = [0, 1, 0]
fov_y_deg = 40
[[lights]]
kind = "point"
position = [1.0, 2.0, 3.0]
[[lights]]
kind = "quad"
corner = [-0.25, 1.9, 0.25]
edge_u = [0.5, 0, 0]
edge_v = [0, 0, -0.5]
"#;

const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";

fn parse(text: &str) -> Result<SceneDescription, SceneError> {
    SceneDescription::parse(text, Path::new("s.toml"))
}

/// `GOOD` with the line starting with `key` replaced (or removed if `with` is empty).
fn edit(key: &str, with: &str) -> String {
    let mut done = false;
    let lines: Vec<&str> = GOOD
        .lines()
        .filter_map(|l| {
            if !done && l.starts_with(key) {
                done = true;
                (!with.is_empty()).then_some(with)
            } else {
                Some(l)
            }
        })
        .collect();
    assert!(done, "no line starts with {key}");
    lines.join("\n")
}

fn invalid_field(text: &str) -> (String, Option<Location>, String) {
    match parse(text) {
        Err(SceneError::Invalid {
            field,
            location,
            reason,
            ..
        }) => (field, location, reason),
        other => panic!("expected Invalid, got {other:?}"),
    }
}

#[test]
fn parses_a_description_with_integer_and_float_numbers() {
    let d = parse(GOOD).unwrap();
    assert_eq!(d.mesh, PathBuf::from("mesh.obj"));
    assert_eq!(
        d.camera,
        Some(Camera {
            eye: [0.0, 1.0, 3.5],
            target: [0.0, 1.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 40.0
        })
    );
    assert_eq!(
        d.lights,
        [
            Light::Point {
                position: [1.0, 2.0, 3.0]
            },
            Light::Quad {
                corner: [-0.25, 1.9, 0.25],
                edge_u: [0.5, 0.0, 0.0],
                edge_v: [0.0, 0.0, -0.5]
            }
        ]
    );
}

#[test]
fn syntax_errors_carry_the_parser_message_and_line() {
    let err = parse(&edit("fov_y_deg", "fov_y_deg = = 40")).unwrap_err();
    let SceneError::Syntax {
        location, message, ..
    } = &err
    else {
        panic!("{err:?}")
    };
    assert_eq!(location.map(|l| l.line), Some(7), "{err}");
    assert!(!message.is_empty());
    assert!(err.to_string().starts_with("s.toml:7:"), "{err}");
}

#[test]
fn unknown_missing_and_mistyped_fields_are_schema_errors_with_a_line() {
    for (text, line, needle) in [
        (
            edit("mesh", "mesh = \"m.obj\"\nscale = 2"),
            3,
            "unknown field `scale`",
        ),
        (edit("up", "up = [0, 1, 0]\nroll = 0"), 7, "unknown field `roll`"),
        (
            edit("position", "position = [1, 2, 3]\ncolour = [1, 1, 1]"),
            11,
            "unknown field `colour`",
        ),
        (edit("up", ""), 3, "missing field `up`"),
        (edit("fov_y_deg", "fov_y_deg = \"wide\""), 7, "invalid type"),
        (edit("eye", "eye = [0, 1]"), 4, "expected an array of length 3"),
    ] {
        let err = parse(&text).unwrap_err();
        let SceneError::Schema {
            location, message, ..
        } = &err
        else {
            panic!("{text}: {err:?}")
        };
        assert!(message.contains(needle), "{err}");
        assert_eq!(location.map(|l| l.line), Some(line), "{err}");
    }
}

#[test]
fn invalid_values_name_the_field_and_line() {
    for (key, with, field, line) in [
        ("eye", "eye = [0, inf, 3]", "camera.eye", 4),
        ("target", "target = [nan, 1, 0]", "camera.target", 5),
        ("target", "target = [1e39, 1, 0]", "camera.target", 5),
        ("target", "target = [0, 1, 3.5]", "camera.target", 5),
        ("up", "up = [0, 0, 2]", "camera.up", 6),
        ("up", "up = [0, 0, 0]", "camera.up", 6),
        ("fov_y_deg", "fov_y_deg = 0", "camera.fov_y_deg", 7),
        ("fov_y_deg", "fov_y_deg = 180", "camera.fov_y_deg", 7),
        ("fov_y_deg", "fov_y_deg = -30", "camera.fov_y_deg", 7),
        ("fov_y_deg", "fov_y_deg = nan", "camera.fov_y_deg", 7),
        ("kind = \"point\"", "kind = \"spot\"", "lights[0].kind", 9),
        ("position", "corner = [0, 0, 0]", "lights[0].corner", 10),
        ("position", "", "lights[0]", 8),
        ("edge_v", "edge_v = [1, 0, 0]", "lights[1].edge_v", 15),
        ("edge_u", "position = [0, 0, 0]", "lights[1].position", 14),
        ("mesh", "mesh = \"\"", "mesh", 2),
    ] {
        let (got_field, location, reason) = invalid_field(&edit(key, with));
        assert_eq!(got_field, field, "{with}: {reason}");
        assert_eq!(location.map(|l| l.line), Some(line), "{with}: {reason}");
    }
    let (_, _, reason) = invalid_field(&edit("kind = \"point\"", "kind = \"spot\""));
    assert!(reason.contains("unknown light kind \"spot\""), "{reason}");
}

#[test]
fn camera_and_lights_may_be_left_out_but_a_light_list_is_not_empty() {
    let no_lights = GOOD.split("[[lights]]").next().unwrap();
    let d = parse(no_lights).unwrap();
    assert!(d.camera.is_some() && d.lights.is_empty());
    assert_eq!(invalid_field(&format!("lights = []\n{no_lights}")).0, "lights");
    let only_mesh = parse("mesh = \"m.glb\"\n").unwrap();
    assert_eq!(
        only_mesh,
        SceneDescription {
            mesh: PathBuf::from("m.glb"),
            camera: None,
            lights: Vec::new(),
        }
    );
    // Lights without a camera; a camera table without a field is still wrong.
    let lights_only = GOOD.replace("[camera]", "").replace("eye = [0, 1, 3.5]\n", "");
    let lights_only: String = lights_only
        .lines()
        .filter(|l| !["target", "up", "fov_y_deg"].iter().any(|k| l.starts_with(k)))
        .collect::<Vec<_>>()
        .join("\n");
    let d = parse(&lights_only).unwrap();
    assert!(d.camera.is_none() && d.lights.len() == 2, "{d:?}");
    assert!(matches!(parse(&edit("up", "")), Err(SceneError::Schema { .. })));
}

#[test]
fn a_scene_renders_only_with_a_camera_and_a_light() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.obj"), SQUARE).unwrap();
    let toml_path = dir.path().join("scene.toml");
    std::fs::write(&toml_path, "mesh = \"m.obj\"\n").unwrap();
    let file = SceneFile::load(&toml_path).unwrap();
    assert_eq!(
        (file.triangles.len(), file.camera, file.lights.len()),
        (2, None, 0)
    );
    let err = file.into_scene().unwrap_err();
    assert!(
        matches!(&err, SceneError::NoCamera { path } if *path == toml_path),
        "{err}"
    );
    assert!(err.to_string().contains("gives no camera"), "{err}");
    let no_lights = GOOD
        .split("[[lights]]")
        .next()
        .unwrap()
        .replace("mesh.obj", "m.obj");
    std::fs::write(&toml_path, no_lights).unwrap();
    let err = Scene::load(&toml_path).unwrap_err();
    assert!(matches!(err, SceneError::NoLights { .. }), "{err}");
    // A bare mesh loads as a scene file of triangles alone.
    let file = SceneFile::load(dir.path().join("m.obj")).unwrap();
    assert_eq!(
        (file.triangles.len(), file.camera, file.lights.len()),
        (2, None, 0)
    );
    let err = Scene::load(dir.path().join("m.obj")).unwrap_err();
    assert!(matches!(err, SceneError::NoCamera { .. }), "{err}");
}

#[test]
fn mesh_formats_follow_the_extension_and_anything_else_is_obj() {
    for (name, format, bare) in [
        ("a.obj", MeshFormat::Obj, true),
        ("a.OBJ", MeshFormat::Obj, true),
        ("a.gltf", MeshFormat::Gltf, true),
        ("dir/a.GLB", MeshFormat::Gltf, true),
        ("a.txt", MeshFormat::Obj, false),
        ("scene.toml", MeshFormat::Obj, false),
        ("glb", MeshFormat::Obj, false),
    ] {
        assert_eq!(MeshFormat::of(name), format, "{name}");
        assert_eq!(MeshFormat::is_mesh(name), bare, "{name}");
    }
}

#[test]
fn cameras_and_lights_made_in_code_are_checked_as_the_file_checks_them() {
    let field = |r: Result<Camera, ValueError>| r.unwrap_err().field;
    let y = Camera::DEFAULT_UP;
    assert!(Camera::new([0.0, 0.0, 5.0], [0.0; 3], y, 60.0).is_ok());
    assert_eq!(field(Camera::new([0.0, f64::NAN, 5.0], [0.0; 3], y, 60.0)), "eye");
    assert_eq!(field(Camera::new([0.0; 3], [1e39, 0.0, 0.0], y, 60.0)), "target");
    assert_eq!(field(Camera::new([0.0; 3], [0.0; 3], y, 60.0)), "target");
    assert_eq!(field(Camera::new([0.0, 5.0, 0.0], [0.0; 3], y, 60.0)), "up");
    assert_eq!(
        field(Camera::new([0.0, 0.0, 5.0], [0.0; 3], y, 180.0)),
        "fov_y_deg"
    );
    assert!(Light::point([1.0, 2.0, 3.0]).is_ok());
    assert_eq!(
        Light::point([f64::INFINITY, 0.0, 0.0]).unwrap_err().field,
        "position"
    );
    let x = [1.0, 0.0, 0.0];
    assert!(Light::quad([0.0; 3], x, [0.0, 0.0, 1.0]).is_ok());
    let err = Light::quad([0.0; 3], x, [2.0, 0.0, 0.0]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "edge_v: is zero or parallel to edge_u: the quad has no area"
    );
}

#[test]
fn the_default_view_looks_at_the_middle_of_the_mesh_from_in_front_and_above() {
    let tris = [
        Triangle::new([0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [4.0, 2.0, 0.0]),
        Triangle::new([0.0, 0.0, -4.0], [0.0, 2.0, -4.0], [4.0, 2.0, -4.0]),
    ];
    let c = Camera::framing(&tris).unwrap();
    // Box [0, 4] × [0, 2] × [-4, 0]: centre (2, 1, -2), half-diagonal 3.
    assert_eq!(c.target, [2.0, 1.0, -2.0]);
    assert_eq!(c.eye, [2.0, 4.0, 4.0]);
    assert_eq!(
        (c.up, c.fov_y_deg),
        (Camera::DEFAULT_UP, Camera::DEFAULT_FOV_Y_DEG)
    );
    // Every vertex is inside the view cone.
    let forward = (dvec(c.target) - dvec(c.eye)).normalize();
    let half = (c.fov_y_deg / 2.0).to_radians();
    for v in tris.iter().flat_map(|t| t.v) {
        let to = (DVec3::from(v.map(f64::from)) - dvec(c.eye)).normalize();
        assert!(to.dot(forward) > half.cos(), "{v:?}");
    }
    // A mesh of one point, and no mesh: a view of unit size.
    let point = [Triangle::new([1.0; 3], [1.0; 3], [1.0; 3])];
    assert_eq!(Camera::framing(&point).unwrap().eye, [1.0, 2.0, 3.0]);
    assert_eq!(Camera::framing(&[]).unwrap().target, [0.0; 3]);
    // Near the coordinate limit the eye would leave single precision.
    let far = [Triangle::new([-MAX_COORDINATE; 3], [MAX_COORDINATE; 3], [0.0; 3])];
    assert_eq!(Camera::framing(&far).unwrap_err().field, "eye");
}

#[test]
fn obj_faces_come_out_in_file_order_fan_triangulated() {
    let obj = "\
mtllib missing.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0
g first
usemtl a
f 1 2 3 4
f 2 5 3
o second
usemtl b
v 3 0 0
v 3 1 0
f 2/1 5/1 -2 -1 3
f -3 -2 -1
";
    let tris = parse_obj(obj.as_bytes(), Path::new("m.obj")).unwrap();
    let (a, b, c, d, e, f, g) = (
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [2.0, 0.0, 0.0],
        [3.0, 0.0, 0.0],
        [3.0, 1.0, 0.0],
    );
    let expected = [
        // Quad 1 2 3 4: (v0, v1, v2), (v0, v2, v3).
        [a, b, c],
        [a, c, d],
        [b, e, c],
        // Pentagon 2 5 6 7 3 (negative indices are relative): fanned from v0.
        [b, e, f],
        [b, f, g],
        [b, g, c],
        [e, f, g],
    ];
    assert_eq!(tris.iter().map(|t| t.v).collect::<Vec<_>>(), expected);
}

#[test]
fn points_lines_and_short_faces_are_not_triangles() {
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\np 1\nl 1 2\nf 1 2\nf 1\nf 1 2 3\n";
    let tris = parse_obj(obj.as_bytes(), Path::new("m.obj")).unwrap();
    assert_eq!(tris.len(), 1);
    let err = parse_obj("v 0 0 0\nv 1 0 0\nl 1 2\n".as_bytes(), Path::new("m.obj")).unwrap_err();
    assert!(matches!(err, SceneError::EmptyMesh { .. }), "{err}");
    let err = parse_obj("# nothing\n".as_bytes(), Path::new("m.obj")).unwrap_err();
    assert_eq!(err.to_string(), "m.obj: the mesh has no triangles");
}

#[test]
fn obj_errors_say_where() {
    let obj = |text: &str| parse_obj(text.as_bytes(), Path::new("m.obj")).unwrap_err();
    let err = obj("v 0 0 0\nv 1 0 0\nv 1 x 0\nf 1 2 3\n");
    assert!(
        matches!(
            err,
            SceneError::Obj {
                location: ObjLocation::Line(3),
                problem: ObjProblem::Position,
                ..
            }
        ),
        "{err:?}"
    );
    assert_eq!(err.to_string(), "m.obj: line 3: position parse error");
    // Not text: say so, not "read error".
    let err = parse_obj(
        &b"v 0 0 0\nv 1 0 0\nv 0 1 \xff\xfe\nf 1 2 3\n"[..],
        Path::new("m.obj"),
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "m.obj: line 3: not UTF-8 text (is it an OBJ file?)"
    );
    // A UTF-8 byte-order mark before the first line is skipped.
    let bom = parse_obj(
        &b"\xEF\xBB\xBFv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"[..],
        Path::new("m.obj"),
    );
    assert_eq!(bom.unwrap().len(), 1);
    // A directory as the mesh.
    let dir = tempfile::tempdir().unwrap();
    let err = load_obj(dir.path()).unwrap_err();
    assert!(
        err.to_string().ends_with("it is a directory, not a file"),
        "{err}"
    );
    // The last line, without a newline.
    let err = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x");
    assert!(
        matches!(
            err,
            SceneError::Obj {
                location: ObjLocation::Line(4),
                ..
            }
        ),
        "{err:?}"
    );
    // tobj finds an out-of-range index only when it closes the group.
    let err = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\nf 1 2 3\ng next\nf 1 2 3\n");
    assert!(
        matches!(
            err,
            SceneError::Obj {
                location: ObjLocation::GroupEndingAt(6),
                problem: ObjProblem::FaceVertexOutOfBounds,
                ..
            }
        ),
        "{err:?}"
    );
    let err = obj("v 0 0 0\nf 0 0 0\n");
    assert!(
        matches!(
            err,
            SceneError::ObjIndex {
                line: 2,
                index: 0,
                ..
            }
        ),
        "{err:?}"
    );
    let err = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv inf 0 0\nf 1 2 3\nf 1 2 4\n");
    assert!(
        matches!(err, SceneError::NonFiniteVertex { triangle: 1, .. }),
        "{err:?}"
    );
    // Finite but beyond ±f32::MAX/2, where differences overflow; the
    // limit itself loads.
    let err = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv -3.4e38 0 0\nf 1 2 3\nf 1 2 4\n");
    assert!(
        matches!(
            err,
            SceneError::VertexOutOfRange {
                triangle: 1,
                vertex: [x, 0.0, 0.0],
                ..
            } if x == -3.4e38
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("beyond ±1.7014117e38"), "{err}");
    let limit = format!("v 0 0 0\nv {MAX_COORDINATE:e} 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(parse_obj(limit.as_bytes(), Path::new("m.obj")).is_ok());
    // Not UTF-8.
    let err = parse_obj(&b"v 0 0 0\n\xff\n"[..], Path::new("m.obj")).unwrap_err();
    assert!(matches!(err, SceneError::ObjNotUtf8 { line: 2, .. }), "{err:?}");
}

#[test]
fn face_indices_tobj_would_overflow_on_are_errors_naming_the_line() {
    let obj = |text: &str| parse_obj(text.as_bytes(), Path::new("m.obj"));
    let head = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\n";
    // Relative indices that stay in range are fine.
    assert_eq!(
        obj(&format!("{head}f -3/-1/-1 -2/-1/-1 -1/-1/-1\n"))
            .unwrap()
            .len(),
        1
    );
    // The fuzzer's find: a relative normal index before the first normal.
    let err = obj(&format!("{head}f -3//1 -2//-11 -1//1\n")).unwrap_err();
    assert_eq!(
        err.to_string(),
        "m.obj: line 6: face index -11 refers to no normal (1 defined so far)"
    );
    for face in [
        "f 1/-2 2/1 3/1",
        "f 1//9223372036854775807 2//1 3//1",
        "f 1/4294967296 2/1 3/1",
        "f -4 -3 -2",
    ] {
        let err = obj(&format!("{head}{face}\n")).unwrap_err();
        assert!(
            matches!(err, SceneError::ObjIndex { line: 6, .. }),
            "{face}: {err:?}"
        );
    }
    // A vertex without a position index is tobj's own (checked) error.
    let err = obj(&format!("{head}f //1 2//1 3//1\n")).unwrap_err();
    assert!(matches!(err, SceneError::Obj { .. }), "{err:?}");
    // Nothing after the bad line reaches tobj.
    let err = obj(&format!("{head}f 1//-5 2//1 3//1\nv oops\n")).unwrap_err();
    assert!(matches!(err, SceneError::ObjIndex { .. }), "{err:?}");
}

#[test]
fn loads_files_relative_to_the_description() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("meshes")).unwrap();
    std::fs::write(dir.path().join("meshes/sq.obj"), SQUARE).unwrap();
    let toml_path = dir.path().join("scene.toml");
    std::fs::write(&toml_path, edit("mesh", "mesh = \"meshes/sq.obj\"")).unwrap();
    let scene = Scene::load(&toml_path).unwrap();
    assert_eq!(scene.triangles.len(), 2);
    assert_eq!(scene.lights.len(), 2);
    assert_eq!(scene.bounds_diagonal(), 2f64.sqrt());
    let text = std::fs::read_to_string(&toml_path).unwrap();
    assert_eq!(Scene::from_toml_str(&text, dir.path()).unwrap(), scene);
    assert_eq!(Scene::from_toml_and_obj_str(&text, SQUARE).unwrap(), scene);

    // Missing mesh, missing description; both name the file.
    std::fs::write(&toml_path, GOOD).unwrap();
    let err = Scene::load(&toml_path).unwrap_err();
    assert!(matches!(err, SceneError::MeshRead { .. }), "{err:?}");
    assert!(err.to_string().contains("mesh.obj"), "{err}");
    let err = Scene::load(dir.path().join("nope.toml")).unwrap_err();
    assert!(matches!(err, SceneError::Read { .. }), "{err:?}");
    assert!(err.to_string().contains("nope.toml"), "{err}");
    // Errors in the description name it.
    std::fs::write(&toml_path, "mesh = 3").unwrap();
    let err = Scene::load(&toml_path).unwrap_err();
    assert!(
        err.to_string()
            .starts_with(&format!("{}:1:", toml_path.display())),
        "{err}"
    );
}
