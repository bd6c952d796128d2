//! PNG maps through the `image` crate: gray, gray+alpha, RGB and RGBA, 8 or 16 bits.

use std::io::Cursor;
use std::path::Path;

use image::codecs::png::{PngDecoder, PngEncoder};
use image::{ColorType, ExtendedColorType, ImageDecoder, ImageEncoder};

use super::raster::{Raster, Samples};
use super::{MapError, check_size};

/// Whether `bytes` start with the PNG signature.
pub(crate) fn is_png(bytes: &[u8]) -> bool {
    bytes.starts_with(b"\x89PNG\r\n\x1a\n")
}

/// Decodes a PNG into samples (palette images arrive expanded to RGB(A)).
pub(crate) fn decode(bytes: &[u8], path: &Path) -> Result<Raster, MapError> {
    let codec = |source: image::ImageError| MapError::Png {
        path: path.to_path_buf(),
        source,
    };
    let decoder = PngDecoder::new(Cursor::new(bytes)).map_err(codec)?;
    let (width, height) = decoder.dimensions();
    check_size(path, u64::from(width), u64::from(height))?;
    let color = decoder.color_type();
    let (colors, stride, wide) = match color {
        ColorType::L8 => (1, 1, false),
        ColorType::La8 => (1, 2, false),
        ColorType::Rgb8 => (3, 3, false),
        ColorType::Rgba8 => (3, 4, false),
        ColorType::L16 => (1, 1, true),
        ColorType::La16 => (1, 2, true),
        ColorType::Rgb16 => (3, 3, true),
        ColorType::Rgba16 => (3, 4, true),
        other => {
            return Err(MapError::format(
                path,
                format!("PNG colour type {other:?} is not supported"),
            ));
        }
    };
    let total = usize::try_from(decoder.total_bytes())
        .map_err(|_| MapError::format(path, "PNG too large for this machine"))?;
    let mut buf = Vec::new();
    buf.try_reserve_exact(total)
        .map_err(|_| MapError::format(path, format!("cannot allocate {total} bytes")))?;
    buf.resize(total, 0);
    decoder.read_image(&mut buf).map_err(codec)?;
    let samples = if wide {
        // The decoder hands 16-bit samples over in native byte order.
        Samples::U16(
            buf.chunks_exact(2)
                .map(|b| u16::from_ne_bytes([b[0], b[1]]))
                .collect(),
        )
    } else {
        Samples::U8(buf)
    };
    Ok(Raster {
        width,
        height,
        maxval: if wide { 65535 } else { 255 },
        colors,
        stride,
        samples,
    })
}

/// Encodes 8-bit gray pixels (rows top first) as a PNG.
pub(crate) fn encode(
    pixels: &[u8],
    width: u32,
    height: u32,
    path: &Path,
) -> Result<Vec<u8>, MapError> {
    let mut out = Vec::new();
    PngEncoder::new(&mut out)
        .write_image(pixels, width, height, ExtendedColorType::L8)
        .map_err(|source| MapError::Png {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(pixels: &[u8], width: u32, height: u32, color: ExtendedColorType) -> Vec<u8> {
        let mut out = Vec::new();
        PngEncoder::new(&mut out)
            .write_image(pixels, width, height, color)
            .unwrap();
        out
    }

    fn path() -> &'static Path {
        Path::new("t.png")
    }

    #[test]
    fn gray_alpha_rgb_rgba_and_16_bit() {
        let r = decode(&png(&[1, 2], 2, 1, ExtendedColorType::L8), path()).unwrap();
        assert_eq!((r.colors, r.stride, r.maxval), (1, 1, 255));
        let r = decode(&png(&[1, 9, 2, 9], 2, 1, ExtendedColorType::La8), path()).unwrap();
        assert_eq!((r.colors, r.stride), (1, 2));
        let r = decode(&png(&[1, 2, 3], 1, 1, ExtendedColorType::Rgb8), path()).unwrap();
        assert_eq!((r.colors, r.stride), (3, 3));
        let r = decode(&png(&[1, 2, 3, 4], 1, 1, ExtendedColorType::Rgba8), path()).unwrap();
        assert_eq!((r.colors, r.stride), (3, 4));
        let v: u16 = 0x1234;
        let r = decode(&png(&v.to_ne_bytes(), 1, 1, ExtendedColorType::L16), path()).unwrap();
        assert_eq!(r.maxval, 65535);
        match r.samples {
            Samples::U16(s) => assert_eq!(s, vec![0x1234]),
            Samples::U8(_) => panic!("16-bit PNG decoded as 8-bit"),
        }
    }

    #[test]
    fn corrupt_png_is_an_error() {
        let good = png(&[0; 64], 8, 8, ExtendedColorType::L8);
        assert!(is_png(&good));
        for cut in [4, 20, 40, good.len() - 13] {
            let e = decode(&good[..cut], path()).unwrap_err();
            assert!(e.to_string().starts_with("t.png: "), "{e}");
        }
    }
}
