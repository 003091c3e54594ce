//! The `scene` target: hostile `scene.toml` and OBJ text.

use srdh_build::bake::{bake, BakeConfig};
use srdh_build::blob::encode_blob;
use srdh_build::scene::{parse_obj, Light, Scene, SceneDescription, SceneFile};
use srdh_core::BvhView;
use std::path::Path;

/// Scenes up to this many triangles are also baked.
const MAX_BAKED_TRIANGLES: usize = 512;

/// Input: the text of a `scene.toml`, a NUL byte, the text of an OBJ mesh
/// (no NUL: all of it is the `scene.toml`, the mesh is empty). Invalid UTF-8
/// is replaced for the string entry points; `parse_obj` also reads the raw
/// bytes.
///
/// `SceneDescription::parse`, `parse_obj` and
/// `SceneFile::from_toml_and_obj_str` must return an error (whose message
/// formats) or a valid scene: every number finite, `0 < fov < 180`, at
/// least one triangle, every triangle finite; the combined call succeeds
/// exactly when both parts do, and its scene renders exactly when the
/// description gives a camera and a light. A renderable scene of up to 512
/// triangles must bake (SRDH, a 4×4 training render) into a blob that
/// validates.
pub fn scene(data: &[u8]) {
    let (toml_bytes, obj_bytes) = match data.iter().position(|&b| b == 0) {
        Some(nul) => (&data[..nul], &data[nul + 1..]),
        None => (data, &[][..]),
    };
    let toml = String::from_utf8_lossy(toml_bytes);
    let obj = String::from_utf8_lossy(obj_bytes);

    let description = SceneDescription::parse(&toml, Path::new("scene.toml"));
    match &description {
        Ok(d) => check_description(d),
        Err(e) => drop(e.to_string()),
    }
    for mesh in [
        parse_obj(obj_bytes, Path::new("raw.obj")),
        parse_obj(obj.as_bytes(), Path::new("mesh.obj")),
    ] {
        match mesh {
            Ok(triangles) => assert!(!triangles.is_empty() && triangles.iter().all(|t| t.is_finite())),
            Err(e) => drop(e.to_string()),
        }
    }
    let mesh_ok = parse_obj(obj.as_bytes(), Path::new("mesh.obj")).is_ok();
    match SceneFile::from_toml_and_obj_str(&toml, &obj) {
        Ok(file) => {
            let d = description.expect("a scene whose description was refused");
            assert!(mesh_ok, "a scene whose mesh was refused");
            assert_eq!((file.camera, &file.lights), (d.camera, &d.lights));
            assert!(!file.triangles.is_empty() && file.triangles.iter().all(|t| t.is_finite()));
            let renderable = d.camera.is_some() && !d.lights.is_empty();
            match file.into_scene() {
                Ok(scene) => {
                    assert!(renderable, "a scene without a camera or light renders");
                    if scene.triangles.len() <= MAX_BAKED_TRIANGLES {
                        check_bakes(&scene);
                    }
                }
                Err(e) => {
                    assert!(
                        !renderable,
                        "a scene with a camera and lights does not render: {e}"
                    );
                    drop(e.to_string());
                }
            }
        }
        Err(e) => {
            assert!(
                description.is_err() || !mesh_ok,
                "a valid description and mesh refused: {e}"
            );
            drop(e.to_string());
        }
    }
}

fn finite(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite() && x.abs() <= f64::from(f32::MAX))
}

fn check_description(d: &SceneDescription) {
    if let Some(c) = &d.camera {
        assert!(finite(&c.eye) && finite(&c.target) && finite(&c.up), "{c:?}");
        assert!(
            c.eye != c.target && c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0,
            "{c:?}"
        );
    }
    for light in &d.lights {
        match light {
            Light::Point { position } => assert!(finite(position)),
            Light::Quad {
                corner,
                edge_u,
                edge_v,
            } => assert!(finite(corner) && finite(edge_u) && finite(edge_v)),
        }
    }
}

fn check_bakes(scene: &Scene) {
    let config = BakeConfig {
        train_res: 4,
        ..BakeConfig::default()
    };
    let bvh = bake(scene, &config).unwrap_or_else(|e| panic!("a valid scene does not bake: {e}"));
    let blob = encode_blob(bvh.view()).expect("a baked tree encodes");
    let view = BvhView::from_bytes(&blob).expect("a baked blob validates");
    assert_eq!(view.triangles().len(), scene.triangles.len());
}
