//! What `srdh bake` bakes from: a bare mesh (OBJ or glTF) with `--light`
//! and an optional `--camera`, or with `--train-rays`; a `scene.toml` whose
//! mesh is glTF; a `scene.toml` without a camera. Each blob answers as brute
//! force over the triangles the mesh places, and each missing piece is a
//! one-line error that says what to give.

use serde_json::json;
use srdh_build::bake::{bake, BakeConfig};
use srdh_build::blob::{encode_blob, read_blob};
use srdh_build::gltf::glb_bytes;
use srdh_build::rayfile::{read_rays, write_rays};
use srdh_build::raygen::shadow_rays;
use srdh_build::sah::{build_sah, SahConfig};
use srdh_build::scene::{load_obj, Camera, Light, Scene};
use srdh_core::{occluded, occluded_brute_force, BvhView, Ray, Triangle};
use std::path::Path;

#[macro_use]
mod support;
use support::{fails, ok, tree_of, tree_of_bytes, TempFiles, TOML};

/// A floor at y = 0 and, above its middle, a panel that shadows it.
const OBJ: &str = "\
v -2 0 -2
v 2 0 -2
v 2 0 2
v -2 0 2
f 1 2 3 4
v -0.5 2 -0.5
v 0.5 2 -0.5
v 0.5 2 0.5
v -0.5 2 0.5
f 5 6 7 8
";

/// The same floor and panel as a GLB whose nodes place them: a root
/// raised by 1 with two children, the floor lowered by 1 (an indexed
/// triangle list), the panel raised by 1 and halved in x and z (a
/// non-indexed fan of a 2 × 2 square).
fn glb() -> Vec<u8> {
    let floor: [[f32; 3]; 4] = [
        [-2.0, 0.0, -2.0],
        [2.0, 0.0, -2.0],
        [2.0, 0.0, 2.0],
        [-2.0, 0.0, 2.0],
    ];
    let panel: [[f32; 3]; 4] = [
        [-1.0, 0.0, -1.0],
        [1.0, 0.0, -1.0],
        [1.0, 0.0, 1.0],
        [-1.0, 0.0, 1.0],
    ];
    let mut bin: Vec<u8> = floor
        .iter()
        .chain(&panel)
        .flatten()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    bin.extend([0u16, 1, 2, 0, 2, 3].iter().flat_map(|i| i.to_le_bytes()));
    let position = |view: usize| {
        json!({"bufferView": view, "componentType": 5126, "count": 4, "type": "VEC3",
               "min": [-2, 0, -2], "max": [2, 0, 2]})
    };
    let document = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"translation": [0, 1, 0], "children": [1, 2]},
            {"mesh": 0, "translation": [0, -1, 0]},
            {"mesh": 1, "translation": [0, 1, 0], "scale": [0.5, 1, 0.5]},
        ],
        "meshes": [
            {"name": "floor", "primitives": [{"attributes": {"POSITION": 0}, "indices": 2}]},
            {"name": "panel", "primitives": [{"attributes": {"POSITION": 1}, "mode": 6}]},
        ],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 48},
            {"buffer": 0, "byteOffset": 96, "byteLength": 12},
        ],
        "accessors": [position(0), position(1),
                      {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}],
    });
    glb_bytes(&document.to_string(), &bin).unwrap()
}

/// The world-space triangles of [`glb`], worked out by hand: the floor's
/// list, then the panel's fan (1, 2, 0), (2, 3, 0).
fn glb_triangles() -> Vec<Triangle> {
    let f = [
        [-2.0, 0.0, -2.0],
        [2.0, 0.0, -2.0],
        [2.0, 0.0, 2.0],
        [-2.0, 0.0, 2.0],
    ];
    let p = [
        [-0.5, 2.0, -0.5],
        [0.5, 2.0, -0.5],
        [0.5, 2.0, 0.5],
        [-0.5, 2.0, 0.5],
    ];
    vec![
        Triangle::new(f[0], f[1], f[2]),
        Triangle::new(f[0], f[2], f[3]),
        Triangle::new(p[1], p[2], p[0]),
        Triangle::new(p[2], p[3], p[0]),
    ]
}

/// Shadow rays from a grid of floor points to a light above: some pass the
/// panel, some hit it.
fn floor_rays() -> Vec<Ray> {
    let light = [0.2f32, 4.0, 0.1];
    (0..100)
        .map(|i| {
            let from = [(i % 10) as f32 * 0.4 - 1.8, 1e-3, (i / 10) as f32 * 0.4 - 1.8];
            let to_light = [light[0] - from[0], light[1] - from[1], light[2] - from[2]];
            Ray::new(from, to_light, 0.0, 1.0 - 1e-4)
        })
        .collect()
}

