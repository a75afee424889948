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

/// A panel of [`figure3`]: its title and, per group, the shares after each stage for the
/// method and for the baseline.
pub type BarPanel = (&'static str, Vec<[Vec<f64>; 2]>);

/// Grouped bar charts like Figure 3 of the tactile-experience paper: one group per object, in
/// each the bars of every stage (initial grasp, then each adjustment), the method's (blue) beside
/// the baseline's (grey), darker with each stage.
pub fn figure3(file: &Path, groups: &[String], panels: &[BarPanel]) -> Result<()> {
    font();
    let fail = |e: String| Error::invalid(file, "plot", e);
    let root = BitMapBackend::new(file, (1200, 40 + 330 * panels.len() as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let root = root
        .titled(
            "Stable grasps after the initial grasp and each adjustment: experience (blue) vs random (grey)",
            ("sans-serif", 18),
        )
        .map_err(|e| fail(e.to_string()))?;
    let n = groups.len().max(1);
    for (area, (title, data)) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
        let stages = data.first().map_or(1, |d| d[0].len()).max(1);
        let mut chart = ChartBuilder::on(area)
            .caption(*title, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0f64..n as f64, 0.0f64..100.0f64)
            .map_err(|e| fail(e.to_string()))?;
        let labels = groups.to_vec();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n * 2 + 1)
            .x_label_formatter(&|x| {
                let g = x.floor() as usize;
                if (x - g as f64 - 0.5).abs() < 1e-6 {
                    labels.get(g).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc("% of grasps")
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        // Bars: stage by stage, method then baseline, in 80% of each group's width.
        let w = 0.8 / (2 * stages) as f64;
        for (g, pair) in data.iter().enumerate() {
            for k in 0..stages {
                let shade = 0.35 + 0.65 * k as f64 / (stages.max(2) - 1) as f64;
                for (m, values) in pair.iter().enumerate() {
                    let x0 = g as f64 + 0.1 + (2 * k + m) as f64 * w;
                    let v = values.get(k).copied().unwrap_or(0.0) * 100.0;
                    let colour = if m == 0 {
                        RGBColor(
                            (200.0 * (1.0 - shade)) as u8,
                            (120.0 + 80.0 * (1.0 - shade)) as u8,
                            (255.0 - 60.0 * shade) as u8,
                        )
                    } else {
                        let c = (210.0 - 130.0 * shade) as u8;
                        RGBColor(c, c, c)
                    };
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(x0, 0.0), (x0 + w * 0.9, v)],
                            colour.filled(),
                        )))
                        .map_err(|e| fail(e.to_string()))?;
                }
            }
        }
    }
    root.present().map_err(|e| fail(e.to_string()))?;
    Ok(())
}

/// A panel of [`share_curves`]: its title and one named series of shares per line.
pub type CurvePanel<'a> = (&'a str, Vec<(String, Vec<f64>)>);

/// Side-by-side panels of shares (0..1, drawn as %) against the stage 0..N, one coloured line
/// per series with a legend.
pub fn share_curves(file: &Path, title: &str, panels: &[CurvePanel]) -> Result<()> {
    font();
    let fail = |e: String| Error::invalid(file, "plot", e);
    let root = BitMapBackend::new(file, (560 * panels.len().max(1) as u32, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let root = root
        .titled(title, ("sans-serif", 18))
        .map_err(|e| fail(e.to_string()))?;
    let colours = [
        RGBColor(120, 120, 120),
        RGBColor(230, 140, 30),
        BLUE,
        RGBColor(20, 150, 60),
    ];
    for (area, (name, series)) in root.split_evenly((1, panels.len().max(1))).iter().zip(panels) {
        let stages = series.first().map_or(1, |s| s.1.len()).max(2);
        let mut chart = ChartBuilder::on(area)
            .caption(*name, ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(32)
            .y_label_area_size(44)
            .build_cartesian_2d(0.0f64..(stages - 1) as f64, 0.0f64..100.0f64)
            .map_err(|e| fail(e.to_string()))?;
        chart
            .configure_mesh()
            .x_labels(stages)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .x_desc("adjustments")
            .y_desc("% of episodes")
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        for (k, (label, values)) in series.iter().enumerate() {
            let colour = colours[k % colours.len()];
            chart
                .draw_series(LineSeries::new(
                    values.iter().enumerate().map(|(i, v)| (i as f64, v * 100.0)),
                    colour.stroke_width(2),
                ))
                .map_err(|e| fail(e.to_string()))?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|e| fail(e.to_string()))?;
    }
    root.present().map_err(|e| fail(e.to_string()))?;
    Ok(())
}

/// A horizontal bar chart of named values.
pub fn bars(file: &Path, title: &str, items: &[(String, f64)]) -> Result<()> {
    font();
    let fail = |e: String| Error::invalid(file, "plot", e);
    let root = BitMapBackend::new(file, (800, 60 + 40 * items.len().max(1) as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let max = items.iter().map(|i| i.1).fold(0.0f64, f64::max).max(1e-9) * 1.1;
    let n = items.len().max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(140)
        .build_cartesian_2d(0.0f64..max, 0.0f64..n as f64)
        .map_err(|e| fail(e.to_string()))?;
    let labels: Vec<String> = items.iter().map(|i| i.0.clone()).collect();
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(2 * n + 1)
        .y_label_formatter(&|y| {
            let g = y.floor() as usize;
            if (y - g as f64 - 0.5).abs() < 1e-6 {
                labels.get(n - 1 - g).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    for (k, (_, v)) in items.iter().enumerate() {
        let y = (n - 1 - k) as f64;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, y + 0.15), (*v, y + 0.85)],
                BLUE.mix(0.7).filled(),
            )))
            .map_err(|e| fail(e.to_string()))?;
    }
    root.present().map_err(|e| fail(e.to_string()))?;
    Ok(())
}

/// Shares (0..1, drawn as %) against values of `x` (named `x_desc`), one line per series with
/// a legend, and a dashed line at `mark` (a share) when given: a calibration curve.
pub fn share_against(
    file: &Path,
    title: &str,
    x_desc: &str,
    xs: &[f64],
    series: &[(String, Vec<f64>)],
    mark: Option<f64>,
) -> Result<()> {
    font();
    let fail = |e: String| Error::invalid(file, "plot", e);
    let root = BitMapBackend::new(file, (720, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let x_max = xs.iter().copied().fold(0.0f64, f64::max).max(1e-9);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 17))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0f64..x_max, 0.0f64..100.0f64)
        .map_err(|e| fail(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("% of episodes")
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    if let Some(m) = mark {
        chart
            .draw_series(DashedLineSeries::new(
                [(0.0, m * 100.0), (x_max, m * 100.0)],
                6,
                4,
                BLACK.stroke_width(1),
            ))
            .map_err(|e| fail(e.to_string()))?;
    }
    for (k, (label, values)) in series.iter().enumerate() {
        // The first series (the mean) drawn thick and black; the others in palette colours.
        let colour = if k == 0 {
            BLACK
        } else {
            let (r, g, b) = Palette99::pick(k - 1).rgb();
            RGBColor(r, g, b)
        };
        let width = if k == 0 { 3 } else { 1 };
        chart
            .draw_series(LineSeries::new(
                xs.iter().zip(values).map(|(&x, v)| (x, v * 100.0)),
                colour.stroke_width(width),
            ))
            .map_err(|e| fail(e.to_string()))?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(width)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    root.present().map_err(|e| fail(e.to_string()))?;
    Ok(())
}
