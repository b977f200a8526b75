//! Reference renders: a film with its exact accumulators saved to EXR, so that renders of disjoint sample
//! ranges (on many machines) merge into the render of their union, and long renders checkpoint and resume
//! without repeating or losing a sample.
//!
//! File layout (one EXR layer): `R,G,B` the image; `variance.*` the per-pixel variance of the estimate (from
//! batch means, see [`crate::film`]); `acc.sum.{hi,lo}.*`, `acc.splat.{hi,lo}.*`, `acc.batchsq.{hi,lo}.*`
//! the f64 accumulators as f32 pairs (value = hi + lo, exact to ~48 bits); `acc.count.*` samples per pixel.
//! Header attributes `veach.*` name the scene, its hash, the settings, the sample ranges and counters.
use crate::film::output::{read_exr, write_exr, ExrImage, ExrLayer};
use crate::film::Film;
use crate::math::Rgb;
use anyhow::{anyhow, bail, Context, Result};
use glam::DVec3;
use std::path::Path;

/// Half-open ranges of sample indices, kept sorted and disjoint.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct SampleRanges(pub Vec<(u64, u64)>);

impl SampleRanges {
    pub fn single(a: u64, b: u64) -> Self {
        SampleRanges(if b > a { vec![(a, b)] } else { vec![] })
    }

    pub fn total(&self) -> u64 {
        self.0.iter().map(|(a, b)| b - a).sum()
    }

    /// Parses "A..B" or "A..B,C..D".
    pub fn parse(s: &str) -> Result<Self> {
        let mut v = Vec::new();
        for part in s.split(',').filter(|p| !p.trim().is_empty()) {
            let (a, b) = part
                .trim()
                .split_once("..")
                .ok_or_else(|| anyhow!("sample range '{part}': expected A..B"))?;
            let a: u64 = a
                .trim()
                .parse()
                .map_err(|_| anyhow!("sample range '{part}': bad start"))?;
            let b: u64 = b
                .trim()
                .parse()
                .map_err(|_| anyhow!("sample range '{part}': bad end"))?;
            if b <= a {
                bail!("sample range '{part}' is empty (the end must exceed the start)");
            }
            v.push((a, b));
        }
        let mut r = SampleRanges(v);
        r.normalize()?;
        Ok(r)
    }

    fn normalize(&mut self) -> Result<()> {
        self.0.sort();
        let mut out: Vec<(u64, u64)> = Vec::new();
        for &(a, b) in &self.0 {
            if let Some(last) = out.last_mut() {
                if a < last.1 {
                    bail!("sample ranges overlap: {}..{} and {a}..{b}", last.0, last.1);
                }
                if a == last.1 {
                    last.1 = b;
                    continue;
                }
            }
            out.push((a, b));
        }
        self.0 = out;
        Ok(())
    }

    /// The union of two disjoint sets; an error if they overlap.
    pub fn union(&self, o: &SampleRanges) -> Result<SampleRanges> {
        let mut r = SampleRanges([self.0.clone(), o.0.clone()].concat());
        r.normalize()?;
        Ok(r)
    }
}

impl std::fmt::Display for SampleRanges {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let parts: Vec<String> = self.0.iter().map(|(a, b)| format!("{a}..{b}")).collect();
        write!(f, "{}", parts.join(","))
    }
}

/// What identifies a render for merging: two parts may be combined only if all of these agree.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RenderIdentity {
    pub scene: String,
    pub scene_hash: String,
    /// The hash of the scene file and its `-D` parameters alone ([`crate::cli::SceneHash::legacy`]), which
    /// references written before meshes and textures were hashed stored as `scene_hash`: it lets such a part be
    /// merged with a newer one of the same scene file. `None` when not recorded (those older references).
    pub scene_file_hash: Option<String>,
    pub resolution: (u32, u32),
    pub integrator: String,
    pub mis: String,
    pub max_depth: u32,
    pub rr_depth: u32,
    pub seed: u64,
    /// The sampler's name (`independent`, `sobol`): parts of different samplers are different random
    /// variables, and a Sobol render's sample ranges continue one sequence only under one sampler.
    pub sampler: String,
}

