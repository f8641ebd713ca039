//! PNG line plots drawn with the image crate alone: axes, ticks, labels in
//! a built-in 5x7 bitmap font (no system fonts), polylines and markers.

use image::{Rgb, RgbImage};

/// A series to draw.
pub struct Series<'a> {
    pub label: &'a str,
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub color: [u8; 3],
    /// Markers (measured data) or a line (a model).
    pub markers: bool,
}

/// A panel of a figure.
pub struct Panel<'a> {
    pub title: String,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub series: Vec<Series<'a>>,
}

pub const BLACK: [u8; 3] = [0, 0, 0];
pub const GREY: [u8; 3] = [150, 150, 150];
pub const BLUE: [u8; 3] = [31, 119, 180];
pub const ORANGE: [u8; 3] = [230, 110, 20];
pub const GREEN: [u8; 3] = [20, 150, 60];
pub const RED: [u8; 3] = [200, 30, 30];

/// 5x7 glyphs: 7 rows of 5 bits, most significant bit on the left.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [31, 2, 4, 2, 1, 17, 14],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        'A' => [14, 17, 17, 31, 17, 17, 17],
        'B' => [30, 17, 17, 30, 17, 17, 30],
        'C' => [14, 17, 16, 16, 16, 17, 14],
        'D' => [28, 18, 17, 17, 17, 18, 28],
        'E' => [31, 16, 16, 30, 16, 16, 31],
        'F' => [31, 16, 16, 30, 16, 16, 16],
        'G' => [14, 17, 16, 23, 17, 17, 15],
        'H' => [17, 17, 17, 31, 17, 17, 17],
        'I' => [14, 4, 4, 4, 4, 4, 14],
        'J' => [7, 2, 2, 2, 2, 18, 12],
        'K' => [17, 18, 20, 24, 20, 18, 17],
        'L' => [16, 16, 16, 16, 16, 16, 31],
        'M' => [17, 27, 21, 21, 17, 17, 17],
        'N' => [17, 17, 25, 21, 19, 17, 17],
        'O' => [14, 17, 17, 17, 17, 17, 14],
        'P' => [30, 17, 17, 30, 16, 16, 16],
        'Q' => [14, 17, 17, 17, 21, 18, 13],
        'R' => [30, 17, 17, 30, 20, 18, 17],
        'S' => [15, 16, 16, 14, 1, 1, 30],
        'T' => [31, 4, 4, 4, 4, 4, 4],
        'U' => [17, 17, 17, 17, 17, 17, 14],
        'V' => [17, 17, 17, 17, 17, 10, 4],
        'W' => [17, 17, 17, 21, 21, 21, 10],
        'X' => [17, 17, 10, 4, 10, 17, 17],
        'Y' => [17, 17, 17, 10, 4, 4, 4],
        'Z' => [31, 1, 2, 4, 8, 16, 31],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        ',' => [0, 0, 0, 0, 12, 4, 8],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        '+' => [0, 4, 4, 31, 4, 4, 0],
        '(' => [2, 4, 8, 8, 8, 4, 2],
        ')' => [8, 4, 2, 2, 2, 4, 8],
        '/' => [0, 1, 2, 4, 8, 16, 0],
        '_' => [0, 0, 0, 0, 0, 0, 31],
        ':' => [0, 12, 12, 0, 12, 12, 0],
        '%' => [24, 25, 2, 4, 8, 19, 3],
        '=' => [0, 0, 31, 0, 31, 0, 0],
        '^' => [4, 10, 17, 0, 0, 0, 0],
        _ => [0; 7],
    }
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, Rgb(c));
    }
}

/// Draws text with its top-left at (x, y), `scale` pixels per font pixel.
pub fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, scale: i64, c: [u8; 3]) {
    for (k, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..5 {
                if bits & (16 >> col) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            put(
                                img,
                                x + (k as i64 * 6 + col) * scale + dx,
                                y + row as i64 * scale + dy,
                                c,
                            );
                        }
                    }
                }
            }
        }
    }
}

/// Text drawn vertically (bottom to top) with its bottom-left at (x, y).
fn text_vertical(img: &mut RgbImage, x: i64, y: i64, s: &str, c: [u8; 3]) {
    for (k, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..5 {
                if bits & (16 >> col) != 0 {
                    put(img, x + row as i64, y - (k as i64 * 6 + col), c);
                }
            }
        }
    }
}

fn line(img: &mut RgbImage, x0: f64, y0: f64, x1: f64, y1: f64, c: [u8; 3], w: i64) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let x = (x0 + (x1 - x0) * t).round() as i64;
        let y = (y0 + (y1 - y0) * t).round() as i64;
        for dx in 0..w {
            for dy in 0..w {
                put(img, x + dx - w / 2, y + dy - w / 2, c);
            }
        }
    }
}

