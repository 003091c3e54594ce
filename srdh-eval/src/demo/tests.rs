//! The demo scene's tests: its size, its geometry, its lights and camera,
//! its occlusion and its exports.

use super::*;
use rayon::prelude::*;
use srdh_core::{occluded_brute_force, PreparedRay, Ray};

fn bounds(triangles: &[Triangle]) -> (Vec3, Vec3) {
    triangles
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), t| {
            (lo.min(Vec3::from(t.min())), hi.max(Vec3::from(t.max())))
        })
}

fn inside_room(p: Vec3, margin: f32) -> bool {
    p.cmpgt(Vec3::splat(margin)).all() && p.cmplt(ROOM - Vec3::splat(margin)).all()
}

fn light_position(light: &Light) -> Vec3 {
    match *light {
        Light::Point { position } => DVec3::from(position).as_vec3(),
        Light::Quad {
            corner,
            edge_u,
            edge_v,
        } => (DVec3::from(corner) + 0.5 * (DVec3::from(edge_u) + DVec3::from(edge_v))).as_vec3(),
    }
}

/// Occlusion of the shadow rays of an `n × n` image, made as FORMATS.md
/// says, all by brute force: (occluded, total) per light.
fn shadow_ray_occlusion(scene: &Scene, n: u32) -> Vec<(usize, usize)> {
    let tris = &scene.triangles;
    let (lo, hi) = bounds(tris);
    let scale = (hi - lo).length();
    let cam = scene.camera;
    let eye = DVec3::from(cam.eye).as_vec3();
    let forward = (DVec3::from(cam.target).as_vec3() - eye).normalize();
    let right = forward.cross(DVec3::from(cam.up).as_vec3()).normalize();
    let up = right.cross(forward);
    let tan = (0.5 * cam.fov_y_deg).to_radians().tan() as f32;
    let lights: Vec<Vec3> = scene.lights.iter().map(light_position).collect();
    let per_pixel: Vec<Option<Vec<bool>>> = (0..n * n)
        .into_par_iter()
        .map(|p| {
            let (px, py) = (p % n, p / n);
            let sx = (2.0 * (px as f32 + 0.5) / n as f32 - 1.0) * tan;
            let sy = (1.0 - 2.0 * (py as f32 + 0.5) / n as f32) * tan;
            let dir = forward + sx * right + sy * up;
            let prepared = PreparedRay::new(&Ray::new(eye.to_array(), dir.to_array(), 0.0, f32::INFINITY));
            let (t, hit) = tris
                .iter()
                .filter_map(|tri| tri.intersect(&prepared).map(|t| (t, tri)))
                .min_by(|a, b| a.0.total_cmp(&b.0))?;
            let [a, b, c] = hit.v.map(Vec3::from);
            let mut normal = (b - a).cross(c - a).normalize();
            if normal.dot(dir) > 0.0 {
                normal = -normal;
            }
            let origin = eye + t * dir + 1e-4 * scale * normal;
            Some(
                lights
                    .iter()
                    .map(|&l| {
                        let ray = Ray::new(origin.to_array(), (l - origin).to_array(), 0.0, 1.0 - 1e-4);
                        occluded_brute_force(tris, &ray)
                    })
                    .collect(),
            )
        })
        .collect();
    (0..lights.len())
        .map(|l| {
            let hits = per_pixel.iter().flatten();
            (hits.clone().filter(|o| o[l]).count(), hits.count())
        })
        .collect()
}

#[test]
fn triangle_count_is_in_the_intended_range() {
    let n = demo_scene().triangles.len();
    println!("demo scene: {n} triangles");
    assert!((30_000..=120_000).contains(&n), "{n} triangles");
}

#[test]
fn triangles_are_finite_and_have_nonzero_area() {
    for (i, t) in demo_scene().triangles.iter().enumerate() {
        assert!(t.is_finite(), "triangle {i}: {t:?}");
        // Nonzero in f32, where traversal works, and not merely rounding
        // noise: at least a square millimetre's hundredth.
        let [a, b, c] = t.v.map(Vec3::from);
        assert!(
            (b - a).cross(c - a).length() > 0.0,
            "triangle {i} is degenerate: {t:?}"
        );
        let [a, b, c] = t.v.map(|v| glam::DVec3::from(v.map(f64::from)));
        let area = 0.5 * (b - a).cross(c - a).length();
        assert!(area > 1e-8, "triangle {i} has area {area:e}: {t:?}");
    }
}

#[test]
fn lights_and_camera_are_inside_the_room() {
    let scene = demo_scene();
    assert!((2..=3).contains(&scene.lights.len()));
    for light in &scene.lights {
        assert!(matches!(light, Light::Point { .. }));
        assert!(inside_room(light_position(light), 0.01), "{light:?}");
    }
    assert!(inside_room(DVec3::from(scene.camera.eye).as_vec3(), 0.1));
    assert!(inside_room(DVec3::from(scene.camera.target).as_vec3(), 0.1));
    assert_eq!(scene.camera.fov_y_deg, 60.0);
    // The walls are the mesh's outer limits, except the window reveal.
    let (lo, hi) = bounds(&scene.triangles);
    assert_eq!(lo, Vec3::ZERO);
    assert!(hi.cmple(ROOM + vec3(0.21, 0.0, 0.0)).all(), "{hi}");
}

