//! Embree 3 as a reference tracer: a triangle scene built with Embree's
//! high-quality builder, and `rtcOccluded1` one ray at a time.
//!
//! Compiled only with the `embree` feature. It links the system's
//! `libembree3` (Debian: `apt-get install libembree-dev`) through the small
//! `extern "C"` block below, written from the Embree 3.13 headers
//! (`/usr/include/embree3`), rather than through a crate: the crates.io ones
//! either bind Embree 3.12 with a math library we do not use (`embree`) or
//! need libclang at build time and skip linking when `CI` is set
//! (`embree3-sys`), and this module needs a dozen functions.

use srdh_core::{Ray, Triangle};
use std::ffi::{c_char, c_int, c_uint, c_void};
use std::ptr::{self, NonNull};

/// The raw Embree 3 API: only what a one-geometry triangle scene and
/// single-ray occlusion queries need. Types and values as in
/// `embree3/rtcore_*.h` of Embree 3.13.
#[allow(non_camel_case_types, non_snake_case, clippy::upper_case_acronyms)]
mod ffi {
    use super::{c_char, c_int, c_uint, c_void};

    /// `RTCDevice`, `RTCScene`, `RTCGeometry`: opaque handles.
    pub type RTCDevice = *mut c_void;
    pub type RTCScene = *mut c_void;
    pub type RTCGeometry = *mut c_void;

    // Enums are C `int`s.
    pub const RTC_ERROR_NONE: c_int = 0;
    pub const RTC_BUILD_QUALITY_HIGH: c_int = 2;
    pub const RTC_GEOMETRY_TYPE_TRIANGLE: c_int = 0;
    pub const RTC_BUFFER_TYPE_INDEX: c_int = 0;
    pub const RTC_BUFFER_TYPE_VERTEX: c_int = 1;
    pub const RTC_FORMAT_UINT3: c_int = 0x5003;
    pub const RTC_FORMAT_FLOAT3: c_int = 0x9003;
    pub const RTC_DEVICE_PROPERTY_VERSION: c_int = 0;
    pub const RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT: c_int = 0;
    pub const RTC_INVALID_GEOMETRY_ID: c_uint = c_uint::MAX;

    /// `struct RTCRay` (`rtcore_ray.h`): 48 bytes, 16-aligned. On a hit,
    /// `rtcOccluded1` sets `tfar` to −∞.
    #[repr(C, align(16))]
    #[derive(Clone, Copy, Debug)]
    pub struct RTCRay {
        pub org_x: f32,
        pub org_y: f32,
        pub org_z: f32,
        pub tnear: f32,
        pub dir_x: f32,
        pub dir_y: f32,
        pub dir_z: f32,
        pub time: f32,
        pub tfar: f32,
        pub mask: c_uint,
        pub id: c_uint,
        pub flags: c_uint,
    }

    const _: () = assert!(core::mem::size_of::<RTCRay>() == 48 && core::mem::align_of::<RTCRay>() == 16);

    /// `struct RTCIntersectContext` (`rtcore_common.h`) as Debian builds
    /// Embree 3.13.5: `RTC_MAX_INSTANCE_LEVEL_COUNT` 1 (so no
    /// `instStackSize`) and `RTC_MIN_WIDTH` 0 (no `minWidthDistanceFactor`).
    #[repr(C)]
    pub struct RTCIntersectContext {
        pub flags: c_int,
        pub filter: Option<unsafe extern "C" fn(*const c_void)>,
        pub instID: [c_uint; 1],
    }

    impl RTCIntersectContext {
        /// What the header's inline `rtcInitIntersectContext` writes.
        pub const fn new() -> RTCIntersectContext {
            RTCIntersectContext {
                flags: RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT,
                filter: None,
                instID: [RTC_INVALID_GEOMETRY_ID],
            }
        }
    }

