//! Labels on pictures: ASCII in font8x8's 8×8 basic Latin font, at any whole scale, on any
//! RGB picture (maps, study charts, the identify overlay).

use image::{Rgb, RgbImage};

/// Writes `s` at pixel (x, y) (its top-left corner) in the 8×8 basic Latin font, each font
/// pixel `scale` pixels wide; what falls outside the picture is cut off, characters outside
/// ASCII are drawn as `?`. Returns the x after the last character.
pub fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, colour: Rgb<u8>, scale: u32) -> i64 {
    let k = i64::from(scale.max(1));
    let mut cx = x;
    for ch in s.chars() {
        let code = if ch.is_ascii() && !ch.is_ascii_control() {
            ch as usize
        } else {
            b'?' as usize
        };
        let glyph = font8x8::legacy::BASIC_LEGACY
            .get(code)
            .copied()
            .unwrap_or([0; 8]);
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 0 {
                    continue;
                }
                for dy in 0..k {
                    for dx in 0..k {
                        let (px, py) = (cx + col * k + dx, y + row as i64 * k + dy);
                        if px >= 0
                            && py >= 0
                            && (px as u32) < img.width()
                            && (py as u32) < img.height()
                        {
                            img.put_pixel(px as u32, py as u32, colour);
                        }
                    }
                }
            }
        }
        cx += 8 * k;
    }
    cx
}

/// How wide `s` is in [`text`] at `scale`, pixels.
pub fn text_width(s: &str, scale: u32) -> i64 {
    s.chars().count() as i64 * 8 * i64::from(scale.max(1))
}