impl RenderIdentity {
    /// The settings in which `other` differs from `self`, as (name, self's value, other's value). The scene is
    /// compared by its hash: the same file may be spelled differently on another machine or in another folder.
    pub fn differences(&self, other: &RenderIdentity) -> Vec<(&'static str, String, String)> {
        let res = |r: (u32, u32)| format!("{}x{}", r.0, r.1);
        let (a, b) = (self, other);
        [
            ("scene", a.scene_hash.clone(), b.scene_hash.clone()),
            ("resolution", res(a.resolution), res(b.resolution)),
            ("integrator", a.integrator.clone(), b.integrator.clone()),
            ("mis", a.mis.clone(), b.mis.clone()),
            (
                "max_depth",
                a.max_depth.to_string(),
                b.max_depth.to_string(),
            ),
            ("rr_depth", a.rr_depth.to_string(), b.rr_depth.to_string()),
            ("seed", a.seed.to_string(), b.seed.to_string()),
            ("sampler", a.sampler.clone(), b.sampler.clone()),
        ]
        .into_iter()
        .filter(|(what, x, y)| x != y && !(*what == "scene" && self.same_scene_file(other)))
        .collect()
    }

    /// One of the two names its scene by the scene file's hash alone (written before meshes and textures were
    /// hashed) and the other, newer one records that same scene-file hash: the scene file is the same, the
    /// files it names could not be compared.
    pub fn same_scene_file(&self, other: &RenderIdentity) -> bool {
        self.scene_hash != other.scene_hash
            && (other.scene_file_hash.as_deref() == Some(self.scene_hash.as_str())
                || self.scene_file_hash.as_deref() == Some(other.scene_hash.as_str()))
    }

    /// The hash a merge of parts naming their scene by `self` and `other` can vouch for: the weaker,
    /// scene-file-only one when they differ ([`Self::same_scene_file`]).
    fn weaker_scene_hash(&self, other: &RenderIdentity) -> RenderIdentity {
        let mut id = self.clone();
        if self.same_scene_file(other) {
            let file_only = if self.scene_file_hash.as_deref() == Some(other.scene_hash.as_str()) {
                other.scene_hash.clone()
            } else {
                self.scene_hash.clone()
            };
            id.scene_hash = file_only.clone();
            id.scene_file_hash = Some(file_only);
        }
        id
    }
}

/// A reference: film, identity, sample ranges and bookkeeping.
#[derive(Clone, Debug)]
pub struct Reference {
    pub film: Film,
    pub identity: RenderIdentity,
    pub ranges: SampleRanges,
    /// Wall time spent rendering (summed over parts).
    pub render_time: f64,
    /// Samples per pixel in one pass (fixed for a reference so that resumed renders batch identically).
    pub pass_spp: u32,
    /// Extra attributes to write (e.g. partial, next sample).
    pub extra: Vec<(String, String)>,
}

