//! DataMatrix codes: making them (for the template library) and finding every one in a
//! high-resolution image, each with its text and its four corners in the code's own orientation.
//!
//! `rxing` decodes one symbol per call and its whole-image multi reader is slow and misses codes,
//! so [`read`] finds candidate regions itself: on a half-resolution copy, cells dense in strong
//! gradients (a code is edges in every direction at module pitch; an instrument's outline is a
//! line) are grouped into regions, each region is cropped at full resolution and decoded, and a
//! decoded code is painted out so the next code in the same region can be read. Codes are told
//! apart by position, never by text: two instruments of one kind carry the same code.
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the picture's own width and height, and every table is sized from them; `fuzz/` drives arbitrary pictures through this code (the `barcodes` and `identify` targets)"
)]

use image::GrayImage;
use rxing::datamatrix::DataMatrixReader;
use rxing::datamatrix::encoder::SymbolShapeHint;
use rxing::{BarcodeFormat, BinaryBitmap, DecodeHints, EncodeHints, Reader, Writer};

mod timing;

/// A code's module grid (no quiet zone): `dark[row * cols + col]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Symbol {
    /// Rows of modules.
    pub rows: usize,
    /// Columns of modules.
    pub cols: usize,
    /// Whether each module is dark, row-major from the code's top-left.
    pub dark: Vec<bool>,
}

/// The square DataMatrix (ECC 200) symbol for `text`.
pub fn encode(text: &str) -> Result<Symbol, String> {
    let hints = EncodeHints {
        DataMatrixShape: Some(SymbolShapeHint::FORCE_SQUARE),
        Margin: Some("0".into()),
        ..Default::default()
    };
    let m = rxing::datamatrix::DataMatrixWriter
        .encode_with_hints(text, &BarcodeFormat::DATA_MATRIX, 0, 0, &hints)
        .map_err(|e| format!("cannot encode {text:?} as DataMatrix: {e}"))?;
    let (cols, rows) = (m.getWidth() as usize, m.getHeight() as usize);
    let mut dark = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            dark.push(m.get(c as u32, r as u32));
        }
    }
    Ok(Symbol { rows, cols, dark })
}

/// A code found in an image.
#[derive(Debug, Clone, PartialEq)]
pub struct Code {
    /// The decoded text.
    pub text: String,
    /// The code's own top-left, top-right, bottom-right and bottom-left corners (the solid "L"
    /// runs from top-left down to bottom-left and on to bottom-right), image pixels.
    pub corners: [[f64; 2]; 4],
}

impl Code {
    /// The centre of its corners.
    pub fn center(&self) -> [f64; 2] {
        let mut c = [0.0; 2];
        for p in &self.corners {
            c[0] += p[0] / 4.0;
            c[1] += p[1] / 4.0;
        }
        c
    }

    /// Its mean side length, pixels.
    pub fn size(&self) -> f64 {
        (0..4)
            .map(|i| dist(self.corners[i], self.corners[(i + 1) % 4]))
            .sum::<f64>()
            / 4.0
    }

