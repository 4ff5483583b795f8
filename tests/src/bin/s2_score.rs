//! Scores S2 images' ground shadows against the exact one (`tessel_tests::s2`).
//!
//! ```text
//! s2_score IMAGE.png [IMAGE.png ...]
//! ```
//!
//! Prints one line per image, `name misclassified shadow_pixels fraction`: the ground pixels
//! the image puts on the wrong side of the shadow's edge, the exact shadow's pixels, and their
//! ratio. Exits 2 on bad arguments and 1 if any image could not be read.

use std::path::Path;
use std::process::ExitCode;

/// The exact shadow of one image size.
type Truth = ((u32, u32), Vec<Option<bool>>);

fn main() -> ExitCode {
    let images: Vec<String> = std::env::args().skip(1).collect();
    if images.is_empty() || images.iter().any(|a| a == "-h" || a == "--help") {
        eprintln!("usage: s2_score IMAGE.png [IMAGE.png ...]");
        return ExitCode::from(2);
    }
    let mut failed = false;
    let mut truth: Option<Truth> = None;
    for path in &images {
        let img = match image::open(path) {
            Ok(i) => i.to_rgb8(),
            Err(e) => {
                eprintln!("{path}: {e}");
                failed = true;
                continue;
            }
        };
        let size = img.dimensions();
        if truth.as_ref().is_none_or(|(s, _)| *s != size) {
            truth = Some((size, tessel_tests::s2::exact(size.0, size.1)));
        }
        let exact = &truth.as_ref().expect("just made").1;
        let (wrong, area, _) = tessel_tests::s2::score(img.as_raw(), exact);
        let name = Path::new(path).file_stem().map_or(path.clone(), |s| s.to_string_lossy().into_owned());
        println!("{name} {wrong} {area} {:.5}", wrong as f64 / area.max(1) as f64);
    }
    if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS }
}
