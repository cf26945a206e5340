//! Reading a picture file with bounds: the pixels are counted from the header before anything
//! is decoded, so a small file that claims a huge picture (a 524 KB PNG of 40,000² pixels) is
//! refused with its size and the limit instead of exhausting memory, and decoding errors are
//! said in words (`the file ends before its pixels do`) rather than the decoder's.

use std::path::Path;

use image::{DynamicImage, ImageReader};

/// The most pixels errand decodes from one picture: 64 megapixels, or `ERRAND_MAX_MEGAPIXELS`.
pub fn max_pixels() -> u64 {
    crate::diag::env_limit("ERRAND_MAX_MEGAPIXELS", 64).saturating_mul(1_000_000)
}

/// Opens the picture at `path` (PNG and PGM/PPM of 8 or 16 bits a sample, JPEG, WebP, BMP): `what`
/// names it in messages (`the map image`). At most `max_px` pixels.
pub fn open(path: &Path, what: &str, max_px: u64) -> Result<DynamicImage, String> {
    let shown = path.display();
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read {what} {shown}: {e}"))?;
    if !meta.is_file() {
        return Err(format!(
            "cannot read {what} {shown}: it is {}",
            if meta.is_dir() {
                "a directory"
            } else {
                "not a regular file (a pipe, socket or device)"
            }
        ));
    }
    let limit = crate::diag::max_input_bytes();
    if meta.len() > limit {
        return Err(format!(
            "{what} {shown} is {} MB, more than the {} MB errand reads",
            meta.len().div_ceil(1_000_000),
            limit / 1_000_000
        ));
    }
    let reader = || {
        ImageReader::open(path)
            .map_err(|e| format!("cannot read {what} {shown}: {e}"))?
            .with_guessed_format()
            .map_err(|e| format!("cannot read {what} {shown}: {e}"))
    };
    let (w, h) = reader()?.into_dimensions().map_err(|e| {
        format!(
            "{what} {shown} is not a picture errand reads: {}",
            words(&e)
        )
    })?;
    if w == 0 || h == 0 {
        return Err(format!("{what} {shown} has no pixels ({w}×{h})"));
    }
    let px = u64::from(w) * u64::from(h);
    if px > max_px {
        return Err(format!(
            "{what} {shown} is {w}×{h} pixels ({:.1} megapixels), more than the {} megapixels errand reads (ERRAND_MAX_MEGAPIXELS raises it)",
            px as f64 / 1e6,
            max_px / 1_000_000
        ));
    }
    let mut r = reader()?;
    if r.format() == Some(image::ImageFormat::Jpeg) && !jpeg_ends(path) {
        // zune-jpeg decodes a cut-short file into a picture grey below the cut: refuse it.
        return Err(format!(
            "cannot decode {what} {shown}: the file ends before its pixels do (no JPEG end marker; cut short in copying?)"
        ));
    }
    let mut limits = image::Limits::default();
    // Up to 16 bytes a pixel (RGBA, 32-bit float), and the decoder's own buffers.
    limits.max_alloc = Some(px.saturating_mul(16).saturating_add(64 << 20));
    r.limits(limits);
    r.decode()
        .map_err(|e| format!("cannot decode {what} {shown}: {}", words(&e)))
}

/// Whether a JPEG file has its end-of-image marker (`FF D9`) in its last kilobyte (cameras may
/// pad after it).
fn jpeg_ends(path: &Path) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    let Ok(mut f) = std::fs::File::open(path) else {
        return false;
    };
    let len = f.metadata().map_or(0, |m| m.len());
    let tail = len.min(1024);
    let mut buf = Vec::new();
    if f.seek(SeekFrom::Start(len - tail)).is_err() || f.read_to_end(&mut buf).is_err() {
        return false;
    }
    buf.windows(2).any(|w| w == [0xff, 0xd9])
}

/// The picture formats errand reads.
pub const READ: &str = "PNG, JPEG, WebP, PGM/PPM or BMP";

/// A decoder's error in a technician's words.
fn words(e: &image::ImageError) -> String {
    let raw = e.to_string();
    if raw.contains("dimensions (0x") || raw.contains("x0 w/") {
        // The decoder calls a picture of no pixels "too large".
        "it has no pixels (0 wide or 0 high)".into()
    } else if raw.contains("failed to fill whole buffer") || raw.contains("unexpected end of file")
    {
        "the file ends before its pixels do (cut short in copying?)".into()
    } else if raw.contains("Memory limit exceeded") || raw.contains("limit") {
        "it needs more memory than its size allows".into()
    } else if let image::ImageError::Unsupported(u) = e
        && let image::error::ImageFormatHint::Exact(f) = u.format_hint()
    {
        let name = f
            .extensions_str()
            .first()
            .map_or_else(|| format!("{f:?}"), |x| x.to_uppercase());
        format!("it is a {name} picture; errand reads {READ} (convert it, e.g. with `convert`)")
    } else if let image::ImageError::Decoding(d) = e
        && let image::error::ImageFormatHint::Exact(f) = d.format_hint()
    {
        let name = f
            .extensions_str()
            .first()
            .map_or_else(|| format!("{f:?}"), |x| x.to_uppercase());
        format!("its bytes are not a whole {name} file ({raw})")
    } else if raw.contains("format could not be determined") || raw.contains("Unsupported") {
        format!("not a picture errand knows ({READ})")
    } else {
        raw
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pictures_are_bounded_before_they_are_decoded() {
        let tmp = tempfile::tempdir().unwrap();
        // A picture larger than the limit: refused from its header, with both figures.
        let img = image::GrayImage::new(4_000, 500);
        let p = tmp.path().join("wide.png");
        img.save(&p).unwrap();
        let e = open(&p, "the picture", 1_000_000).unwrap_err();
        assert!(
            e.contains("4000×500 pixels") && e.contains("more than the 1 megapixels"),
            "{e}"
        );
        // Cut short.
        let small = tmp.path().join("small.png");
        image::GrayImage::from_pixel(64, 64, image::Luma([7]))
            .save(&small)
            .unwrap();
        let bytes = std::fs::read(&small).unwrap();
        std::fs::write(&small, &bytes[..bytes.len() / 2]).unwrap();
        let e = open(&small, "the picture", max_pixels()).unwrap_err();
        assert!(
            e.contains("cannot decode") || e.contains("ends before"),
            "{e}"
        );
        // A directory.
        let e = open(tmp.path(), "the picture", max_pixels()).unwrap_err();
        assert!(e.contains("a directory"), "{e}");
        // A 0×0 BMP: no pixels, not "too large".
        let mut bmp = vec![0u8; 54];
        bmp[0..2].copy_from_slice(b"BM");
        bmp[2..6].copy_from_slice(&54u32.to_le_bytes());
        bmp[10..14].copy_from_slice(&54u32.to_le_bytes());
        bmp[14..18].copy_from_slice(&40u32.to_le_bytes());
        bmp[26..28].copy_from_slice(&1u16.to_le_bytes());
        bmp[28..30].copy_from_slice(&24u16.to_le_bytes());
        let p0 = tmp.path().join("zero.bmp");
        std::fs::write(&p0, &bmp).unwrap();
        let e = open(&p0, "the picture", max_pixels()).unwrap_err();
        assert!(!e.contains("large"), "{e}");
    }
}
