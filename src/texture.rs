//! Textures: constant colours and RGB images (PNG, decoded from sRGB; or linear EXR), looked up by surface
//! (u, v) with bilinear filtering and wrap-around. v = 0 is the bottom row of the image (the OBJ convention).
use crate::math::Rgb;
use glam::Vec2;
use std::path::Path;
use std::sync::Arc;

#[derive(Clone, Debug)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Rgb>,
}

impl Image {
    /// Bilinear lookup with repeat wrapping.
    #[inline]
    pub fn lookup(&self, uv: Vec2) -> Rgb {
        let (w, h) = (self.width as f32, self.height as f32);
        let x = uv.x.rem_euclid(1.0) * w - 0.5;
        let y = (1.0 - uv.y.rem_euclid(1.0)) * h - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let px = |xi: f32, yi: f32| -> Rgb {
            let xi = (xi as i64).rem_euclid(self.width as i64) as usize;
            let yi = (yi as i64).rem_euclid(self.height as i64) as usize;
            self.pixels[yi * self.width as usize + xi]
        };
        let a = px(x0, y0) * (1.0 - fx) + px(x0 + 1.0, y0) * fx;
        let b = px(x0, y0 + 1.0) * (1.0 - fx) + px(x0 + 1.0, y0 + 1.0) * fx;
        a * (1.0 - fy) + b * fy
    }

    /// Loads a PNG (8 or 16 bit, grey/RGB/RGBA; sRGB-decoded unless `linear`) or an EXR (linear RGB). The
    /// format is the extension's, and the file must start with that format's signature (PNG: `89 50 4E 47`,
    /// PNG specification §5.2; OpenEXR: the magic number 20000630, OpenEXR file layout §"Magic Number").
    /// Images of more than 2²⁸ pixels are refused before their pixels are read.
    pub fn load(path: &Path, linear: bool) -> Result<Image, String> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        if ext != "png" && ext != "exr" {
            return Err(format!(
                "unsupported image format{}: expected a .png or .exr file",
                if ext.is_empty() {
                    String::new()
                } else {
                    format!(" .{ext}")
                }
            ));
        }
        let head = read_head(path)?;
        if head.is_empty() {
            return Err("the image file is empty (0 bytes)".into());
        }
        let found = if head.starts_with(PNG_SIGNATURE) {
            "png"
        } else if head.starts_with(EXR_MAGIC) {
            "exr"
        } else {
            ""
        };
        if found != ext {
            return Err(match found {
                "png" => "this is a PNG image, but its name ends in .exr".to_string(),
                "exr" => "this is an OpenEXR image, but its name ends in .png".to_string(),
                _ => format!(
                    "not a{} image: the file does not start with the {} signature",
                    if ext == "png" { " PNG" } else { "n OpenEXR" },
                    if ext == "png" { "PNG" } else { "OpenEXR" }
                ),
            });
        }
        match ext.as_str() {
            "png" => load_png(path, linear),
            _ => load_exr(path),
        }
    }
}

const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
const EXR_MAGIC: &[u8] = &[0x76, 0x2f, 0x31, 0x01];
/// The largest image accepted (pixels).
const MAX_PIXELS: u64 = 1 << 28;

fn read_head(path: &Path) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| format!("cannot open the image: {e}"))?;
    let mut head = Vec::with_capacity(8);
    f.by_ref()
        .take(8)
        .read_to_end(&mut head)
        .map_err(|e| format!("cannot read the image: {e}"))?;
    Ok(head)
}

