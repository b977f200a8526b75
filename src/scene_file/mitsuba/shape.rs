//! `<shape>` → veach meshes and spheres, with a nested `area` emitter (Mitsuba 3 plugin reference,
//! "Shapes"):
//! - `obj`, `ply`: triangle meshes from files, `face_normals` drops the vertex normals, `flip_tex_coords`
//!   (default true for OBJ: v ↦ 1 − v, which Mitsuba's bottom-up OBJ convention needs);
//! - `rectangle`: [-1, 1]² in the plane z = 0, normal +z; `cube`: [-1, 1]³, normals outward;
//! - `disk`: the unit disk in z = 0, normal +z (tessellated: veach has no analytic disk);
//! - `sphere`: `center` (0), `radius` (1), then `to_world` (a similarity);
//! - `flip_normals` turns every normal (and the emitting side) around.
//!
//! Texture coordinates: Mitsuba's v = 0 is the top row of a bitmap, veach's the bottom row, so veach
//! receives (u, 1 − v) of Mitsuba's parameterization.
use super::{bsdf, Loader, Obj, SILENT};
use crate::geometry::Mesh;
use crate::light::AreaEmission;
use crate::scene_file::shared::{load_mesh_file, transformed_sphere, MeshFormat};
use crate::scene_file::SceneError;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Triangles of the tessellated `disk`.
pub const DISK_SEGMENTS: usize = 256;

/// The unit disk as a fan of `n` triangles whose area is exactly π (the polygon's vertices sit at radius
/// r with n/2 · r² sin(2π/n) = π), normal +z, with Mitsuba's (u, v) = (r, φ / 2π) mapped to (u, 1 − v).
pub fn disk_mesh(n: usize) -> Mesh {
    let r = (2.0 * PI / (n as f32 * (2.0 * PI / n as f32).sin())).sqrt();
    let mut m = Mesh {
        positions: vec![Vec3::ZERO],
        normals: None,
        uvs: Some(vec![Vec2::new(0.0, 1.0)]),
        indices: Vec::new(),
    };
    for i in 0..=n {
        let phi = 2.0 * PI * i as f32 / n as f32;
        m.positions
            .push(Vec3::new(r * phi.cos(), r * phi.sin(), 0.0));
        m.uvs
            .as_mut()
            .unwrap()
            .push(Vec2::new(1.0, 1.0 - i as f32 / n as f32));
    }
    for i in 0..n as u32 {
        m.indices.push([0, i + 1, i + 2]);
    }
    m
}

