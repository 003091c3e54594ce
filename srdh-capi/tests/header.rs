//! `include/srdh.h` is what cbindgen makes of `src/lib.rs` with
//! `cbindgen.toml`: regenerated here and compared byte for byte, so CI
//! fails on a header that is not current. `SRDH_BLESS=1` writes it instead.

use std::path::PathBuf;

#[test]
fn the_committed_header_is_current() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_src(dir.join("src/lib.rs"))
        .with_config(config)
        .generate()
        .expect("cbindgen cannot read src/lib.rs")
        .write(&mut generated);
    let path = dir.join("include/srdh.h");
    if std::env::var_os("SRDH_BLESS").is_some() {
        std::fs::write(&path, &generated).expect("cannot write include/srdh.h");
        return;
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/srdh.h is not what cbindgen makes of src/lib.rs: regenerate it with \
         `SRDH_BLESS=1 cargo test -p srdh-capi --test header` and commit it"
    );
}
