//! Binary pictures a bit a pixel: 64 pixels to a word, each row starting on a new word, the
//! bits past the width always clear. What the pipeline asks of whole-picture masks — a
//! threshold, a difference, a square dilation, the connected pieces of at least some size — is
//! done a word (64 pixels) at a time, and pieces are found run by run instead of pixel by
//! pixel: a 1600 × 1200 mask is 30,000 words.
#![allow(
    clippy::indexing_slicing,
    reason = "word indices come from loops bounded by the mask's own rows and stride, and every table is sized from them"
)]

/// A `w × h` binary picture; only rows `top..top + rows` are stored (and can be set).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    w: usize,
    h: usize,
    top: usize,
    rows: usize,
    /// Words a row.
    stride: usize,
    words: Vec<u64>,
}

impl Mask {
    /// A clear `w × h` mask.
    pub fn new(w: usize, h: usize) -> Self {
        Mask::new_rows(w, h, 0, h)
    }

    /// A clear `w × h` mask that can be set in rows `y0..y1` only (one instrument's rows of a
    /// picture, say): the rest is clear and takes no room.
    pub fn new_rows(w: usize, h: usize, y0: usize, y1: usize) -> Self {
        let stride = w.div_ceil(64);
        let (top, end) = (y0.min(h), y1.min(h));
        let rows = end.saturating_sub(top);
        Mask {
            w,
            h,
            top,
            rows,
            stride,
            words: vec![0; stride * rows],
        }
    }

    /// The word holding (x, y), if it is stored.
    #[inline]
    fn word(&self, x: usize, y: usize) -> Option<usize> {
        (x < self.w && y >= self.top && y < self.top + self.rows)
            .then(|| (y - self.top) * self.stride + x / 64)
    }

    /// The mask with every row stored.
    fn whole(&self) -> Mask {
        if (self.top, self.rows) == (0, self.h) {
            return self.clone();
        }
        let mut m = Mask::new(self.w, self.h);
        m.or_from(self);
        m
    }

    /// Width, pixels.
    pub fn width(&self) -> usize {
        self.w
    }

    /// Height, pixels.
    pub fn height(&self) -> usize {
        self.h
    }

    /// Whether (x, y) is set (false outside the mask).
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> bool {
        self.word(x, y)
            .is_some_and(|i| self.words[i] >> (x % 64) & 1 != 0)
    }

    /// Sets (x, y); nothing outside the rows it stores.
    #[inline]
    pub fn set(&mut self, x: usize, y: usize) {
        if let Some(i) = self.word(x, y) {
            self.words[i] |= 1 << (x % 64);
        }
    }

    /// The words of row `y` (pixel `x` is bit `x % 64` of word `x / 64`); none for a row it
    /// does not store (all clear).
    pub fn row(&self, y: usize) -> &[u64] {
        if y < self.top || y >= self.top + self.rows {
            return &[];
        }
        let i = (y - self.top) * self.stride;
        &self.words[i..i + self.stride]
    }

    /// The rows it stores.
    pub fn stored_rows(&self) -> std::ops::Range<usize> {
        self.top..self.top + self.rows
    }

    /// Clears what `other` (of the same width) does not set.
    pub fn keep_where(&mut self, other: &Mask) {
        if other.stride != self.stride {
            return;
        }
        for y in self.stored_rows() {
            let i = (y - self.top) * self.stride;
            let theirs = other.row(y);
            for (k, a) in self.words[i..i + self.stride].iter_mut().enumerate() {
                *a &= theirs.get(k).copied().unwrap_or(0);
            }
        }
    }

    /// Whether this and `other` (of the same width) set a pixel in common.
    pub fn meets(&self, other: &Mask) -> bool {
        self.stored_rows().any(|y| {
            let (a, b) = (self.row(y), other.row(y));
            a.iter().zip(b).any(|(x, y)| x & y != 0)
        })
    }

    /// Sets what `other` (of the same width) sets, in the rows this stores.
    pub fn or_from(&mut self, other: &Mask) {
        if other.stride != self.stride {
            return;
        }
        for y in other.stored_rows() {
            let Some(i) = self.word(0, y) else {
                continue;
            };
            for (a, &b) in self.words[i..i + self.stride].iter_mut().zip(other.row(y)) {
                *a |= b;
            }
        }
    }

