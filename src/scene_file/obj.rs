//! Wavefront OBJ meshes through tobj: positions, normals and UVs with one index per vertex, polygons
//! triangulated, all groups merged into one mesh. Materials in MTL files are not used (veach materials are
//! assigned in the scene file).
use crate::geometry::Mesh;
use glam::{Vec2, Vec3};
use std::path::Path;

pub fn load_obj(path: &Path) -> Result<Mesh, String> {
    if !path.is_file() {
        return Err(if path.exists() {
            "not a file".into()
        } else {
            "no such file".into()
        });
    }
    let opts = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _materials) =
        tobj::load_obj(path, &opts).map_err(|e| format!("cannot load OBJ: {e}"))?;
    let mut mesh = Mesh::default();
    let mut all_normals = true;
    let mut all_uvs = true;
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    for m in &models {
        let mm = &m.mesh;
        let base = mesh.positions.len() as u32;
        let nv = mm.positions.len() / 3;
        for v in mm.positions.chunks_exact(3) {
            mesh.positions.push(Vec3::new(v[0], v[1], v[2]));
        }
        if mm.normals.len() == mm.positions.len() && nv > 0 {
            normals.extend(
                mm.normals
                    .chunks_exact(3)
                    .map(|n| Vec3::new(n[0], n[1], n[2])),
            );
        } else {
            all_normals = false;
        }
        if mm.texcoords.len() / 2 == nv && nv > 0 {
            uvs.extend(mm.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], t[1])));
        } else {
            all_uvs = false;
        }
        for t in mm.indices.chunks_exact(3) {
            let idx = [t[0] + base, t[1] + base, t[2] + base];
            if idx.iter().any(|&i| i as usize >= mesh.positions.len()) {
                return Err(format!("face index out of range in object '{}'", m.name));
            }
            mesh.indices.push(idx);
        }
    }
    if all_normals && !normals.is_empty() {
        mesh.normals = Some(normals);
    }
    if all_uvs && !uvs.is_empty() {
        mesh.uvs = Some(uvs);
    }
    if mesh.indices.is_empty() {
        return Err("the OBJ file contains no faces".into());
    }
    Ok(mesh)
}