/// The blob at `path` answers every ray as brute force over `triangles`,
/// and holds exactly them; some rays are blocked and some not.
fn assert_answers(blob: &Path, triangles: &[Triangle], rays: &[Ray]) {
    let bytes = read_blob(blob).unwrap();
    let view = BvhView::from_bytes(&bytes).unwrap();
    let sorted = |t: &[Triangle]| {
        let mut v: Vec<[[u32; 3]; 3]> = t.iter().map(|t| t.v.map(|p| p.map(f32::to_bits))).collect();
        v.sort_unstable();
        v
    };
    assert_eq!(sorted(view.triangles()), sorted(triangles));
    let blocked = rays
        .iter()
        .map(|r| {
            assert_eq!(occluded(&view, r), occluded_brute_force(triangles, r), "{r:?}");
            occluded(&view, r)
        })
        .filter(|&b| b)
        .count();
    assert!(
        (1..rays.len()).contains(&blocked),
        "{blocked} of {} blocked",
        rays.len()
    );
}

/// A folder holding the OBJ, the GLB and the floor's rays.
fn dir() -> TempFiles {
    let files = TempFiles::new();
    files.write("mesh.obj", OBJ);
    files.write("mesh.glb", glb());
    write_rays(files.path("floor.rays"), &floor_rays()).unwrap();
    files
}

#[test]
fn a_bare_obj_bakes_with_a_light_from_the_default_view_or_a_given_camera() {
    let d = dir();
    let (mesh, blob) = (d.path("mesh.obj"), d.path("obj.srdh"));
    let out = ok(args![
        "bake",
        mesh,
        "--method",
        "srdh",
        "--light",
        "0.2,4,0.1",
        "--train-res",
        "8",
        "-o",
        blob
    ]);
    assert!(
        out.contains("training rays from the 8×8 pre-render (camera at ("),
        "{out}"
    );
    // The library's bake of the mesh seen from its default view.
    let triangles = load_obj(&mesh).unwrap();
    let scene = Scene {
        camera: Camera::framing(&triangles).unwrap(),
        lights: vec![Light::point([0.2, 4.0, 0.1]).unwrap()],
        triangles,
    };
    let config = BakeConfig {
        train_res: 8,
        ..BakeConfig::default()
    };
    // The CLI's blob records its preset too: the trees are compared.
    let library = encode_blob(bake(&scene, &config).unwrap().view()).unwrap();
    assert_eq!(tree_of(&blob), tree_of_bytes(&library));
    assert_answers(&blob, &scene.triangles, &floor_rays());
    let rendered = shadow_rays(
        &scene,
        &build_sah(&scene.triangles, &SahConfig::default()).unwrap().view(),
        16,
        0,
    );
    assert_answers(&blob, &scene.triangles, &rendered);

    // A given camera (with an up hint) and two lights, one a quad.
    let out = ok(args![
        "bake",
        mesh,
        "--method",
        "srdh",
        "--camera",
        "0,3,6,0,0,0,0,1,0",
        "--light",
        "0.2,4,0.1",
        "--light=-1,3.5,-1,0.8,0,0,0,0,0.8",
        "--train-res",
        "8",
        "-o",
        blob
    ]);
    assert!(!out.contains("camera at"), "{out}");
    let scene = Scene {
        camera: Camera::new([0.0, 3.0, 6.0], [0.0; 3], Camera::DEFAULT_UP, 60.0).unwrap(),
        lights: vec![
            Light::point([0.2, 4.0, 0.1]).unwrap(),
            Light::quad([-1.0, 3.5, -1.0], [0.8, 0.0, 0.0], [0.0, 0.0, 0.8]).unwrap(),
        ],
        ..scene
    };
    // The CLI's blob records its preset too: the trees are compared.
    let library = encode_blob(bake(&scene, &config).unwrap().view()).unwrap();
    assert_eq!(tree_of(&blob), tree_of_bytes(&library));
}