fn load_exr(path: &Path) -> Result<Image, String> {
    let corrupt = |e: &dyn std::fmt::Display| {
        format!("cannot read the OpenEXR image (truncated or corrupt?): {e}")
    };
    // the header first: refuse absurd sizes before anything is allocated for the pixels
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(|e| corrupt(&e))?;
    for h in &meta.headers {
        let (w, hh) = (h.layer_size.width() as u64, h.layer_size.height() as u64);
        if w * hh > MAX_PIXELS {
            return Err(format!(
                "unsupported image size {w}x{hh}: more than {MAX_PIXELS} pixels"
            ));
        }
    }
    let img = crate::film::output::read_exr(path).map_err(|e| {
        // read_exr names the file; the caller does too
        let m = format!("{e:#}");
        let m = m
            .split_once(": cannot read EXR: ")
            .map_or(m.clone(), |(_, r)| r.to_string());
        corrupt(&m)
    })?;
    let pixels = img
        .layer("")
        .ok_or("the EXR has no R, G, B channels")?
        .to_vec();
    if pixels.iter().any(|p| !crate::math::is_finite3(*p)) {
        return Err("the EXR contains non-finite values (NaN or infinity)".into());
    }
    Ok(Image {
        width: img.width,
        height: img.height,
        pixels,
    })
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn load_png(path: &Path, linear: bool) -> Result<Image, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("cannot open the image: {e}"))?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec
        .read_info()
        .map_err(|e| format!("cannot decode the PNG image (truncated or corrupt?): {e}"))?;
    let (w, h) = (reader.info().width, reader.info().height);
    if w == 0 || h == 0 || (w as u64) * (h as u64) > MAX_PIXELS {
        return Err(format!(
            "unsupported image size {w}x{h}: from 1 to {MAX_PIXELS} pixels"
        ));
    }
    let mut buf = vec![0; reader.output_buffer_size().ok_or("PNG too large")?];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| format!("cannot decode the PNG image (truncated or corrupt?): {e}"))?;
    let bytes = &buf[..info.buffer_size()];
    let channels = info.color_type.samples();
    let sixteen = info.bit_depth == png::BitDepth::Sixteen;
    let sample = |i: usize| -> f32 {
        if sixteen {
            u16::from_be_bytes([bytes[2 * i], bytes[2 * i + 1]]) as f32 / 65535.0
        } else {
            bytes[i] as f32 / 255.0
        }
    };
    let decode = |v: f32| if linear { v } else { srgb_to_linear(v) };
    let mut pixels = Vec::with_capacity((w * h) as usize);
    for p in 0..(w * h) as usize {
        let base = p * channels;
        let (r, g, b) = match channels {
            1 | 2 => {
                let v = decode(sample(base));
                (v, v, v)
            }
            _ => (
                decode(sample(base)),
                decode(sample(base + 1)),
                decode(sample(base + 2)),
            ),
        };
        pixels.push(Rgb::new(r, g, b));
    }
    Ok(Image {
        width: w,
        height: h,
        pixels,
    })
}

/// A spatially varying RGB parameter.
#[derive(Clone, Debug)]
pub enum Texture {
    Constant(Rgb),
    Image { image: Arc<Image>, scale: Rgb },
}

impl Texture {
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Image { image, scale } => image.lookup(uv) * *scale,
        }
    }

    /// The largest value it takes anywhere.
    pub fn max_value(&self) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Image { image, scale } => {
                image.pixels.iter().fold(Rgb::ZERO, |a, p| a.max(*p)) * *scale
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_lookup_interpolates_and_wraps() {
        let img = Image {
            width: 2,
            height: 1,
            pixels: vec![Rgb::ZERO, Rgb::ONE],
        };
        // texel centres at u = 0.25 and 0.75
        assert!((img.lookup(Vec2::new(0.25, 0.5)) - Rgb::ZERO).length() < 1e-6);
        assert!((img.lookup(Vec2::new(0.75, 0.5)) - Rgb::ONE).length() < 1e-6);
        assert!((img.lookup(Vec2::new(0.5, 0.5)) - Rgb::splat(0.5)).length() < 1e-6);
        // wraps: u = 0 is halfway between the last and first texel
        assert!((img.lookup(Vec2::new(0.0, 0.5)) - Rgb::splat(0.5)).length() < 1e-6);
        assert!((img.lookup(Vec2::new(1.75, 0.5)) - Rgb::ONE).length() < 1e-6);
    }
}
