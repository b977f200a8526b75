//! `<bsdf>` → veach materials, with Mitsuba 3's defaults (plugin reference, "BSDFs"):
//!
//! | Mitsuba | veach | defaults |
//! | --- | --- | --- |
//! | `diffuse` | diffuse | reflectance 0.5 |
//! | `dielectric`, `roughdielectric` | dielectric (GGX when rough) | int_ior bk7 (1.5046), ext_ior air (1.000277); rough: alpha 0.1, beckmann |
//! | `thindielectric` | thin dielectric | as dielectric |
//! | `conductor`, `roughconductor` | conductor | material none (a perfect mirror, η = 0, κ = 1); rough: alpha 0.1, beckmann |
//! | `plastic` (`roughplastic`: smooth, warned) | plastic | diffuse_reflectance 0.5, int_ior polypropylene (1.49), ext_ior air, nonlinear false |
//! | `twosided` | the nested BSDF with `two_sided` | |
//! | `mask`, `bumpmap`, `normalmap` (warned) | the nested BSDF | |
//!
//! Mitsuba's BSDFs are **one-sided** (black from the back) unless wrapped in `twosided`, so a veach
//! material made from them has `two_sided: false`. veach's microfacets are GGX: Beckmann becomes GGX of the
//! same α with a warning.
use super::{ior, Loader, Obj, Value, SILENT};
use crate::bsdf::{fresnel, ConductorFresnel, Ggx};
use crate::material::{Material, MaterialKind, Roughness, Texture};
use crate::scene_file::SceneError;
use crate::texture::Image;
use glam::Vec3;
use std::sync::Arc;

/// A converted BSDF: its material index and whether it has an image texture.
#[derive(Clone, Copy)]
pub struct Converted {
    pub material: u32,
    pub textured: bool,
}

/// The material of a shape: its one `<bsdf>` (nested or `<ref>`), else Mitsuba's default, a one-sided
/// diffuse of reflectance 0.5.
pub fn of_shape(l: &mut Loader, shape: Obj) -> Result<Converted, SceneError> {
    let bsdfs = shape.children_tagged("bsdf");
    match bsdfs.as_slice() {
        [] => {
            let id = match l.default_material {
                Some(id) => id,
                None => {
                    let mut m =
                        Material::diffuse("default (Mitsuba: diffuse 0.5)", Vec3::splat(0.5));
                    m.two_sided = false;
                    let id = l.b.material(m);
                    l.default_material = Some(id);
                    id
                }
            };
            Ok(Converted {
                material: id,
                textured: false,
            })
        }
        [(_, b)] => material(l, *b),
        [_, (c, _), ..] => Err(shape.err_at(c.loc, "a shape has at most one <bsdf>")),
    }
}

/// Converts a BSDF object once; shapes that refer to the same object share the material.
pub fn material(l: &mut Loader, b: Obj) -> Result<Converted, SceneError> {
    if let Some(&c) = l.materials.get(&b.idx) {
        return Ok(c);
    }
    let mut textured = false;
    let mut m = convert(l, b, &mut textured)?;
    m.name = match &b.o().id {
        Some(id) => id.clone(),
        None => format!("{} at line {}", b.describe(), b.loc().line),
    };
    let c = Converted {
        material: l.b.material(m),
        textured,
    };
    l.materials.insert(b.idx, c);
    Ok(c)
}

fn nested(b: Obj) -> Result<Obj, SceneError> {
    let inner = b.children_tagged("bsdf");
    match inner.as_slice() {
        [(_, i)] => Ok(*i),
        [] => Err(b.err("needs a nested <bsdf>")),
        [(_, i), (c, _)] if b.plugin() == "twosided" => {
            let _ = c;
            Ok(*i)
        }
        [_, (c, _), ..] => Err(b.err_at(c.loc, "expected one nested <bsdf>")),
    }
}