    /// The area of its quadrilateral, square pixels.
    pub fn area(&self) -> f64 {
        let k = &self.corners;
        (0..4)
            .map(|i| {
                let (a, b) = (k[i], k[(i + 1) % 4]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f64>()
            .abs()
            / 2.0
    }

    /// Whether `p` lies inside its quadrilateral.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        inside_quad(&self.corners, p)
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Whether `p` lies inside the convex quadrilateral `q` (either winding).
pub fn inside_quad(q: &[[f64; 2]; 4], p: [f64; 2]) -> bool {
    let mut sign = 0.0f64;
    for i in 0..4 {
        let a = q[i];
        let b = q[(i + 1) % 4];
        let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
        if cross != 0.0 {
            if sign != 0.0 && cross.signum() != sign {
                return false;
            }
            sign = cross.signum();
        }
    }
    true
}

/// How [`read`] looks for codes.
#[derive(Debug, Clone)]
pub struct ReadOptions {
    /// Also hand the whole image to the decoder when it is at most this many pixels (small
    /// images are usually one code; large ones are scanned by regions only).
    pub whole_image_max_px: usize,
    /// Codes one region may hold before it is given up on.
    pub max_per_region: usize,
    /// Also look for light codes on dark (as zxing-cpp's `try_invert`): every region that
    /// yields nothing is tried again inverted. Off for trays, whose labels are printed dark.
    pub also_inverted: bool,
    /// Also try small regions at four times their size, for codes of one-pixel modules. Off
    /// for trays, whose codes have several pixels a module.
    pub tiny_modules: bool,
    /// Also look where no 2 × 2 block of gradient-dense cells is (first or after a code was
    /// read there): codes narrower than three cells (48 px in a large picture) may have none.
    /// Off for trays, whose codes are larger: there such places are the crossings of
    /// instruments' rings and the uncovered corners of codes lying under something, and
    /// looking at them was most of the reader's time, all of it failing.
    pub small_codes: bool,
}

impl ReadOptions {
    /// For any picture, not only a tray's: light codes on dark and one-pixel modules too, as
    /// zxing-cpp reads photographs (`errand barcodes`).
    pub fn any_picture() -> Self {
        ReadOptions {
            also_inverted: true,
            tiny_modules: true,
            small_codes: true,
            ..ReadOptions::default()
        }
    }
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            whole_image_max_px: 1_000_000,
            max_per_region: 4,
            also_inverted: false,
            tiny_modules: false,
            small_codes: false,
        }
    }
}

/// Every DataMatrix code in `img`, in no particular order, each once.
pub fn read(img: &GrayImage) -> Vec<Code> {
    read_with(img, &ReadOptions::default())
}

/// [`read`] with options.
pub fn read_with(img: &GrayImage, opt: &ReadOptions) -> Vec<Code> {
    read_on(img, opt, super::threads::get())
}

/// [`read_with`] on up to `threads` threads.
fn read_on(img: &GrayImage, opt: &ReadOptions, threads: usize) -> Vec<Code> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let mut found: Vec<Code> = Vec::new();
    if w < 8 || h < 8 {
        return found;
    }
    let regions: Vec<Candidate> = candidates(img, threads)
        .into_iter()
        .filter(|r| opt.small_codes || has_block(&r.hot))
        .collect();
    // Regions are decoded independently, on several threads when there are several, and their
    // codes gathered in region order: the same codes whatever the number of threads. The
    // largest are handed out first, so no thread is left with a large one at the end while
    // the others wait.
    let mut by_size: Vec<usize> = (0..regions.len()).collect();
    by_size.sort_by_key(|&i| {
        std::cmp::Reverse(
            regions
                .get(i)
                .map_or(0, |r| (r.rect.x1 - r.rect.x0) * (r.rect.y1 - r.rect.y0)),
        )
    });
    let decode = |k: usize| {
        let i = by_size.get(k).copied().unwrap_or(usize::MAX);
        let codes = regions
            .get(i)
            .map(|r| decode_region(img, r.rect, Some(r), opt))
            .unwrap_or_default();
        (i, codes)
    };
    let mut per_region = super::threads::map_on(threads, regions.len(), decode);
    per_region.sort_by_key(|&(i, _)| i);
    for (_, codes) in per_region {
        for code in codes {
            add_new(&mut found, code);
        }
    }
    if w * h <= opt.whole_image_max_px {
        let whole = decode_region(
            img,
            Rect {
                x0: 0,
                y0: 0,
                x1: w,
                y1: h,
            },
            None,
            opt,
        );
        for code in whole {
            add_new(&mut found, code);
        }
    }
    found
}

/// Adds `code` to `found` unless it is one already there (by position: either's centre inside
/// the other).
fn add_new(found: &mut Vec<Code>, code: Code) {
    let c = code.center();
    if !found
        .iter()
        .any(|f| f.contains(c) || code.contains(f.center()))
    {
        found.push(code);
    }
}

/// A pixel rectangle `x0..x1 × y0..y1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rect {
    /// Left column.
    pub x0: usize,
    /// Top row.
    pub y0: usize,
    /// One past the right column.
    pub x1: usize,
    /// One past the bottom row.
    pub y1: usize,
}

/// Cell size of the candidate search, in half-resolution pixels.
const CELL: usize = 8;

/// Regions that may hold codes: groups of cells dense in strong gradients, padded by a quiet
/// zone, at full resolution.
pub fn candidate_regions(img: &GrayImage) -> Vec<Rect> {
    candidates(img, super::threads::get())
        .into_iter()
        .map(|c| c.rect)
        .collect()
}

/// A region that may hold codes, with what made it one.
struct Candidate {
    rect: Rect,
    /// Its cells dense in strong gradients (column, row of the cell grid).
    hot: Vec<(usize, usize)>,
    /// A cell's side, full-resolution pixels.
    cell_px: f64,
}

