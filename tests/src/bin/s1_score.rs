//! Scores S1 images against the exact reference (`tessel_tests::s1`).
//!
//! ```text
//! s1_score [-v] coarse|fine IMAGE.png [IMAGE.png ...]
//! ```
//!
//! Prints one line per image, `name whole near mid far`: the image's file stem and its PSNR in
//! dB (2 decimals) over the masked plane pixels and over the near, mid and far bands. The
//! reference is computed at each image's size (once per size), nothing is cached on disk. `-v`
//! also prints, on stderr, how long each reference took. Exits 2 on bad arguments and 1 if any
//! image could not be read.

use std::collections::HashMap;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use tessel_tests::s1::{self, Band, Variant};

/// The reference, mask and bands of one image size.
type Truth = (Vec<[f64; 3]>, Vec<bool>, Vec<Band>);

fn main() -> ExitCode {
    let mut verbose = false;
    let mut positional = Vec::new();
    for arg in std::env::args().skip(1) {
        match arg.as_str() {
            "-v" | "--verbose" => verbose = true,
            "-h" | "--help" => {
                println!("usage: s1_score [-v] coarse|fine IMAGE.png [IMAGE.png ...]");
                return ExitCode::SUCCESS;
            }
            _ => positional.push(arg),
        }
    }
    let Some((variant, images)) = positional.split_first() else {
        return usage("missing the variant");
    };
    let variant: Variant = match variant.parse() {
        Ok(v) => v,
        Err(e) => return usage(&e),
    };
    if images.is_empty() {
        return usage("no image given");
    }

    let mut truths: HashMap<(u32, u32), Truth> = HashMap::new();
    let mut failed = false;
    for path in images {
        let img = match image::open(path) {
            Ok(img) => img.to_rgb8(),
            Err(e) => {
                eprintln!("s1_score: {path}: {e}");
                failed = true;
                continue;
            }
        };
        let (w, h) = img.dimensions();
        let (reference, mask, bands) = truths.entry((w, h)).or_insert_with(|| {
            let t0 = Instant::now();
            let reference = s1::reference(variant, w, h);
            let (mask, bands) = (s1::mask(w, h), s1::band(w, h));
            if verbose {
                eprintln!(
                    "s1_score: {variant} reference at {w}x{h}: {:.0} ms",
                    t0.elapsed().as_secs_f64() * 1e3
                );
            }
            (reference, mask, bands)
        });
        let pixels: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        match s1::score(&pixels, reference, mask, bands) {
            Ok(s) => {
                let name =
                    Path::new(path).file_stem().map_or_else(|| path.clone(), |s| s.to_string_lossy().into());
                println!("{name} {:.2} {:.2} {:.2} {:.2}", s.whole, s.near, s.mid, s.far);
            }
            Err(e) => {
                eprintln!("s1_score: {path}: {e}");
                failed = true;
            }
        }
    }
    if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS }
}

fn usage(msg: &str) -> ExitCode {
    eprintln!("s1_score: {msg}\nusage: s1_score [-v] coarse|fine IMAGE.png [IMAGE.png ...]");
    ExitCode::from(2)
}