fn convert(l: &mut Loader, b: Obj, textured: &mut bool) -> Result<Material, SceneError> {
    let one_sided = |kind| Material {
        name: String::new(),
        kind,
        two_sided: false,
    };
    let m = match b.plugin() {
        "twosided" => {
            let all = b.children_tagged("bsdf");
            if all.len() == 2 {
                b.warn_at(
                    &mut l.warn,
                    all[1].0.loc,
                    "a different back-side BSDF is not supported: the front BSDF is used on both sides",
                );
            } else if all.len() > 2 {
                return Err(b.err("twosided takes one or two nested BSDFs"));
            }
            let i = nested(b)?;
            let mut m = convert(l, i, textured)?;
            if matches!(
                m.kind,
                MaterialKind::Dielectric { .. } | MaterialKind::ThinDielectric { .. }
            ) {
                b.warn(
                    &mut l.warn,
                    "has no effect on a dielectric, which is two-sided by nature",
                );
            } else {
                m.two_sided = true;
            }
            b.finish(&[], &mut l.warn)?;
            return Ok(m);
        }
        "mask" | "bumpmap" | "normalmap" => {
            let what = match b.plugin() {
                "mask" => {
                    "the surface is opaque (veach has no alpha masks): the nested BSDF is used"
                }
                _ => "veach does not perturb shading normals: the nested BSDF is used as it is",
            };
            b.warn(&mut l.warn, what);
            let i = nested(b)?;
            let m = convert(l, i, textured)?;
            b.finish(
                &[
                    ("opacity", SILENT),
                    ("scale", SILENT),
                    ("flip_invert", SILENT),
                ],
                &mut l.warn,
            )?;
            // the opacity / bump texture objects are not converted
            for c in &b.o().children {
                c.used.set(true);
            }
            return Ok(m);
        }
        "diffuse" => {
            // Mitsuba 0.x called it diffuseReflectance (upgraded by Mitsuba 3 as here)
            let name = if b.doc.version.0 < 2 && b.has("diffuse_reflectance") {
                "diffuse_reflectance"
            } else {
                "reflectance"
            };
            let albedo = texture(l, b, name, Vec3::splat(0.5), textured)?;
            one_sided(MaterialKind::Diffuse { albedo })
        }
        "dielectric" | "roughdielectric" | "thindielectric" => {
            let eta = eta(b, 1.5046)?;
            let reflectance = unit_color(b, "specular_reflectance")?;
            let transmittance = unit_color(b, "specular_transmittance")?;
            if b.plugin() == "thindielectric" {
                one_sided(MaterialKind::ThinDielectric {
                    eta,
                    reflectance,
                    transmittance,
                })
            } else {
                let roughness = if b.plugin() == "roughdielectric" {
                    roughness(l, b)?
                } else {
                    None
                };
                one_sided(MaterialKind::Dielectric {
                    eta,
                    roughness,
                    reflectance,
                    transmittance,
                })
            }
        }
        "conductor" | "roughconductor" => {
            let fresnel = conductor_fresnel(b)?;
            let roughness = if b.plugin() == "roughconductor" {
                roughness(l, b)?
            } else {
                None
            };
            one_sided(MaterialKind::Conductor {
                fresnel,
                roughness,
                reflectance: unit_color(b, "specular_reflectance")?,
            })
        }
        "plastic" | "roughplastic" => {
            if b.plugin() == "roughplastic" {
                b.warn(
                    &mut l.warn,
                    "approximated by a smooth plastic (veach has no rough plastic): distribution and \
                     alpha are ignored",
                );
                let _ = b.string("distribution")?;
                let _ = b.float("alpha")?;
            }
            let eta = eta(b, 1.49)?;
            let fdr_int = fresnel::diffuse_reflectance(1.0 / eta);
            let nonlinear = b.boolean("nonlinear", false)?;
            let mut diffuse = texture(l, b, "diffuse_reflectance", Vec3::splat(0.5), textured)?;
            if !nonlinear {
                diffuse = linear_to_nonlinear(diffuse, fdr_int);
            }
            one_sided(MaterialKind::Plastic {
                diffuse,
                specular: unit_color(b, "specular_reflectance")?,
                eta,
                fdr_int,
            })
        }
        p @ ("blendbsdf" | "principled" | "principledthin" | "hair" | "measured" | "pplastic"
        | "polarizer" | "retarder" | "circular" | "null") => {
            return Err(b.err(format!(
                "BSDF \"{p}\" is not supported (supported: diffuse, dielectric, thindielectric, \
                 roughdielectric, conductor, roughconductor, plastic, roughplastic, twosided, mask)"
            )))
        }
        p => return Err(b.err(format!("unknown BSDF \"{p}\""))),
    };
    b.finish(&[("sample_visible", SILENT)], &mut l.warn)?;
    Ok(m)
}

