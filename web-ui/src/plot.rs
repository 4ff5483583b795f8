//! Speed against accuracy, drawn with egui_plot. One [`Chart`] type for both pictures the preview
//! shows: where a render's milliseconds go (bars per pass, one series per render, side by side
//! when comparing two), and, when `GET /v1/tradeoffs` lands, time against error per method
//! ([`Chart::Tradeoff`]: one series per method, a point per setting, joined in order).

use eframe::egui::{self, Color32};
use egui_plot::{Bar, BarChart, Legend, Line, Plot, PlotPoints, Points};

use crate::api::PassTime;

/// One render's pass times.
#[derive(Clone, Debug, PartialEq)]
pub struct BarSeries {
    /// Legend name (e.g. `A: perspective`).
    pub label: String,
    /// Its passes, in the order they ran.
    pub passes: Vec<PassTime>,
}

/// One setting of a method in the speed-against-accuracy study.
#[derive(Clone, Debug, PartialEq)]
pub struct TradeoffPoint {
    /// The setting (e.g. `16x`).
    pub label: String,
    /// Time in milliseconds.
    pub ms: f64,
    /// Error against the reference (e.g. RMSE), lower is better.
    pub error: f64,
}

/// One method's settings, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct TradeoffSeries {
    /// The method (e.g. `anisotropic`).
    pub label: String,
    /// Its settings.
    pub points: Vec<TradeoffPoint>,
}

/// What a plot shows.
#[derive(Clone, Debug, PartialEq)]
pub enum Chart {
    /// Milliseconds per pass; several series are drawn as grouped bars.
    Passes(Vec<BarSeries>),
    /// Time (x) against error (y), one line of points per method.
    Tradeoff {
        /// What the y axis measures (e.g. `RMSE`).
        error_label: String,
        /// The methods.
        series: Vec<TradeoffSeries>,
    },
}

const PALETTE: [Color32; 4] = [
    Color32::from_rgb(0x4e, 0xa8, 0xde),
    Color32::from_rgb(0xf0, 0x9a, 0x3e),
    Color32::from_rgb(0x6c, 0xc6, 0x7a),
    Color32::from_rgb(0xd0, 0x6c, 0xc0),
];

impl Chart {
    /// The pass names along the x axis: every series' passes, first appearance first.
    pub fn categories(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        if let Chart::Passes(series) = self {
            for s in series {
                for p in &s.passes {
                    if !out.contains(&p.name) {
                        out.push(p.name.clone());
                    }
                }
            }
        }
        out
    }

    /// Whether there is nothing to draw.
    pub fn is_empty(&self) -> bool {
        match self {
            Chart::Passes(s) => s.iter().all(|s| s.passes.is_empty()),
            Chart::Tradeoff { series, .. } => series.iter().all(|s| s.points.is_empty()),
        }
    }

    /// One line per series, for reading without the plot (and for screen readers).
    pub fn summary(&self) -> Vec<String> {
        match self {
            Chart::Passes(series) => series
                .iter()
                .map(|s| {
                    let total: f64 = s.passes.iter().map(|p| p.ms).sum();
                    let parts: Vec<String> =
                        s.passes.iter().map(|p| format!("{} {:.2} ms", p.name, p.ms)).collect();
                    format!("{}: {:.2} ms in all ({})", s.label, total, parts.join(", "))
                })
                .collect(),
            Chart::Tradeoff { error_label, series } => series
                .iter()
                .map(|s| {
                    let parts: Vec<String> = s
                        .points
                        .iter()
                        .map(|p| format!("{} {:.2} ms {error_label} {:.4}", p.label, p.ms, p.error))
                        .collect();
                    format!("{}: {}", s.label, parts.join(", "))
                })
                .collect(),
        }
    }

    /// Draws the chart in the space given, with a summary line per series beneath it.
    pub fn show(&self, ui: &mut egui::Ui, id_salt: &str) {
        if self.is_empty() {
            ui.weak("No timings yet: render to see where the milliseconds go.");
            return;
        }
        let summary_height = 18.0 * self.summary().len() as f32 + 4.0;
        let height = (ui.available_height() - summary_height).max(80.0);
        match self {
            Chart::Passes(series) => self.show_bars(ui, id_salt, series, height),
            Chart::Tradeoff { error_label, series } => {
                show_tradeoff(ui, id_salt, error_label, series, height)
            }
        }
        for line in self.summary() {
            ui.label(egui::RichText::new(line).small());
        }
    }

