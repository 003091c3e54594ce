//! `cargo +nightly fuzz run refit`: see `srdh_fuzz_logic::refit` for the
//! input format and what is asserted.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| srdh_fuzz_logic::refit(data));