/// Mitsuba's `rectangle`: [-1, 1]² at z = 0, normal +z, (u, v) = ((x + 1) / 2, (y + 1) / 2).
pub fn rectangle_mesh() -> Mesh {
    let mut m = Mesh::quad(
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    );
    m.uvs = Some(vec![
        Vec2::new(0.0, 1.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(0.0, 0.0),
    ]);
    m
}

fn flip(m: &mut Mesh) {
    for t in &mut m.indices {
        t.swap(1, 2);
    }
    if let Some(ns) = &mut m.normals {
        for n in ns {
            *n = -*n;
        }
    }
}

pub fn shape(l: &mut Loader, s: Obj) -> Result<(), SceneError> {
    let mat = bsdf::of_shape(l, s)?;
    let emission = area_emitter(l, s)?;
    let (_, xf) = super::to_world(s)?;
    let flip_normals = s.boolean("flip_normals", false)?;
    let name = match &s.o().id {
        Some(id) => id.clone(),
        None => format!("{} at line {}", s.describe(), s.loc().line),
    };
    let uv_differs = |l: &mut Loader, what: &str| {
        if mat.textured {
            s.warn(
                &mut l.warn,
                format!("a texture follows veach's texture coordinates of {what}, not Mitsuba's"),
            );
        }
    };
    let mut mesh = match s.plugin() {
        p @ ("obj" | "ply") => {
            let prop = s
                .prop("filename")
                .ok_or_else(|| s.err("needs a filename"))?;
            let super::Value::String(rel) = &prop.value else {
                return Err(s.err_at(prop.loc, "filename must be a <string>"));
            };
            let full = s.base_dir(prop.loc).join(rel);
            let format = if p == "obj" {
                MeshFormat::Obj
            } else {
                MeshFormat::Ply
            };
            let (mut m, mesh_warnings) =
                load_mesh_file(&full, format).map_err(|e| s.err_at(prop.loc, e))?;
            for w in mesh_warnings {
                s.warn(&mut l.warn, w);
            }
            if s.boolean("face_normals", false)? {
                m.normals = None;
            }
            // veach reads OBJ texture coordinates bottom-up already; Mitsuba flips them (default) so that
            // its top-down lookup agrees. Without the flip, Mitsuba's v is the file's v, veach's 1 − v.
            let flip_tex = s.boolean("flip_tex_coords", p == "obj")?;
            if !flip_tex {
                if let Some(uvs) = &mut m.uvs {
                    for t in uvs {
                        t.y = 1.0 - t.y;
                    }
                }
            }
            Some(m)
        }
        "rectangle" => Some(rectangle_mesh()),
        "cube" => {
            uv_differs(l, "a cube's faces");
            Some(Mesh::cube())
        }
        "disk" => {
            s.warn(
                &mut l.warn,
                format!(
                    "tessellated into {DISK_SEGMENTS} triangles of the same total area (veach has no analytic disk)"
                ),
            );
            Some(disk_mesh(DISK_SEGMENTS))
        }
        "sphere" => {
            uv_differs(l, "a sphere (azimuth about +y)");
            let c = s.vector("center")?.unwrap_or_default().as_vec3();
            let r = s.float_or("radius", 1.0)?;
            if r <= 0.0 {
                return Err(s.err("radius must be positive"));
            }
            let sphere = transformed_sphere(&xf, c, r as f32, flip_normals).map_err(|m| s.err(m))?;
            l.b.sphere(&name, sphere, mat.material, emission);
            None
        }
        p @ ("serialized" | "instance" | "shapegroup" | "cylinder" | "bsplinecurve"
        | "linearcurve" | "sdfgrid" | "ellipsoids" | "ellipsoidsmesh") => {
            return Err(s.err(format!(
                "shape \"{p}\" is not supported (supported: obj, ply, rectangle, cube, disk, sphere){}",
                if p == "serialized" {
                    "; convert the mesh to PLY or OBJ"
                } else {
                    ""
                }
            )))
        }
        p => return Err(s.err(format!("unknown shape \"{p}\""))),
    };
    if let Some(m) = &mut mesh {
        if flip_normals {
            flip(m);
        }
        m.transform(&xf);
    }
    s.finish(
        &[
            ("bsdf", SILENT),
            ("emitter", SILENT),
            ("mesh_attributes", SILENT),
            ("maintain_order", SILENT),
            ("flip_tex_coords", SILENT),
            ("interior", "participating media are not supported"),
            ("exterior", "participating media are not supported"),
            ("medium", "participating media are not supported"),
        ],
        &mut l.warn,
    )?;
    if let Some(m) = mesh {
        if m.indices.is_empty() {
            return Err(s.err("the mesh has no triangles"));
        }
        let dropped = l.b.mesh(&name, m, mat.material, emission);
        if dropped > 0 {
            s.warn(
                &mut l.warn,
                format!("dropped {dropped} degenerate triangle(s)"),
            );
        }
    }
    Ok(())
}

/// The shape's `<emitter type="area">`, emitting `radiance` (default 1) on the side of its normal.
fn area_emitter(l: &mut Loader, s: Obj) -> Result<Option<AreaEmission>, SceneError> {
    let ems = s.children_tagged("emitter");
    let (c, e) = match ems.as_slice() {
        [] => return Ok(None),
        [one] => *one,
        [_, (c, _), ..] => return Err(s.err_at(c.loc, "a shape has at most one emitter")),
    };
    let _ = c;
    if e.plugin() != "area" {
        return Err(e.err(format!(
            "a shape can only hold an area emitter, not \"{}\"",
            e.plugin()
        )));
    }
    let radiance = e.color("radiance", Vec3::ONE)?;
    if radiance.min_element() < 0.0 {
        return Err(e.err("radiance must not be negative"));
    }
    e.finish(
        &[(
            "sampling_weight",
            "veach chooses lights in proportion to their power",
        )],
        &mut l.warn,
    )?;
    Ok(Some(AreaEmission {
        radiance,
        two_sided: false,
    }))
}
