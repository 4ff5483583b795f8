//! Compositing throughput: our f32 premultiplied Porter-Duff operators against tiny-skia's 8-bit
//! blend modes, on the same two 1920 × 1080 images, one thread each.
//!
//! For each operator: the median of 30 timed runs after 3 warm-up runs of
//! `Operator::apply_into` (f32 RGBA, 16 bytes a pixel) and of tiny-skia's `draw_pixmap` with
//! the matching blend mode (premultiplied RGBA8, 4 bytes a pixel). The destination is restored
//! from a pristine copy before every run, outside the timing. MP/s counts output pixels; GB/s
//! counts one image's pixel data per output pixel (MP/s × bytes a pixel: 16 ours, 4 tiny-skia).
//!
//! Run: `cargo run --release -p tessel-tests --bin composite_bench`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use tessel_core::image::RgbaImage;
use tessel_tests::operators::OPERATORS;
use tessel_tests::random::{Rng, random_pixmap};
use tiny_skia::{Pixmap, PixmapPaint, Transform};

const W: u32 = 1920;
const H: u32 = 1080;
const WARMUP: usize = 3;
const RUNS: usize = 30;

/// The same pixels as f32, `v / 255`.
fn to_float(p: &Pixmap) -> RgbaImage {
    let pixels = p.data().chunks(4).map(|c| [c[0], c[1], c[2], c[3]].map(|v| f32::from(v) / 255.0)).collect();
    RgbaImage { width: W, height: H, pixels }
}

fn median(mut t: Vec<Duration>) -> Duration {
    t.sort_unstable();
    t[t.len() / 2]
}

/// Times `run` on `state` `WARMUP + RUNS` times, calling `reset` (untimed) before each; the
/// median of the timed runs.
fn time<T>(state: &mut T, reset: impl Fn(&mut T), run: impl Fn(&mut T)) -> Duration {
    let mut times = Vec::with_capacity(RUNS);
    for i in 0..WARMUP + RUNS {
        reset(state);
        let t = Instant::now();
        run(state);
        let e = t.elapsed();
        if i >= WARMUP {
            times.push(e);
        }
    }
    median(times)
}

fn main() {
    let mut rng = Rng(42);
    let (src8, dst8) = (random_pixmap(&mut rng, W, H), random_pixmap(&mut rng, W, H));
    let (src, dst) = (to_float(&src8), to_float(&dst8));
    let mpix = f64::from(W * H) / 1e6;
    println!(
        "composite_bench: {W}×{H}, median of {RUNS} runs after {WARMUP} warm-up, one thread; \
         GB/s = MP/s × bytes a pixel (ours 16, tiny-skia 4)"
    );
    println!(
        "| operator | tiny-skia mode | ours ms | ours MP/s | ours GB/s | tiny-skia ms | tiny-skia MP/s | \
         tiny-skia GB/s | MP/s ours/ts | GB/s ours/ts |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (op, name, mode) in OPERATORS {
        let mut g = dst.clone();
        let ours = time(
            &mut g,
            |g| g.pixels.copy_from_slice(&dst.pixels),
            |g| {
                op.apply_into(black_box(&src), black_box(g));
                black_box(g);
            },
        );
        let mut d8 = dst8.clone();
        let paint = PixmapPaint { blend_mode: mode, ..PixmapPaint::default() };
        let theirs = time(
            &mut d8,
            |d| d.data_mut().copy_from_slice(dst8.data()),
            |d| {
                black_box(&mut *d).draw_pixmap(
                    0,
                    0,
                    black_box(src8.as_ref()),
                    &paint,
                    Transform::identity(),
                    None,
                );
                black_box(d);
            },
        );
        let (o, t) = (ours.as_secs_f64(), theirs.as_secs_f64());
        let (omp, tmp) = (mpix / o, mpix / t);
        let (ogb, tgb) = (omp * 16.0 / 1e3, tmp * 4.0 / 1e3);
        println!(
            "| {name} | {mode:?} | {:.2} | {omp:.0} | {ogb:.2} | {:.2} | {tmp:.0} | {tgb:.2} | {:.2} | {:.2} |",
            o * 1e3,
            t * 1e3,
            omp / tmp,
            ogb / tgb
        );
    }
}
