//! Tactile images in a terminal: one character per taxel, shaded by pressure.

use super::layout::SkinLayout;
use super::sensor::TactileFrame;

const SHADES: [char; 5] = [' ', '░', '▒', '▓', '█'];

/// Every pad's image of `frame`, side by side where they fit, shaded against the frame's peak.
pub fn render(layout: &SkinLayout, frame: &TactileFrame) -> String {
    let peak = frame.values.iter().copied().fold(0.0f32, f32::max);
    let mut out = String::new();
    for (pi, pad) in layout.pads.iter().enumerate() {
        let slice = &frame.values[pad.address..pad.address + pad.size()];
        let m = frame.moments[pi];
        let centroid = if m[0] > 0.0 {
            format!(", centroid (col {:.1}, row {:.1})", m[1] / m[0], m[2] / m[0])
        } else {
            String::new()
        };
        out.push_str(&format!(
            "  {} ({} x {}): max {:.1} kPa, force {:.2} N{}\n",
            pad.name,
            pad.rows,
            pad.cols,
            slice.iter().copied().fold(0.0f32, f32::max),
            frame.taxel_force[pi],
            centroid
        ));
        let mut grid = vec![vec!['·'; pad.cols]; pad.rows];
        for (t, &v) in pad.taxels.iter().zip(slice) {
            grid[t.row][t.col] = if v <= 0.0 || peak <= 0.0 {
                ' '
            } else {
                let k = ((v / peak) * (SHADES.len() - 1) as f32).ceil() as usize;
                SHADES[k.clamp(1, SHADES.len() - 1)]
            };
        }
        for row in grid {
            out.push_str("    |");
            for ch in row {
                out.push(ch);
                out.push(ch);
            }
            out.push_str("|\n");
        }
    }
    out.push_str(&format!("  ('·' no taxel, ' ' zero, '█' = {peak:.1} kPa)\n"));
    out
}