    #[link(name = "embree3")]
    extern "C" {
        pub fn rtcNewDevice(config: *const c_char) -> RTCDevice;
        pub fn rtcReleaseDevice(device: RTCDevice);
        pub fn rtcGetDeviceError(device: RTCDevice) -> c_int;
        pub fn rtcGetDeviceProperty(device: RTCDevice, prop: c_int) -> isize;
        pub fn rtcNewScene(device: RTCDevice) -> RTCScene;
        pub fn rtcSetSceneBuildQuality(scene: RTCScene, quality: c_int);
        pub fn rtcCommitScene(scene: RTCScene);
        pub fn rtcReleaseScene(scene: RTCScene);
        pub fn rtcNewGeometry(device: RTCDevice, kind: c_int) -> RTCGeometry;
        pub fn rtcSetNewGeometryBuffer(
            geometry: RTCGeometry,
            kind: c_int,
            slot: c_uint,
            format: c_int,
            byte_stride: usize,
            item_count: usize,
        ) -> *mut c_void;
        pub fn rtcCommitGeometry(geometry: RTCGeometry);
        pub fn rtcAttachGeometry(scene: RTCScene, geometry: RTCGeometry) -> c_uint;
        pub fn rtcReleaseGeometry(geometry: RTCGeometry);
        pub fn rtcOccluded1(scene: RTCScene, context: *mut RTCIntersectContext, ray: *mut RTCRay);
    }
}

/// What can go wrong making an Embree scene.
#[derive(Debug, thiserror::Error)]
pub enum EmbreeError {
    /// `rtcNewDevice` returned no device.
    #[error("Embree could not make a device ({})", error_name(*.0))]
    NoDevice(i32),
    /// An Embree call reported an error.
    #[error("Embree failed at {step} ({})", error_name(*code))]
    Call {
        /// The call.
        step: &'static str,
        /// Embree's `RTCError`.
        code: i32,
    },
    /// Embree numbers vertices with 32-bit indices.
    #[error("{0} triangles are more than Embree's 32-bit vertex indices can number (3 vertices each)")]
    TooManyTriangles(usize),
}

/// The name of an `RTCError` code (`rtcore_device.h`).
fn error_name(code: i32) -> &'static str {
    match code {
        0 => "RTC_ERROR_NONE",
        1 => "RTC_ERROR_UNKNOWN",
        2 => "RTC_ERROR_INVALID_ARGUMENT",
        3 => "RTC_ERROR_INVALID_OPERATION",
        4 => "RTC_ERROR_OUT_OF_MEMORY",
        5 => "RTC_ERROR_UNSUPPORTED_CPU",
        6 => "RTC_ERROR_CANCELLED",
        _ => "an unknown RTCError",
    }
}

/// An Embree device, released on drop.
struct Device(NonNull<c_void>);

impl Device {
    /// The device's pending error after `step`, if any.
    fn check(&self, step: &'static str) -> Result<(), EmbreeError> {
        // SAFETY: the device is live; reading its error also clears it.
        match unsafe { ffi::rtcGetDeviceError(self.0.as_ptr()) } {
            ffi::RTC_ERROR_NONE => Ok(()),
            code => Err(EmbreeError::Call { step, code }),
        }
    }

    /// The error of a `step` that returned nothing (unknown if Embree set
    /// none).
    fn error(&self, step: &'static str) -> EmbreeError {
        self.check(step)
            .err()
            .unwrap_or(EmbreeError::Call { step, code: 1 })
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: released once, after everything made from it (the scene
        // is released in `EmbreeScene::drop`, before its fields drop).
        unsafe { ffi::rtcReleaseDevice(self.0.as_ptr()) };
    }
}

/// A committed Embree scene of one triangle mesh, built with
/// `RTC_BUILD_QUALITY_HIGH`, for occlusion queries. Dropping it releases the
/// scene and its device.
pub struct EmbreeScene {
    scene: NonNull<c_void>,
    device: Device,
}

impl EmbreeScene {
    /// Build Embree's scene of `triangles`: each triangle gets its own three
    /// vertices, in its winding order (no welding, so every vertex is the
    /// blob's bit for bit).
    ///
    /// # Errors
    /// When Embree reports an error, or the vertices do not fit 32-bit
    /// indices.
    pub fn new(triangles: &[Triangle]) -> Result<EmbreeScene, EmbreeError> {
        let vertices = triangles
            .len()
            .checked_mul(3)
            .filter(|&n| u32::try_from(n).is_ok());
        let Some(vertex_count) = vertices else {
            return Err(EmbreeError::TooManyTriangles(triangles.len()));
        };
        // SAFETY: a null configuration string asks for the defaults.
        let device = unsafe { ffi::rtcNewDevice(ptr::null::<c_char>()) };
        let Some(device) = NonNull::new(device).map(Device) else {
            // SAFETY: with a null device Embree reports the calling thread's
            // last error, which is what a failed rtcNewDevice set.
            return Err(EmbreeError::NoDevice(unsafe {
                ffi::rtcGetDeviceError(ptr::null_mut())
            }));
        };
        // SAFETY: the device is live.
        let scene = unsafe { ffi::rtcNewScene(device.0.as_ptr()) };
        let scene = NonNull::new(scene).ok_or_else(|| device.error("rtcNewScene"))?;
        // From here `Drop` releases the scene and device on every error path.
        let made = EmbreeScene { scene, device };
        // SAFETY: the scene is live; HIGH is a valid RTCBuildQuality.
        unsafe { ffi::rtcSetSceneBuildQuality(scene.as_ptr(), ffi::RTC_BUILD_QUALITY_HIGH) };
        made.device.check("rtcSetSceneBuildQuality")?;
        if !triangles.is_empty() {
            made.attach(triangles, vertex_count)?;
        }
        // SAFETY: the scene is live and its geometry committed.
        unsafe { ffi::rtcCommitScene(scene.as_ptr()) };
        made.device.check("rtcCommitScene")?;
        Ok(made)
    }

