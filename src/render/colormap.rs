//! The perceptual colour map for taxel pressures (viridis: even steps in lightness, readable in
//! grey and by most colour-blind readers), a "nice" scale maximum, and sRGB to linear.

/// Viridis at 0, 1/8, ..., 1 (the published sRGB hex values); in between it is interpolated.
const VIRIDIS: [[u8; 3]; 9] = [
    [0x44, 0x01, 0x54],
    [0x47, 0x2d, 0x7b],
    [0x3b, 0x52, 0x8b],
    [0x2c, 0x72, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x28, 0xae, 0x80],
    [0x5e, 0xc9, 0x62],
    [0xad, 0xdc, 0x30],
    [0xfd, 0xe7, 0x25],
];

/// Viridis at `t` in 0..1 (clamped; NaN reads as 0), sRGB components in 0..1.
pub fn viridis(t: f32) -> [f32; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f32;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    [0, 1, 2].map(|k| (a[k] as f32 + (b[k] as f32 - a[k] as f32) * f) / 255.0)
}

/// An sRGB component (0..1) as linear light, what the shader works in.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// An sRGB colour as linear light.
pub fn linear(rgb: [f32; 3]) -> [f32; 3] {
    rgb.map(srgb_to_linear)
}

/// The top of a colour scale that shows `max` (kPa): the next of 1, 2, 5 times a power of ten
/// at or above it, at least `floor`, so that legends read in round numbers and nearby frames
/// share a scale.
pub fn nice_max(max: f32, floor: f32) -> f32 {
    let m = if max.is_finite() { max.max(floor) } else { floor };
    if m <= 0.0 {
        return 1.0;
    }
    let p = 10f32.powf(m.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|k| k * p)
        .find(|&v| v >= m * (1.0 - 1e-6))
        .unwrap_or(10.0 * p)
}

/// The top of the pressure scale for readings peaking at `peak` on a skin that saturates at
/// `saturation` (kPa): [`nice_max`] of the peak (at least 10 kPa), but never above the
/// saturation, which no reading passes.
pub fn pressure_scale(peak: f32, saturation: f32) -> f32 {
    let nice = nice_max(peak, 10.0);
    if saturation.is_finite() && saturation > 0.0 && nice > saturation {
        saturation
    } else {
        nice
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_lightness_rises() {
        let lo = viridis(0.0);
        let hi = viridis(1.0);
        assert!((lo[0] - 0x44 as f32 / 255.0).abs() < 1e-6);
        assert!((hi[1] - 0xe7 as f32 / 255.0).abs() < 1e-6);
        // Perceptual: luminance grows monotonically along the map.
        let lum = |c: [f32; 3]| {
            let l = linear(c);
            0.2126 * l[0] + 0.7152 * l[1] + 0.0722 * l[2]
        };
        let mut last = -1.0;
        for i in 0..=64 {
            let y = lum(viridis(i as f32 / 64.0));
            assert!(y > last, "luminance falls at {i}");
            last = y;
        }
        assert_eq!(viridis(f32::NAN), viridis(0.0));
    }

    #[test]
    fn nice_maxima() {
        assert_eq!(nice_max(0.0, 10.0), 10.0);
        assert_eq!(nice_max(11.0, 10.0), 20.0);
        assert_eq!(nice_max(180.0, 10.0), 200.0);
        assert_eq!(nice_max(200.0, 10.0), 200.0);
        assert_eq!(nice_max(201.0, 10.0), 500.0);
        assert_eq!(nice_max(f32::NAN, 10.0), 10.0);
        assert_eq!(pressure_scale(1500.0, 1500.0), 1500.0);
        assert_eq!(pressure_scale(458.0, 1500.0), 500.0);
    }
}