#[test]
fn the_scene_is_deterministic() {
    assert_eq!(demo_scene(), demo_scene());
}

/// Each shaded bulb sees out through its shade's opening and is blocked
/// sideways by the shade; the cove light escapes along the wall and is
/// hidden from the room by the headboard.
#[test]
fn lights_see_out_only_where_intended() {
    let scene = demo_scene();
    let blocked = |from: Vec3, to: Vec3| {
        occluded_brute_force(
            &scene.triangles,
            &Ray::new(from.to_array(), (to - from).to_array(), 0.0, 1.0),
        )
    };
    let cases = [
        (TABLE_LAMP_LIGHT.as_vec3(), Vec3::Y * 0.5, Vec3::X * 0.5),
        (PENDANT_LIGHT.as_vec3(), Vec3::NEG_Y * 0.5, Vec3::Z * 0.5),
        (HEADBOARD_LIGHT.as_vec3(), Vec3::NEG_X * 0.5, Vec3::Z * 0.5),
    ];
    for (light, open, shut) in cases {
        assert!(
            !blocked(light, light + open),
            "{light} cannot see out along {open}"
        );
        assert!(blocked(light, light + shut), "{light} is not hidden along {shut}");
    }
    // Straight up, the socket and the bell's closed top are in the way.
    let pendant = PENDANT_LIGHT.as_vec3();
    assert!(blocked(pendant, pendant + Vec3::Y * 0.5));
}

/// Brute force over a coarse image: the share of shadow rays that are
/// blocked must be in the band that makes this a high-occlusion scene
/// (the paper's Bedroom is 93%), and every light must matter.
#[test]
fn shadow_rays_from_the_camera_are_mostly_occluded() {
    let n = 32;
    let per_light = shadow_ray_occlusion(&demo_scene(), n);
    let (occ, total) = per_light
        .iter()
        .fold((0, 0), |(o, t), &(lo, lt)| (o + lo, t + lt));
    let fraction = occ as f64 / total as f64;
    for (i, &(o, t)) in per_light.iter().enumerate() {
        println!(
            "light {i}: {o}/{t} occluded ({:.1}%)",
            100.0 * o as f64 / t as f64
        );
        assert!(o < t, "light {i} lights nothing the camera sees");
    }
    println!(
        "{n}x{n}: {occ}/{total} shadow rays occluded ({:.1}%)",
        100.0 * fraction
    );
    assert!(total > (n * n) as usize, "too few primary hits: {total}");
    assert!((0.75..=0.95).contains(&fraction), "occluded fraction {fraction}");
}

#[test]
fn obj_export_round_trips_exactly() {
    let triangles = &demo_scene().triangles[..2000];
    let mut bytes = Vec::new();
    write_obj(triangles, &mut bytes).unwrap();
    let text = String::from_utf8(bytes).unwrap();
    let mut vertices: Vec<[f32; 3]> = Vec::new();
    let mut read = Vec::new();
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let v: Vec<f32> = words.map(|w| w.parse().unwrap()).collect();
                vertices.push([v[0], v[1], v[2]]);
            }
            Some("f") => {
                let f: Vec<usize> = words.map(|w| w.parse().unwrap()).collect();
                assert_eq!(f.len(), 3);
                read.push(Triangle::new(
                    vertices[f[0] - 1],
                    vertices[f[1] - 1],
                    vertices[f[2] - 1],
                ));
            }
            _ => {}
        }
    }
    assert_eq!(read, triangles);
    assert!(vertices.len() < 3 * triangles.len(), "vertices are shared");
}

#[test]
fn toml_export_describes_the_camera_and_lights() {
    let scene = demo_scene();
    let text = demo_scene_toml("bed \"room\".obj");
    let value: toml::Value = toml::from_str(&text).unwrap();
    assert_eq!(value["mesh"].as_str(), Some("bed \"room\".obj"));
    let floats = |v: &toml::Value| -> [f64; 3] {
        let a = v.as_array().unwrap();
        assert_eq!(a.len(), 3);
        [0, 1, 2].map(|i| a[i].as_float().unwrap())
    };
    let cam = &value["camera"];
    assert_eq!(floats(&cam["eye"]), scene.camera.eye);
    assert_eq!(floats(&cam["target"]), scene.camera.target);
    assert_eq!(floats(&cam["up"]), scene.camera.up);
    assert_eq!(cam["fov_y_deg"].as_float().unwrap(), scene.camera.fov_y_deg);
    let lights = value["lights"].as_array().unwrap();
    assert_eq!(lights.len(), scene.lights.len());
    for (l, want) in lights.iter().zip(&scene.lights) {
        assert_eq!(l["kind"].as_str(), Some("point"));
        assert_eq!(
            Light::Point {
                position: floats(&l["position"])
            },
            *want
        );
    }
}
