//! Text on the image, rasterised on the CPU with ab_glyph from DejaVu Sans
//! (assets/fonts/, Bitstream Vera licence: free to ship and embed).

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use image::RgbaImage;

static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).expect("the embedded font parses"))
}

/// Horizontal anchor of a text run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    Left,
    Centre,
    Right,
}

/// Width and height (ascent + descent) of `text` at `px` pixels, in pixels.
pub fn measure(text: &str, px: f32) -> (f32, f32) {
    let f = font().as_scaled(PxScale::from(px));
    let mut w = 0.0;
    let mut prev = None;
    for ch in text.chars() {
        let id = f.glyph_id(ch);
        if let Some(p) = prev {
            w += f.kern(p, id);
        }
        w += f.h_advance(id);
        prev = Some(id);
    }
    (w, f.ascent() - f.descent())
}

/// Draws `text` with its top at `y` and anchored at `x`, blending coverage
/// over what is there.
pub fn draw(img: &mut RgbaImage, text: &str, x: f32, y: f32, px: f32, rgb: [u8; 3], align: Align) {
    let f = font().as_scaled(PxScale::from(px));
    let (w, _) = measure(text, px);
    let mut pen = match align {
        Align::Left => x,
        Align::Centre => x - 0.5 * w,
        Align::Right => x - w,
    };
    let baseline = y + f.ascent();
    let mut prev = None;
    let (iw, ih) = (img.width() as i32, img.height() as i32);
    for ch in text.chars() {
        let id = f.glyph_id(ch);
        if let Some(p) = prev {
            pen += f.kern(p, id);
        }
        let glyph = id.with_scale_and_position(PxScale::from(px), ab_glyph::point(pen, baseline));
        pen += f.h_advance(id);
        prev = Some(id);
        let Some(outline) = font().outline_glyph(glyph) else {
            continue;
        };
        let b = outline.px_bounds();
        outline.draw(|gx, gy, c| {
            let px_x = b.min.x as i32 + gx as i32;
            let px_y = b.min.y as i32 + gy as i32;
            if px_x < 0 || px_y < 0 || px_x >= iw || px_y >= ih {
                return;
            }
            let c = c.clamp(0.0, 1.0);
            let p = img.get_pixel_mut(px_x as u32, px_y as u32);
            for (channel, &target) in p.0.iter_mut().zip(rgb.iter()).take(3) {
                *channel = (*channel as f32 * (1.0 - c) + target as f32 * c).round() as u8;
            }
        });
    }
}