    fn show_bars(&self, ui: &mut egui::Ui, id_salt: &str, series: &[BarSeries], height: f32) {
        let cats = self.categories();
        let n = series.len().max(1) as f64;
        let width = 0.8 / n;
        let names = cats.clone();
        Plot::new(id_salt)
            .height(height)
            .legend(Legend::default())
            .allow_scroll(false)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_boxed_zoom(false)
            .show_grid([false, true])
            .y_axis_label("ms")
            .include_y(0.0)
            .x_axis_formatter(move |mark, _range| {
                let i = mark.value.round();
                if (mark.value - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
                    names[i as usize].clone()
                } else {
                    String::new()
                }
            })
            .show(ui, |plot| {
                for (si, s) in series.iter().enumerate() {
                    let offset = (si as f64 - (n - 1.0) / 2.0) * width;
                    let bars: Vec<Bar> = s
                        .passes
                        .iter()
                        .filter_map(|p| {
                            let x = cats.iter().position(|c| c == &p.name)? as f64 + offset;
                            Some(Bar::new(x, p.ms).width(width * 0.95).name(&p.name))
                        })
                        .collect();
                    plot.bar_chart(
                        BarChart::new(s.label.clone(), bars)
                            .color(PALETTE[si % PALETTE.len()])
                            .element_formatter(Box::new(|bar, _| {
                                format!("{}: {:.3} ms", bar.name, bar.value)
                            })),
                    );
                }
            });
    }
}

fn show_tradeoff(
    ui: &mut egui::Ui,
    id_salt: &str,
    error_label: &str,
    series: &[TradeoffSeries],
    height: f32,
) {
    Plot::new(id_salt)
        .height(height)
        .legend(Legend::default())
        .x_axis_label("time (ms)")
        .y_axis_label(error_label.to_owned())
        .show(ui, |plot| {
            for (si, s) in series.iter().enumerate() {
                let color = PALETTE[si % PALETTE.len()];
                let pts: Vec<[f64; 2]> = s.points.iter().map(|p| [p.ms, p.error]).collect();
                plot.line(Line::new(s.label.clone(), PlotPoints::from(pts.clone())).color(color));
                plot.points(Points::new(s.label.clone(), PlotPoints::from(pts)).color(color).radius(3.5));
            }
        });
}

// Native only: the harness (and a dropped file's synchronous read) are not on wasm32.
#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    fn pass(name: &str, ms: f64) -> PassTime {
        PassTime { name: name.into(), ms }
    }

    #[test]
    fn categories_merge_every_series_in_first_appearance_order() {
        let chart = Chart::Passes(vec![
            BarSeries { label: "A".into(), passes: vec![pass("layer:back", 2.0), pass("composite", 0.5)] },
            BarSeries { label: "B".into(), passes: vec![pass("layer:front", 1.0), pass("composite", 0.25)] },
        ]);
        assert_eq!(chart.categories(), ["layer:back", "composite", "layer:front"]);
        assert_eq!(
            chart.summary(),
            [
                "A: 2.50 ms in all (layer:back 2.00 ms, composite 0.50 ms)",
                "B: 1.25 ms in all (layer:front 1.00 ms, composite 0.25 ms)"
            ]
        );
        assert!(!chart.is_empty() && Chart::Passes(vec![]).is_empty());
    }

    #[test]
    fn both_kinds_draw_headless() {
        let bars = Chart::Passes(vec![BarSeries { label: "render".into(), passes: vec![pass("main", 3.0)] }]);
        let tradeoff = Chart::Tradeoff {
            error_label: "RMSE".into(),
            series: vec![TradeoffSeries {
                label: "anisotropic".into(),
                points: vec![
                    TradeoffPoint { label: "2x".into(), ms: 4.0, error: 0.02 },
                    TradeoffPoint { label: "16x".into(), ms: 9.0, error: 0.008 },
                ],
            }],
        };
        use egui_kittest::kittest::Queryable as _;
        let mut h = egui_kittest::Harness::new_ui(|ui| {
            bars.show(ui, "bars");
            tradeoff.show(ui, "tradeoff");
        });
        h.run();
        h.get_by_label("render: 3.00 ms in all (main 3.00 ms)");
        h.get_by_label("anisotropic: 2x 4.00 ms RMSE 0.0200, 16x 9.00 ms RMSE 0.0080");
    }
}
