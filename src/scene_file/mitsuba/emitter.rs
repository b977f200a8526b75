//! Emitters that are not shapes (Mitsuba 3 plugin reference, "Emitters"), with Mitsuba's defaults:
//! - `point`: `intensity` (1) at `position` or the origin of `to_world`;
//! - `spot`: `intensity` (1) along local +z of `to_world`, `cutoff_angle` 20°, `beam_width` ¾ of it,
//!   fading linearly in angle between the two (Mitsuba's profile);
//! - `directional`: `irradiance` (1), travelling along `direction` or local +z of `to_world`;
//! - `constant`: `radiance` (1) from every direction;
//! - `envmap`: a lat-long `filename` (EXR or PNG) times `scale` (1), rotated by `to_world`.
use super::{transform, Loader, Obj, SILENT};
use crate::light::{SpotFalloff, SpotLight};
use crate::scene_file::SceneError;
use crate::texture::Image;
use glam::{DVec3, Mat3, Vec3};
use std::sync::Arc;

fn non_negative(e: Obj, name: &str) -> Result<Vec3, SceneError> {
    let c = e.color(name, Vec3::ONE)?;
    if c.min_element() < 0.0 {
        return Err(e.err(format!("{name} must not be negative")));
    }
    Ok(c)
}

pub fn emitter(l: &mut Loader, e: Obj) -> Result<(), SceneError> {
    let weight = (
        "sampling_weight",
        "veach chooses lights in proportion to their power",
    );
    match e.plugin() {
        "point" => {
            let i = non_negative(e, "intensity")?;
            let p = match (e.vector("position")?, e.transform("to_world")?) {
                (Some(_), Some(_)) => return Err(e.err("give either position or to_world")),
                (Some(p), None) => p,
                (None, Some(m)) => m.transform_point3(DVec3::ZERO),
                (None, None) => DVec3::ZERO,
            };
            l.b.point_light(p.as_vec3(), i);
        }
        "spot" => {
            let i = non_negative(e, "intensity")?;
            let (m, _) = super::to_world(e)?;
            let cut = e.float_or("cutoff_angle", 20.0)?;
            let beam = e.float_or("beam_width", 0.75 * cut)?;
            if !(cut > 0.0 && cut <= 90.0) {
                return Err(e.err("cutoff_angle must lie in (0, 90] degrees"));
            }
            if !(0.0..=cut).contains(&beam) {
                return Err(e.err("beam_width must lie in [0, cutoff_angle] degrees"));
            }
            if e.child_named("texture").is_some() {
                return Err(e.err("a projected texture is not supported"));
            }
            let p = m.transform_point3(DVec3::ZERO).as_vec3();
            let d = m.transform_vector3(DVec3::Z).as_vec3();
            l.b.spot_light(
                SpotLight::new(p, d, i, cut as f32, beam as f32)
                    .with_falloff(SpotFalloff::LinearAngle),
            );
        }
        "directional" => {
            let irr = non_negative(e, "irradiance")?;
            let d = match (e.vector("direction")?, e.transform("to_world")?) {
                (Some(_), Some(_)) => return Err(e.err("give either direction or to_world")),
                (Some(d), None) => d,
                (None, Some(m)) => m.transform_vector3(DVec3::Z),
                (None, None) => DVec3::Z,
            };
            if d.length_squared() == 0.0 {
                return Err(e.err("the direction is zero"));
            }
            l.b.directional_light(-d.normalize().as_vec3(), irr);
        }
        "constant" | "envmap" => {
            if l.has_environment {
                return Err(e.err(
                    "a second environment emitter (constant or envmap): veach supports one",
                ));
            }
            l.has_environment = true;
            if e.plugin() == "constant" {
                let r = non_negative(e, "radiance")?;
                l.b.environment(None, r, Mat3::IDENTITY);
            } else {
                let p = e
                    .prop("filename")
                    .ok_or_else(|| e.err("an envmap needs a filename"))?;
                let super::Value::String(rel) = &p.value else {
                    return Err(e.err_at(p.loc, "filename must be a <string>"));
                };
                let full = e.base_dir(p.loc).join(rel);
                crate::scene_file::note_input(&full);
                let img = Image::load(&full, false)
                    .map_err(|m| e.err_at(p.loc, format!("{}: {m}", full.display())))?;
                if img.pixels.iter().any(|p| p.min_element() < 0.0) {
                    return Err(e.err_at(p.loc, format!("{}: negative radiance", full.display())));
                }
                let scale = e.float_or("scale", 1.0)?;
                if scale < 0.0 {
                    return Err(e.err("scale must not be negative"));
                }
                let (m, _) = super::to_world(e)?;
                if !transform::is_rigid(&m, 1e-4) {
                    return Err(e.err("an envmap's to_world must be a rotation"));
                }
                // Mitsuba looks up the map in the emitter's frame: local = to_world⁻¹ · world
                let to_local = glam::DMat3::from_mat4(m).transpose().as_mat3();
                l.b.environment(
                    Some(Arc::new(img)),
                    Vec3::splat(scale as f32),
                    to_local,
                );
                e.finish(
                    &[
                        weight,
                        ("filter_type", "bilinear filtering"),
                        ("mis_compensation", SILENT),
                    ],
                    &mut l.warn,
                )?;
                return Ok(());
            }
        }
        "area" => {
            return Err(e.err(
                "an area emitter belongs inside the <shape> that emits",
            ))
        }
        p => {
            return Err(e.err(format!(
                "emitter \"{p}\" is not supported: expected point, spot, directional, constant, envmap \
                 (or area inside a shape)"
            )))
        }
    }
    e.finish(&[weight], &mut l.warn)
}