    /// Make, fill, commit and attach the triangle geometry
    /// (`vertex_count` = 3 · triangles, known to fit a `u32`).
    fn attach(&self, triangles: &[Triangle], vertex_count: usize) -> Result<(), EmbreeError> {
        let (device, scene) = (self.device.0.as_ptr(), self.scene.as_ptr());
        // SAFETY: the device is live; TRIANGLE is a valid geometry type.
        let geometry = unsafe { ffi::rtcNewGeometry(device, ffi::RTC_GEOMETRY_TYPE_TRIANGLE) };
        if geometry.is_null() {
            return Err(self.device.error("rtcNewGeometry"));
        }
        let filled = self.fill(geometry, triangles, vertex_count);
        if filled.is_ok() {
            // SAFETY: the geometry is live and its buffers filled.
            unsafe { ffi::rtcCommitGeometry(geometry) };
        }
        let committed = filled.and_then(|()| self.device.check("rtcCommitGeometry"));
        if committed.is_ok() {
            // SAFETY: both are live and of the same device; the scene takes
            // its own reference to the geometry.
            unsafe { ffi::rtcAttachGeometry(scene, geometry) };
        }
        // SAFETY: our reference to the geometry, released once whatever
        // happened (the scene keeps its own when attached).
        unsafe { ffi::rtcReleaseGeometry(geometry) };
        committed.and_then(|()| self.device.check("rtcAttachGeometry"))
    }

    /// Write the vertex and index buffers of `geometry`.
    fn fill(
        &self,
        geometry: ffi::RTCGeometry,
        triangles: &[Triangle],
        vertex_count: usize,
    ) -> Result<(), EmbreeError> {
        // SAFETY: the geometry is live; Embree allocates `vertex_count` float
        // triples of stride 12 (padded for its 16-byte loads) and returns
        // them, or null on error.
        let vertices = unsafe {
            ffi::rtcSetNewGeometryBuffer(
                geometry,
                ffi::RTC_BUFFER_TYPE_VERTEX,
                0,
                ffi::RTC_FORMAT_FLOAT3,
                12,
                vertex_count,
            )
        };
        let vertices =
            NonNull::new(vertices.cast::<[f32; 3]>()).ok_or_else(|| self.device.error("vertex buffer"))?;
        // SAFETY: as above, `triangles.len()` index triples of stride 12.
        let indices = unsafe {
            ffi::rtcSetNewGeometryBuffer(
                geometry,
                ffi::RTC_BUFFER_TYPE_INDEX,
                0,
                ffi::RTC_FORMAT_UINT3,
                12,
                triangles.len(),
            )
        };
        let indices =
            NonNull::new(indices.cast::<[u32; 3]>()).ok_or_else(|| self.device.error("index buffer"))?;
        // SAFETY: Embree's buffers hold exactly these many elements, are
        // aligned to at least 16 bytes, and nothing else refers to them until
        // the geometry is committed.
        let (vertices, indices) = unsafe {
            (
                std::slice::from_raw_parts_mut(vertices.as_ptr(), vertex_count),
                std::slice::from_raw_parts_mut(indices.as_ptr(), triangles.len()),
            )
        };
        for (i, (t, (v, ix))) in triangles
            .iter()
            .zip(vertices.chunks_exact_mut(3).zip(indices.iter_mut()))
            .enumerate()
        {
            v.copy_from_slice(&t.v);
            // Fits: 3 · triangles fits a u32 (checked by the caller).
            let first = (3 * i) as u32;
            *ix = [first, first + 1, first + 2];
        }
        Ok(())
    }

