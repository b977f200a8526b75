//! veach's JSON scene format (documented in docs/scene-format.md). Parsing is strict: unknown fields, missing
//! required fields, wrong types and non-finite numbers are errors naming the JSON path and line/column;
//! references (material names, files) are checked after parsing, with the same precision.
use super::locate::locate;
use super::shared::{load_mesh_file, transformed_sphere, MeshFormat};
use super::{SceneError, Warnings};
use crate::bsdf::{fresnel, ConductorFresnel, Ggx};
use crate::camera::Camera;
use crate::geometry::Mesh;
use crate::light::{AreaEmission, SpotLight};
use crate::material::{Material, MaterialKind, Roughness, Texture};
use crate::math::Transform;
use crate::scene::{RenderDefaults, Scene, SceneBuilder};
use crate::texture::Image;
use glam::{Mat4, Vec3};
use serde::{Deserialize, Deserializer};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A finite number (JSON has no NaN, but 1e39 overflows f32 and 1e999 overflows f64).
#[derive(Clone, Copy, Debug)]
struct Num(f32);

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let x = f64::deserialize(d)?;
        let y = x as f32;
        if !x.is_finite() || !y.is_finite() {
            return Err(serde::de::Error::custom(format!(
                "number {x:e} is not finite in single precision (the largest is about 3.4e38)"
            )));
        }
        Ok(Num(y))
    }
}

type V3 = [Num; 3];

fn v3(v: &V3) -> Vec3 {
    Vec3::new(v[0].0, v[1].0, v[2].0)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    camera: CameraDef,
    #[serde(default)]
    render: Option<RenderDef>,
    // shapes, materials and lights are objects tagged by "type": read as JSON values first and decoded one by
    // one by [`decode_tagged`], so that an error inside one names its field (serde's internally tagged enums
    // buffer the object and lose the path below it)
    #[serde(default)]
    materials: BTreeMap<String, serde_json::Value>,
    #[serde(default)]
    shapes: Vec<serde_json::Value>,
    #[serde(default)]
    lights: Vec<serde_json::Value>,
}

/// Decodes a `{"type": "NAME", …fields}` object as variant NAME of the externally tagged enum `T`, with
/// errors at the JSON path of the field at fault (below `path`), located in the text.
fn decode_tagged<T: serde::de::DeserializeOwned>(
    value: &serde_json::Value,
    ctx: &Ctx,
    path: &str,
) -> Result<T, SceneError> {
    let serde_json::Value::Object(fields) = value else {
        return Err(ctx.err(
            path,
            format!(
                "expected an object with a \"type\", got {}",
                json_kind(value)
            ),
        ));
    };
    let kind = match fields.get("type") {
        Some(serde_json::Value::String(k)) => k.clone(),
        Some(other) => {
            return Err(ctx.err(
                &format!("{path}.type"),
                format!("expected a string, got {}", json_kind(other)),
            ))
        }
        None => return Err(ctx.err(path, "missing field `type`")),
    };
    let mut rest = fields.clone();
    rest.remove("type");
    let mut outer = serde_json::Map::new();
    outer.insert(kind, serde_json::Value::Object(rest));
    serde_path_to_error::deserialize(serde_json::Value::Object(outer)).map_err(|e| {
        // the first segment is the variant name: `type` when the variant is unknown, else the object itself
        let inner = e.path().to_string();
        let msg = e.into_inner().to_string();
        let below = inner.split_once('.').map(|(_, r)| r);
        let full = match below {
            _ if msg.starts_with("unknown variant") => format!("{path}.type"),
            Some(r) if !r.is_empty() && r != "?" => format!("{path}.{r}"),
            _ => path.to_string(),
        };
        // a path that names a field the object lacks (or `?`) is located at its nearest existing parent
        let mut at = full.clone();
        while locate(ctx.text, &at).is_none() && at.len() > path.len() {
            match at.rfind(['.', '[']) {
                Some(i) if i >= path.len() => at.truncate(i),
                _ => break,
            }
        }
        let mut err = ctx.err(&at, msg);
        err.path = full.trim_end_matches(".?").to_string();
        err
    })
}

