//! `cargo +nightly fuzz run gltf`: see `srdh_fuzz_logic::gltf` for the input
//! format and what is asserted.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| srdh_fuzz_logic::gltf(data));