impl Candidate {
    /// The centre of cell `c`, full-resolution pixels.
    fn centre(&self, c: (usize, usize)) -> [f64; 2] {
        [
            (c.0 as f64 + 0.5) * self.cell_px,
            (c.1 as f64 + 0.5) * self.cell_px,
        ]
    }

    /// Whether some of its gradient-dense cells lie outside the codes read in it (with
    /// `block`, four of them in a 2 × 2 block): only then can it hold another code. A cell
    /// counts as read when its centre lies within a cell of a code grown as [`paint_out`]
    /// grows it (the cells along a code's edges reach past it).
    fn more_after(&self, read: &[Code], block: bool) -> bool {
        let grown: Vec<[[f64; 2]; 4]> = read
            .iter()
            .map(|code| {
                let c = code.center();
                let grow = 1.0 + 1.0 / 6.0 + 2.0 * self.cell_px / code.size().max(1.0);
                code.corners
                    .map(|p| [c[0] + (p[0] - c[0]) * grow, c[1] + (p[1] - c[1]) * grow])
            })
            .collect();
        let left: Vec<(usize, usize)> = self
            .hot
            .iter()
            .copied()
            .filter(|&c| !grown.iter().any(|q| inside_quad(q, self.centre(c))))
            .collect();
        if block {
            has_block(&left)
        } else {
            !left.is_empty()
        }
    }
}

/// Whether four of `cells` make a 2 × 2 block.
fn has_block(cells: &[(usize, usize)]) -> bool {
    let set: std::collections::HashSet<(usize, usize)> = cells.iter().copied().collect();
    cells.iter().any(|&(x, y)| {
        set.contains(&(x + 1, y)) && set.contains(&(x, y + 1)) && set.contains(&(x + 1, y + 1))
    })
}

fn candidates(img: &GrayImage, threads: usize) -> Vec<Candidate> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let f = if w.max(h) > 900 { 2 } else { 1 };
    let (dw, dh) = (w / f, h / f);
    let small = downsampled(img.as_raw(), w, f, dw, dh, threads);
    let (cw, ch) = (dw.div_ceil(CELL), dh.div_ceil(CELL));
    // Per cell: how many strong edges, and the structure tensor of their gradients. A code has
    // edges running two ways (low coherence); an instrument's outline runs one way. The sums
    // are integers: a cell's 64 squared gradients (each at most 255²) stay far below 2²⁴, so
    // they are the same as summed in f32 — and the same whichever thread sums which rows.
    #[derive(Clone, Copy, Default)]
    struct Sums {
        count: u32,
        area: u32,
        tensor: [i32; 3],
    }
    let mut sums = vec![Sums::default(); cw * ch];
    // Bands of cell rows, a few a thread.
    let band = ch.div_ceil(2 * threads.max(1)).max(1);
    super::threads::for_chunks_on(threads, &mut sums, band * cw, |b, out| {
        let first = b * band * CELL;
        let (y0, y1) = (
            first.max(1),
            (first + band * CELL).min(dh.saturating_sub(1)),
        );
        for y in y0..y1 {
            let (up, row, down) = (
                &small[(y - 1) * dw..y * dw],
                &small[y * dw..(y + 1) * dw],
                &small[(y + 1) * dw..(y + 2) * dw],
            );
            let cells = (y / CELL - b * band) * cw;
            for cx in 0..cw {
                let (xa, xb) = ((cx * CELL).max(1), ((cx + 1) * CELL).min(dw - 1));
                if xa >= xb {
                    continue;
                }
                let (mut n, mut t) = (0u32, [0i32; 3]);
                let sides = row[xa - 1..xb - 1].iter().zip(&row[xa + 1..xb + 1]);
                for ((&l, &r), (&u, &d)) in sides.zip(up[xa..xb].iter().zip(&down[xa..xb])) {
                    let gx = r as i32 - l as i32;
                    let gy = d as i32 - u as i32;
                    // Most of a tray is not an edge: only strong ones are summed.
                    if gx.abs().max(gy.abs()) > 40 {
                        n += 1;
                        t[0] += gx * gx;
                        t[1] += gy * gy;
                        t[2] += gx * gy;
                    }
                }
                let c = &mut out[cells + cx];
                c.area += (xb - xa) as u32;
                c.count += n;
                for (a, b) in c.tensor.iter_mut().zip(t) {
                    *a += b;
                }
            }
        }
    });
    let hot: Vec<bool> = (0..cw * ch)
        .map(|c| {
            let Sums {
                count,
                area,
                tensor,
            } = sums[c];
            let [xx, yy, xy] = tensor.map(|v| v as f32);
            let coherence = ((xx - yy).powi(2) + 4.0 * xy * xy).sqrt() / (xx + yy).max(1e-6);
            area > 0 && count as f32 >= 0.25 * area as f32 && coherence < 0.6
        })
        .collect();
    // 8-connected groups of hot cells.
    let mut seen = vec![false; cw * ch];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..cw * ch {
        if !hot[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let (mut cx0, mut cy0, mut cx1, mut cy1) = (usize::MAX, usize::MAX, 0, 0);
        let s = CELL * f;
        let mut cells = Vec::new();
        while let Some(c) = stack.pop() {
            let (cx, cy) = (c % cw, c / cw);
            cells.push((cx, cy));
            cx0 = cx0.min(cx);
            cy0 = cy0.min(cy);
            cx1 = cx1.max(cx);
            cy1 = cy1.max(cy);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (cx as i64 + dx, cy as i64 + dy);
                    if nx < 0 || ny < 0 || nx >= cw as i64 || ny >= ch as i64 {
                        continue;
                    }
                    let n = ny as usize * cw + nx as usize;
                    if hot[n] && !seen[n] {
                        seen[n] = true;
                        stack.push(n);
                    }
                }
            }
        }
        if cells.len() < 2 {
            continue;
        }
        let pad = s + s / 2;
        out.push(Candidate {
            rect: Rect {
                x0: (cx0 * s).saturating_sub(pad),
                y0: (cy0 * s).saturating_sub(pad),
                x1: ((cx1 + 1) * s + pad).min(w),
                y1: ((cy1 + 1) * s + pad).min(h),
            },
            hot: cells,
            cell_px: s as f64,
        });
    }
    out
}

