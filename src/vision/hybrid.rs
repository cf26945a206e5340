//! zxing's hybrid binarizer (rxing's `HybridBinarizer`), its black matrix made a row of words
//! at a time: the same bits. rxing sets them one at a time, and for the crops the DataMatrix
//! reader decodes (enlarged twice, turned) that was a fifth of the decoding.
//!
//! The algorithm, as zxing has it: the picture in blocks of 8 × 8 pixels (the last row and
//! column of blocks moved in to end at the picture's edge, overlapping the one before); each
//! block's black point is its mean, or — when its grey levels span no more than 24 — half its
//! least, raised to its upper and left neighbours' when they say more; each block's threshold
//! is the mean of the 5 × 5 black points around it (the window moved in at the edges); a pixel
//! is black when it is no brighter than the threshold of a block that holds it. Pictures under
//! 40 pixels on a side go to rxing's own (its global histogram).

use std::borrow::Cow;

use rxing::common::{BitArray, BitMatrix, HybridBinarizer, LineOrientation, Result};
use rxing::{Binarizer, Luma8Source, LuminanceSource};

/// Block side, pixels.
const BLOCK: usize = 8;
/// zxing's `MINIMUM_DIMENSION`: smaller pictures take the global histogram.
const MINIMUM: usize = BLOCK * 5;
/// Bits in a word of rxing's bit arrays (`usize`).
const WORD: usize = usize::BITS as usize;
/// zxing's `MIN_DYNAMIC_RANGE`.
const MIN_RANGE: u8 = 24;

/// A binarizer giving rxing's hybrid black matrix, made here.
pub struct Hybrid<'a> {
    rxing: HybridBinarizer<Luma8Source<'a>>,
    /// Made here when the picture is large enough; else rxing's.
    matrix: Option<BitMatrix>,
}

impl<'a> Hybrid<'a> {
    /// The black matrix of `source`, made at once.
    pub fn new(source: Luma8Source<'a>) -> Self {
        let (w, h) = (source.get_width(), source.get_height());
        let matrix = if w >= MINIMUM && h >= MINIMUM {
            black_matrix(&source.get_matrix(), w, h)
        } else {
            None
        };
        Hybrid {
            rxing: HybridBinarizer::new(source),
            matrix,
        }
    }
}

impl<'a> Binarizer for Hybrid<'a> {
    type Source = Luma8Source<'a>;

    fn get_luminance_source(&self) -> &Self::Source {
        self.rxing.get_luminance_source()
    }

    fn get_black_row(&self, y: usize) -> Result<Cow<'_, BitArray>> {
        self.rxing.get_black_row(y)
    }

    fn get_black_row_from_matrix(&self, y: usize) -> Result<Cow<'_, BitArray>> {
        match &self.matrix {
            Some(m) => Ok(Cow::Owned(m.getRow(y as u32))),
            None => self.rxing.get_black_row_from_matrix(y),
        }
    }

    fn get_black_matrix(&self) -> Result<&BitMatrix> {
        match &self.matrix {
            Some(m) => Ok(m),
            None => self.rxing.get_black_matrix(),
        }
    }

    fn get_black_line(&self, l: usize, lt: LineOrientation) -> Result<Cow<'_, BitArray>> {
        self.rxing.get_black_line(l, lt)
    }

    fn create_binarizer(&self, source: Self::Source) -> Self {
        Hybrid::new(source)
    }

    fn get_width(&self) -> usize {
        self.rxing.get_width()
    }

    fn get_height(&self) -> usize {
        self.rxing.get_height()
    }
}

/// Where block `b` of `n` begins along a side of `len` pixels (the last moved in).
fn block_start(b: usize, len: usize) -> usize {
    (b * BLOCK).min(len - BLOCK)
}