#[test]
fn a_bare_glb_bakes_on_given_rays_and_places_its_nodes() {
    let d = dir();
    let blob = d.path("glb.srdh");
    let out = ok(args![
        "bake",
        d.path("mesh.glb"),
        "--method",
        "srdh",
        "--train-rays",
        d.path("floor.rays"),
        "-o",
        blob
    ]);
    assert!(out.contains("\n  4 triangles, "), "{out}");
    assert!(
        out.contains(&format!(
            "training rays from {}: 100 rays",
            d.path("floor.rays").display()
        )),
        "{out}"
    );
    assert_answers(&blob, &glb_triangles(), &floor_rays());
    // The OBJ of the same surfaces (its panel split along the other
    // diagonal) answers the same.
    let obj = d.path("obj.srdh");
    ok(args![
        "bake",
        d.path("mesh.obj"),
        "--train-rays",
        d.path("floor.rays"),
        "-o",
        obj
    ]);
    assert_answers(&obj, &load_obj(d.path("mesh.obj")).unwrap(), &floor_rays());
    let answers = |blob: &Path| {
        let bytes = read_blob(blob).unwrap();
        let view = BvhView::from_bytes(&bytes).unwrap();
        floor_rays()
            .iter()
            .map(|r| occluded(&view, r))
            .collect::<Vec<_>>()
    };
    assert_eq!(answers(&obj), answers(&blob));
    // And `srdh trace` agrees with the library.
    let occ = d.path("glb.occ");
    ok(args![
        "trace",
        blob,
        d.path("floor.rays"),
        "-o",
        occ,
        "--passes",
        "1"
    ]);
    let expected: Vec<u8> = floor_rays()
        .iter()
        .map(|r| u8::from(occluded_brute_force(&glb_triangles(), r)))
        .collect();
    assert_eq!(std::fs::read(&occ).unwrap(), expected);
}

#[test]
fn a_scene_toml_without_a_camera_bakes_on_given_rays_and_with_sah() {
    let d = dir();
    let toml = d.write("scene.toml", "mesh = \"mesh.glb\"\n");
    let blob = d.path("toml.srdh");
    ok(args![
        "bake",
        toml,
        "--train-rays",
        d.path("floor.rays"),
        "-o",
        blob
    ]);
    assert_answers(&blob, &glb_triangles(), &floor_rays());
    // The bare mesh bakes the same blob from the same rays.
    let bare = d.path("bare.srdh");
    ok(args![
        "bake",
        d.path("mesh.glb"),
        "--train-rays",
        d.path("floor.rays"),
        "-o",
        bare
    ]);
    assert_eq!(std::fs::read(&blob).unwrap(), std::fs::read(&bare).unwrap());
    // An SAH tree needs no rays, so no camera or lights.
    let sah = d.path("sah.srdh");
    ok(args!["bake", toml, "--method", "sah", "-o", sah]);
    assert_answers(&sah, &glb_triangles(), &floor_rays());
    // A camera alone lets the pre-render run with --light.
    let out = ok(args![
        "bake",
        toml,
        "--method",
        "srdh",
        "--camera",
        "0,3,6,0,0,0",
        "--light",
        "0,4,0",
        "--train-res",
        "8",
        "-o",
        blob
    ]);
    assert!(out.contains("8×8 pre-render: "), "{out}");
}

