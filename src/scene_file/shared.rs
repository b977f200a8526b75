//! Pieces both scene formats (JSON, Mitsuba XML) build scenes with.
use crate::geometry::Sphere;
use crate::math::Transform;
use glam::Vec3;

/// The sphere `xf(center + radius · S²)`, if `xf` is a similarity (rotation, uniform scale, translation,
/// possibly mirrored): its centre is transformed and its radius multiplied by the scale.
pub fn transformed_sphere(
    xf: &Transform,
    center: Vec3,
    radius: f32,
    flip: bool,
) -> Result<Sphere, &'static str> {
    let c = xf.point(center);
    let (ex, ey, ez) = (xf.vector(Vec3::X), xf.vector(Vec3::Y), xf.vector(Vec3::Z));
    let (sx, sy, sz) = (ex.length(), ey.length(), ez.length());
    // all three image axes mutually perpendicular (no shear)
    let ortho = ex.dot(ey).abs() < 1e-4 * sx * sy
        && ex.dot(ez).abs() < 1e-4 * sx * sz
        && ey.dot(ez).abs() < 1e-4 * sy * sz;
    if (sx - sy).abs() > 1e-4 * sx || (sx - sz).abs() > 1e-4 * sx || !ortho {
        return Err(
            "a sphere's transform must be a similarity (rotation, uniform scale, translation)",
        );
    }
    Ok(Sphere {
        center: c,
        radius: radius * sx,
        flip,
    })
}

/// Which reader a mesh file goes to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    Obj,
    Ply,
}

/// Loads an OBJ or PLY mesh for a scene loader: the mesh and the reader's warnings, each prefixed by the
/// file, or an error message that starts with the file and the place in it (`mesh.obj:12: …`).
pub fn load_mesh_file(
    full: &std::path::Path,
    format: MeshFormat,
) -> Result<(crate::geometry::Mesh, Vec<String>), String> {
    super::note_input(full);
    let loaded = match format {
        MeshFormat::Ply => super::ply::load_ply(full).map(|mesh| super::obj::ObjMesh {
            mesh,
            warnings: Vec::new(),
        }),
        MeshFormat::Obj => super::obj::load_obj(full).map_err(|e| {
            let place = e.line.map_or(String::new(), |l| format!(":{l}"));
            format!("{place}: {}", e.message)
        }),
    }
    .map_err(|msg| {
        // an OBJ error starts with its line (":12: …"), a PLY error names its place itself
        let sep = if msg.starts_with(':') { "" } else { ": " };
        format!("{}{sep}{msg}", full.display())
    })?;
    let warnings = loaded
        .warnings
        .into_iter()
        .map(|w| format!("{}: {w}", full.display()))
        .collect();
    Ok((loaded.mesh, warnings))
}