/// The hybrid black matrix of `lum` (`w × h`, both at least [`MINIMUM`]).
#[allow(
    clippy::indexing_slicing,
    reason = "`lum` is w × h (rxing's source checks it); blocks begin at most 8 before either \
              side's end and hold 8 × 8 pixels; `points` and `thresholds` are sw × sh and are \
              indexed by block column below sw and block row below sh"
)]
fn black_matrix(lum: &[u8], w: usize, h: usize) -> Option<BitMatrix> {
    if lum.len() != w * h || w < MINIMUM || h < MINIMUM {
        return None;
    }
    let (sw, sh) = (w.div_ceil(BLOCK), h.div_ceil(BLOCK));
    // Black points, block by block in order (each looks at those above and to its left).
    // Each row of blocks: the sum, least and most of each column over its 8 rows first (a
    // straight pass the compiler vectorises), then each block's 8 columns.
    let mut points = vec![0u32; sw * sh];
    let (mut sums, mut los, mut his) = (vec![0u16; w], vec![0u8; w], vec![0u8; w]);
    for by in 0..sh {
        let y0 = block_start(by, h);
        let first = &lum[y0 * w..(y0 + 1) * w];
        for (s, &p) in sums.iter_mut().zip(first) {
            *s = u16::from(p);
        }
        los.copy_from_slice(first);
        his.copy_from_slice(first);
        for row in lum[(y0 + 1) * w..].chunks(w).take(BLOCK - 1) {
            for (((s, lo), hi), &p) in sums.iter_mut().zip(&mut los).zip(&mut his).zip(row) {
                *s += u16::from(p);
                *lo = (*lo).min(p);
                *hi = (*hi).max(p);
            }
        }
        for bx in 0..sw {
            let x0 = block_start(bx, w);
            let sum: u32 = sums[x0..x0 + BLOCK].iter().map(|&s| u32::from(s)).sum();
            let lo = los[x0..x0 + BLOCK].iter().copied().min().unwrap_or(0);
            let hi = his[x0..x0 + BLOCK].iter().copied().max().unwrap_or(0);
            // zxing stops taking the least and most once they span more than the range, and
            // then uses the mean: the same as looking at them all.
            let mut point = sum >> 6;
            if hi - lo <= MIN_RANGE {
                point = u32::from(lo) / 2;
                if by > 0 && bx > 0 {
                    let near = (points[(by - 1) * sw + bx]
                        + 2 * points[by * sw + bx - 1]
                        + points[(by - 1) * sw + bx - 1])
                        / 4;
                    if u32::from(lo) < near {
                        point = near;
                    }
                }
            }
            points[by * sw + bx] = point;
        }
    }
    // Each block's threshold: the mean of the 5 × 5 black points around it.
    let mut thresholds = vec![0u32; sw * sh];
    for by in 0..sh {
        let top = by.clamp(2, sh - 3);
        for bx in 0..sw {
            let left = bx.clamp(2, sw - 3);
            let mut sum = 0;
            for row in points[(top - 2) * sw..].chunks(sw).take(5) {
                sum += row[left - 2..=left + 2].iter().sum::<u32>();
            }
            thresholds[by * sw + bx] = sum / 25;
        }
    }
    // A pixel's threshold is its block's. (zxing thresholds the moved-in last block of a row
    // or column too, over pixels of the block before it; but both take the same 5 × 5 window,
    // so the same threshold.)
    let mut matrix = BitMatrix::new(w as u32, h as u32).ok()?;
    let mut limit = vec![0u8; w];
    let mut row_bits = BitArray::with_size(w);
    for y in 0..h {
        if y % BLOCK == 0 {
            let of_row = &thresholds[(y / BLOCK) * sw..(y / BLOCK + 1) * sw];
            for (l, &t) in limit.chunks_mut(BLOCK).zip(of_row) {
                // Means of grey levels: never above 255.
                l.fill(t.min(255) as u8);
            }
        }
        let row = &lum[y * w..(y + 1) * w];
        for (k, (px, lim)) in row.chunks(WORD).zip(limit.chunks(WORD)).enumerate() {
            let mut bits = 0usize;
            let (px8, lim8) = (px.chunks_exact(8), lim.chunks_exact(8));
            let tail = px8.remainder().iter().zip(lim8.remainder());
            let mut i = 0;
            for (p, t) in px8.zip(lim8) {
                bits |= usize::from(no_brighter(p, t)) << i;
                i += 8;
            }
            for (&p, &t) in tail {
                bits |= usize::from(p <= t) << i;
                i += 1;
            }
            row_bits.setBulk(k * WORD, bits);
        }
        matrix.setRow(y as u32, &row_bits);
    }
    Some(matrix)
}

