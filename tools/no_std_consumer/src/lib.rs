//! A `#![no_std]`, allocation-free consumer of `srdh-core`: validates a blob
//! and traces one ray behind a C ABI. If anything in `srdh-core`'s dependency
//! graph needed `std` or `alloc`, this cdylib would not link.
#![no_std]

use core::panic::PanicInfo;
use srdh_core::{occluded, BvhView, Ray};

/// The blob was valid and the ray is blocked.
pub const SRDH_OCCLUDED: i32 = 1;
/// The blob was valid and the ray is not blocked (or is degenerate).
pub const SRDH_CLEAR: i32 = 0;
/// A pointer was null.
pub const SRDH_NULL_POINTER: i32 = -1;
/// The bytes are not a valid blob (bad header, checksum, archive or tree, or
/// not 16-byte aligned).
pub const SRDH_INVALID_BLOB: i32 = -2;

/// Validate the blob at `blob .. blob + blob_len` and trace one ray.
///
/// `ray` points to eight `f32`s laid out as `srdh_core::Ray`: origin x, y, z,
/// tmin, direction x, y, z, tmax. Returns one of the `SRDH_*` codes.
///
/// # Safety
/// `blob` must be readable for `blob_len` bytes and `ray` for 32 bytes (any
/// alignment), both unchanged during the call; either may be null.
#[no_mangle]
pub unsafe extern "C" fn srdh_occluded(blob: *const u8, blob_len: usize, ray: *const f32) -> i32 {
    if blob.is_null() || ray.is_null() {
        return SRDH_NULL_POINTER;
    }
    // SAFETY: the caller promises `blob_len` readable bytes at `blob`.
    let bytes = unsafe { core::slice::from_raw_parts(blob, blob_len) };
    // SAFETY: the caller promises 32 readable bytes at `ray`; the read is
    // unaligned and every bit pattern is a valid `[f32; 8]`.
    let r = unsafe { core::ptr::read_unaligned(ray.cast::<[f32; 8]>()) };
    let ray = Ray::new([r[0], r[1], r[2]], [r[4], r[5], r[6]], r[3], r[7]);
    match BvhView::from_bytes(bytes) {
        Ok(view) if occluded(&view, &ray) => SRDH_OCCLUDED,
        Ok(_) => SRDH_CLEAR,
        Err(_) => SRDH_INVALID_BLOB,
    }
}

/// The precompiled `core` refers to the unwinding personality even under
/// `panic = "abort"`; nothing unwinds here, so a stub keeps the library
/// loadable (no unresolved symbol).
#[no_mangle]
extern "C" fn rust_eh_personality() {}

/// `srdh-core` never panics on any input; should it ever, stop dead.
#[panic_handler]
fn panic(_: &PanicInfo<'_>) -> ! {
    loop {}
}