/// "a number", "an array", … for messages.
fn json_kind(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
enum CameraType {
    Perspective,
    ThinLens,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraDef {
    #[serde(rename = "type", default = "default_camera_type")]
    kind: CameraType,
    position: V3,
    look_at: V3,
    #[serde(default = "default_up")]
    up: V3,
    /// vertical field of view, degrees
    fov: Num,
    resolution: [u32; 2],
    #[serde(default)]
    aperture_radius: Option<Num>,
    #[serde(default)]
    focus_distance: Option<Num>,
}

fn default_camera_type() -> CameraType {
    CameraType::Perspective
}

fn default_up() -> V3 {
    [Num(0.0), Num(1.0), Num(0.0)]
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RenderDef {
    #[serde(default)]
    integrator: Option<String>,
    #[serde(default)]
    spp: Option<u32>,
    #[serde(default)]
    max_depth: Option<u32>,
    #[serde(default)]
    seed: Option<u64>,
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum MaterialDef {
    Diffuse {
        albedo: ColorOrTexture,
        #[serde(default = "yes")]
        two_sided: bool,
    },
    Dielectric {
        #[serde(default = "glass_ior")]
        ior: Num,
        #[serde(default)]
        alpha: Option<Num>,
        #[serde(default)]
        alpha_u: Option<Num>,
        #[serde(default)]
        alpha_v: Option<Num>,
        #[serde(default)]
        reflectance: Option<V3>,
        #[serde(default)]
        transmittance: Option<V3>,
    },
    ThinDielectric {
        #[serde(default = "glass_ior")]
        ior: Num,
        #[serde(default)]
        reflectance: Option<V3>,
        #[serde(default)]
        transmittance: Option<V3>,
    },
    Conductor {
        /// a named metal: Au, Ag, Cu, Al, Cr; or "none" for a perfect mirror
        #[serde(default)]
        material: Option<String>,
        #[serde(default)]
        eta: Option<V3>,
        #[serde(default)]
        k: Option<V3>,
        #[serde(default)]
        reflectance: Option<V3>,
        #[serde(default)]
        alpha: Option<Num>,
        #[serde(default)]
        alpha_u: Option<Num>,
        #[serde(default)]
        alpha_v: Option<Num>,
        #[serde(default = "yes")]
        two_sided: bool,
    },
    Plastic {
        diffuse: ColorOrTexture,
        #[serde(default = "plastic_ior")]
        ior: Num,
        #[serde(default)]
        specular: Option<V3>,
        #[serde(default = "yes")]
        two_sided: bool,
    },
}

/// An RGB triple, or an image texture looked up by the surface's (u, v).
enum ColorOrTexture {
    Color(V3),
    Texture(TextureDef),
}

// chosen by the JSON type (an array or an object), so that an error inside either names the problem, where
// serde's untagged enums only say that no variant matched
impl<'de> Deserialize<'de> for ColorOrTexture {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let v = serde_json::Value::deserialize(d)?;
        let r = match &v {
            serde_json::Value::Array(_) => V3::deserialize(v).map(ColorOrTexture::Color),
            serde_json::Value::Object(_) => TextureDef::deserialize(v).map(ColorOrTexture::Texture),
            other => {
                return Err(D::Error::custom(format!(
                    "expected an RGB triple [r, g, b] or a texture {{\"texture\": FILE}}, got {}",
                    json_kind(other)
                )))
            }
        };
        r.map_err(D::Error::custom)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TextureDef {
    /// PNG (sRGB unless `linear`) or EXR (linear)
    texture: String,
    #[serde(default)]
    scale: Option<V3>,
    #[serde(default)]
    linear: bool,
}

fn glass_ior() -> Num {
    Num(1.5)
}

fn plastic_ior() -> Num {
    Num(1.49)
}

fn yes() -> bool {
    true
}

struct Common {
    material: String,
    emission: Option<V3>,
    emission_two_sided: bool,
    transform: Vec<TransformOp>,
    name: Option<String>,
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum ShapeDef {
    Obj {
        file: String,
        /// ignore the file's vertex normals (flat shading)
        #[serde(default)]
        flat: bool,
        material: String,
        #[serde(default)]
        emission: Option<V3>,
        #[serde(default)]
        emission_two_sided: bool,
        #[serde(default)]
        transform: Vec<TransformOp>,
        #[serde(default)]
        name: Option<String>,
    },
    /// a PLY mesh: the same fields as `obj`
    Ply {
        file: String,
        #[serde(default)]
        flat: bool,
        material: String,
        #[serde(default)]
        emission: Option<V3>,
        #[serde(default)]
        emission_two_sided: bool,
        #[serde(default)]
        transform: Vec<TransformOp>,
        #[serde(default)]
        name: Option<String>,
    },
    Quad {
        corner: V3,
        edge_u: V3,
        edge_v: V3,
        material: String,
        #[serde(default)]
        emission: Option<V3>,
        #[serde(default)]
        emission_two_sided: bool,
        #[serde(default)]
        transform: Vec<TransformOp>,
        #[serde(default)]
        name: Option<String>,
    },
    Box {
        min: V3,
        max: V3,
        material: String,
        #[serde(default)]
        emission: Option<V3>,
        #[serde(default)]
        emission_two_sided: bool,
        #[serde(default)]
        transform: Vec<TransformOp>,
        #[serde(default)]
        name: Option<String>,
    },
    Sphere {
        center: V3,
        radius: Num,
        #[serde(default)]
        flip_normals: bool,
        material: String,
        #[serde(default)]
        emission: Option<V3>,
        #[serde(default)]
        emission_two_sided: bool,
        #[serde(default)]
        transform: Vec<TransformOp>,
        #[serde(default)]
        name: Option<String>,
    },
}

impl ShapeDef {
    fn common(&self) -> Common {
        let (material, emission, emission_two_sided, transform, name) = match self {
            ShapeDef::Obj {
                material,
                emission,
                emission_two_sided,
                transform,
                name,
                ..
            }
            | ShapeDef::Ply {
                material,
                emission,
                emission_two_sided,
                transform,
                name,
                ..
            }
            | ShapeDef::Quad {
                material,
                emission,
                emission_two_sided,
                transform,
                name,
                ..
            }
            | ShapeDef::Box {
                material,
                emission,
                emission_two_sided,
                transform,
                name,
                ..
            }
            | ShapeDef::Sphere {
                material,
                emission,
                emission_two_sided,
                transform,
                name,
                ..
            } => (material, emission, emission_two_sided, transform, name),
        };
        Common {
            material: material.clone(),
            emission: *emission,
            emission_two_sided: *emission_two_sided,
            transform: transform.clone(),
            name: name.clone(),
        }
    }
}

#[derive(Deserialize, Clone)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum TransformOp {
    Translate(V3),
    Scale(ScaleArg),
    Rotate {
        axis: V3,
        angle: Num,
    },
    /// 16 numbers, row-major
    Matrix([Num; 16]),
}

#[derive(Clone)]
enum ScaleArg {
    Uniform(Num),
    Axes(V3),
}

impl<'de> Deserialize<'de> for ScaleArg {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let v = serde_json::Value::deserialize(d)?;
        let r = match &v {
            serde_json::Value::Number(_) => Num::deserialize(v).map(ScaleArg::Uniform),
            serde_json::Value::Array(_) => V3::deserialize(v).map(ScaleArg::Axes),
            other => {
                return Err(D::Error::custom(format!(
                    "expected a number or three numbers [x, y, z], got {}",
                    json_kind(other)
                )))
            }
        };
        r.map_err(D::Error::custom)
    }
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum LightDef {
    Point {
        position: V3,
        intensity: V3,
    },
    Spot {
        position: V3,
        look_at: V3,
        intensity: V3,
        /// half-angle of the cone, degrees
        cutoff_angle: Num,
        /// half-angle of the full-strength core, degrees (default: 3/4 of the cutoff)
        #[serde(default)]
        beam_width: Option<Num>,
    },
    Directional {
        /// the direction the light travels in
        direction: V3,
        irradiance: V3,
    },
    Environment {
        #[serde(default)]
        radiance: Option<V3>,
        /// lat-long EXR or PNG map
        #[serde(default)]
        file: Option<String>,
        #[serde(default)]
        scale: Option<ScaleArg>,
        /// rotation of the map about +y, degrees
        #[serde(default)]
        rotate_y: Option<Num>,
    },
}

struct Ctx<'a> {
    file: &'a Path,
    text: &'a str,
}

impl Ctx<'_> {
    fn err(&self, path: &str, message: impl Into<String>) -> SceneError {
        let (line, column) = match locate(self.text, path) {
            Some((l, c)) => (Some(l), Some(c)),
            None => (None, None),
        };
        SceneError {
            file: self.file.to_path_buf(),
            path: path.to_string(),
            line,
            column,
            message: message.into(),
        }
    }
}

pub fn load(path: &Path) -> Result<(Scene, Warnings), SceneError> {
    let bytes = std::fs::read(path).map_err(|e| SceneError {
        file: path.to_path_buf(),
        path: String::new(),
        line: None,
        column: None,
        message: format!("cannot read the scene file: {e}"),
    })?;
    let text = String::from_utf8(bytes).map_err(|e| SceneError {
        file: path.to_path_buf(),
        path: String::new(),
        line: None,
        column: None,
        message: {
            let at = e.utf8_error().valid_up_to();
            let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
            format!("not a JSON scene: bytes that are not UTF-8 text at line {line} (byte {at})")
        },
    })?;
    load_str(&text, path)
}

fn transform_of(ops: &[TransformOp], ctx: &Ctx, path: &str) -> Result<Transform, SceneError> {
    let mut m = Mat4::IDENTITY;
    for (i, op) in ops.iter().enumerate() {
        let step = match op {
            TransformOp::Translate(t) => Mat4::from_translation(v3(t)),
            TransformOp::Scale(ScaleArg::Uniform(s)) => Mat4::from_scale(Vec3::splat(s.0)),
            TransformOp::Scale(ScaleArg::Axes(s)) => Mat4::from_scale(v3(s)),
            TransformOp::Rotate { axis, angle } => {
                let a = v3(axis);
                if a.length_squared() == 0.0 {
                    return Err(
                        ctx.err(&format!("{path}[{i}].rotate.axis"), "rotation axis is zero")
                    );
                }
                Mat4::from_axis_angle(a.normalize(), angle.0.to_radians())
            }
            TransformOp::Matrix(v) => {
                let r: Vec<f32> = v.iter().map(|x| x.0).collect();
                Mat4::from_cols_array(&[
                    r[0], r[4], r[8], r[12], r[1], r[5], r[9], r[13], r[2], r[6], r[10], r[14],
                    r[3], r[7], r[11], r[15],
                ])
            }
        };
        m = step * m;
    }
    Transform::new(m).ok_or_else(|| {
        let det = m.determinant();
        let msg = if !m.is_finite() || !det.is_finite() {
            format!(
                "the transform scales by too much: its determinant ({det:e}) overflows single precision"
            )
        } else {
            format!("the transform is singular: it flattens space (determinant {det:e}; a zero scale?)")
        };
        ctx.err(path, msg)
    })
}

pub fn load_str(text: &str, file: &Path) -> Result<(Scene, Warnings), SceneError> {
    let ctx = Ctx { file, text };
    let whole = |message: &str| SceneError {
        file: file.to_path_buf(),
        path: String::new(),
        line: None,
        column: None,
        message: message.to_string(),
    };
    match text.trim_start().chars().next() {
        None => return Err(whole("the scene file is empty")),
        Some('{') => {}
        Some(_) => {
            return Err(whole(
                "not a JSON scene: expected an object, {\"camera\": …, \"shapes\": […], …}",
            ))
        }
    }
    let de = &mut serde_json::Deserializer::from_str(text);
    let parsed: Result<File, _> = serde_path_to_error::deserialize(de);
    let f = match parsed {
        Ok(f) => f,
        Err(e) => {
            // serde_path_to_error writes `?` for a place it cannot name (inside an object before its next
            // key, where a syntax error or the end of the text stops the parser): drop it, so the message says
            // `materials.white` rather than `materials.white.?`
            let p = e.path().to_string();
            let p = p.trim_end_matches(".?");
            let p = if p == "?" { "" } else { p }.to_string();
            let inner = e.into_inner();
            let msg = inner.to_string();
            // serde_json appends " at line L column C"; keep the message clean and put the place in front
            let mut msg = match msg.rfind(" at line ") {
                Some(i) => msg[..i].to_string(),
                None => msg,
            };
            if inner.is_syntax() && inner.line() > 0 {
                // JSON has no NaN or infinity literals: say so when one is where a value was expected
                let line = text.lines().nth(inner.line() - 1).unwrap_or("");
                let rest = line.get(inner.column().saturating_sub(1)..).unwrap_or("");
                let rest = rest.trim_start_matches(['-', '+']);
                if ["NaN", "nan", "Infinity", "inf"]
                    .iter()
                    .any(|w| rest.starts_with(w))
                {
                    msg.push_str(" (JSON has no NaN or Infinity: write a finite number)");
                }
            }
            let mut path = if p == "." { String::new() } else { p };
            // a path into deeply nested garbage: its start says where
            if path.len() > 80 {
                let cut = path[40..].find(['.', '[']).map_or(path.len(), |i| i + 40);
                path.truncate(cut);
                path.push('…');
            }
            let mut line = Some(inner.line()).filter(|&l| l > 0);
            let mut column = Some(inner.column()).filter(|_| inner.line() > 0);
            // serde reports a data error where its reader stopped, which can be past the value (e.g. at
            // the end of an array with a bad element). The text is valid JSON here, so the value the path
            // names can be found exactly.
            if inner.is_data() {
                if let Some((l, c)) = locate(text, &path) {
                    (line, column) = (Some(l), Some(c));
                }
            }
            return Err(SceneError {
                file: file.to_path_buf(),
                path,
                line,
                column,
                message: msg,
            });
        }
    };
    let base = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut warnings = Vec::new();
    let mut b = SceneBuilder::new();
    b.source(&file.display().to_string());

    // camera
    let c = &f.camera;
    let (lens, focus) = match c.kind {
        CameraType::Perspective => {
            if c.aperture_radius.is_some() || c.focus_distance.is_some() {
                return Err(ctx.err(
                    "camera",
                    "aperture_radius and focus_distance belong to a \"thin_lens\" camera",
                ));
            }
            (0.0, 1.0)
        }
        CameraType::ThinLens => {
            let r = c
                .aperture_radius
                .ok_or_else(|| ctx.err("camera", "a thin_lens camera needs aperture_radius"))?
                .0;
            let d = c
                .focus_distance
                .ok_or_else(|| ctx.err("camera", "a thin_lens camera needs focus_distance"))?
                .0;
            if r <= 0.0 {
                return Err(ctx.err("camera.aperture_radius", "must be positive"));
            }
            (r, d)
        }
    };
    let [w, h] = c.resolution;
    if w == 0 || h == 0 || w > 1 << 15 || h > 1 << 15 {
        return Err(ctx.err(
            "camera.resolution",
            format!("{w}x{h} is outside 1x1 … 32768x32768"),
        ));
    }
    for (field, v) in [("position", &c.position), ("look_at", &c.look_at)] {
        if !within_extent(v3(v)) {
            return Err(ctx.err(
                &format!("camera.{field}"),
                format!("{} {OUTSIDE_EXTENT}", fmt_point(v3(v))),
            ));
        }
    }
    let cam = Camera::new(
        v3(&c.position),
        v3(&c.look_at),
        v3(&c.up),
        c.fov.0,
        w,
        h,
        lens,
        focus,
    )
    .map_err(|m| ctx.err("camera", m))?;
    b.camera(cam);

    // render defaults
    let mut d = RenderDefaults::default();
    if let Some(r) = &f.render {
        if let Some(i) = &r.integrator {
            if crate::integrators::IntegratorKind::parse(i).is_none() {
                return Err(ctx.err(
                    "render.integrator",
                    format!("unknown integrator \"{i}\": expected path, light or bdpt"),
                ));
            }
            d.integrator = i.clone();
        }
        if let Some(s) = r.spp {
            if s == 0 {
                return Err(ctx.err("render.spp", "must be at least 1"));
            }
            d.spp = s;
        }
        if let Some(m) = r.max_depth {
            if m == 0 || m > crate::integrators::MAX_DEPTH_LIMIT {
                return Err(ctx.err(
                    "render.max_depth",
                    format!(
                        "{m} is outside 1 … {} (path segments)",
                        crate::integrators::MAX_DEPTH_LIMIT
                    ),
                ));
            }
            d.max_depth = m;
        }
        if let Some(s) = r.seed {
            d.seed = s;
        }
    }
    b.defaults(d);

    // materials
    for (name, m) in &f.materials {
        let path = format!("materials.{name}");
        let m: MaterialDef = decode_tagged(m, &ctx, &path)?;
        let mat = material(name, &m, &ctx, &path, &base)?;
        b.material(mat);
    }

    // shapes
    for (i, s) in f.shapes.iter().enumerate() {
        let path = format!("shapes[{i}]");
        let s: ShapeDef = decode_tagged(s, &ctx, &path)?;
        let s = &s;
        let com = s.common();
        let material = b.material_id(&com.material).ok_or_else(|| {
            ctx.err(
                &format!("{path}.material"),
                format!("unknown material \"{}\"", com.material),
            )
        })?;
        let emission = match com.emission {
            Some(e) => {
                let e = v3(&e);
                if e.min_element() < 0.0 {
                    return Err(
                        ctx.err(&format!("{path}.emission"), "emission must not be negative")
                    );
                }
                if e.max_element() > MAX_RADIOMETRIC {
                    return Err(ctx.err(&format!("{path}.emission"), too_bright(e)));
                }
                if e == Vec3::ZERO {
                    warnings.push(format!(
                        "{}: {path}.emission: zero emission: the shape is not a light",
                        file.display()
                    ));
                }
                Some(AreaEmission {
                    radiance: e,
                    two_sided: com.emission_two_sided,
                })
            }
            None => None,
        };
        let xf = transform_of(&com.transform, &ctx, &format!("{path}.transform"))?;
        let name = com.name.clone().unwrap_or_else(|| path.clone());
        let mesh = match s {
            ShapeDef::Obj {
                file: rel, flat, ..
            }
            | ShapeDef::Ply {
                file: rel, flat, ..
            } => {
                let full: PathBuf = base.join(rel);
                let format = match s {
                    ShapeDef::Ply { .. } => MeshFormat::Ply,
                    _ => MeshFormat::Obj,
                };
                let (mut m, mesh_warnings) = load_mesh_file(&full, format)
                    .map_err(|msg| ctx.err(&format!("{path}.file"), msg))?;
                warnings.extend(mesh_warnings);
                if *flat {
                    m.normals = None;
                }
                Some(m)
            }
            ShapeDef::Quad {
                corner,
                edge_u,
                edge_v,
                ..
            } => {
                let (u, v) = (v3(edge_u), v3(edge_v));
                if u.cross(v).length_squared() == 0.0 {
                    return Err(ctx.err(&path, "quad edges are parallel or zero"));
                }
                Some(Mesh::quad(v3(corner), u, v))
            }
            ShapeDef::Box { min, max, .. } => {
                let (lo, hi) = (v3(min), v3(max));
                if !(hi.cmpgt(lo).all()) {
                    return Err(ctx.err(
                        &format!("{path}.max"),
                        "box max must exceed min on every axis",
                    ));
                }
                let mut m = Mesh::cube();
                let to = Transform::new(
                    Mat4::from_translation(0.5 * (lo + hi)) * Mat4::from_scale(0.5 * (hi - lo)),
                )
                .expect("box transform");
                m.transform(&to);
                Some(m)
            }
            ShapeDef::Sphere {
                center,
                radius,
                flip_normals,
                ..
            } => {
                if radius.0 <= 0.0 {
                    return Err(ctx.err(&format!("{path}.radius"), "radius must be positive"));
                }
                // a similarity transform maps a sphere to a sphere
                let sphere = transformed_sphere(&xf, v3(center), radius.0, *flip_normals)
                    .map_err(|m| ctx.err(&format!("{path}.transform"), m))?;
                let (c, r) = (sphere.center, sphere.radius);
                if !within_extent(c.abs() + Vec3::splat(r)) {
                    let at = if com.transform.is_empty() {
                        path.clone()
                    } else {
                        format!("{path}.transform")
                    };
                    return Err(ctx.err(
                        &at,
                        format!(
                            "a sphere of radius {r:e} at {} {OUTSIDE_EXTENT}",
                            fmt_point(c)
                        ),
                    ));
                }
                b.sphere(&name, sphere, material, emission);
                None
            }
        };
        if let Some(mut m) = mesh {
            m.transform(&xf);
            if m.indices.is_empty() {
                return Err(ctx.err(&path, "the mesh has no triangles"));
            }
            let at = if com.transform.is_empty() {
                path.clone()
            } else {
                format!("{path}.transform")
            };
            if let Some(p) = m.positions.iter().find(|p| !within_extent(**p)) {
                return Err(ctx.err(
                    &at,
                    format!("a vertex at {} {OUTSIDE_EXTENT}", fmt_point(*p)),
                ));
            }
            let total = m.indices.len();
            let dropped = b.mesh(&name, m, material, emission);
            if dropped == total {
                warnings.push(format!(
                    "{}: {path}: all {dropped} triangle(s) are degenerate (zero area) and were dropped: the shape is empty",
                    file.display()
                ));
            } else if dropped > 0 {
                warnings.push(format!(
                    "{}: {path}: dropped {dropped} degenerate triangle(s) (zero area) of {total}",
                    file.display()
                ));
            }
        }
    }

    for (i, l) in f.lights.iter().enumerate() {
        let path = format!("lights[{i}]");
        let l: LightDef = decode_tagged(l, &ctx, &path)?;
        let l = &l;
        let mut zero: Vec<String> = Vec::new();
        let mut non_negative = |v: &V3, field: &str| -> Result<Vec3, SceneError> {
            let v = v3(v);
            if v.min_element() < 0.0 {
                Err(ctx.err(
                    &format!("{path}.{field}"),
                    format!("{field} must not be negative"),
                ))
            } else if v.max_element() > MAX_RADIOMETRIC {
                Err(ctx.err(&format!("{path}.{field}"), too_bright(v)))
            } else {
                if v == Vec3::ZERO {
                    zero.push(format!(
                        "{}: {path}.{field}: zero {field}: the light emits nothing",
                        file.display()
                    ));
                }
                Ok(v)
            }
        };
        match l {
            LightDef::Point {
                position,
                intensity,
            } => {
                let it = non_negative(intensity, "intensity")?;
                if !within_extent(v3(position)) {
                    return Err(ctx.err(
                        &format!("{path}.position"),
                        format!("{} {OUTSIDE_EXTENT}", fmt_point(v3(position))),
                    ));
                }
                b.point_light(v3(position), it);
            }
            LightDef::Spot {
                position,
                look_at,
                intensity,
                cutoff_angle,
                beam_width,
            } => {
                let it = non_negative(intensity, "intensity")?;
                for (field, v) in [("position", position), ("look_at", look_at)] {
                    if !within_extent(v3(v)) {
                        return Err(ctx.err(
                            &format!("{path}.{field}"),
                            format!("{} {OUTSIDE_EXTENT}", fmt_point(v3(v))),
                        ));
                    }
                }
                let dir = v3(look_at) - v3(position);
                if dir.length_squared() == 0.0 {
                    return Err(ctx.err(&format!("{path}.look_at"), "look_at equals position"));
                }
                let cut = cutoff_angle.0;
                if !(cut > 0.0 && cut <= 90.0) {
                    return Err(ctx.err(
                        &format!("{path}.cutoff_angle"),
                        "must lie in (0, 90] degrees",
                    ));
                }
                let beam = beam_width.map_or(0.75 * cut, |b| b.0);
                if !(beam >= 0.0 && beam <= cut) {
                    return Err(ctx.err(
                        &format!("{path}.beam_width"),
                        "must lie in [0, cutoff_angle] degrees",
                    ));
                }
                b.spot_light(SpotLight::new(v3(position), dir, it, cut, beam));
            }
            LightDef::Directional {
                direction,
                irradiance,
            } => {
                let e = non_negative(irradiance, "irradiance")?;
                let d = v3(direction);
                if d.length_squared() == 0.0 {
                    return Err(ctx.err(&format!("{path}.direction"), "direction is zero"));
                }
                b.directional_light(-d.normalize(), e);
            }
            LightDef::Environment {
                radiance,
                file: map_file,
                scale,
                rotate_y,
            } => {
                let scale = match scale {
                    None => Vec3::ONE,
                    Some(ScaleArg::Uniform(s)) => Vec3::splat(s.0),
                    Some(ScaleArg::Axes(v)) => v3(v),
                };
                if scale.min_element() < 0.0 {
                    return Err(ctx.err(&format!("{path}.scale"), "scale must not be negative"));
                }
                if scale.max_element() > MAX_RADIOMETRIC {
                    return Err(ctx.err(&format!("{path}.scale"), too_bright(scale)));
                }
                let rot = glam::Mat3::from_rotation_y(-rotate_y.map_or(0.0, |r| r.0).to_radians());
                match (radiance, map_file) {
                    (Some(r), None) => {
                        b.environment(None, non_negative(r, "radiance")? * scale, rot)
                    }
                    (None, Some(rel)) => {
                        let full = base.join(rel);
                        super::note_input(&full);
                        let img = Image::load(&full, false).map_err(|m| {
                            ctx.err(&format!("{path}.file"), format!("{}: {m}", full.display()))
                        })?;
                        if img.pixels.iter().any(|p| p.min_element() < 0.0) {
                            return Err(ctx.err(
                                &format!("{path}.file"),
                                format!("{}: negative radiance", full.display()),
                            ));
                        }
                        if let Some(p) = img
                            .pixels
                            .iter()
                            .find(|p| (**p * scale).max_element() > MAX_RADIOMETRIC)
                        {
                            return Err(ctx.err(
                                &format!("{path}.file"),
                                format!("{}: {}", full.display(), too_bright(*p * scale)),
                            ));
                        }
                        b.environment(Some(Arc::new(img)), scale, rot);
                    }
                    _ => return Err(ctx.err(&path, "an environment needs either radiance or file")),
                }
            }
        }
        warnings.extend(zero);
    }
    let mut scene = b.build().map_err(|m| ctx.err("", m))?;
    for w in &scene.warnings {
        warnings.push(format!("{}: {w}", file.display()));
    }
    if scene.lights.is_empty() {
        warnings.push(format!(
            "{}: the scene has no lights: the image will be black",
            file.display()
        ));
    }
    use crate::integrators::probe;
    if let Some(name) = probe::camera_inside(&scene) {
        warnings.push(format!(
            "{}: camera.position: the camera is inside {name} (every probe ray from it hits that shape's inner side)",
            file.display()
        ));
    }
    if !scene.light_sampler.is_empty() {
        // a probe render at a tiny resolution of the same view
        let (w, h) = (scene.camera.width, scene.camera.height);
        let pw = probe::PROBE_WIDTH.min(w);
        let ph = ((h as u64 * pw as u64 / w as u64) as u32).clamp(1, probe::PROBE_WIDTH);
        if let Ok(small) = scene.camera.with_resolution(pw, ph) {
            let full = std::mem::replace(&mut scene.camera, small);
            let reaches = probe::light_reaches_camera(&scene, scene.defaults.max_depth.min(16));
            scene.camera = full;
            if !reaches {
                warnings.push(format!(
                    "{}: no light reached the camera in a probe of {} bidirectional paths: every light may be hidden behind geometry or facing away (the image may be black)",
                    file.display(),
                    pw as u64 * ph as u64 * probe::PROBE_SPP as u64
                ));
            }
        }
    }
    Ok((scene, warnings))
}

/// The largest emitted radiance, intensity or irradiance (any unit) accepted: with the largest scene extent
/// ([`crate::geometry::MAX_COORDINATE`]) a light's power, e.g. π L A for an area light, stays far below the
/// single-precision limit (3.4e38), so light selection by power never sees an infinity.
const MAX_RADIOMETRIC: f32 = 1e15;

fn too_bright(v: Vec3) -> String {
    format!(
        "{} is too bright: components must not exceed 1e15 (a light's power would overflow single precision)",
        fmt_point(v)
    )
}

/// The end of a message about a point too far out.
const OUTSIDE_EXTENT: &str = "lies outside the supported extent: coordinates must lie within ±1e9 \
     (single-precision intersection arithmetic would overflow)";

/// A point for messages: plain numbers, or exponents for large ones (`[-1e30, 0, -1]`).
fn fmt_point(p: Vec3) -> String {
    let f = |x: f32| {
        if x.abs() >= 1e6 {
            format!("{x:e}")
        } else {
            format!("{x}")
        }
    };
    format!("[{}, {}, {}]", f(p.x), f(p.y), f(p.z))
}

fn within_extent(p: Vec3) -> bool {
    p.abs().max_element() <= crate::geometry::MAX_COORDINATE
}

fn unit_color(c: &Option<V3>, default: Vec3, ctx: &Ctx, path: &str) -> Result<Vec3, SceneError> {
    match c {
        None => Ok(default),
        Some(v) => {
            let v = v3(v);
            if v.min_element() < 0.0 || v.max_element() > 1.0 {
                Err(ctx.err(path, "components must lie in [0, 1]"))
            } else {
                Ok(v)
            }
        }
    }
}

fn texture(t: &ColorOrTexture, ctx: &Ctx, path: &str, base: &Path) -> Result<Texture, SceneError> {
    match t {
        ColorOrTexture::Color(c) => Ok(Texture::Constant(unit_color(
            &Some(*c),
            Vec3::ONE,
            ctx,
            path,
        )?)),
        ColorOrTexture::Texture(def) => {
            let full = base.join(&def.texture);
            let tpath = format!("{path}.texture");
            super::note_input(&full);
            let image = Image::load(&full, def.linear)
                .map_err(|m| ctx.err(&tpath, format!("{}: {m}", full.display())))?;
            let scale = unit_color(&def.scale, Vec3::ONE, ctx, &format!("{path}.scale"))?;
            let bad = image
                .pixels
                .iter()
                .any(|p| p.min_element() < 0.0 || (*p * scale).max_element() > 1.0 + 1e-4);
            if bad {
                let msg = format!(
                    "{}: texel values must lie in [0, 1] for a reflectance",
                    full.display()
                );
                return Err(ctx.err(&tpath, msg));
            }
            Ok(Texture::Image {
                image: Arc::new(image),
                scale,
            })
        }
    }
}

fn roughness(
    alpha: &Option<Num>,
    au: &Option<Num>,
    av: &Option<Num>,
    ctx: &Ctx,
    path: &str,
) -> Result<Roughness, SceneError> {
    let (x, y) = match (alpha, au, av) {
        (None, None, None) => return Ok(None),
        (Some(a), None, None) => (a.0, a.0),
        (None, Some(u), Some(v)) => (u.0, v.0),
        _ => return Err(ctx.err(path, "give either alpha, or both alpha_u and alpha_v")),
    };
    if !(0.0..=4.0).contains(&x) || !(0.0..=4.0).contains(&y) {
        return Err(ctx.err(path, "GGX alpha must lie in [0, 4]"));
    }
    // below this the microfacet lobe is numerically a delta: use the smooth model
    Ok(if x.max(y) < Ggx::MIN_ALPHA {
        None
    } else {
        Some((x, y))
    })
}

fn ior(i: Num, ctx: &Ctx, path: &str) -> Result<f32, SceneError> {
    if i.0 <= 0.0 || i.0 == 1.0 {
        return Err(ctx.err(
            path,
            "ior (interior index / exterior index) must be positive and not 1",
        ));
    }
    Ok(i.0)
}

fn material(
    name: &str,
    m: &MaterialDef,
    ctx: &Ctx,
    path: &str,
    base: &Path,
) -> Result<Material, SceneError> {
    let sub = |field: &str| format!("{path}.{field}");
    let (kind, two_sided) = match m {
        MaterialDef::Diffuse { albedo, two_sided } => (
            MaterialKind::Diffuse {
                albedo: texture(albedo, ctx, &sub("albedo"), base)?,
            },
            *two_sided,
        ),
        MaterialDef::Dielectric {
            ior: i,
            alpha,
            alpha_u,
            alpha_v,
            reflectance,
            transmittance,
        } => (
            MaterialKind::Dielectric {
                eta: ior(*i, ctx, &sub("ior"))?,
                roughness: roughness(alpha, alpha_u, alpha_v, ctx, path)?,
                reflectance: unit_color(reflectance, Vec3::ONE, ctx, &sub("reflectance"))?,
                transmittance: unit_color(transmittance, Vec3::ONE, ctx, &sub("transmittance"))?,
            },
            false,
        ),
        MaterialDef::ThinDielectric {
            ior: i,
            reflectance,
            transmittance,
        } => (
            MaterialKind::ThinDielectric {
                eta: ior(*i, ctx, &sub("ior"))?,
                reflectance: unit_color(reflectance, Vec3::ONE, ctx, &sub("reflectance"))?,
                transmittance: unit_color(transmittance, Vec3::ONE, ctx, &sub("transmittance"))?,
            },
            false,
        ),
        MaterialDef::Conductor {
            material,
            eta,
            k,
            reflectance,
            alpha,
            alpha_u,
            alpha_v,
            two_sided,
        } => {
            let fresnel = match (material.as_deref(), eta, k) {
                (Some("none"), None, None) | (None, None, None) => ConductorFresnel::None,
                (Some(p), None, None) => {
                    let (e, kk) = fresnel::conductor_preset(p).ok_or_else(|| {
                        let known = fresnel::CONDUCTOR_PRESETS.join(", ");
                        ctx.err(
                            &sub("material"),
                            format!("unknown conductor \"{p}\": expected one of {known} or none"),
                        )
                    })?;
                    ConductorFresnel::Complex { eta: e, k: kk }
                }
                (None, Some(e), Some(kk)) => {
                    let (e, kk) = (v3(e), v3(kk));
                    if e.min_element() <= 0.0 || kk.min_element() < 0.0 {
                        return Err(
                            ctx.err(path, "conductor eta must be positive and k non-negative")
                        );
                    }
                    ConductorFresnel::Complex { eta: e, k: kk }
                }
                _ => {
                    let msg =
                        "give either material, or both eta and k, or neither (a perfect mirror)";
                    return Err(ctx.err(path, msg));
                }
            };
            (
                MaterialKind::Conductor {
                    fresnel,
                    roughness: roughness(alpha, alpha_u, alpha_v, ctx, path)?,
                    reflectance: unit_color(reflectance, Vec3::ONE, ctx, &sub("reflectance"))?,
                },
                *two_sided,
            )
        }
        MaterialDef::Plastic {
            diffuse,
            ior: i,
            specular,
            two_sided,
        } => {
            let eta = ior(*i, ctx, &sub("ior"))?;
            (
                MaterialKind::Plastic {
                    diffuse: texture(diffuse, ctx, &sub("diffuse"), base)?,
                    specular: unit_color(specular, Vec3::ONE, ctx, &sub("specular"))?,
                    eta,
                    fdr_int: fresnel::diffuse_reflectance(1.0 / eta),
                },
                *two_sided,
            )
        }
    };
    Ok(Material {
        name: name.to_string(),
        kind,
        two_sided,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene_with_sphere_transform(t: &str) -> String {
        format!(
            r#"{{"camera": {{"position": [0,0,5], "look_at": [0,0,0], "fov": 40, "resolution": [4,4]}},
               "materials": {{"m": {{"type": "diffuse", "albedo": [0.5,0.5,0.5]}}}},
               "shapes": [{{"type": "sphere", "center": [0,0,0], "radius": 1, "material": "m", "transform": {t}}}]}}"#
        )
    }

    #[test]
    fn sphere_transforms_must_be_similarities() {
        let p = Path::new("s.json");
        let ok = scene_with_sphere_transform(
            r#"[{"rotate": {"axis": [1,1,0], "angle": 30}}, {"scale": 2}, {"translate": [1,2,3]}]"#,
        );
        let (scene, _) = load_str(&ok, p).unwrap();
        assert!((scene.spheres[0].radius - 2.0).abs() < 1e-5);
        assert!((scene.spheres[0].center - Vec3::new(1.0, 2.0, 3.0)).length() < 1e-5);
        // Z maps to (0.6, 0, 0.8): every axis keeps unit length and X ⟂ Y, but X and Z are not perpendicular
        let shear = scene_with_sphere_transform(
            r#"[{"matrix": [1,0,0.6,0, 0,1,0,0, 0,0,0.8,0, 0,0,0,1]}]"#,
        );
        let e = load_str(&shear, p)
            .err()
            .expect("a sheared sphere is refused");
        assert_eq!(e.path, "shapes[0].transform");
        assert!(e.message.contains("similarity"), "{}", e.message);
        let stretch = scene_with_sphere_transform(r#"[{"scale": [1, 2, 1]}]"#);
        assert!(load_str(&stretch, p).is_err());
    }
}