/// `raw` (`w` pixels a row) as `dw`×`dh`: itself when `f` is 1, else (`f` is 2) averaged over
/// 2×2 blocks, rounded down.
fn downsampled(raw: &[u8], w: usize, f: usize, dw: usize, dh: usize, threads: usize) -> Vec<u8> {
    if f == 1 {
        return (0..dh)
            .flat_map(|y| &raw[y * w..y * w + dw])
            .copied()
            .collect();
    }
    let mut small = vec![0u8; dw * dh];
    let band = dh.div_ceil(2 * threads.max(1)).max(1);
    super::threads::for_chunks_on(threads, &mut small, (band * dw).max(1), |b, rows| {
        for (i, out) in rows.chunks_exact_mut(dw.max(1)).enumerate() {
            let y = b * band + i;
            let (r0, r1) = (
                &raw[2 * y * w..][..2 * dw],
                &raw[(2 * y + 1) * w..][..2 * dw],
            );
            for ((o, a), b) in out
                .iter_mut()
                .zip(r0.chunks_exact(2))
                .zip(r1.chunks_exact(2))
            {
                *o = ((a[0] as u16 + a[1] as u16 + b[0] as u16 + b[1] as u16) / 4) as u8;
            }
        }
    });
    small
}

/// Decodes up to `max` codes in `r`, painting each out before looking again while its
/// `candidate` (if it is one) has gradient-dense cells left outside them.
fn decode_region(
    img: &GrayImage,
    r: Rect,
    candidate: Option<&Candidate>,
    opt: &ReadOptions,
) -> Vec<Code> {
    let max = opt.max_per_region;
    let (rw, rh) = (r.x1 - r.x0, r.y1 - r.y0);
    let mut read_here: Vec<Code> = Vec::new();
    if rw < 8 || rh < 8 {
        return read_here;
    }
    let w = img.width() as usize;
    let raw = img.as_raw();
    let mut crop = Vec::with_capacity(rw * rh);
    for y in r.y0..r.y1 {
        crop.extend_from_slice(&raw[y * w + r.x0..y * w + r.x1]);
    }
    for _ in 0..max {
        let Some(mut code) = decode_hard(&crop, rw, rh, opt.tiny_modules).or_else(|| {
            if !opt.also_inverted {
                return None;
            }
            let inverted: Vec<u8> = crop.iter().map(|&v| 255 - v).collect();
            decode_hard(&inverted, rw, rh, opt.tiny_modules)
        }) else {
            return read_here;
        };
        for p in &mut code.corners {
            p[0] += r.x0 as f64;
            p[1] += r.y0 as f64;
        }
        paint_out(&mut crop, rw, rh, &code, r);
        // A region hardly bigger than this code holds no other.
        // (By area: a rectangular code is long and thin, and its mean side says little.)
        let room = code.area() * 1.4 * 1.4;
        let last = ((rw * rh) as f64) < 2.5 * room;
        read_here.push(code);
        // Nothing code-like left: another look would only fail, and failing is the slow part
        // (the crop enlarged and turned).
        if last || candidate.is_some_and(|c| !c.more_after(&read_here, !opt.small_codes)) {
            break;
        }
    }
    read_here
}

