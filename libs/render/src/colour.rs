//! Colours and colour maps: a distinct palette per label, a ramp for heights and depths,
//! packed cloud colours, and the dimming and shading the pictures use.

/// 8-bit red, green, blue.
pub type Rgb = [u8; 3];

/// Label 0 (no object: table, background, outliers).
pub const NO_LABEL: Rgb = [150, 150, 150];

/// Ten well-separated hues (Tableau 10 without its grey, which is label 0's).
const PALETTE: [Rgb; 9] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [188, 189, 34],
    [23, 190, 207],
];

/// Label 0 grey, labels 1.. a distinct hue each (the palette repeats after nine).
pub fn label_colour(label: u32) -> Rgb {
    if label == 0 {
        NO_LABEL
    } else {
        PALETTE[(label as usize - 1) % PALETTE.len()]
    }
}

/// Stops of a viridis-like ramp: dark blue, teal, green, yellow; monotonic in lightness, so
/// it reads in grey print too.
const RAMP: [Rgb; 5] = [
    [68, 1, 84],
    [59, 82, 139],
    [33, 145, 140],
    [94, 201, 98],
    [253, 231, 37],
];

/// `t` in [0, 1] (clamped; NaN is 0) along the ramp.
pub fn ramp(t: f32) -> Rgb {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (RAMP.len() - 1) as f32;
    let i = (x.floor() as usize).min(RAMP.len() - 2);
    let f = x - i as f32;
    let (a, b) = (RAMP[i], RAMP[i + 1]);
    std::array::from_fn(|k| {
        (f32::from(a[k]) + f * (f32::from(b[k]) - f32::from(a[k]))).round() as u8
    })
}

/// `value` between `lo` and `hi` along the ramp (`lo` at the dark end).
pub fn ramp_between(value: f32, lo: f32, hi: f32) -> Rgb {
    let span = hi - lo;
    ramp(if span > 0.0 { (value - lo) / span } else { 0.5 })
}

/// A cloud's packed `0x00RRGGBB`.
pub fn unpack_rgb(rgb: u32) -> Rgb {
    [(rgb >> 16) as u8, (rgb >> 8) as u8, rgb as u8]
}

/// `c` moved `amount` (0: unchanged, 1: `toward`) towards `toward`.
pub fn mix(c: Rgb, toward: Rgb, amount: f32) -> Rgb {
    let a = amount.clamp(0.0, 1.0);
    std::array::from_fn(|k| {
        (f32::from(c[k]) + a * (f32::from(toward[k]) - f32::from(c[k]))).round() as u8
    })
}

/// `c` times `intensity` (clamped to [0, 1]): the shaded face colour.
pub fn shade(c: Rgb, intensity: f32) -> Rgb {
    let i = intensity.clamp(0.0, 1.0);
    c.map(|v| (f32::from(v) * i).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_grey_then_distinct() {
        assert_eq!(label_colour(0), NO_LABEL);
        let first: Vec<Rgb> = (1..=9).map(label_colour).collect();
        for (i, a) in first.iter().enumerate() {
            assert_ne!(*a, NO_LABEL);
            for b in &first[i + 1..] {
                assert_ne!(a, b);
            }
        }
        assert_eq!(label_colour(10), label_colour(1));
    }

    #[test]
    fn ramp_ends_and_clamps() {
        assert_eq!(ramp(0.0), RAMP[0]);
        assert_eq!(ramp(1.0), RAMP[4]);
        assert_eq!(ramp(-3.0), RAMP[0]);
        assert_eq!(ramp(f32::NAN), RAMP[0]);
        assert_eq!(ramp(0.5), RAMP[2]);
        assert_eq!(ramp_between(2.0, 2.0, 2.0), RAMP[2]);
    }

    #[test]
    fn packing_mixing_and_shading() {
        assert_eq!(unpack_rgb(0x00FF8001), [255, 128, 1]);
        assert_eq!(mix([0, 0, 0], [200, 100, 50], 0.5), [100, 50, 25]);
        assert_eq!(shade([200, 100, 50], 0.5), [100, 50, 25]);
        assert_eq!(shade([200, 100, 50], 2.0), [200, 100, 50]);
    }
}
