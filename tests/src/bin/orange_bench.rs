//! The orange at 1920×1080 (issue 20's benchmark): the time and the error of a bump map against
//! displacement at several `max_edge_px`, each against a reference.
//!
//! ```text
//! orange_bench [--frames N] [--reference-px P] [--reference-samples S] [--out DIR]
//! ```
//!
//! Renders `fixtures/bench/orange_plain.json`, `orange_bump.json` and
//! `orange_displace_px{4,2,1}.json`. For each it prints the set-up time (`prepare`: the map and,
//! for displacement, the tessellation in the camera's view, which a moving camera pays each
//! frame), the median of N frames after two untimed ones, the triangles drawn, and the error
//! in linear light against the reference (RMSE, PSNR with peak 1, the largest channel error).
//! The reference is the displaced orange at `max_edge_px` P (default 0.5) and S samples a pixel
//! (default 16). The triangle limit is raised to 80 M for all of them (a count past the service's
//! limit is marked: the service would refuse that scene). `--out DIR` writes each image as PNG.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use tessel_core::output::encode::{self, Encoding8};
use tessel_core::{Assets, Cancel, Frame, Limits, Prepared};

struct Args {
    frames: usize,
    reference_px: f32,
    reference_samples: u32,
    out: Option<PathBuf>,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args { frames: 5, reference_px: 0.5, reference_samples: 16, out: None };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--frames" => args.frames = value("--frames")?.parse().map_err(|e| format!("--frames: {e}"))?,
            "--reference-px" => {
                args.reference_px =
                    value("--reference-px")?.parse().map_err(|e| format!("--reference-px: {e}"))?
            }
            "--reference-samples" => {
                args.reference_samples =
                    value("--reference-samples")?.parse().map_err(|e| format!("--reference-samples: {e}"))?
            }
            "--out" => args.out = Some(value("--out")?.into()),
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if args.frames == 0 {
        return Err("--frames must be at least 1".into());
    }
    Ok(args)
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/bench").join(name)
}

/// The scene of fixture `name`, edited by `edit`, prepared (timed) under `limits`.
fn prepare(
    name: &str,
    limits: &Limits,
    edit: impl Fn(&mut serde_json::Value),
) -> Result<(Prepared, f64), String> {
    let bytes = std::fs::read(fixture(name)).map_err(|e| format!("{name}: {e}"))?;
    let mut doc: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| format!("{name}: {e}"))?;
    edit(&mut doc);
    let bytes = serde_json::to_vec(&doc).map_err(|e| e.to_string())?;
    let t0 = Instant::now();
    let scene = tessel_core::scene::parse_with(&bytes, limits).map_err(|e| format!("{name}: {e}"))?;
    let prepared =
        tessel_core::prepare(&scene, &Assets::new(), limits).map_err(|e| format!("{name}: {e}"))?;
    Ok((prepared, t0.elapsed().as_secs_f64() * 1e3))
}

/// The median frame time of `frames` frames after two untimed ones, and the last frame.
fn time(p: &Prepared, frames: usize) -> Result<(f64, Frame), String> {
    let cancel = Cancel::new();
    let render = || tessel_core::render(p, &cancel).map_err(|e| e.to_string());
    for _ in 0..2 {
        render()?;
    }
    let mut ms = Vec::with_capacity(frames);
    let mut last = None;
    for _ in 0..frames {
        let t0 = Instant::now();
        last = Some(render()?);
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    ms.sort_by(f64::total_cmp);
    Ok((ms[ms.len() / 2], last.ok_or("no frame")?))
}

/// RMSE, PSNR (peak 1) and the largest channel error of `a` against `b`, RGB in linear light.
fn error(a: &Frame, b: &Frame) -> (f64, f64, f64) {
    let (mut sum, mut max) = (0.0f64, 0.0f64);
    for (p, q) in a.image.pixels.iter().zip(&b.image.pixels) {
        for c in 0..3 {
            let d = f64::from(p[c].clamp(0.0, 1.0) - q[c].clamp(0.0, 1.0));
            sum += d * d;
            max = max.max(d.abs());
        }
    }
    let mse = sum / (a.image.pixels.len() * 3) as f64;
    (mse.sqrt(), -10.0 * mse.log10(), max)
}

fn write(out: &Option<PathBuf>, name: &str, frame: &Frame) -> Result<(), String> {
    let Some(dir) = out else { return Ok(()) };
    std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    let png = encode::png(&frame.image, Encoding8::Srgb).map_err(|e| e.to_string())?;
    std::fs::write(dir.join(format!("{name}.png")), png).map_err(|e| e.to_string())
}

fn run(args: &Args) -> Result<(), String> {
    let raised = Limits { max_triangles: 80_000_000, ..Limits::default() };
    let (px, samples) = (args.reference_px, args.reference_samples);
    let (reference, setup) = prepare("orange_displace_px1.json", &raised, |doc| {
        doc["image"]["samples"] = samples.into();
        doc["materials"]["rind"]["displacement"]["max_edge_px"] = px.into();
    })?;
    let t0 = Instant::now();
    let truth = tessel_core::render(&reference, &Cancel::new()).map_err(|e| e.to_string())?;
    eprintln!(
        "reference: max_edge_px {px}, {samples} samples, {} triangles, set-up {setup:.0} ms, frame {:.0} ms",
        reference.tessellated_triangles,
        t0.elapsed().as_secs_f64() * 1e3
    );
    write(&args.out, "reference", &truth)?;
    drop(reference);
    println!(
        "| variant | set-up ms | frame ms (median of {}) | triangles | RMSE | PSNR dB | max error |",
        args.frames
    );
    println!("|---|---|---|---|---|---|---|");
    let limit = Limits::default().max_triangles;
    for (name, file) in [
        ("plain", "orange_plain.json"),
        ("bump", "orange_bump.json"),
        ("displacement, max_edge_px 4", "orange_displace_px4.json"),
        ("displacement, max_edge_px 2", "orange_displace_px2.json"),
        ("displacement, max_edge_px 1", "orange_displace_px1.json"),
    ] {
        let (p, setup) = prepare(file, &raised, |_| {})?;
        let (ms, frame) = time(&p, args.frames)?;
        let (rmse, psnr, max) = error(&frame, &truth);
        let triangles = frame.stats.triangles_in;
        // Past the service's triangle limit, which would refuse it (422): measured here anyway.
        let over = if triangles > limit { " (over the limit)" } else { "" };
        println!("| {name} | {setup:.1} | {ms:.1} | {triangles}{over} | {rmse:.5} | {psnr:.2} | {max:.3} |");
        write(&args.out, file.trim_end_matches(".json"), &frame)?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!(
                "orange_bench: {e}\nusage: orange_bench [--frames N] [--reference-px P] [--reference-samples S] [--out DIR]"
            );
            return ExitCode::from(2);
        }
    };
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("orange_bench: {e}");
            ExitCode::FAILURE
        }
    }
}
