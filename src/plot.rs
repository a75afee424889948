//! PNG plots (plotters, with a bundled DejaVu Sans so that text renders on any machine).

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

use crate::error::{Error, Result};

static FONT: Once = Once::new();

/// Register the bundled font as plotters' `sans-serif`.
pub(crate) fn font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
        // The font is bundled: a failure here is a build defect, and plots then lack text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

/// One panel of a stacked time plot: a step series and an optional threshold line.
pub struct Panel<'a> {
    /// Panel title.
    pub title: &'a str,
    /// Values, one per time.
    pub values: &'a [f64],
    /// Horizontal threshold line.
    pub threshold: Option<f64>,
    /// The sample where a decision fell (a vertical line).
    pub decision: Option<usize>,
}

/// Stacked panels over a shared time axis, like the stability paper's Figures 1 and 2.
pub fn time_panels(file: &Path, title: &str, times: &[f64], panels: &[Panel]) -> Result<()> {
    font();
    let fail = |e: String| Error::invalid(file, "plot", e);
    let height = 40 + 220 * panels.len() as u32;
    let root = BitMapBackend::new(file, (900, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let root = root
        .titled(title, ("sans-serif", 20))
        .map_err(|e| fail(e.to_string()))?;
    let t_end = times.last().copied().unwrap_or(1.0).max(1e-6);
    let t0 = times.first().copied().unwrap_or(0.0);
    for (area, p) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
        let mut chart = ChartBuilder::on(area)
            .caption(p.title, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(44)
            .build_cartesian_2d(t0..t_end, -0.05f64..1.05f64)
            .map_err(|e| fail(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("time, s")
            .y_labels(6)
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        chart
            .draw_series(LineSeries::new(
                times.iter().zip(p.values).map(|(&t, &v)| (t, v)),
                BLUE.stroke_width(2),
            ))
            .map_err(|e| fail(e.to_string()))?;
        if let Some(thr) = p.threshold {
            chart
                .draw_series(LineSeries::new([(t0, thr), (t_end, thr)], RED.stroke_width(1)))
                .map_err(|e| fail(e.to_string()))?;
        }
        if let Some(k) = p.decision.and_then(|k| times.get(k)) {
            chart
                .draw_series(LineSeries::new([(*k, -0.05), (*k, 1.05)], GREEN.stroke_width(2)))
                .map_err(|e| fail(e.to_string()))?;
        }
    }
    root.present().map_err(|e| fail(e.to_string()))?;
    Ok(())
}