/// One code in a grey crop, corners in crop pixels; when the crop as it is yields none, the
/// crop enlarged twice (small modules), turned by 45° (the detector's weak angle), and last
/// read by its timing patterns (uneven modules, no quiet zone: [`timing`]).
fn decode_hard(crop: &[u8], w: usize, h: usize, tiny_modules: bool) -> Option<Code> {
    if let Some(c) = decode_one(crop, w, h) {
        return Some(c);
    }
    if w * h > 400 * 400 {
        // Too big to enlarge or turn (and it needs neither): only the timing read is left.
        let (text, quad) = timing::decode(crop, w, h)?;
        return Some(Code {
            text,
            corners: orient(crop, w, h, quad),
        });
    }
    // Twice the size, bilinear.
    let (w2, h2) = (2 * w, 2 * h);
    let big = upsample2(crop, w, h);
    if let Some(mut c) = decode_one(&big, w2, h2) {
        for p in &mut c.corners {
            p[0] /= 2.0;
            p[1] /= 2.0;
        }
        return Some(c);
    }
    // A code of one-pixel modules: four times the size, so the detector's edge tracer has
    // a few pixels a module to follow.
    if tiny_modules && w * h <= 200 * 200 {
        let huge = upsample2(&big, w2, h2);
        if let Some(mut c) = decode_one(&huge, 2 * w2, 2 * h2) {
            for p in &mut c.corners {
                p[0] /= 4.0;
                p[1] /= 4.0;
            }
            return Some(c);
        }
    }
    // Turned by 45° about the centre, into a square that holds the whole crop.
    let side = ((w * w + h * h) as f64).sqrt().ceil() as usize;
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    let oc = side as f64 / 2.0;
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let fill = crop.iter().map(|&v| v as u32).sum::<u32>() / crop.len().max(1) as u32;
    let mut turned = vec![fill as u8; side * side];
    for y in 0..side {
        let dy = y as f64 + 0.5 - oc;
        // Source position at x = 0, stepped by (r, −r) along the row.
        let mut sx = r * (0.5 - oc + dy) + cx;
        let mut sy = r * (dy - (0.5 - oc)) + cy;
        let row = &mut turned[y * side..(y + 1) * side];
        for px in row.iter_mut() {
            // Not negative: truncated as the unsigned cast would, in fewer instructions.
            let (ix, iy) = (sx as i64 as usize, sy as i64 as usize);
            if sx >= 0.0 && sy >= 0.0 && ix < w && iy < h {
                *px = crop[iy * w + ix];
            }
            sx += r;
            sy -= r;
        }
    }
    if let Some(mut c) = decode_one(&turned, side, side) {
        for p in &mut c.corners {
            let (dx, dy) = (p[0] - oc, p[1] - oc);
            *p = [r * (dx + dy) + cx, r * (dy - dx) + cy];
        }
        return Some(c);
    }
    // Last, by its own timing patterns: modules of uneven widths, or no quiet zone.
    let (text, quad) = timing::decode(crop, w, h)?;
    Some(Code {
        text,
        corners: orient(crop, w, h, quad),
    })
}

