//! The pressure legend: a viridis bar with its scale in kPa, drawn onto a read-back picture
//! (plotters, with the bundled DejaVu Sans, so text looks the same on every machine). It is an
//! overlay on the CPU; a window draws its legend with its own UI.

use image::RgbaImage;
use plotters::prelude::*;

use super::colormap::viridis;

/// Draw the legend for a scale of 0..`max_kpa` in the picture's right margin. Pictures too
/// small to hold it (under 160x120) are left as they are.
pub fn draw(picture: &mut RgbaImage, max_kpa: f32) {
    let (w, h) = picture.dimensions();
    if w < 160 || h < 120 || !(max_kpa.is_finite() && max_kpa > 0.0) {
        return;
    }
    crate::plot::font();
    let mut rgb: Vec<u8> = picture.pixels().flat_map(|p| [p.0[0], p.0[1], p.0[2]]).collect();
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        // Sizes follow the picture's height so that the legend reads at any resolution.
        let unit = h as f32 / 480.0;
        let bar_w = (14.0 * unit).round().max(6.0) as i32;
        let bar_h = (h as f32 * 0.45).round() as i32;
        let x0 = w as i32 - bar_w - (58.0 * unit).round() as i32;
        let y0 = (h as i32 - bar_h) / 2;
        // The bar, one filled row per pixel (top: the scale's maximum).
        for y in 0..bar_h {
            let t = 1.0 - y as f32 / (bar_h - 1).max(1) as f32;
            let c = viridis(t).map(|v| (v * 255.0).round() as u8);
            let _ = root.draw(&Rectangle::new(
                [(x0, y0 + y), (x0 + bar_w, y0 + y + 1)],
                RGBColor(c[0], c[1], c[2]).filled(),
            ));
        }
        let _ = root.draw(&Rectangle::new(
            [(x0 - 1, y0 - 1), (x0 + bar_w, y0 + bar_h)],
            RGBColor(60, 60, 60).stroke_width(1),
        ));
        let size = (13.0 * unit).round().max(9.0) as i32;
        let font = ("sans-serif", size).into_font().color(&RGBColor(40, 40, 40));
        for k in 0..=4 {
            let v = max_kpa * k as f32 / 4.0;
            let y = y0 + bar_h - 1 - ((bar_h - 1) as f32 * k as f32 / 4.0).round() as i32;
            let _ = root.draw(&PathElement::new(
                vec![(x0 + bar_w, y), (x0 + bar_w + 4, y)],
                RGBColor(60, 60, 60),
            ));
            // Whole numbers where the tick is one (125, 250), else one decimal (2.5, 7.5).
            let label = if (v - v.round()).abs() < 1e-3 {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            };
            let _ = root.draw(&Text::new(label, (x0 + bar_w + 7, y - size / 2), font.clone()));
        }
        let _ = root.draw(&Text::new("kPa", (x0 - 2, y0 - size - 6), font));
        let _ = root.present();
    }
    for (p, c) in picture.pixels_mut().zip(rgb.chunks_exact(3)) {
        p.0 = [c[0], c[1], c[2], 255];
    }
}
