//! The viridis colour map (van der Walt & Smith, matplotlib 2015):
//! perceptually uniform, readable in grey scale and by colour-blind readers.
//!
//! It is evaluated from the degree-6 polynomial fit by Matt Zucker
//! (shadertoy "viridis approximation", CC0), which alone strays up to 3.5/255
//! from matplotlib's table, plus a piecewise-linear correction that makes it
//! pass exactly through the nine stops of viridis(9) (the matplotlib data as
//! R's viridisLite lists it), and sampled once into a 256-entry table. The
//! GPU colours fragments from that same table (linear interpolation between
//! entries) and the colour bar is drawn from it, so the bar's ends are
//! exactly the colours of the field's extremes.

/// Entries of the table shared with the shader (`lut` in shaders/render/mesh.wgsl).
pub const LUT_SIZE: usize = 256;

const C: [[f64; 3]; 7] = [
    [
        0.277_727_327_223_417_7,
        0.005_407_344_544_966_578,
        0.334_099_805_335_306_1,
    ],
    [
        0.105_093_043_108_577_4,
        1.404_613_529_898_575,
        1.384_590_162_594_685,
    ],
    [
        -0.330_861_828_725_556_3,
        0.214_847_559_468_213,
        0.095_095_163_028_236_59,
    ],
    [
        -4.634_230_498_983_486,
        -5.799_100_973_351_585,
        -19.332_440_956_279_87,
    ],
    [
        6.228_269_936_347_081,
        14.179_933_366_805_09,
        56.690_552_600_681_05,
    ],
    [
        4.776_384_997_670_288,
        -13.745_145_377_746_01,
        -65.353_032_633_372_34,
    ],
    [
        -5.435_455_855_934_631,
        4.645_852_612_178_535,
        26.312_435_249_583_2,
    ],
];

/// viridis(9): matplotlib's viridis at t = 0, 1/8, ..., 1, 8-bit sRGB.
pub const STOPS: [[u8; 3]; 9] = [
    [0x44, 0x01, 0x54],
    [0x47, 0x2D, 0x7B],
    [0x3B, 0x52, 0x8B],
    [0x2C, 0x72, 0x8E],
    [0x21, 0x90, 0x8C],
    [0x27, 0xAD, 0x81],
    [0x5D, 0xC8, 0x63],
    [0xAA, 0xDC, 0x32],
    [0xFD, 0xE7, 0x25],
];

fn polynomial(t: f64) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut v = C[6][k];
        for i in (0..6).rev() {
            v = C[i][k] + t * v;
        }
        *o = v;
    }
    out
}

/// viridis(t) for t in [0, 1] (clamped), sRGB components in [0, 1].
pub fn viridis(t: f64) -> [f64; 3] {
    let t = t.clamp(0.0, 1.0);
    let x = t * 8.0;
    let i = (x.floor() as usize).min(7);
    let f = x - i as f64;
    let correction =
        |j: usize, k: usize| STOPS[j][k] as f64 / 255.0 - polynomial(j as f64 / 8.0)[k];
    let p = polynomial(t);
    let mut out = [0.0; 3];
    for k in 0..3 {
        let c = (1.0 - f) * correction(i, k) + f * correction(i + 1, k);
        out[k] = (p[k] + c).clamp(0.0, 1.0);
    }
    out
}

/// The shared table, RGBA in [0, 1].
pub fn lut() -> Vec<[f32; 4]> {
    (0..LUT_SIZE)
        .map(|i| {
            let c = viridis(i as f64 / (LUT_SIZE - 1) as f64);
            [c[0] as f32, c[1] as f32, c[2] as f32, 1.0]
        })
        .collect()
}

/// The colour of normalised value t from the table, as the shader computes
/// it (linear between entries), as 8-bit sRGB.
pub fn lut_rgb8(lut: &[[f32; 4]], t: f64) -> [u8; 3] {
    let x = t.clamp(0.0, 1.0) as f32 * (LUT_SIZE - 1) as f32;
    let i = (x.floor() as usize).min(LUT_SIZE - 2);
    let f = x - i as f32;
    let mut out = [0u8; 3];
    for k in 0..3 {
        let v = lut[i][k] * (1.0 - f) + lut[i + 1][k] * f;
        out[k] = (v * 255.0).round().clamp(0.0, 255.0) as u8;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_through_the_stops_and_stays_smooth() {
        for (j, rgb) in STOPS.iter().enumerate() {
            let c = viridis(j as f64 / 8.0);
            for k in 0..3 {
                assert!((c[k] * 255.0 - rgb[k] as f64).abs() < 0.01, "stop {j}");
            }
        }
        // Lightness grows monotonically (the point of viridis).
        let lum = |c: [f64; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
        for i in 0..255 {
            assert!(lum(viridis((i + 1) as f64 / 255.0)) > lum(viridis(i as f64 / 255.0)));
        }
    }
}