/// A grey image at twice its size, bilinear with pixel centres kept (weights 3:1 between
/// neighbours), in integers.
fn upsample2(src: &[u8], w: usize, h: usize) -> Vec<u8> {
    let w2 = 2 * w;
    // Rows first: four times the value.
    let mut rows = vec![0u16; w2 * h];
    for y in 0..h {
        let s = &src[y * w..(y + 1) * w];
        let r = &mut rows[y * w2..(y + 1) * w2];
        for x in 0..w {
            let c = s[x] as u16;
            let l = s[x.saturating_sub(1)] as u16;
            let rr = s[(x + 1).min(w - 1)] as u16;
            r[2 * x] = 3 * c + l;
            r[2 * x + 1] = 3 * c + rr;
        }
    }
    let mut out = vec![0u8; w2 * 2 * h];
    for y in 0..h {
        let c = &rows[y * w2..(y + 1) * w2];
        let up = &rows[y.saturating_sub(1) * w2..(y.saturating_sub(1) + 1) * w2];
        let dn = &rows[(y + 1).min(h - 1) * w2..((y + 1).min(h - 1) + 1) * w2];
        for x in 0..w2 {
            out[(2 * y) * w2 + x] = ((3 * c[x] + up[x] + 8) / 16) as u8;
            out[(2 * y + 1) * w2 + x] = ((3 * c[x] + dn[x] + 8) / 16) as u8;
        }
    }
    out
}

/// The crop with its grey levels stretched over 0…255 when they span less than half of it (a
/// code printed faintly, or lit dimly): between its 1st and 99th percentiles.
fn stretched(crop: &[u8]) -> Option<Vec<u8>> {
    let mut hist = [0usize; 256];
    for &v in crop {
        hist[v as usize] += 1;
    }
    let cut = crop.len() / 100;
    let (mut lo, mut hi, mut seen) = (0usize, 255usize, 0usize);
    for (v, &n) in hist.iter().enumerate() {
        seen += n;
        if seen > cut {
            lo = v;
            break;
        }
    }
    seen = 0;
    for (v, &n) in hist.iter().enumerate().rev() {
        seen += n;
        if seen > cut {
            hi = v;
            break;
        }
    }
    let span = hi.saturating_sub(lo);
    if !(8..128).contains(&span) {
        return None;
    }
    Some(
        crop.iter()
            .map(|&v| ((v as usize).saturating_sub(lo) * 255 / span).min(255) as u8)
            .collect(),
    )
}

/// One code in a grey crop, corners in crop pixels.
fn decode_one(crop: &[u8], w: usize, h: usize) -> Option<Code> {
    let hints = DecodeHints {
        TryHarder: Some(true),
        ..Default::default()
    };
    let source = match stretched(crop) {
        Some(pixels) => rxing::Luma8Source::new(pixels, w as u32, h as u32),
        None => rxing::Luma8Source::new_with_slice(crop, w as u32, h as u32),
    }
    .ok()?;
    let mut bitmap = BinaryBitmap::new(super::hybrid::Hybrid::new(source));
    let result = DataMatrixReader
        .decode_with_hints(&mut bitmap, &hints)
        .ok()?;
    let pts = result.getPoints();
    if pts.len() < 4 {
        return None;
    }
    let quad: Vec<[f64; 2]> = pts[..4].iter().map(|p| [p.x as f64, p.y as f64]).collect();
    let corners = orient(crop, w, h, [quad[0], quad[1], quad[2], quad[3]]);
    Some(Code {
        text: result.getText().to_string(),
        corners,
    })
}

/// Puts four corners in the code's own order TL, TR, BR, BL: sorted clockwise (on screen), the
/// bottom-left corner is where the two solid sides of the finder "L" meet.
fn orient(crop: &[u8], w: usize, h: usize, q: [[f64; 2]; 4]) -> [[f64; 2]; 4] {
    let cx = q.iter().map(|p| p[0]).sum::<f64>() / 4.0;
    let cy = q.iter().map(|p| p[1]).sum::<f64>() / 4.0;
    let mut pts = q;
    pts.sort_by(|a, b| {
        let ta = (a[1] - cy).atan2(a[0] - cx);
        let tb = (b[1] - cy).atan2(b[0] - cx);
        ta.total_cmp(&tb)
    });
    // Darkness along each side i (from pts[i] to pts[i+1]), sampled just inside the code.
    let dark_threshold = {
        let mut lo = 255u8;
        let mut hi = 0u8;
        for p in &pts {
            for t in [0.25, 0.5, 0.75] {
                let x = (p[0] + (cx - p[0]) * t) as usize;
                let y = (p[1] + (cy - p[1]) * t) as usize;
                if x < w && y < h {
                    lo = lo.min(crop[y * w + x]);
                    hi = hi.max(crop[y * w + x]);
                }
            }
        }
        (lo as f64 + hi as f64) / 2.0
    };
    let solid = |i: usize| -> f64 {
        let a = pts[i];
        let b = pts[(i + 1) % 4];
        let len = dist(a, b).max(1.0);
        // Inward normal (towards the centre), 1.5 px in.
        let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        let (mut nx, mut ny) = (cx - mid[0], cy - mid[1]);
        let nl = (nx * nx + ny * ny).sqrt().max(1e-9);
        nx /= nl;
        ny /= nl;
        let n = (len as usize).max(8);
        let mut dark = 0;
        let mut total = 0;
        for k in 1..n {
            let t = k as f64 / n as f64;
            let x = a[0] + (b[0] - a[0]) * t + nx * 1.5;
            let y = a[1] + (b[1] - a[1]) * t + ny * 1.5;
            if x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h {
                total += 1;
                if (crop[y as usize * w + x as usize] as f64) < dark_threshold {
                    dark += 1;
                }
            }
        }
        if total == 0 {
            0.0
        } else {
            dark as f64 / total as f64
        }
    };
    let s: Vec<f64> = (0..4).map(solid).collect();
    // Corner k joins side k-1 (into it) and side k (out of it).
    let bl = (0..4)
        .max_by(|&a, &b| {
            let sa = s[(a + 3) % 4] + s[a];
            let sb = s[(b + 3) % 4] + s[b];
            sa.total_cmp(&sb)
        })
        .unwrap_or(0);
    [
        pts[(bl + 1) % 4],
        pts[(bl + 2) % 4],
        pts[(bl + 3) % 4],
        pts[bl],
    ]
}