/// Mitsuba's `plastic` divides the diffuse reflectance ρ by (1 − F_dr,int) unless `nonlinear`, veach's by
/// (1 − ρ F_dr,int) (Mitsuba's `nonlinear = true`). The same lobe in veach's form has
/// ρ' = k / (1 + k F_dr,int) with k = ρ / (1 − F_dr,int): ρ' / (1 − ρ' F) = k. Exact, texel by texel.
pub fn linear_to_nonlinear(t: Texture, fdr_int: f32) -> Texture {
    let f = |rho: Vec3| {
        let k = rho / (1.0 - fdr_int);
        k / (Vec3::ONE + k * fdr_int)
    };
    match t {
        Texture::Constant(c) => Texture::Constant(f(c)),
        Texture::Image { image, scale } => {
            let pixels = image.pixels.iter().map(|p| f(*p * scale)).collect();
            Texture::Image {
                image: Arc::new(Image {
                    width: image.width,
                    height: image.height,
                    pixels,
                }),
                scale: Vec3::ONE,
            }
        }
    }
}

/// η = int_ior / ext_ior, each a number or a name from Mitsuba's table.
fn eta(b: Obj, int_default: f64) -> Result<f32, SceneError> {
    let side = |name: &str, dflt: f64| -> Result<f64, SceneError> {
        let Some(p) = b.prop(name) else {
            return Ok(dflt);
        };
        let v = match &p.value {
            Value::Float(x) => *x,
            Value::Integer(i) => *i as f64,
            Value::String(s) => ior::lookup(s).ok_or_else(|| {
                b.err_at(
                    p.loc,
                    format!(
                        "unknown {name} \"{s}\": expected a number or one of {}",
                        ior::names()
                    ),
                )
            })?,
            _ => return Err(b.err_at(p.loc, format!("{name} must be a <float> or a <string>"))),
        };
        if v <= 0.0 {
            return Err(b.err_at(p.loc, format!("{name} must be positive")));
        }
        Ok(v)
    };
    let e = side("int_ior", int_default)? / side("ext_ior", 1.000277)?;
    if (e - 1.0).abs() < 1e-9 {
        return Err(b.err("int_ior equals ext_ior: the interface is invisible (use a null BSDF)"));
    }
    Ok(e as f32)
}

fn unit_color(b: Obj, name: &str) -> Result<Vec3, SceneError> {
    let c = b.color(name, Vec3::ONE)?;
    if c.min_element() < 0.0 || c.max_element() > 1.0 {
        let loc = b.prop(name).map_or(b.loc(), |p| p.loc);
        return Err(b.err_at(loc, format!("{name} components must lie in [0, 1]")));
    }
    Ok(c)
}

fn conductor_fresnel(b: Obj) -> Result<ConductorFresnel, SceneError> {
    let material = b.string("material")?;
    let has_eta = b.has("eta") || b.has("k");
    match (material, has_eta) {
        (Some(m), true) if m != "none" => Err(b.err("give either material or eta and k, not both")),
        (None | Some("none"), _) | (Some(_), true) => {
            let eta = b.color("eta", Vec3::ZERO)?;
            let k = b.color("k", Vec3::ONE)?;
            if eta.min_element() < 0.0 || k.min_element() < 0.0 {
                return Err(b.err("eta and k must not be negative"));
            }
            Ok(if eta == Vec3::ZERO && k == Vec3::ONE {
                ConductorFresnel::None
            } else {
                ConductorFresnel::Complex { eta, k }
            })
        }
        (Some(m), false) => {
            let (e, k) = ior::conductor(m).ok_or_else(|| {
                b.err(format!(
                    "unknown conductor material \"{m}\": expected one of {}",
                    ior::conductor_names()
                ))
            })?;
            Ok(ConductorFresnel::Complex {
                eta: Vec3::from(e),
                k: Vec3::from(k),
            })
        }
    }
}