    /// The pixels of a row-major grey picture brighter than `t`.
    pub fn above(raw: &[u8], w: usize, h: usize, t: u8) -> Self {
        let mut m = Mask::new(w, h);
        if raw.len() < w * h || m.stride == 0 {
            return m;
        }
        // In bands of rows on the picture's threads: each row's words from its own pixels.
        let stride = m.stride;
        let band = h.div_ceil(2 * super::threads::get()).max(1);
        super::threads::for_chunks(&mut m.words, band * stride, |b, words| {
            for (i, out) in words.chunks_exact_mut(stride).enumerate() {
                let y = b * band + i;
                let row = &raw[y * w..(y + 1) * w];
                let whole = row.chunks_exact(64);
                let rest = whole.remainder();
                for (word, px) in out.iter_mut().zip(whole) {
                    // A fixed 64: the compiler compares them all at once.
                    let mut flags = [0u8; 64];
                    for (f, &v) in flags.iter_mut().zip(px) {
                        *f = u8::from(v > t);
                    }
                    *word = flags
                        .iter()
                        .enumerate()
                        .fold(0u64, |b, (i, &f)| b | u64::from(f) << i);
                }
                if let Some(word) = out.get_mut(w / 64).filter(|_| !rest.is_empty()) {
                    *word = rest
                        .iter()
                        .enumerate()
                        .fold(0u64, |b, (i, &v)| b | u64::from(v > t) << i);
                }
            }
        });
        m
    }

    /// A mask from one flag a pixel, row-major.
    pub fn from_bools(flags: &[bool], w: usize, h: usize) -> Self {
        let mut m = Mask::new(w, h);
        for (i, _) in flags.iter().enumerate().take(w * h).filter(|(_, f)| **f) {
            m.set(i % w, i / w);
        }
        m
    }

    /// One flag a pixel, row-major.
    pub fn to_bools(&self) -> Vec<bool> {
        (0..self.w * self.h)
            .map(|i| self.get(i % self.w, i / self.w))
            .collect()
    }

    /// How many pixels are set.
    pub fn count(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Whether no pixel is set.
    pub fn is_clear(&self) -> bool {
        self.words.iter().all(|&w| w == 0)
    }

    /// Clears the pixels `other` sets (masks of one size and rows; nothing otherwise).
    pub fn clear_where(&mut self, other: &Mask) {
        if (other.w, other.h, other.top, other.rows) != (self.w, self.h, self.top, self.rows) {
            return;
        }
        for (a, b) in self.words.iter_mut().zip(&other.words) {
            *a &= !b;
        }
    }

    /// Dilated by a square of half-size `r`: set wherever a set pixel lies within `r` in both x
    /// and y (as `raster::dilate`).
    pub fn dilated(&self, r: usize) -> Mask {
        if r == 0 {
            return self.whole();
        }
        let s = self.stride;
        if s == 0 {
            return self.whole();
        }
        // Each row on its own (along it), then each row from the rows around it (down the
        // columns): both in bands of rows on the picture's threads.
        let band = self.h.div_ceil(2 * super::threads::get()).max(1);
        let pad = self.padding();
        // Along the rows, up to 63 pixels of reach at a time.
        let mut across = self.whole();
        super::threads::for_chunks(&mut across.words, band * s, |_, words| {
            let mut grown = vec![0u64; s];
            for row in words.chunks_exact_mut(s) {
                let mut left = r;
                while left > 0 {
                    let d = left.min(63);
                    for (i, out) in grown.iter_mut().enumerate() {
                        let here = row[i];
                        let lower = if i > 0 { row[i - 1] } else { 0 };
                        let higher = row.get(i + 1).copied().unwrap_or(0);
                        *out = here;
                        for k in 1..=d {
                            // Pixel x − k lights x (towards higher x), and pixel x + k lights x.
                            *out |= here << k | lower >> (64 - k) | here >> k | higher << (64 - k);
                        }
                    }
                    row.copy_from_slice(&grown);
                    if let Some(last) = row.last_mut() {
                        *last &= pad;
                    }
                    left -= d;
                }
            }
        });
        // Down the columns: the rows within r.
        let mut out = Mask::new(self.w, self.h);
        let h = self.h;
        super::threads::for_chunks(&mut out.words, band * s, |b, words| {
            for (i, dst) in words.chunks_exact_mut(s).enumerate() {
                let y = b * band + i;
                let (a, b) = (y.saturating_sub(r), (y + r + 1).min(h));
                for yy in a..b {
                    for (o, &v) in dst.iter_mut().zip(&across.words[yy * s..(yy + 1) * s]) {
                        *o |= v;
                    }
                }
            }
        });
        out
    }

    /// The bits of a row's last word that lie inside the width.
    fn padding(&self) -> u64 {
        if self.w.is_multiple_of(64) {
            u64::MAX
        } else {
            (1u64 << (self.w % 64)) - 1
        }
    }

    /// The runs of set pixels of row `y`, as `x0..x1`, left to right.
    pub fn runs(&self, y: usize) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        let row = self.row(y);
        let mut start: Option<usize> = None;
        for (i, &word) in row.iter().enumerate() {
            let base = i * 64;
            let mut bit = 0usize;
            while bit < 64 {
                // The next change from what we are in (set or clear).
                let rest = word >> bit;
                let inside = start.is_some();
                let step = if inside {
                    (!rest).trailing_zeros() as usize
                } else {
                    rest.trailing_zeros() as usize
                };
                if bit + step >= 64 {
                    break;
                }
                bit += step;
                match start.take() {
                    Some(a) => out.push((a, base + bit)),
                    None => start = Some(base + bit),
                }
            }
        }
        if let Some(a) = start {
            out.push((a, self.w));
        }
        out
    }