#[test]
fn a_bake_that_must_render_says_what_is_missing() {
    let d = dir();
    let out = d.path("x.srdh");
    let only_mesh = d.write("only-mesh.toml", "mesh = \"mesh.glb\"\n");
    fails(
        args!["bake", only_mesh, "-o", out],
        &[
            "only-mesh.toml gives no camera to render training rays from",
            "give --camera EYE,TARGET and --light X,Y,Z, or --train-rays FILE",
        ],
    );
    let lit = d.write(
        "lit.toml",
        "mesh = \"mesh.obj\"\n[[lights]]\nkind = \"point\"\nposition = [0, 4, 0]\n",
    );
    fails(
        args!["bake", lit, "--method", "ordered", "-o", out],
        &[
            "lit.toml gives no camera",
            "give --camera EYE,TARGET, or --train-rays FILE",
        ],
    );
    fails(
        args!["bake", only_mesh, "--camera", "0,3,6,0,0,0", "-o", out],
        &["gives no lights", "give --light X,Y,Z, or --train-rays FILE"],
    );
    // A bare mesh has a default view, but no light.
    fails(
        args!["bake", d.path("mesh.obj"), "-o", out],
        &["mesh.obj gives no lights", "--light X,Y,Z", "--train-rays"],
    );
    // Commands that always render need a camera from the file.
    fails(
        args!["rays", only_mesh, "-o", d.path("x.rays")],
        &["only-mesh.toml gives no camera", "[camera]"],
    );
    fails(
        args!["rays", d.path("mesh.glb"), "-o", d.path("x.rays")],
        &["mesh.glb gives no camera"],
    );
    // Options that contradict one another, and values no camera or light has.
    for (extra, needles) in [
        (
            &["--method", "sah", "--light", "0,4,0"][..],
            &["--method sah renders no rays"][..],
        ),
        (&["--light", "1,2"], &["2 numbers", "X,Y,Z"]),
        (&["--light", "0,inf,0"], &["position", "not finite"]),
        (&["--light", "0,0,0,1,0,0,2,0,0"], &["edge_v", "no area"]),
        (
            &["--camera", "0,5,0,0,0,0", "--light", "0,4,0"],
            &["vertical", "UX,UY,UZ"],
        ),
        (
            &["--camera", "1,1,1,1,1,1", "--light", "0,4,0"],
            &["target", "equals the eye"],
        ),
        (&["--camera", "0,1,x,0,0,0"], &["\"x\" is not a number"]),
        (
            &["--camera", "0,3,6,0,0,0", "--train-rays", "floor.rays"],
            &["cannot be used with"],
        ),
    ] {
        let mesh = d.path("mesh.obj");
        let mut a: Vec<&std::ffi::OsStr> = args!["bake", mesh, "-o", out].to_vec();
        a.extend(extra.iter().map(std::ffi::OsStr::new));
        fails(&a, needles);
    }
    assert!(!out.exists());
}

#[test]
fn a_broken_gltf_is_a_one_line_error_naming_the_place() {
    let d = dir();
    let out = d.path("x.srdh");
    // The panel as lines.
    let glb = glb();
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let text = std::str::from_utf8(&glb[20..20 + json_len]).unwrap();
    let lines = text.replace("\"mode\":6", "\"mode\":1");
    assert_ne!(lines, text);
    let bin_start = 20 + json_len + 8;
    let broken = d.write(
        "lines.glb",
        glb_bytes(lines.trim_end(), &glb[bin_start..]).unwrap(),
    );
    fails(
        args!["bake", broken, "--method", "sah", "-o", out],
        &["lines.glb: mesh 1 (\"panel\"), primitive 0 (placed by node 2): its mode is LINES"],
    );
    let truncated = d.write("truncated.glb", &glb[..glb.len() - 20]);
    fails(
        args!["bake", truncated, "--method", "sah", "-o", out],
        &["truncated.glb: not a valid glTF 2.0 file"],
    );
    // A scene.toml naming a glTF with a missing external buffer.
    d.write(
        "external.gltf",
        text.replace("\"buffers\":[{", "\"buffers\":[{\"uri\":\"gone.bin\","),
    );
    let toml = d.write("external.toml", "mesh = \"external.gltf\"\n");
    fails(
        args!["bake", toml, "--method", "sah", "-o", out],
        &["external.gltf: buffer 0: cannot read", "gone.bin"],
    );
    assert!(!out.exists());
}

#[test]
fn a_gltf_scene_bakes_and_traces_the_brute_force_answers() {
    let d = dir();
    // The CLI tests' fixture setup, with the glTF mesh.
    let scene = d.write("scene.toml", TOML.replace("mesh.obj", "mesh.glb"));
    assert_eq!(Scene::load(&scene).unwrap().triangles, glb_triangles());
    let rays = d.path("eval.rays");
    ok(args!["rays", scene, "--res", "24", "-o", rays]);
    for method in ["sah", "ordered", "srdh"] {
        let blob = d.path(&format!("{method}.srdh"));
        // `--method sah` reads no rays, so takes no --train-res.
        let train_res: &[&std::ffi::OsStr] = if method == "sah" {
            &[]
        } else {
            args!["--train-res", "8"]
        };
        let mut bake = args!["bake", scene, "--method", method, "-o", blob].to_vec();
        bake.extend_from_slice(train_res);
        ok(bake);
        assert_answers(&blob, &glb_triangles(), &read_rays(&rays).unwrap());
        let occ = d.path(&format!("{method}.occ"));
        ok(args!["trace", blob, rays, "-o", occ, "--passes", "1"]);
        let expected: Vec<u8> = read_rays(&rays)
            .unwrap()
            .iter()
            .map(|r| u8::from(occluded_brute_force(&glb_triangles(), r)))
            .collect();
        assert_eq!(std::fs::read(&occ).unwrap(), expected, "{method}");
    }
}
