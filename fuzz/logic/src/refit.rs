//! The `refit` target: the run-time refit on arbitrary rays.

use crate::check::check_rays;
use crate::trace::{blobs, decode_rays};
use srdh_build::bake::BakeConfig;
use srdh_build::blob::{encode_blob, BlobBytes};
use srdh_build::refit::{core_options, refit_tree_with, RefitWide};
use srdh_build::srdh::KernelSet;
use srdh_build::tree::Bvh;
use srdh_core::refit::{refit_in_place, scratch_len, RefitError};
use srdh_core::{occluded, BvhView};

/// Input: one control byte, then rays as the `trace` target reads them.
///
/// The control byte's low two bits are the kernel passes (0 to 3), bit 2
/// picks the left/right kernels instead of all four. Each of the `trace`
/// target's blobs is refitted in place from the rays
/// (`srdh_core::refit::refit_in_place`): one word too little scratch must be
/// refused with the exact need and leave the blob as it was; enough must
/// give a blob that validates, answers every ray as before (and as brute
/// force), costs the rays no more than the input under any fixed order, and
/// is byte for byte srdh-build's refit of the same blob that keeps its wide
/// shape (`refit_tree_with(.., RefitWide::Keep)`).
pub fn refit(data: &[u8]) {
    let Some((&control, rest)) = data.split_first() else {
        return;
    };
    let rays = decode_rays(rest);
    let config = BakeConfig {
        srdh: srdh_build::srdh::SrdhConfig {
            kernels: if control & 4 != 0 {
                KernelSet::Lr
            } else {
                KernelSet::All
            },
            ..BakeConfig::DEFAULT.srdh
        },
        kernel_passes: usize::from(control & 3),
        ..BakeConfig::DEFAULT
    };
    let options = core_options(&config).expect("the default costs are one a test");
    for blob in blobs() {
        let input = BvhView::from_bytes(blob).expect("a baked blob validates");
        let needed = scratch_len(&input, &rays);
        let mut bytes = blob.clone();
        let mut scratch = vec![0u32; needed - 1];
        assert_eq!(
            refit_in_place(&mut bytes, &rays, &mut scratch, &options),
            Err(RefitError::ScratchTooSmall {
                needed,
                given: needed - 1
            })
        );
        assert!(bytes[..] == blob[..], "a refused refit changed the blob");
        scratch.push(0);
        let summary = refit_in_place(&mut bytes, &rays, &mut scratch, &options).expect("the refit runs");
        assert!(
            summary.fixed_tests.iter().all(|&fixed| summary.tests() <= fixed),
            "{summary:?}"
        );
        let view = BvhView::from_bytes(&bytes).expect("the refitted blob validates");
        check_rays(&view, input.triangles(), &rays);
        for ray in &rays {
            assert_eq!(occluded(&view, ray), occluded(&input, ray), "{ray:?}");
        }
        let loaded = Bvh::from_view(&input).expect("a baked blob loads");
        let (library, kept) = refit_tree_with(&loaded, &rays, &config, RefitWide::Keep);
        assert_eq!(summary.kept_fixed, kept);
        let library: BlobBytes = encode_blob(library.view()).expect("the library's refit encodes");
        assert!(
            bytes[..] == library[..],
            "the core's refit differs from the library's"
        );
    }
}