/// "Nice" tick positions over [lo, hi].
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-300);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(10.0 * mag);
    let mut v = Vec::new();
    let mut t = (lo / step).ceil() * step;
    while t <= hi + 1e-9 * step {
        v.push(if t.abs() < 1e-12 * step { 0.0 } else { t });
        t += step;
    }
    v
}

fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.2}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{v:.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    }
}

/// Draws `panel` into the rectangle (x, y, w, h) of `img`.
fn draw_panel(img: &mut RgbImage, px: i64, py: i64, pw: i64, ph: i64, panel: &Panel) {
    let (l, r, t, b) = (px + 80, px + pw - 20, py + 40, py + ph - 50);
    let (mut xlo, mut xhi, mut ylo, mut yhi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in &panel.series {
        for (&x, &y) in s.x.iter().zip(s.y) {
            if x.is_finite() && y.is_finite() {
                xlo = xlo.min(x);
                xhi = xhi.max(x);
                ylo = ylo.min(y);
                yhi = yhi.max(y);
            }
        }
    }
    if !xlo.is_finite() {
        return;
    }
    if xhi <= xlo {
        xhi = xlo + 1.0;
    }
    if yhi <= ylo {
        yhi = ylo + 1.0;
    }
    let pad = 0.05 * (yhi - ylo);
    ylo -= pad;
    yhi += pad;
    let sx = |x: f64| l as f64 + (x - xlo) / (xhi - xlo) * (r - l) as f64;
    let sy = |y: f64| b as f64 - (y - ylo) / (yhi - ylo) * (b - t) as f64;
    text(img, l, py + 12, &panel.title, 2, BLACK);
    for tv in ticks(xlo, xhi) {
        let x = sx(tv);
        line(img, x, b as f64, x, b as f64 + 5.0, BLACK, 1);
        line(img, x, t as f64, x, b as f64, [235, 235, 235], 1);
        let s = tick_label(tv);
        text(img, x as i64 - 3 * s.len() as i64, b + 8, &s, 1, BLACK);
    }
    for tv in ticks(ylo, yhi) {
        let y = sy(tv);
        line(img, l as f64 - 5.0, y, l as f64, y, BLACK, 1);
        line(img, l as f64, y, r as f64, y, [235, 235, 235], 1);
        let s = tick_label(tv);
        text(img, l - 8 - 6 * s.len() as i64, y as i64 - 3, &s, 1, BLACK);
    }
    if ylo < 0.0 && yhi > 0.0 {
        line(img, l as f64, sy(0.0), r as f64, sy(0.0), GREY, 1);
    }
    line(img, l as f64, b as f64, r as f64, b as f64, BLACK, 1);
    line(img, l as f64, t as f64, l as f64, b as f64, BLACK, 1);
    text(
        img,
        (l + r) / 2 - 3 * panel.x_label.len() as i64,
        b + 24,
        panel.x_label,
        1,
        BLACK,
    );
    text_vertical(
        img,
        px + 8,
        (t + b) / 2 + 3 * panel.y_label.len() as i64,
        panel.y_label,
        BLACK,
    );
    for s in &panel.series {
        if s.markers {
            for (&x, &y) in s.x.iter().zip(s.y) {
                let (cx, cy) = (sx(x).round() as i64, sy(y).round() as i64);
                for dx in -2..=2 {
                    for dy in -2..=2 {
                        if dx * dx + dy * dy <= 5 {
                            put(img, cx + dx, cy + dy, s.color);
                        }
                    }
                }
            }
        } else {
            for k in 1..s.x.len() {
                line(
                    img,
                    sx(s.x[k - 1]),
                    sy(s.y[k - 1]),
                    sx(s.x[k]),
                    sy(s.y[k]),
                    s.color,
                    2,
                );
            }
        }
    }
    // Legend.
    for (k, s) in panel.series.iter().enumerate() {
        let y = t + 8 + 14 * k as i64;
        let x = r - 8 - 6 * s.label.len() as i64 - 24;
        for dx in 0..16 {
            for dy in 0..3 {
                put(img, x + dx, y + 2 + dy, s.color);
            }
        }
        text(img, x + 22, y, s.label, 1, BLACK);
    }
}

/// Writes a figure of panels stacked vertically.
pub fn write_figure(
    path: &std::path::Path,
    panels: &[Panel],
    width: u32,
    panel_height: u32,
) -> Result<(), String> {
    let h = panel_height * panels.len().max(1) as u32;
    let mut img = RgbImage::from_pixel(width, h, Rgb([255, 255, 255]));
    for (k, p) in panels.iter().enumerate() {
        draw_panel(
            &mut img,
            0,
            k as i64 * panel_height as i64,
            width as i64,
            panel_height as i64,
            p,
        );
    }
    img.save(path)
        .map_err(|e| format!("{}: {e}", path.display()))
}
