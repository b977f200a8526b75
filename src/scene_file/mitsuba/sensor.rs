//! `<sensor>` (with its `<film>` and `<sampler>`) and `<integrator>` → veach's camera and render defaults.
//!
//! Mitsuba's camera frame (Mitsuba 3 documentation, `perspective` plugin; `src/sensors/perspective.cpp`):
//! the sensor looks along local +z from its local origin, local +y is up in the image and local +x points
//! to the image's **left**, so `to_world` = `lookat(origin, target, up)` gives the image's right =
//! (target − origin) × up, as veach's [`Camera::new`]. A `to_world` whose linear part mirrors (negative
//! determinant) mirrors the image: a [`Camera::mirrored`] camera.
use super::{transform, Loader, Obj, SILENT};
use crate::camera::Camera;
use crate::integrators::IntegratorKind;
use crate::scene::RenderDefaults;
use crate::scene_file::SceneError;
use glam::{DVec3, Vec3};

/// Mitsuba's default film (`hdrfilm`): 768 × 576.
pub const DEFAULT_FILM: (u32, u32) = (768, 576);
/// Mitsuba's default sampler (`independent`) takes 4 samples per pixel.
pub const DEFAULT_SPP: u32 = 4;
/// veach's largest path length, standing for Mitsuba's `max_depth = -1` (unbounded).
pub const MAX_DEPTH: u32 = 1024;

/// Mitsuba's `parse_fov` (`src/render/sensor.cpp`): the horizontal field of view in degrees from `fov` and
/// `fov_axis` (x, y, diagonal, smaller, larger) or a 35 mm-equivalent `focal_length` (default 50 mm, taken
/// along the film diagonal of 36 × 24 mm), for an image of aspect `aspect` = width / height.
pub fn horizontal_fov(
    fov: Option<f64>,
    fov_axis: &str,
    focal_length_mm: Option<f64>,
    aspect: f64,
) -> Result<f64, String> {
    let (fov, axis) = match (fov, focal_length_mm) {
        (Some(_), Some(_)) => return Err("give either fov or focal_length, not both".into()),
        (Some(f), None) => {
            let axis = match fov_axis {
                "smaller" if aspect > 1.0 => "y",
                "smaller" => "x",
                "larger" if aspect > 1.0 => "x",
                "larger" => "y",
                a => a,
            };
            (f, axis)
        }
        (None, f) => {
            let f = f.unwrap_or(50.0);
            if f <= 0.0 {
                return Err("focal_length must be positive".into());
            }
            let diagonal = (36.0f64 * 36.0 + 24.0 * 24.0).sqrt();
            (2.0 * (diagonal / (2.0 * f)).atan().to_degrees(), "diagonal")
        }
    };
    let half = (0.5 * fov).to_radians().tan();
    let x = match axis {
        "x" => fov,
        "y" => 2.0 * (half * aspect).atan().to_degrees(),
        "diagonal" => {
            let width = 2.0 * half / (1.0 + 1.0 / (aspect * aspect)).sqrt();
            2.0 * (0.5 * width).atan().to_degrees()
        }
        a => {
            return Err(format!(
                "fov_axis \"{a}\": expected x, y, diagonal, smaller or larger"
            ))
        }
    };
    if !(x > 0.0 && x < 180.0) {
        return Err(format!(
            "the horizontal field of view {x}° must lie in (0, 180)"
        ));
    }
    Ok(x)
}

/// veach's vertical field of view (degrees) for a horizontal one and the image aspect.
pub fn vertical_fov(x_fov_deg: f64, aspect: f64) -> f64 {
    2.0 * ((0.5 * x_fov_deg).to_radians().tan() / aspect)
        .atan()
        .to_degrees()
}

fn focal_length_mm(o: Obj) -> Result<Option<f64>, SceneError> {
    let Some(p) = o.prop("focal_length") else {
        return Ok(None);
    };
    let s = match &p.value {
        super::Value::String(s) => s.trim().trim_end_matches("mm").trim().to_string(),
        super::Value::Float(x) => x.to_string(),
        _ => return Err(o.err_at(p.loc, "focal_length must be a string such as \"50mm\"")),
    };
    s.parse::<f64>().map(Some).map_err(|_| {
        o.err_at(
            p.loc,
            format!("focal_length \"{s}\": expected e.g. \"50mm\""),
        )
    })
}