/// Paints a decoded code (grown by a sixth of its size) white in the crop.
fn paint_out(crop: &mut [u8], w: usize, h: usize, code: &Code, r: Rect) {
    let c = code.center();
    let grow = 1.0 + 1.0 / 6.0;
    let q: Vec<[f64; 2]> = code
        .corners
        .iter()
        .map(|p| {
            [
                c[0] + (p[0] - c[0]) * grow - r.x0 as f64,
                c[1] + (p[1] - c[1]) * grow - r.y0 as f64,
            ]
        })
        .collect();
    let q = [q[0], q[1], q[2], q[3]];
    let (x0, y0, x1, y1) = super::raster::pixel_box(&q, w, h);
    for y in y0..y1 {
        for x in x0..x1 {
            if inside_quad(&q, [x as f64 + 0.5, y as f64 + 0.5]) {
                crop[y * w + x] = 255;
            }
        }
    }
}

/// Draws `sym` into a grey image: `module` pixels per module, `quiet` modules of white around,
/// dark modules at `dark`, light at `light`.
pub fn draw(sym: &Symbol, module: u32, quiet: u32, dark: u8, light: u8) -> GrayImage {
    let side_w = (sym.cols as u32 + 2 * quiet) * module;
    let side_h = (sym.rows as u32 + 2 * quiet) * module;
    GrayImage::from_fn(side_w, side_h, |x, y| {
        let c = (x / module) as i64 - quiet as i64;
        let r = (y / module) as i64 - quiet as i64;
        let is_dark = c >= 0
            && r >= 0
            && (c as usize) < sym.cols
            && (r as usize) < sym.rows
            && sym.dark[r as usize * sym.cols + c as usize];
        image::Luma([if is_dark { dark } else { light }])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotate(img: &GrayImage, angle: f64, fill: u8) -> GrayImage {
        let (w, h) = (img.width() as f64, img.height() as f64);
        let side = (w.hypot(h) + 4.0) as u32;
        let (c, s) = (angle.cos(), angle.sin());
        let oc = side as f64 / 2.0;
        GrayImage::from_fn(side, side, |x, y| {
            let (dx, dy) = (x as f64 + 0.5 - oc, y as f64 + 0.5 - oc);
            let sx = c * dx + s * dy + w / 2.0;
            let sy = -s * dx + c * dy + h / 2.0;
            if sx >= 0.0 && sy >= 0.0 && sx < w && sy < h {
                *img.get_pixel(sx as u32, sy as u32)
            } else {
                image::Luma([fill])
            }
        })
    }

    #[test]
    fn encodes_and_reads_back_with_corners_at_any_rotation() {
        let sym = encode("SCM01F").unwrap();
        assert_eq!((sym.rows, sym.cols), (12, 12));
        let img = draw(&sym, 6, 3, 20, 235);
        // Unrotated: TL of the modules at (18, 18), side 72.
        let codes = read(&img);
        assert_eq!(codes.len(), 1, "{codes:?}");
        assert_eq!(codes[0].text, "SCM01F");
        let expect = [[18.0, 18.0], [90.0, 18.0], [90.0, 90.0], [18.0, 90.0]];
        for (got, want) in codes[0].corners.iter().zip(expect) {
            assert!(
                dist(*got, want) < 1.5,
                "{:?} vs {expect:?}",
                codes[0].corners
            );
        }
        for deg in [30.0f64, 90.0, 135.0, 200.0, 290.0] {
            let a = deg.to_radians();
            let r = rotate(&img, a, 235);
            let codes = read(&r);
            assert_eq!(codes.len(), 1, "at {deg}°");
            let k = &codes[0].corners;
            // The code's top edge (TL → TR) turns with the image.
            let got = (k[1][1] - k[0][1]).atan2(k[1][0] - k[0][0]);
            let diff = crate::geom::angle_diff(got, a).abs();
            assert!(diff < 0.05, "at {deg}°: top edge at {}°", got.to_degrees());
        }
    }

    #[test]
    fn two_codes_with_the_same_text_are_two_codes() {
        let sym = encode("FAD02B").unwrap();
        let one = draw(&sym, 5, 2, 20, 235);
        let mut img = GrayImage::from_pixel(260, 120, image::Luma([235]));
        image::imageops::overlay(&mut img, &one, 10, 20);
        image::imageops::overlay(&mut img, &one, 150, 30);
        let codes = read(&img);
        assert_eq!(codes.len(), 2, "{codes:?}");
        assert!(codes.iter().all(|c| c.text == "FAD02B"));
    }

    #[test]
    fn a_picture_of_many_codes_reads_the_same_on_one_thread_and_on_several() {
        // Twelve codes, turned, on a grey ground, in a picture large enough to be searched at
        // half resolution as a tray's is.
        let mut img = GrayImage::from_pixel(1200, 900, image::Luma([200]));
        for k in 0..12u32 {
            let sym = encode(&format!("TRAY{k:02}")).unwrap();
            let code = rotate(&draw(&sym, 5, 2, 30, 220), 0.3 * k as f64, 200);
            let (x, y) = (40 + (k % 4) * 280, 40 + (k / 4) * 280);
            image::imageops::overlay(&mut img, &code, x as i64, y as i64);
        }
        let one = read_on(&img, &ReadOptions::default(), 1);
        assert_eq!(one.len(), 12, "{one:?}");
        // The search, in bands of rows on each thread, finds the same regions and cells.
        let regions = |threads| {
            candidates(&img, threads)
                .into_iter()
                .map(|c| (c.rect, c.hot))
                .collect::<Vec<_>>()
        };
        let searched = regions(1);
        assert!(searched.len() >= 12, "{searched:?}");
        for threads in [2, 3, 16] {
            assert_eq!(regions(threads), searched, "{threads} threads");
            assert_eq!(read_on(&img, &ReadOptions::default(), threads), one);
        }
    }

    #[test]
    fn small_codes_in_a_large_picture_are_read_when_asked_for() {
        // Eight codes of ten modules in a picture too large to be decoded whole. A tray's
        // reader looks only where a 2 × 2 block of the search's cells is dense in gradients:
        // codes of 30 px make one and are all read; of 20 px, most are read only by a reader
        // told to look for small codes too.
        let picture = |module: u32| {
            let mut img = GrayImage::from_pixel(1600, 1200, image::Luma([200]));
            for k in 0..8i64 {
                let code = draw(&encode(&format!("S{k}")).unwrap(), module, 2, 30, 220);
                image::imageops::overlay(&mut img, &code, 100 + 197 * k, 517 + 3 * k);
            }
            img
        };
        let texts = |codes: Vec<Code>| {
            let mut t: Vec<String> = codes.into_iter().map(|c| c.text).collect();
            t.sort();
            t
        };
        let all: Vec<String> = (0..8).map(|k| format!("S{k}")).collect();
        assert_eq!(texts(read(&picture(3))), all);
        let small = picture(2);
        let any = texts(read_with(&small, &ReadOptions::any_picture()));
        assert!(any.len() >= 7, "{any:?}");
        assert!(read(&small).len() < any.len());
    }

    #[test]
    fn nothing_in_noise_or_tiny_images() {
        let img = GrayImage::from_fn(300, 200, |x, y| {
            image::Luma([((x * 7919 + y * 104729) % 251) as u8])
        });
        assert!(read(&img).is_empty());
        assert!(read(&GrayImage::new(3, 3)).is_empty());
        assert!(read(&GrayImage::new(0, 0)).is_empty());
    }
}
