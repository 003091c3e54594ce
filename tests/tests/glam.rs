//! glam conversions: rays, triangles, instance transforms and indexed
//! meshes made from glam types (through srdh-core's re-export) are what
//! the same values as arrays make.

use srdh_build::blob::encode_blob;
use srdh_build::{bake_indexed, indexed_triangles, BakeConfig, IndexError};
use srdh_core::glam::{uvec3, vec3, Affine3A, Mat4, Quat, UVec3, Vec3};
use srdh_core::{Instance, InstanceError, Ray, Triangle};
use srdh_tests::Rng;

fn random_vec3(rng: &mut Rng, scale: f32) -> Vec3 {
    vec3(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5) * scale
}

#[test]
fn rays_from_vec3_are_rays_from_arrays() {
    let ray = Ray::from_vec3(vec3(1.0, 2.0, 3.0), vec3(-4.0, 5.0, -6.0), 0.25, 0.75);
    assert_eq!(ray, Ray::new([1.0, 2.0, 3.0], [-4.0, 5.0, -6.0], 0.25, 0.75));
    // Usable in constants, as `Ray::new` is.
    const RAY: Ray = Ray::from_vec3(Vec3::ZERO, Vec3::Y, 0.0, f32::INFINITY);
    assert_eq!(RAY.dir, [0.0, 1.0, 0.0]);
    assert_eq!(RAY.tmax, f32::INFINITY);
}

#[test]
fn triangles_convert_to_and_from_vec3_both_ways() {
    let mut rng = Rng::new(3);
    for _ in 0..100 {
        let [a, b, c] = [0; 3].map(|_| random_vec3(&mut rng, 10.0));
        let triangle = Triangle::from_vec3(a, b, c);
        assert_eq!(triangle, Triangle::new(a.to_array(), b.to_array(), c.to_array()));
        assert_eq!(Triangle::from([a, b, c]), triangle);
        assert_eq!(triangle.vertices(), [a, b, c]);
        assert_eq!(<[Vec3; 3]>::from(triangle), [a, b, c]);
    }
}

/// An affine transform's instance is the instance of its rows: the same
/// record, so the same rays and bounds, and its transform maps points as
/// glam does.
#[test]
fn instances_from_affine_are_instances_from_rows() {
    let mut rng = Rng::new(5);
    for i in 0..200 {
        let rotation =
            Quat::from_axis_angle(random_vec3(&mut rng, 1.0).normalize_or(Vec3::X), rng.unit() * 6.0);
        let mut scale = vec3(0.5, 0.5, 0.5) + random_vec3(&mut rng, 2.0).abs();
        if i % 3 == 0 {
            scale.y = -scale.y; // a mirror
        }
        let affine = Affine3A::from_scale_rotation_translation(scale, rotation, random_vec3(&mut rng, 50.0));
        let instance = Instance::from_affine(affine, 7).unwrap();
        let m = Mat4::from(affine);
        let rows = [m.row(0), m.row(1), m.row(2)].map(|row| row.to_array());
        assert_eq!(instance, Instance::new(rows, 7).unwrap());
        assert_eq!(instance.prototype(), 7);
        let p = random_vec3(&mut rng, 20.0);
        let mapped = Vec3::from_array(
            instance
                .world_from_object()
                .map(|[a, b, c, t]| a * p.x + b * p.y + c * p.z + t),
        );
        assert!(
            (mapped - affine.transform_point3(p)).length() <= 1e-4 * (1.0 + mapped.length()),
            "{i}"
        );
    }
    // What `Instance::new` refuses, `from_affine` refuses alike.
    let flat = Affine3A::from_scale(vec3(1.0, 0.0, 1.0));
    assert!(matches!(
        Instance::from_affine(flat, 0),
        Err(InstanceError::Singular { .. })
    ));
    let nan = Affine3A::from_translation(vec3(0.0, f32::NAN, 0.0));
    assert_eq!(
        Instance::from_affine(nan, 0).unwrap_err(),
        InstanceError::NonFinite { row: 1, column: 3 }
    );
}

/// A random indexed mesh: positions on a grid with noise, and triangles of
/// random corners.
fn random_mesh(rng: &mut Rng) -> (Vec<Vec3>, Vec<UVec3>) {
    let positions: Vec<Vec3> = (0..200).map(|_| random_vec3(rng, 20.0)).collect();
    let indices = (0..300)
        .map(|_| {
            uvec3(
                rng.below(200) as u32,
                rng.below(200) as u32,
                rng.below(200) as u32,
            )
        })
        .collect();
    (positions, indices)
}

#[test]
fn indexed_meshes_of_glam_types_bake_as_arrays_do() {
    let mut rng = Rng::new(11);
    let (positions, indices) = random_mesh(&mut rng);
    let position_arrays: Vec<[f32; 3]> = positions.iter().map(|p| p.to_array()).collect();
    let index_arrays: Vec<[u32; 3]> = indices.iter().map(|i| i.to_array()).collect();
    let triangles = indexed_triangles(&positions, &indices).unwrap();
    assert_eq!(
        triangles,
        indexed_triangles(&position_arrays, &index_arrays).unwrap()
    );
    assert_eq!(
        triangles[17],
        Triangle::from(indices[17].to_array().map(|i| positions[i as usize]))
    );
    let rays: Vec<Ray> = (0..200)
        .map(|_| Ray::from_vec3(random_vec3(&mut rng, 40.0), random_vec3(&mut rng, 40.0), 0.0, 1.0))
        .collect();
    let config = BakeConfig::default();
    let glam_blob = encode_blob(bake_indexed(&positions, &indices, &rays, &config).unwrap().view()).unwrap();
    let array_blob = encode_blob(
        bake_indexed(&position_arrays, &index_arrays, &rays, &config)
            .unwrap()
            .view(),
    )
    .unwrap();
    assert!(glam_blob.as_slice() == array_blob.as_slice());
    // An index past the last position names its triangle, whatever the types.
    assert_eq!(
        indexed_triangles(&positions, &[uvec3(0, 1, 2), uvec3(3, 200, 4)]).unwrap_err(),
        IndexError {
            triangle: 1,
            index: 200,
            positions: 200
        }
    );
}