/// Converts the sensor (and the integrator, if any) and returns the scene's render defaults.
pub fn sensor(
    l: &mut Loader,
    s: Obj,
    integrator: Option<Obj>,
) -> Result<RenderDefaults, SceneError> {
    let mut d = RenderDefaults {
        spp: DEFAULT_SPP,
        max_depth: MAX_DEPTH,
        ..RenderDefaults::default()
    };
    let thin = match s.plugin() {
        "perspective" => false,
        "thinlens" => true,
        p => {
            return Err(s.err(format!(
                "sensor \"{p}\" is not supported: expected perspective or thinlens"
            )))
        }
    };
    // film
    let (mut w, mut h) = DEFAULT_FILM;
    let films = s.children_tagged("film");
    if films.len() > 1 {
        return Err(s.err("a sensor has at most one <film>"));
    }
    if let Some((_, f)) = films.first() {
        if f.plugin() != "hdrfilm" {
            f.warn(
                &mut l.warn,
                "read as an hdrfilm: veach writes a linear RGB EXR and a PNG",
            );
        }
        let dim = |name: &str, dflt: u32| -> Result<u32, SceneError> {
            match f.int(name)? {
                None => Ok(dflt),
                Some(v) if (1..=1 << 15).contains(&v) => Ok(v as u32),
                Some(v) => Err(f.err(format!("{name} {v} is outside 1 … 32768"))),
            }
        };
        w = dim("width", w)?;
        h = dim("height", h)?;
        for (_, r) in f.children_tagged("rfilter") {
            if r.plugin() != "box" {
                r.warn(
                    &mut l.warn,
                    "veach reconstructs with a box filter (each sample counts for its pixel only): the \
                     image is a little sharper than Mitsuba's",
                );
            }
            r.finish(
                &[
                    ("radius", SILENT),
                    ("stddev", SILENT),
                    ("b", SILENT),
                    ("c", SILENT),
                    ("lobes", SILENT),
                ],
                &mut l.warn,
            )?;
        }
        let crop = "the whole film is rendered";
        let out = "veach writes a linear RGB EXR (float32) and an sRGB PNG";
        f.finish(
            &[
                ("crop_offset_x", crop),
                ("crop_offset_y", crop),
                ("crop_width", crop),
                ("crop_height", crop),
                ("file_format", out),
                ("pixel_format", out),
                ("component_format", out),
                ("banner", SILENT),
                ("high_quality_edges", SILENT),
                ("sample_border", SILENT),
                ("compensate", SILENT),
            ],
            &mut l.warn,
        )?;
    }
    // sampler
    let samplers = s.children_tagged("sampler");
    if samplers.len() > 1 {
        return Err(s.err("a sensor has at most one <sampler>"));
    }
    if let Some((_, sm)) = samplers.first() {
        if sm.plugin() != "independent" {
            sm.warn(
                &mut l.warn,
                "veach draws independent random numbers: the noise differs from this sampler's, not the \
                 expected image",
            );
        }
        if let Some(n) = sm.int("sample_count")? {
            if n < 1 || n > u32::MAX as i64 {
                return Err(sm.err(format!("sample_count {n} must be at least 1")));
            }
            d.spp = n as u32;
        }
        if let Some(seed) = sm.int("seed")? {
            d.seed = seed as u64;
        }
        sm.finish(
            &[
                ("jitter", SILENT),
                ("scramble", SILENT),
                ("dimension", SILENT),
            ],
            &mut l.warn,
        )?;
    }
    // frame
    let (m, _) = super::to_world(s)?;
    let origin = m.transform_point3(DVec3::ZERO);
    let left = m.transform_vector3(DVec3::X);
    let up = m.transform_vector3(DVec3::Y);
    let dir = m.transform_vector3(DVec3::Z);
    if !transform::is_rigid(&m, 1e-4) {
        return Err(s.err(
            "the sensor's to_world has a scale or shear (Mitsuba does not allow scale factors in a \
             camera-to-world transform)",
        ));
    }
    let aspect = w as f64 / h as f64;
    let axis = s.string("fov_axis")?.unwrap_or("x").to_ascii_lowercase();
    let fov = s.float("fov")?;
    let focal = focal_length_mm(s)?;
    let x_fov = horizontal_fov(fov, &axis, focal, aspect).map_err(|m| s.err(m))?;
    let y_fov = vertical_fov(x_fov, aspect);
    let (lens, focus) = if thin {
        let r = s.float("aperture_radius")?.ok_or_else(|| {
            s.err("a thinlens sensor needs aperture_radius (Mitsuba has no default)")
        })?;
        let far = s.float_or("far_clip", 1e4)?;
        let f = s.float_or("focus_distance", far)?;
        if r <= 0.0 || f <= 0.0 {
            return Err(s.err("aperture_radius and focus_distance must be positive"));
        }
        (r as f32, f as f32)
    } else {
        (0.0, 1.0)
    };
    let o = origin.as_vec3();
    let mut cam = Camera::new(
        o,
        o + dir.as_vec3(),
        up.as_vec3(),
        y_fov as f32,
        w,
        h,
        lens,
        focus,
    )
    .map_err(|e| s.err(e))?;
    // Mitsuba's left is up × dir; veach's right is dir × up: the same frame unless to_world mirrors
    if left.dot(dir.cross(up)) > 0.0 {
        cam = cam.mirrored();
    }
    debug_assert!(cam.frame.s.dot(-left.as_vec3()) > 0.99 || cam.frame.s == Vec3::ZERO);
    l.b.camera(cam);
    s.finish(
        &[
            ("near_clip", SILENT),
            ("far_clip", SILENT),
            ("shutter_open", "there is no motion blur"),
            ("shutter_close", "there is no motion blur"),
            ("srf", "veach renders in RGB"),
        ],
        &mut l.warn,
    )?;
    if let Some(i) = integrator {
        integrator_defaults(l, i, &mut d)?;
    }
    Ok(d)
}

