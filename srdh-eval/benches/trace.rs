//! Any-hit throughput of the baked trees, side by side: the embedded demo
//! scene baked by each method, traced on the shadow rays of a 128×128
//! render, one thread; and the validation a mapped blob gets before its
//! first ray. `cargo bench -p srdh-eval --bench trace`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use srdh_build::bake::{bake, BakeConfig, Method};
use srdh_build::blob::encode_blob;
use srdh_build::raygen::shadow_rays;
use srdh_build::sah::{build_sah, SahConfig};
use srdh_core::{occluded, BvhView};
use srdh_eval::demo::demo_scene;
use std::hint::black_box;

fn trace(c: &mut Criterion) {
    let scene = demo_scene();
    let sah = build_sah(&scene.triangles, &SahConfig::default()).expect("the demo scene builds");
    let rays = shadow_rays(&scene, &sah.view(), 128, 0);
    let mut group = c.benchmark_group("occluded/demo-128");
    group.throughput(Throughput::Elements(rays.len() as u64));
    group.sample_size(20);
    for (name, method) in [
        ("sah", Method::Sah),
        ("ordered", Method::Ordered),
        ("srdh", Method::Srdh),
    ] {
        let bvh = bake(
            &scene,
            &BakeConfig {
                method,
                ..BakeConfig::default()
            },
        )
        .expect("bakes");
        // Traced from the blob bytes, as an engine would.
        let blob = encode_blob(bvh.view()).expect("encodes");
        let view = BvhView::from_bytes(&blob).expect("validates");
        group.bench_function(name, |b| {
            b.iter(|| rays.iter().filter(|r| occluded(&view, black_box(r))).count())
        });
    }
    group.finish();
}

/// `BvhView::from_bytes` on the demo's SRDH blob: header, CRC-32, archive
/// and tree checks, all linear in the blob.
fn validate(c: &mut Criterion) {
    let scene = demo_scene();
    let bvh = bake(&scene, &BakeConfig::default()).expect("bakes");
    let blob = encode_blob(bvh.view()).expect("encodes");
    let mut group = c.benchmark_group("from_bytes/demo");
    group.throughput(Throughput::Bytes(blob.len() as u64));
    group.sample_size(50);
    group.bench_function("srdh", |b| {
        b.iter(|| {
            BvhView::from_bytes(black_box(&blob))
                .expect("validates")
                .nodes()
                .len()
        })
    });
    group.finish();
}

criterion_group!(benches, trace, validate);
criterion_main!(benches);