    /// The pieces of at least `min` pixels, a piece being the set pixels joined through their
    /// four neighbours.
    pub fn pieces_at_least(&self, min: usize) -> Mask {
        let mut out = Mask::new(self.w, self.h);
        for piece in self.pieces() {
            if piece.iter().map(|&(_, a, b)| b - a).sum::<usize>() >= min {
                for (y, a, b) in piece {
                    out.fill_run(y, a, b);
                }
            }
        }
        out
    }

    /// The connected pieces (4-connected), each as its runs `(y, x0, x1)` top to bottom, the
    /// pieces in the order of their first run.
    pub fn pieces(&self) -> Vec<Vec<(usize, usize, usize)>> {
        // Each row's runs; runs of neighbouring rows that share a column are one piece.
        let mut runs: Vec<(usize, usize, usize)> = Vec::new(); // (y, x0, x1)
        let mut first = Vec::with_capacity(self.h + 1);
        for y in 0..self.h {
            first.push(runs.len());
            runs.extend(self.runs(y).into_iter().map(|(a, b)| (y, a, b)));
        }
        first.push(runs.len());
        let mut parent: Vec<usize> = (0..runs.len()).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        for y in 1..self.h {
            let (mut i, mut j) = (first[y - 1], first[y]);
            while i < first[y] && j < first[y + 1] {
                let (_, a0, a1) = runs[i];
                let (_, b0, b1) = runs[j];
                if a0 < b1 && b0 < a1 {
                    let (ra, rb) = (root(&mut parent, i), root(&mut parent, j));
                    if ra != rb {
                        parent[ra.max(rb)] = ra.min(rb);
                    }
                }
                // Move on from whichever run ends first.
                if a1 <= b1 {
                    i += 1;
                } else {
                    j += 1;
                }
            }
        }
        // A root is the piece's first run: number the pieces in that order.
        let mut piece_of = vec![usize::MAX; runs.len()];
        let mut pieces: Vec<Vec<(usize, usize, usize)>> = Vec::new();
        for (k, &run) in runs.iter().enumerate() {
            let r = root(&mut parent, k);
            if piece_of[r] == usize::MAX {
                piece_of[r] = pieces.len();
                pieces.push(Vec::new());
            }
            pieces[piece_of[r]].push(run);
        }
        pieces
    }

