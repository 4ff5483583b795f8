//! The timings file of `tessel render --timings` (CONTRACT.md).

use serde::Serialize;
use std::collections::BTreeMap;
use tessel_core::Frame;
use tessel_core::passes::PassTiming;
use utoipa::ToSchema;

/// The document.
#[derive(Debug, Serialize, ToSchema)]
pub struct Timings {
    /// Every timed frame, in ms.
    pub frames_ms: Vec<f64>,
    /// Median frame time.
    pub median_ms: f64,
    /// Fastest frame.
    pub min_ms: f64,
    /// Slowest frame.
    pub max_ms: f64,
    /// Median time of each pass.
    pub passes_ms: BTreeMap<String, f64>,
    /// Counters of the last frame.
    pub stats: Stats,
}

/// Counters of the last frame.
#[derive(Debug, Serialize, ToSchema)]
pub struct Stats {
    pub triangles_in: u64,
    pub triangles_rasterized: u64,
    pub triangles_clipped: u64,
    pub tessellated_triangles: u64,
    pub mip_levels_built: u64,
    pub threads: u32,
    pub width: u32,
    pub height: u32,
}

impl Timings {
    /// From the frame times, the per-pass times of every timed frame (medians per pass) and
    /// the last frame (for its counters).
    pub fn new(frames_ms: Vec<f64>, passes: &[Vec<PassTiming>], last: &Frame) -> Self {
        let mut sorted = frames_ms.clone();
        sorted.sort_by(f64::total_cmp);
        let mid = median(&sorted);
        let mut per_pass: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for f in passes {
            for p in f {
                per_pass.entry(p.name.clone()).or_default().push(p.ms);
            }
        }
        let passes_ms = per_pass
            .into_iter()
            .map(|(k, mut v)| {
                v.sort_by(f64::total_cmp);
                (k, median(&v))
            })
            .collect();
        let s = &last.stats;
        Timings {
            median_ms: mid,
            min_ms: sorted.first().copied().unwrap_or(0.0),
            max_ms: sorted.last().copied().unwrap_or(0.0),
            frames_ms,
            passes_ms,
            stats: Stats {
                triangles_in: s.triangles_in,
                triangles_rasterized: s.triangles_rasterized,
                triangles_clipped: s.triangles_clipped,
                tessellated_triangles: s.tessellated_triangles,
                mip_levels_built: s.mip_levels_built,
                threads: s.threads,
                width: s.width,
                height: s.height,
            },
        }
    }
}

fn median(sorted: &[f64]) -> f64 {
    match sorted.len() {
        0 => 0.0,
        n if n % 2 == 1 => sorted[n / 2],
        n => 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]),
    }
}