    /// Embree's version, e.g. `3.13.5`.
    #[must_use]
    pub fn version(&self) -> String {
        // SAFETY: the device is live; VERSION is a valid property.
        let v =
            unsafe { ffi::rtcGetDeviceProperty(self.device.0.as_ptr(), ffi::RTC_DEVICE_PROPERTY_VERSION) };
        format!("{}.{}.{}", v / 10_000, v / 100 % 100, v % 100)
    }

    /// Whether Embree finds a hit on `ray` (`rtcOccluded1`). Embree accepts
    /// `tmin < t <= tmax`, an open start where srdh's is closed.
    #[must_use]
    pub fn occluded(&self, ray: &Ray) -> bool {
        let mut r = ffi::RTCRay {
            org_x: ray.origin[0],
            org_y: ray.origin[1],
            org_z: ray.origin[2],
            tnear: ray.tmin,
            dir_x: ray.dir[0],
            dir_y: ray.dir[1],
            dir_z: ray.dir[2],
            time: 0.0,
            tfar: ray.tmax,
            mask: u32::MAX,
            id: 0,
            flags: 0,
        };
        let mut context = ffi::RTCIntersectContext::new();
        // SAFETY: the scene is live and committed; both pointers are to
        // properly laid out, aligned locals that outlive the call.
        unsafe { ffi::rtcOccluded1(self.scene.as_ptr(), &mut context, &mut r) };
        r.tfar == f32::NEG_INFINITY
    }
}

impl Drop for EmbreeScene {
    fn drop(&mut self) {
        // SAFETY: released once, before its device (a field, dropped after
        // this body).
        unsafe { ffi::rtcReleaseScene(self.scene.as_ptr()) };
    }
}

#[cfg(test)]
mod tests {
    use super::EmbreeScene;
    use srdh_build::rayfile::read_rays;
    use srdh_build::scene::Scene;
    use srdh_core::{Ray, Triangle};
    use std::path::PathBuf;

    #[test]
    fn a_ray_through_a_triangle_is_occluded_and_its_open_start_is_embrees() {
        let tri = Triangle::new([-1.0, -1.0, 1.0], [1.0, -1.0, 1.0], [0.0, 1.0, 1.0]);
        let scene = EmbreeScene::new(&[tri]).unwrap();
        assert!(scene.version().starts_with("3."), "{}", scene.version());
        let ray = |tmin: f32, tmax: f32| Ray {
            origin: [0.0, 0.0, 0.0],
            tmin,
            dir: [0.0, 0.0, 1.0],
            tmax,
        };
        assert!(scene.occluded(&ray(0.0, 2.0)));
        assert!(scene.occluded(&ray(0.0, 1.0)), "tmax is closed");
        assert!(!scene.occluded(&ray(1.0, 2.0)), "tmin is open");
        assert!(!scene.occluded(&ray(0.0, 0.5)));
        let empty = EmbreeScene::new(&[]).unwrap();
        assert!(!empty.occluded(&ray(0.0, 2.0)));
    }

    /// The wrapper reproduces the recorded Embree 3.13.5 answers, ray for
    /// ray, on scenes small enough to load in seconds.
    #[test]
    fn answers_equal_the_recorded_embree_answers_on_shared_scenes() {
        let shared = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared");
        if !shared.join("FORMATS.md").is_file() {
            eprintln!("skipping: ../shared (the real scenes and reference answers) is not present");
            return;
        }
        for name in ["cornell_box", "bunny", "sibenik"] {
            let scene = Scene::load(shared.join("scenes").join(name).join("scene.toml")).unwrap();
            let dir = shared.join("rays").join(name);
            let rays = read_rays(dir.join("eval256.rays")).unwrap();
            let expected = std::fs::read(dir.join("eval256.embree.occ")).unwrap();
            let embree = EmbreeScene::new(&scene.triangles).unwrap();
            let answers: Vec<u8> = rays.iter().map(|r| u8::from(embree.occluded(r))).collect();
            let differ = answers.iter().zip(&expected).filter(|(a, b)| a != b).count();
            assert_eq!(answers.len(), expected.len(), "{name}");
            assert_eq!(differ, 0, "{name}: {differ} of {} rays differ", rays.len());
        }
    }
}