    /// Sets pixels `a..b` of row `y`.
    fn fill_run(&mut self, y: usize, a: usize, b: usize) {
        let b = b.min(self.w);
        let row = &mut self.words[y * self.stride..(y + 1) * self.stride];
        let mut x = a;
        while x < b {
            let (i, bit) = (x / 64, x % 64);
            let n = (b - x).min(64 - bit);
            let ones = if n == 64 {
                u64::MAX
            } else {
                ((1u64 << n) - 1) << bit
            };
            row[i] |= ones;
            x += n;
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::indexing_slicing, reason = "tests")]
    use super::*;
    use crate::rng::Rng;
    use crate::vision::raster;

    /// The pieces of at least `min` pixels, by a flood fill pixel by pixel.
    fn pieces_plain(flags: &[bool], w: usize, h: usize, min: usize) -> Vec<bool> {
        let mut out = flags.to_vec();
        let mut seen = vec![false; w * h];
        for s in 0..w * h {
            if !flags[s] || seen[s] {
                continue;
            }
            seen[s] = true;
            let (mut stack, mut piece) = (vec![s], Vec::new());
            while let Some(i) = stack.pop() {
                piece.push(i);
                let (x, y) = (i % w, i / w);
                let mut near = Vec::new();
                if x > 0 {
                    near.push(i - 1);
                }
                if x + 1 < w {
                    near.push(i + 1);
                }
                if y > 0 {
                    near.push(i - w);
                }
                if y + 1 < h {
                    near.push(i + w);
                }
                for j in near {
                    if flags[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
            if piece.len() < min {
                for i in piece {
                    out[i] = false;
                }
            }
        }
        out
    }

    /// Random masks of blobs, sparse and dense, at widths on and off a word.
    fn masks() -> Vec<(Vec<bool>, usize, usize)> {
        let mut rng = Rng::new(11);
        let mut out = Vec::new();
        for (w, h) in [
            (1, 1),
            (5, 3),
            (63, 9),
            (64, 7),
            (65, 12),
            (130, 40),
            (200, 77),
        ] {
            for density in [0.02, 0.3, 0.6, 0.97] {
                let flags: Vec<bool> = (0..w * h).map(|_| rng.uniform() < density).collect();
                out.push((flags, w, h));
            }
        }
        out
    }

    #[test]
    fn dilation_is_the_plain_square_dilation() {
        for (flags, w, h) in masks() {
            for r in [1, 3, 6, 64, 70] {
                assert_eq!(
                    Mask::from_bools(&flags, w, h).dilated(r).to_bools(),
                    raster::dilate(&flags, w, h, r),
                    "{w}x{h} r {r}"
                );
            }
        }
    }

    #[test]
    fn pieces_are_the_flood_filled_pieces() {
        for (flags, w, h) in masks() {
            let m = Mask::from_bools(&flags, w, h);
            assert_eq!(m.count(), flags.iter().filter(|&&f| f).count());
            for min in [1, 2, 5, 40, 1000] {
                assert_eq!(
                    m.pieces_at_least(min).to_bools(),
                    pieces_plain(&flags, w, h, min),
                    "{w}x{h} min {min}"
                );
            }
        }
    }

    #[test]
    fn a_threshold_and_a_difference_are_pixel_by_pixel() {
        let mut rng = Rng::new(5);
        for (w, h) in [(1, 1), (63, 2), (64, 3), (100, 9)] {
            let raw: Vec<u8> = (0..w * h).map(|_| (rng.next_u64() % 256) as u8).collect();
            let m = Mask::above(&raw, w, h, 128);
            assert_eq!(
                m.to_bools(),
                raw.iter().map(|&v| v > 128).collect::<Vec<_>>()
            );
            let mut d = m.clone();
            let other = Mask::above(&raw, w, h, 200);
            d.clear_where(&other);
            assert_eq!(
                d.to_bools(),
                raw.iter().map(|&v| v > 128 && v <= 200).collect::<Vec<_>>()
            );
            let runs: usize = (0..h).map(|y| m.runs(y).len()).sum();
            assert!(runs > 0 || m.is_clear());
        }
    }
}
