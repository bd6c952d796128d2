//! PNG maps through the `png` crate: gray, gray+alpha, RGB and RGBA (palette images expanded),
//! 1 to 16 bits.

use std::io::Cursor;
use std::path::Path;

use ::png::{BitDepth, ColorType, Decoder, Encoder, Transformations};

use super::raster::{Raster, Samples};
use super::{MapError, check_size};

/// Whether `bytes` start with the PNG signature.
pub(crate) fn is_png(bytes: &[u8]) -> bool {
    bytes.starts_with(b"\x89PNG\r\n\x1a\n")
}

/// Decodes a PNG into samples (palette images and transparency arrive expanded to RGB(A) or
/// gray+alpha, and depths below 8 bits to 8).
pub(crate) fn decode(bytes: &[u8], path: &Path) -> Result<Raster, MapError> {
    let codec = |source: ::png::DecodingError| MapError::Png {
        path: path.to_path_buf(),
        source: source.into(),
    };
    let mut decoder = Decoder::new(Cursor::new(bytes));
    decoder.set_transformations(Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(codec)?;
    let (width, height) = reader.info().size();
    check_size(path, u64::from(width), u64::from(height))?;
    let total = reader
        .output_buffer_size()
        .ok_or_else(|| MapError::format(path, "PNG too large for this machine"))?;
    let mut buf = Vec::new();
    buf.try_reserve_exact(total)
        .map_err(|_| MapError::format(path, format!("cannot allocate {total} bytes")))?;
    buf.resize(total, 0);
    let frame = reader.next_frame(&mut buf).map_err(codec)?;
    buf.truncate(frame.buffer_size());
    let (colors, stride) = match frame.color_type {
        ColorType::Grayscale => (1, 1),
        ColorType::GrayscaleAlpha => (1, 2),
        ColorType::Rgb => (3, 3),
        ColorType::Rgba => (3, 4),
        ColorType::Indexed => {
            return Err(MapError::format(path, "PNG palette was not expanded"));
        }
    };
    let wide = match frame.bit_depth {
        BitDepth::Eight => false,
        BitDepth::Sixteen => true,
        other => {
            return Err(MapError::format(
                path,
                format!("PNG bit depth {other:?} was not expanded to 8"),
            ));
        }
    };
    let samples = if wide {
        // PNG stores 16-bit samples big-endian.
        Samples::U16(
            buf.chunks_exact(2)
                .map(|b| u16::from_be_bytes([b[0], b[1]]))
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

/// Encodes 8-bit pixels (rows top first, `channels` 1 for gray or 3 for RGB) as a PNG.
pub fn encode_8bit(
    pixels: &[u8],
    width: u32,
    height: u32,
    channels: u8,
) -> Result<Vec<u8>, ::png::EncodingError> {
    let mut out = Vec::new();
    let mut encoder = Encoder::new(&mut out, width, height);
    encoder.set_color(match channels {
        3 => ColorType::Rgb,
        4 => ColorType::Rgba,
        2 => ColorType::GrayscaleAlpha,
        _ => ColorType::Grayscale,
    });
    encoder.set_depth(BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(pixels)?;
    writer.finish()?;
    Ok(out)
}

/// Encodes 8-bit gray pixels (rows top first) as a PNG.
pub(crate) fn encode(
    pixels: &[u8],
    width: u32,
    height: u32,
    path: &Path,
) -> Result<Vec<u8>, MapError> {
    encode_8bit(pixels, width, height, 1).map_err(|source| MapError::Png {
        path: path.to_path_buf(),
        source: source.into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PNG of `pixels` in `color` at `depth` (16-bit samples big-endian, as PNG stores them).
    pub(crate) fn png(
        pixels: &[u8],
        width: u32,
        height: u32,
        color: ColorType,
        depth: BitDepth,
    ) -> Vec<u8> {
        let mut out = Vec::new();
        let mut e = Encoder::new(&mut out, width, height);
        e.set_color(color);
        e.set_depth(depth);
        let mut w = e.write_header().unwrap();
        w.write_image_data(pixels).unwrap();
        w.finish().unwrap();
        out
    }

    fn path() -> &'static Path {
        Path::new("t.png")
    }

    #[test]
    fn gray_alpha_rgb_rgba_palette_and_16_bit() {
        let e8 = BitDepth::Eight;
        let r = decode(&png(&[1, 2], 2, 1, ColorType::Grayscale, e8), path()).unwrap();
        assert_eq!((r.colors, r.stride, r.maxval), (1, 1, 255));
        let r = decode(
            &png(&[1, 9, 2, 9], 2, 1, ColorType::GrayscaleAlpha, e8),
            path(),
        )
        .unwrap();
        assert_eq!((r.colors, r.stride), (1, 2));
        let r = decode(&png(&[1, 2, 3], 1, 1, ColorType::Rgb, e8), path()).unwrap();
        assert_eq!((r.colors, r.stride), (3, 3));
        let r = decode(&png(&[1, 2, 3, 4], 1, 1, ColorType::Rgba, e8), path()).unwrap();
        assert_eq!((r.colors, r.stride), (3, 4));
        let v: u16 = 0x1234;
        let r = decode(
            &png(
                &v.to_be_bytes(),
                1,
                1,
                ColorType::Grayscale,
                BitDepth::Sixteen,
            ),
            path(),
        )
        .unwrap();
        assert_eq!(r.maxval, 65535);
        match r.samples {
            Samples::U16(s) => assert_eq!(s, vec![0x1234]),
            Samples::U8(_) => panic!("16-bit PNG decoded as 8-bit"),
        }
        // 1-bit gray: 0b1010_0000 is white, black, white, black for 4 pixels.
        let r = decode(
            &png(&[0b1010_0000], 4, 1, ColorType::Grayscale, BitDepth::One),
            path(),
        )
        .unwrap();
        match r.samples {
            Samples::U8(s) => assert_eq!(s, vec![255, 0, 255, 0]),
            Samples::U16(_) => panic!("1-bit PNG decoded as 16-bit"),
        }
        // A palette image arrives as RGB.
        let mut out = Vec::new();
        let mut e = Encoder::new(&mut out, 2, 1);
        e.set_color(ColorType::Indexed);
        e.set_depth(e8);
        e.set_palette(vec![0, 0, 0, 250, 250, 250]);
        let mut w = e.write_header().unwrap();
        w.write_image_data(&[1, 0]).unwrap();
        w.finish().unwrap();
        let r = decode(&out, path()).unwrap();
        assert_eq!((r.colors, r.stride), (3, 3));
        match r.samples {
            Samples::U8(s) => assert_eq!(s, vec![250, 250, 250, 0, 0, 0]),
            Samples::U16(_) => panic!("8-bit palette decoded as 16-bit"),
        }
    }

    #[test]
    fn corrupt_png_is_an_error() {
        let good = png(&[0; 64], 8, 8, ColorType::Grayscale, BitDepth::Eight);
        assert!(is_png(&good));
        for cut in [4, 20, 40, good.len() - 13] {
            let e = decode(&good[..cut], path()).unwrap_err();
            assert!(e.to_string().starts_with("t.png: "), "{e}");
        }
    }
}