/// `distribution` (beckmann: approximated by GGX), `alpha` or `alpha_u` + `alpha_v` (default 0.1).
fn roughness(l: &mut Loader, b: Obj) -> Result<Roughness, SceneError> {
    match b.string("distribution")?.unwrap_or("beckmann") {
        "ggx" => {}
        "beckmann" => b.warn(
            &mut l.warn,
            "the Beckmann distribution is approximated by GGX with the same alpha (veach's microfacets are GGX)",
        ),
        d => return Err(b.err(format!("distribution \"{d}\": expected beckmann or ggx"))),
    }
    for n in ["alpha", "alpha_u", "alpha_v"] {
        if let Some(c) = b.child_named(n) {
            return Err(b.err_at(
                c.loc,
                format!("{n}: veach takes a constant roughness, not a texture"),
            ));
        }
    }
    let (au, av) = match (b.float("alpha")?, b.float("alpha_u")?, b.float("alpha_v")?) {
        (None, None, None) => (0.1, 0.1),
        (Some(a), None, None) => (a, a),
        (None, Some(u), Some(v)) => (u, v),
        _ => return Err(b.err("give either alpha, or both alpha_u and alpha_v")),
    };
    let (au, av) = (au as f32, av as f32);
    if !(0.0..=4.0).contains(&au) || !(0.0..=4.0).contains(&av) {
        return Err(b.err("alpha must lie in [0, 4]"));
    }
    Ok(if au.max(av) < Ggx::MIN_ALPHA {
        None
    } else {
        Some((au, av))
    })
}

/// A reflectance: a constant colour in [0, 1] or a nested / referenced `bitmap` texture.
fn texture(
    l: &mut Loader,
    b: Obj,
    name: &str,
    dflt: Vec3,
    textured: &mut bool,
) -> Result<Texture, SceneError> {
    if let Some(c) = b.child_named(name) {
        let t = b.target(c);
        if t.o().tag != "texture" {
            return Err(b.err_at(c.loc, format!("{name} must be a colour or a <texture>")));
        }
        *textured = true;
        return bitmap(l, t);
    }
    let c = b.color(name, dflt)?;
    if c.min_element() < 0.0 || c.max_element() > 1.0 {
        let loc = b.prop(name).map_or(b.loc(), |p| p.loc);
        return Err(b.err_at(loc, format!("{name} components must lie in [0, 1]")));
    }
    Ok(Texture::Constant(c))
}

/// Mitsuba's `bitmap` texture: `filename` (PNG decoded from sRGB unless `raw`, or linear EXR), bilinear,
/// repeating. Mitsuba's texture space has v = 0 at the image's top row; the shapes hand veach (u, 1 − v).
fn bitmap(l: &mut Loader, t: Obj) -> Result<Texture, SceneError> {
    if t.plugin() != "bitmap" {
        return Err(t.err(format!(
            "texture \"{}\" is not supported: expected bitmap",
            t.plugin()
        )));
    }
    let p = t
        .prop("filename")
        .ok_or_else(|| t.err("a bitmap needs a filename"))?;
    let Value::String(rel) = &p.value else {
        return Err(t.err_at(p.loc, "filename must be a <string>"));
    };
    let full = t.base_dir(p.loc).join(rel);
    let raw = t.boolean("raw", false)?;
    crate::scene_file::note_input(&full);
    let image =
        Image::load(&full, raw).map_err(|m| t.err_at(p.loc, format!("{}: {m}", full.display())))?;
    if image
        .pixels
        .iter()
        .any(|p| p.min_element() < 0.0 || p.max_element() > 1.0 + 1e-4)
    {
        return Err(t.err_at(
            p.loc,
            format!(
                "{}: texel values must lie in [0, 1] for a reflectance",
                full.display()
            ),
        ));
    }
    match t.string("filter_type")?.unwrap_or("bilinear") {
        "bilinear" => {}
        f => t.warn(
            &mut l.warn,
            format!("filter_type \"{f}\" replaced by bilinear filtering"),
        ),
    }
    match t.string("wrap_mode")?.unwrap_or("repeat") {
        "repeat" => {}
        w => t.warn(&mut l.warn, format!("wrap_mode \"{w}\" replaced by repeat")),
    }
    if let Some(m) = t.transform("to_uv")? {
        if m != glam::DMat4::IDENTITY {
            return Err(t.err("a to_uv transform is not supported"));
        }
    }
    t.finish(&[("format", SILENT), ("accurate", SILENT)], &mut l.warn)?;
    Ok(Texture::Image {
        image: Arc::new(image),
        scale: Vec3::ONE,
    })
}