/// FNV-1a, 64 bits: a stable hash of a scene file's bytes.
pub fn hash_bytes(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

fn split(v: &[DVec3]) -> (Vec<Rgb>, Vec<Rgb>) {
    let hi: Vec<Rgb> = v.iter().map(|d| d.as_vec3()).collect();
    let lo: Vec<Rgb> = v
        .iter()
        .zip(&hi)
        .map(|(d, h)| (*d - h.as_dvec3()).as_vec3())
        .collect();
    (hi, lo)
}

fn join(img: &ExrImage, name: &str, path: &Path) -> Result<Vec<DVec3>> {
    let hi = img
        .layer(&format!("{name}.hi"))
        .ok_or_else(|| anyhow!("{}: not a veach reference (no {name}.hi)", path.display()))?;
    let lo = img
        .layer(&format!("{name}.lo"))
        .ok_or_else(|| anyhow!("{}: not a veach reference (no {name}.lo)", path.display()))?;
    Ok(hi
        .iter()
        .zip(lo)
        .map(|(h, l)| h.as_dvec3() + l.as_dvec3())
        .collect())
}

impl Reference {
    pub fn metadata(&self) -> Vec<(String, String)> {
        let id = &self.identity;
        let (min_spp, max_spp) = self.film.spp_range();
        let var = self.film.variance_of_mean();
        let img = self.film.image();
        let mut m = vec![
            ("veach.version".into(), env!("CARGO_PKG_VERSION").into()),
            ("veach.kind".into(), "reference".into()),
            ("veach.scene".into(), id.scene.clone()),
            ("veach.scene_hash".into(), id.scene_hash.clone()),
            (
                "veach.resolution".into(),
                format!("{}x{}", id.resolution.0, id.resolution.1),
            ),
            ("veach.integrator".into(), id.integrator.clone()),
            ("veach.mis".into(), id.mis.clone()),
            ("veach.max_depth".into(), id.max_depth.to_string()),
            ("veach.rr_depth".into(), id.rr_depth.to_string()),
            ("veach.seed".into(), id.seed.to_string()),
            ("veach.sampler".into(), id.sampler.clone()),
            ("veach.sample_range".into(), self.ranges.to_string()),
            (
                "veach.spp".into(),
                if min_spp == max_spp {
                    min_spp.to_string()
                } else {
                    format!("{min_spp}-{max_spp}")
                },
            ),
            (
                "veach.light_paths".into(),
                self.film.light_paths.to_string(),
            ),
            ("veach.batches".into(), self.film.batches.to_string()),
            (
                "veach.batch_samples".into(),
                self.film.batch_samples.to_string(),
            ),
            ("veach.pass_spp".into(), self.pass_spp.to_string()),
            (
                "veach.render_time_s".into(),
                format!("{:.3}", self.render_time),
            ),
            (
                "veach.mean_relative_stderr".into(),
                format!("{:.6}", mean_relative_stderr(&img, &var)),
            ),
        ];
        if let Some(h) = &id.scene_file_hash {
            m.push(("veach.scene_file_hash".into(), h.clone()));
        }
        m.extend(self.extra.iter().cloned());
        m
    }

    /// Writes the reference atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let f = &self.film;
        let img = f.image();
        let var = f.variance_of_mean();
        let (sum_hi, sum_lo) = split(&f.sum);
        let (splat_hi, splat_lo) = split(&f.splat);
        let (sq_hi, sq_lo) = split(&f.batch_sq);
        let count: Vec<Rgb> = f.count.iter().map(|&c| Rgb::splat(c as f32)).collect();
        let layers = [
            ExrLayer {
                name: "",
                pixels: &img,
            },
            ExrLayer {
                name: "variance",
                pixels: &var,
            },
            ExrLayer {
                name: "acc.sum.hi",
                pixels: &sum_hi,
            },
            ExrLayer {
                name: "acc.sum.lo",
                pixels: &sum_lo,
            },
            ExrLayer {
                name: "acc.splat.hi",
                pixels: &splat_hi,
            },
            ExrLayer {
                name: "acc.splat.lo",
                pixels: &splat_lo,
            },
            ExrLayer {
                name: "acc.batchsq.hi",
                pixels: &sq_hi,
            },
            ExrLayer {
                name: "acc.batchsq.lo",
                pixels: &sq_lo,
            },
            ExrLayer {
                name: "acc.count",
                pixels: &count,
            },
        ];
        write_exr(path, f.width, f.height, &layers, &self.metadata())
    }

    pub fn load(path: &Path) -> Result<Reference> {
        let img = read_exr(path)?;
        let meta = |k: &str| -> Result<String> {
            img.meta(k).map(str::to_string).ok_or_else(|| {
                anyhow!(
                    "{}: not a veach reference (no {k} attribute)",
                    path.display()
                )
            })
        };
        let num = |k: &str| -> Result<u64> {
            meta(k)?
                .parse::<u64>()
                .map_err(|_| anyhow!("{}: attribute {k} is not a number", path.display()))
        };
        let (w, h) = (img.width, img.height);
        let mut film = Film::new(w, h);
        film.sum = join(&img, "acc.sum", path)?;
        film.splat = join(&img, "acc.splat", path)?;
        film.batch_sq = join(&img, "acc.batchsq", path)?;
        film.count = img
            .layer("acc.count")
            .ok_or_else(|| anyhow!("{}: not a veach reference (no acc.count)", path.display()))?
            .iter()
            .map(|c| c.x as u32)
            .collect();
        film.light_paths = num("veach.light_paths")?;
        film.batches = num("veach.batches")? as u32;
        film.batch_samples = num("veach.batch_samples")?;
        let res = meta("veach.resolution")?;
        let identity = RenderIdentity {
            scene: meta("veach.scene")?,
            scene_hash: meta("veach.scene_hash")?,
            scene_file_hash: img.meta("veach.scene_file_hash").map(str::to_string),
            resolution: (w, h),
            integrator: meta("veach.integrator")?,
            mis: meta("veach.mis")?,
            max_depth: num("veach.max_depth")? as u32,
            rr_depth: num("veach.rr_depth")? as u32,
            seed: num("veach.seed")?,
            // references written before the sampler was recorded used independent samples
            sampler: img
                .meta("veach.sampler")
                .unwrap_or("independent")
                .to_string(),
        };
        if res != format!("{w}x{h}") {
            bail!(
                "{}: header says {res} but the image is {w}x{h}",
                path.display()
            );
        }
        Ok(Reference {
            film,
            identity,
            ranges: SampleRanges::parse(&meta("veach.sample_range")?)
                .with_context(|| path.display().to_string())?,
            render_time: meta("veach.render_time_s")?.parse().unwrap_or(0.0),
            pass_spp: num("veach.pass_spp")? as u32,
            extra: img
                .metadata
                .iter()
                .filter(|(k, _)| k == "veach.next_sample" || k == "veach.target_end")
                .cloned()
                .collect(),
        })
    }

    /// Combines renders of disjoint sample ranges of the same scene and settings into their union. A part
    /// that names its scene by the scene file's hash alone (written before meshes and textures were hashed)
    /// merges with newer parts recording that hash ([`RenderIdentity::same_scene_file`]); the union then
    /// carries the scene-file hash, the most it can vouch for (`veach merge` warns).
    pub fn merge(parts: &[(std::path::PathBuf, Reference)]) -> Result<Reference> {
        let (_, first) = parts.first().ok_or_else(|| anyhow!("nothing to merge"))?;
        let mut out = first.clone();
        out.extra.clear();
        for (_, r) in &parts[1..] {
            out.identity = out.identity.weaker_scene_hash(&r.identity);
        }
        for (i, (p, r)) in parts.iter().enumerate().skip(1) {
            // every pair: two newer parts must agree on the full hash even when an older part sits between
            for (q, earlier) in &parts[..i] {
                if let Some((what, x, y)) =
                    earlier.identity.differences(&r.identity).into_iter().next()
                {
                    bail!(
                        "{} and {} differ in {what} ({x} vs {y}): they are not parts of one render",
                        q.display(),
                        p.display()
                    );
                }
            }
            out.ranges = out.ranges.union(&r.ranges).map_err(|e| {
                // name the earlier parts it collides with, not only the one that revealed the overlap
                let with: Vec<String> = parts[..i]
                    .iter()
                    .filter(|(_, q)| q.ranges.union(&r.ranges).is_err())
                    .map(|(q, _)| q.display().to_string())
                    .collect();
                anyhow!(
                    "{} overlaps {}: {e} (parts must cover disjoint samples)",
                    p.display(),
                    with.join(", ")
                )
            })?;
            out.film.merge(&r.film);
            out.render_time += r.render_time;
        }
        Ok(out)
    }
}

/// Mean over pixels of σ / max(mean, 0.01) (per channel average): the relative standard error of a reference.
pub fn mean_relative_stderr(img: &[Rgb], var: &[Rgb]) -> f64 {
    if img.is_empty() {
        return 0.0;
    }
    let mut s = 0.0f64;
    for (m, v) in img.iter().zip(var) {
        for c in 0..3 {
            s += (v[c].max(0.0) as f64).sqrt() / (m[c] as f64).max(0.01);
        }
    }
    s / (3 * img.len()) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_parse_union_and_refuse_overlap() {
        let a = SampleRanges::parse("0..10").unwrap();
        let b = SampleRanges::parse("10..20,30..40").unwrap();
        let u = a.union(&b).unwrap();
        assert_eq!(u.to_string(), "0..20,30..40");
        assert_eq!(u.total(), 30);
        assert!(a.union(&SampleRanges::parse("5..12").unwrap()).is_err());
        assert!(SampleRanges::parse("5..5").is_err());
        assert!(SampleRanges::parse("x..5").is_err());
    }
}
