//! One module per subcommand, plus what they share.

pub mod bake;
pub mod bench;
pub mod demo;
pub mod info;
pub mod rays;
pub mod trace;

use anyhow::Context;
use memmap2::Mmap;
use std::fs::File;
use std::path::Path;

/// Map a file read-only.
pub fn map_file(path: &Path) -> anyhow::Result<Mmap> {
    let file = File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    // SAFETY: the map is read-only and private to this process; the file must
    // not be truncated while mapped (it is validated right after mapping, and a
    // concurrent writer is outside what any mmap-based reader can defend
    // against). `srdh` itself replaces files only by atomic rename, which
    // leaves existing maps intact.
    unsafe { Mmap::map(&file) }.with_context(|| format!("cannot map {}", path.display()))
}

/// A byte count in human units.
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["B", "KiB", "MiB", "GiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}