/// Mitsuba's integrators: `path`, `bdpt` (Mitsuba 0.6; veach's own), `ptracer` (veach's `light`), and
/// `volpath`/`volpathmis`/`prb`/`prb_basic` (the same estimate as `path` in a scene without media) and
/// `direct` (paths of at most two segments) mapped to `path` with a warning.
fn integrator_defaults(l: &mut Loader, i: Obj, d: &mut RenderDefaults) -> Result<(), SceneError> {
    let kind = match i.plugin() {
        "path" => IntegratorKind::Path,
        "bdpt" => IntegratorKind::Bdpt,
        "ptracer" => IntegratorKind::Light,
        p @ ("volpath" | "volpathmis" | "prb" | "prb_basic") => {
            i.warn(
                &mut l.warn,
                format!("rendered by veach's path tracer (the same image as {p} without media)"),
            );
            IntegratorKind::Path
        }
        "direct" => {
            i.warn(
                &mut l.warn,
                "rendered by veach's path tracer with max_depth 2 (direct illumination: the same image)",
            );
            d.max_depth = 2;
            IntegratorKind::Path
        }
        p => {
            return Err(i.err(format!(
                "integrator \"{p}\" is not supported: expected path, bdpt, ptracer, volpath, volpathmis, \
                 prb or direct"
            )))
        }
    };
    d.integrator = kind.name().to_string();
    if i.plugin() != "direct" {
        if let Some(m) = i.int("max_depth")? {
            d.max_depth = match m {
                -1 => MAX_DEPTH,
                m if m >= 1 && m <= MAX_DEPTH as i64 => m as u32,
                m if m > MAX_DEPTH as i64 => {
                    i.warn(
                        &mut l.warn,
                        format!("max_depth {m} clamped to veach's largest, {MAX_DEPTH}"),
                    );
                    MAX_DEPTH
                }
                m => {
                    return Err(i.err(format!(
                        "max_depth {m}: expected -1 (unbounded) or at least 1 segment"
                    )))
                }
            };
        }
        if let Some(r) = i.int("rr_depth")? {
            if r < 1 || r > u32::MAX as i64 {
                return Err(i.err(format!("rr_depth {r} must be at least 1")));
            }
            d.rr_depth = r as u32;
        }
    }
    d.hide_emitters = i.boolean("hide_emitters", false)?;
    let sampling = "veach's sampling is fixed";
    i.finish(
        &[
            ("samples_per_pass", SILENT),
            ("timeout", "render time is set with --time"),
            ("emitter_samples", sampling),
            ("bsdf_samples", sampling),
        ],
        &mut l.warn,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn focal_length_default_is_50mm_on_the_diagonal() {
        // 2 atan(43.27 / 100) = 46.79° diagonal; for 768 × 576 (aspect 4:3) the width is 4/5 of the diagonal
        let x = horizontal_fov(None, "x", None, 768.0 / 576.0).unwrap();
        let diag = 2.0 * (43.266_615_305_567_87f64 / 100.0).atan();
        let expect = 2.0 * ((diag / 2.0).tan() * 0.8).atan().to_degrees();
        assert!((x - expect).abs() < 1e-9, "{x} vs {expect}");
    }
}