/// Bit i set when `p[i] <= t[i]`, for eight grey levels and their thresholds at once: in each
/// byte, whether t + (255 − p) + 1 carries out of the byte (t − p does not borrow).
fn no_brighter(p: &[u8], t: &[u8]) -> u8 {
    const LOW: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    const ONES: u64 = 0x0101_0101_0101_0101;
    const HIGH: u64 = 0x8080_8080_8080_8080;
    let word = |b: &[u8]| {
        let mut w = [0u8; 8];
        for (o, &v) in w.iter_mut().zip(b) {
            *o = v;
        }
        u64::from_le_bytes(w)
    };
    let (x, y) = (word(t), !word(p));
    // Each byte's low seven bits and the one summed: bit 7 is the carry into the top bit.
    let low = (x & LOW) + (y & LOW) + ONES;
    let carries = ((x & y) | ((x | y) & low)) & HIGH;
    // Bit 7 of byte i to bit 56 + i: the products land on distinct bits, so nothing carries.
    ((carries >> 7).wrapping_mul(0x0102_0408_1020_4080) >> 56) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use rxing::Luma8LuminanceSource;

    /// rxing's own black matrix of a picture.
    /// (Small pictures' global histogram refuses some pictures: then none.)
    fn rxing_matrix(px: &[u8], w: usize, h: usize) -> Option<BitMatrix> {
        let source = Luma8LuminanceSource::new(px.to_vec(), w as u32, h as u32).expect("source");
        HybridBinarizer::new(source)
            .get_black_matrix()
            .ok()
            .cloned()
    }

    fn ours(px: &[u8], w: usize, h: usize) -> Option<BitMatrix> {
        let source = Luma8LuminanceSource::new(px.to_vec(), w as u32, h as u32).expect("source");
        Hybrid::new(source).get_black_matrix().ok().cloned()
    }

    #[test]
    fn the_black_matrix_is_rxings_bit_for_bit_at_every_size_and_contrast() {
        let mut rng = crate::rng::Rng::new(17);
        let mut checked = 0;
        for (w, h) in [
            (40, 40),
            (41, 40),
            (40, 47),
            (63, 64),
            (64, 65),
            (97, 131),
            (200, 143),
            (257, 256),
            (33, 80),
            (80, 12),
        ] {
            for kind in 0..8 {
                // Flat patches (the low-contrast rule and its neighbours), blocks of code-like
                // squares, gradients, noise, all three together, and blocks whose grey levels
                // span just the range and one more beside flat ones darker than their
                // neighbours' black points.
                let px: Vec<u8> = (0..w * h)
                    .map(|i| {
                        let (x, y) = (i % w, i / w);
                        let square = ((x / 5 + y / 7) % 2) as f64;
                        let v = match kind {
                            0 => 200.0 - (x / 16) as f64 * 3.0,
                            1 => 30.0 + 190.0 * square,
                            2 => (x + 2 * y) as f64 % 256.0,
                            3 => 255.0 * rng.uniform(),
                            4 => {
                                let flat = if (x / 24 + y / 24) % 3 == 0 { 1.0 } else { 0.0 };
                                flat * (90.0 + 100.0 * square)
                                    + (1.0 - flat) * 170.0
                                    + 20.0 * rng.uniform()
                            }
                            5 => 128.0 + 100.0 * (x as f64 * 0.3).sin() * square,
                            6 => {
                                let (bx, by) = (x / 8, y / 8);
                                let span = [24.0, 25.0, 23.0][(bx + 2 * by) % 3];
                                100.0 + span * ((x + y) % 2) as f64
                            }
                            _ => {
                                let (bx, by) = (x / 8, y / 8);
                                match (bx * 7 + by * 3) % 4 {
                                    0 => 40.0 + 10.0 * rng.uniform(),
                                    1 => 60.0 + 150.0 * square,
                                    2 => 90.0 + 24.0 * ((x * y) % 2) as f64,
                                    _ => 200.0,
                                }
                            }
                        };
                        v.clamp(0.0, 255.0) as u8
                    })
                    .collect();
                assert_eq!(
                    ours(&px, w, h),
                    rxing_matrix(&px, w, h),
                    "{w}×{h}, kind {kind}"
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 80);
    }

    #[test]
    fn eight_levels_are_compared_at_once_as_one_at_a_time() {
        let mut rng = crate::rng::Rng::new(5);
        let levels = [0u8, 1, 2, 127, 128, 129, 254, 255];
        for k in 0..20_000 {
            let (mut p, mut t) = ([0u8; 8], [0u8; 8]);
            for i in 0..8 {
                // Every pair of edge levels, then random ones, equal ones among them.
                (p[i], t[i]) = if k < 64 {
                    (levels[(k / 8 + i) % 8], levels[(k + i) % 8])
                } else {
                    let a = (rng.uniform() * 256.0) as u8;
                    (
                        a,
                        if rng.uniform() < 0.2 {
                            a
                        } else {
                            (rng.uniform() * 256.0) as u8
                        },
                    )
                };
            }
            let want = (0..8).fold(0u8, |m, i| m | (u8::from(p[i] <= t[i]) << i));
            assert_eq!(no_brighter(&p, &t), want, "{p:?} against {t:?}");
        }
    }

    #[test]
    fn codes_read_the_same_through_it() {
        let sym = crate::vision::datamatrix::encode("ERRAND-42").expect("encodes");
        let img = crate::vision::datamatrix::draw(&sym, 4, 8, 20, 235);
        let (w, h) = (img.width() as usize, img.height() as usize);
        let m = ours(img.as_raw(), w, h);
        assert!(m.is_some());
        assert_eq!(m, rxing_matrix(img.as_raw(), w, h));
    }
}
