//! Image files: OpenEXR (linear RGB f32, with metadata attributes) and an 8-bit sRGB PNG preview. Every file is
//! written to a temporary name beside its destination and renamed into place, so a failed or interrupted write
//! never leaves a half-written file nor truncates an existing one.
use crate::math::Rgb;
use anyhow::{anyhow, Context, Result};
use std::path::{Path, PathBuf};

/// Writes `bytes_writer` to a temporary file next to `path`, then renames it over `path`.
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| anyhow!("{}: not a file path", path.display()))?
        .to_string_lossy()
        .into_owned();
    // keep the extension last: some writers pick the format from it
    let tmp: PathBuf = dir.join(format!(
        ".{}.{}.tmp.{}",
        name,
        std::process::id(),
        extension_of(path)
    ));
    let result = write(&tmp).and_then(|_| {
        std::fs::rename(&tmp, path).with_context(|| {
            format!(
                "{}: cannot move the finished file into place",
                path.display()
            )
        })
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn extension_of(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Named RGB layers for an EXR file: the first is written as R, G, B; the others as `name.R`, `name.G`, `name.B`.
pub struct ExrLayer<'a> {
    pub name: &'a str,
    pub pixels: &'a [Rgb],
}

/// Writes an EXR image with string attributes (`key` → `value`) in its header.
pub fn write_exr(
    path: &Path,
    width: u32,
    height: u32,
    layers: &[ExrLayer],
    metadata: &[(String, String)],
) -> Result<()> {
    use exr::prelude::*;
    let n = width as usize * height as usize;
    let mut channels: smallvec::SmallVec<[AnyChannel<FlatSamples>; 4]> = smallvec::SmallVec::new();
    for (li, layer) in layers.iter().enumerate() {
        if layer.pixels.len() != n {
            return Err(anyhow!(
                "internal error: layer {} has {} pixels, expected {n}",
                layer.name,
                layer.pixels.len()
            ));
        }
        for (ci, c) in ["R", "G", "B"].iter().enumerate() {
            let name = if li == 0 {
                c.to_string()
            } else {
                format!("{}.{}", layer.name, c)
            };
            let data: Vec<f32> = layer.pixels.iter().map(|p| p[ci]).collect();
            channels.push(AnyChannel::new(name.as_str(), FlatSamples::F32(data)));
        }
    }
    let mut attrs = LayerAttributes::named("veach");
    for (k, v) in metadata {
        attrs.other.insert(
            Text::from(k.as_str()),
            AttributeValue::Text(Text::from(v.as_str())),
        );
    }
    let layer = Layer::new(
        (width as usize, height as usize),
        attrs,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels),
    );
    let image = Image::from_layer(layer);
    write_atomically(path, |tmp| {
        image
            .write()
            .to_file(tmp)
            .map_err(|e| anyhow!("{}: cannot write EXR: {e}", path.display()))
    })
}

/// An EXR image read back: its RGB layers by name ("" for the main R, G, B) and its string attributes.
pub struct ExrImage {
    pub width: u32,
    pub height: u32,
    pub layers: Vec<(String, Vec<Rgb>)>,
    pub metadata: Vec<(String, String)>,
}

impl ExrImage {
    pub fn layer(&self, name: &str) -> Option<&[Rgb]> {
        self.layers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, p)| p.as_slice())
    }

    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// Reads an EXR file's first layer: RGB channels grouped by prefix (`R`, `G`, `B` → "", `var.R` … → "var").
pub fn read_exr(path: &Path) -> Result<ExrImage> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| anyhow!("{}: cannot read EXR: {e}", path.display()))?;
    let layer = &image.layer_data;
    let (w, h) = (layer.size.width(), layer.size.height());
    let n = w * h;
    let mut layers: Vec<(String, [Option<Vec<f32>>; 3])> = Vec::new();
    for ch in &layer.channel_data.list {
        let name = ch.name.to_string();
        let (prefix, comp) = match name.rsplit_once('.') {
            Some((p, c)) => (p.to_string(), c.to_string()),
            None => (String::new(), name.clone()),
        };
        let ci = match comp.as_str() {
            "R" => 0,
            "G" => 1,
            "B" => 2,
            _ => continue,
        };
        let entry = match layers.iter_mut().position(|(p, _)| *p == prefix) {
            Some(i) => &mut layers[i].1,
            None => {
                layers.push((prefix, [None, None, None]));
                &mut layers.last_mut().unwrap().1
            }
        };
        entry[ci] = Some(ch.sample_data.values_as_f32().collect());
    }
    let mut out = Vec::new();
    for (name, [r, g, b]) in layers {
        match (r, g, b) {
            (Some(r), Some(g), Some(b)) if r.len() == n && g.len() == n && b.len() == n => {
                out.push((name, (0..n).map(|i| Rgb::new(r[i], g[i], b[i])).collect()));
            }
            _ => {
                return Err(anyhow!(
                    "{}: layer '{name}' lacks one of R, G, B",
                    path.display()
                ))
            }
        }
    }
    let mut metadata = Vec::new();
    for (k, v) in &layer.attributes.other {
        if let AttributeValue::Text(t) = v {
            metadata.push((k.to_string(), t.to_string()));
        }
    }
    metadata.sort();
    Ok(ExrImage {
        width: w as u32,
        height: h as u32,
        layers: out,
        metadata,
    })
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in [0, 1].
#[inline]
pub fn linear_to_srgb(x: f32) -> f32 {
    if x <= 0.0031308 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Writes an 8-bit sRGB PNG preview: pixel · 2^exposure, sRGB-encoded, clamped to [0, 1].
pub fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Rgb],
    exposure: f32,
) -> Result<()> {
    let scale = 2f32.powf(exposure);
    let mut bytes = Vec::with_capacity(pixels.len() * 3);
    for p in pixels {
        for c in [p.x, p.y, p.z] {
            let v = if c.is_finite() { c * scale } else { 0.0 };
            bytes.push((linear_to_srgb(v.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8);
        }
    }
    write_atomically(path, |tmp| {
        let file = std::fs::File::create(tmp)
            .with_context(|| format!("{}: cannot create", path.display()))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc
            .write_header()
            .with_context(|| format!("{}: cannot write PNG", path.display()))?;
        w.write_image_data(&bytes)
            .with_context(|| format!("{}: cannot write PNG", path.display()))?;
        w.finish()
            .with_context(|| format!("{}: cannot write PNG", path.display()))?;
        Ok(())
    })
}
