//! Load: `TESSEL_LOAD_REQUESTS` requests (default 200) from `TESSEL_LOAD_CONCURRENCY` clients
//! (default 16) against the real binary with a pool of 2 workers (and the default queue of 16),
//! loopback only, bounded in count and time. Ignored by default; `scripts/test.sh` runs it with
//! a small count:
//!
//! ```sh
//! TESSEL_LOAD_REQUESTS=200 cargo test -p tessel-server --test load -- --ignored --nocapture
//! ```
//!
//! Reports p50/p95/p99 latency, the status counts and the server's peak RSS (`VmHWM`), and
//! asserts no 5xx, every answer a 200 or a 429, and peak RSS under a bound set from the limits:
//!
//! ```text
//! bound = RSS after start-up
//!       + (workers + queue) × 2 × body     (every admitted request holds its body, and its parse)
//!       + workers × 64 B × W × H × S       (per running render: 16 B colour + 4 B depth + 8 B
//!                                           visibility per sample, the resolved layer and the
//!                                           PNG encoder, rounded up to 64 B per sample)
//!       + workers × 4 × decoded upload     (the decoded map as float RGBA and its mip chain)
//!       + 48 MiB                           (allocator slack, thread stacks, connection buffers)
//! ```

mod common;

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use common::binary::*;
use ureq::unversioned::multipart::{Form, Part};

const WORKERS: u64 = 2;
const QUEUE: u64 = 16;
/// The image: width, height, samples per pixel.
const W: u64 = 256;
const H: u64 = 192;
const S: u64 = 4;
/// The uploaded map's side.
const MAP: u32 = 64;

fn scene(textured: bool) -> String {
    let material = if textured {
        r#""texture": { "map": "wall.png", "filter": "trilinear" }"#
    } else {
        r#""texture": { "map": "tiles" }"#
    };
    format!(
        r#"{{ "image": {{ "width": {W}, "height": {H}, "samples": {S} }},
  "camera": {{ "eye": [0, 1.5, 4], "target": [0, 0.5, 0] }},
  "lights": [ {{ "directional": {{ "direction": [-0.5, -1, -0.4] }} }} ],
  "maps": {{ "tiles": {{ "checker": {{ "size": 64, "checks": 8 }} }} }},
  "materials": {{ "m": {{ "color": [0.9, 0.8, 0.7], {material} }} }},
  "objects": [
    {{ "mesh": {{ "plane": {{ "size": [6, 6] }} }}, "material": "m" }},
    {{ "mesh": {{ "sphere": {{ "radius": 0.6, "segments": 32, "rings": 16 }} }}, "transform": {{ "translate": [0, 0.6, 0] }}, "material": "m" }}
  ] }}"#
    )
}

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

#[test]
#[ignore = "a load test: run with --ignored (scripts/test.sh runs it with a small count)"]
fn load_at_16_concurrent_against_a_pool_of_2() {
    let requests = env_or("TESSEL_LOAD_REQUESTS", 200).min(100_000);
    let concurrency = env_or("TESSEL_LOAD_CONCURRENCY", 16).clamp(1, 256);
    let server = Server::start(&["--workers", &WORKERS.to_string(), "--queue", &QUEUE.to_string()]);
    std::thread::sleep(Duration::from_millis(100));
    let idle_kib = server.proc_status_kib("VmRSS").expect("/proc/PID/status");
    let url = format!("{}/v1/render", server.url);
    let mut png = std::io::Cursor::new(Vec::new());
    image::RgbImage::from_fn(MAP, MAP, |x, y| image::Rgb([(x * 4) as u8, (y * 4) as u8, 128]))
        .write_to(&mut png, image::ImageFormat::Png)
        .unwrap();
    let png = png.into_inner();
    let (plain, textured) = (scene(false), scene(true));

    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::with_capacity(requests));
    let started = Instant::now();
    // Bounded in time as well as count: no request starts after this.
    let cutoff = Duration::from_secs(300);
    std::thread::scope(|s| {
        for _ in 0..concurrency {
            s.spawn(|| {
                let agent = agent();
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= requests || started.elapsed() > cutoff {
                        break;
                    }
                    let t = Instant::now();
                    // Half as JSON, half as multipart with an uploaded PNG (like `curl -F`).
                    let r = if i.is_multiple_of(2) {
                        agent.post(&url).header("content-type", "application/json").send(plain.as_str())
                    } else {
                        let form = Form::new()
                            .part("scene", Part::text(&textured).file_name("scene.json"))
                            .part("wall.png", Part::bytes(&png).file_name("wall.png"));
                        agent.post(&url).send(form)
                    };
                    let status = match r {
                        Ok(resp) => {
                            let a = answer(resp);
                            if a.status == 200 {
                                let img = image::load_from_memory(&a.body).expect("a PNG");
                                assert_eq!((img.width() as u64, img.height() as u64), (W, H));
                            }
                            a.status
                        }
                        Err(e) => panic!("request {i} failed: {e}"),
                    };
                    results.lock().unwrap().push((status, t.elapsed().as_secs_f64() * 1e3));
                }
            });
        }
    });
    let wall = started.elapsed();
    let results = results.into_inner().unwrap();
    let peak_kib = server.proc_status_kib("VmHWM").expect("/proc/PID/status");

    let mut counts: BTreeMap<u16, usize> = BTreeMap::new();
    for (s, _) in &results {
        *counts.entry(*s).or_default() += 1;
    }
    let mut ms: Vec<f64> = results.iter().map(|r| r.1).collect();
    ms.sort_by(f64::total_cmp);
    let body = textured.len().max(plain.len()) as u64 + png.len() as u64 + 1024;
    let decoded = u64::from(MAP) * u64::from(MAP) * 16;
    let bound = idle_kib * 1024
        + (WORKERS + QUEUE) * 2 * body
        + WORKERS * 64 * W * H * S
        + WORKERS * 4 * decoded
        + (48 << 20);
    println!(
        "load: {} requests, {concurrency} concurrent, {WORKERS} workers, queue {QUEUE}, {W}x{H}x{S} samples, {:.1} s",
        results.len(),
        wall.as_secs_f64()
    );
    println!(
        "load: latency ms p50 {:.1}  p95 {:.1}  p99 {:.1}  max {:.1}",
        percentile(&ms, 50.0),
        percentile(&ms, 95.0),
        percentile(&ms, 99.0),
        ms.last().copied().unwrap_or(0.0)
    );
    println!("load: status counts {counts:?}");
    println!(
        "load: server RSS after start-up {:.1} MiB, peak (VmHWM) {:.1} MiB, bound {:.1} MiB",
        idle_kib as f64 / 1024.0,
        peak_kib as f64 / 1024.0,
        bound as f64 / (1 << 20) as f64
    );

    assert_eq!(results.len(), requests, "stopped at the time cutoff");
    assert!(counts.keys().all(|s| *s == 200 || *s == 429), "statuses other than 200/429: {counts:?}");
    assert!(counts.get(&200).copied().unwrap_or(0) > 0, "nothing rendered");
    assert!(peak_kib * 1024 < bound, "peak RSS {peak_kib} KiB over the bound of {bound} bytes");
    // The server logged every request, one line each.
    let log = server.log_with("route=/v1/render", requests);
    assert_eq!(log.lines().filter(|l| l.contains("route=/v1/render")).count(), requests, "{log}");
}
