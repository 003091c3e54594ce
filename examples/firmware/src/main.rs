//! Print which panels the terrain shades through the day:
//! `cargo run -p srdh-example-firmware`. (On a device, the loop's body is
//! the firmware's; printing is the host's.)

use srdh_example_firmware::{shaded, terrain, HOURS, PANELS};

fn main() -> Result<(), srdh_core::BlobError> {
    let view = terrain()?;
    println!(
        "terrain: {} triangles, validated in place; panels 0..{PANELS} south to north",
        view.triangles().len()
    );
    for hour in HOURS {
        let mask: String = shaded(&view, hour as f32)
            .iter()
            .map(|&s| if s { '#' } else { '.' })
            .collect();
        println!("{hour:02}:00 {mask}  (# in shade)");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_example_runs() {
        super::main().unwrap();
    }
}
