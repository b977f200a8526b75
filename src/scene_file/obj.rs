//! Wavefront OBJ meshes (the statements of the OBJ specification, Wavefront "Advanced Visualizer" manual,
//! appendix B1, that describe polygonal geometry): `v` positions, `vt` texture coordinates, `vn` normals and
//! `f` polygons, with 1-based indices (negative ones count back from the last element defined so far).
//! Polygons are fan-triangulated and every object and group of the file is merged into one mesh with one
//! index per vertex (a vertex for every distinct position/uv/normal triple). Grouping, smoothing and material
//! statements (`o`, `g`, `s`, `mtllib`, `usemtl`) and points and lines (`p`, `l`) are ignored: veach
//! materials are assigned in the scene file, so an MTL file is never read. Other statements (free-form
//! curves and surfaces) are ignored with a warning.
//!
//! Errors give the line: a number that does not parse or is not finite, a coordinate outside the supported
//! extent ([`crate::geometry::MAX_COORDINATE`]), an index that is zero or out of range, a face of fewer than
//! three vertices, text that is not UTF-8.
use crate::geometry::{Mesh, MAX_COORDINATE};
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::path::Path;

/// A problem in an OBJ file, at a line when it has one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObjError {
    pub line: Option<usize>,
    pub message: String,
}

impl ObjError {
    fn at(line: usize, message: impl Into<String>) -> Self {
        ObjError {
            line: Some(line),
            message: message.into(),
        }
    }

    fn whole(message: impl Into<String>) -> Self {
        ObjError {
            line: None,
            message: message.into(),
        }
    }
}

/// The mesh of an OBJ file, and warnings about what was ignored.
pub struct ObjMesh {
    pub mesh: Mesh,
    pub warnings: Vec<String>,
}

/// Reads and parses an OBJ file.
pub fn load_obj(path: &Path) -> Result<ObjMesh, ObjError> {
    if !path.is_file() {
        return Err(ObjError::whole(if path.exists() {
            "not a file"
        } else {
            "no such file"
        }));
    }
    let bytes = std::fs::read(path).map_err(|e| ObjError::whole(format!("cannot read: {e}")))?;
    parse_obj(&bytes)
}

/// A face corner: indices (0-based) of position, uv and normal.
type Corner = (u32, Option<u32>, Option<u32>);

/// Parses the text of an OBJ file.
pub fn parse_obj(bytes: &[u8]) -> Result<ObjMesh, ObjError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        ObjError::at(line, "not an OBJ text file (bytes that are not UTF-8 text)")
    })?;
    let mut positions: Vec<Vec3> = Vec::new();
    let mut uvs: Vec<Vec2> = Vec::new();
    let mut normals: Vec<Vec3> = Vec::new();
    // every face's corners, with the face's line, for index checks once all vertices are known
    let mut corners: Vec<Corner> = Vec::new();
    let mut faces: Vec<(usize, u32, u32)> = Vec::new(); // (line, first corner, corner count)
    let mut ignored: Option<(usize, String)> = None;
    let mut ignored_count = 0usize;
    let mut lines = text.lines().enumerate().peekable();
    while let Some((i, raw)) = lines.next() {
        let line_no = i + 1;
        // a backslash at the end of a line continues the statement on the next one
        let mut stmt = raw.to_string();
        while stmt.ends_with('\\') {
            stmt.pop();
            match lines.next() {
                Some((_, next)) => {
                    stmt.push(' ');
                    stmt.push_str(next);
                }
                None => break,
            }
        }
        let stmt = stmt.split('#').next().unwrap_or("");
        let mut words = stmt.split_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        match keyword {
            "v" => positions.push(point(&mut words, line_no, "vertex position", 3)?.into()),
            "vn" => normals.push(point(&mut words, line_no, "vertex normal", 3)?.into()),
            "vt" => {
                let t = point(&mut words, line_no, "texture coordinate", 1)?;
                uvs.push(Vec2::new(t[0], t[1]));
            }
            "f" => {
                let first = corners.len() as u32;
                for w in words {
                    corners.push(corner(w, line_no, &positions, &uvs, &normals)?);
                }
                let n = corners.len() as u32 - first;
                if n < 3 {
                    return Err(ObjError::at(
                        line_no,
                        format!("a face needs at least 3 vertices, this one has {n}"),
                    ));
                }
                faces.push((line_no, first, n));
            }
            "o" | "g" | "s" | "mg" | "mtllib" | "usemtl" | "usemap" | "maplib" | "p" | "l" => {}
            other => {
                ignored_count += 1;
                if ignored.is_none() {
                    ignored = Some((line_no, other.chars().take(40).collect()));
                }
            }
        }
    }
    // indices may refer forward: check them against the final counts
    for &(line, first, n) in &faces {
        for &(v, t, nn) in &corners[first as usize..(first + n) as usize] {
            check_index(v, positions.len(), line, "vertex")?;
            if let Some(t) = t {
                check_index(t, uvs.len(), line, "texture coordinate")?;
            }
            if let Some(nn) = nn {
                check_index(nn, normals.len(), line, "normal")?;
            }
        }
    }
    if faces.is_empty() {
        return Err(ObjError::whole(if positions.is_empty() {
            "the OBJ file contains no vertices and no faces".to_string()
        } else {
            format!(
                "the OBJ file contains no faces ({} vertices)",
                positions.len()
            )
        }));
    }
    // one vertex per distinct (position, uv, normal) corner, in order of first use
    let mut mesh = Mesh::default();
    let all_uvs = corners.iter().all(|c| c.1.is_some());
    let all_normals = corners.iter().all(|c| c.2.is_some());
    let mut vertex_of: HashMap<Corner, u32> = HashMap::new();
    let mut out_uvs = Vec::new();
    let mut out_normals = Vec::new();
    let mut index = |c: Corner, mesh: &mut Mesh| -> u32 {
        let key = (c.0, c.1.filter(|_| all_uvs), c.2.filter(|_| all_normals));
        *vertex_of.entry(key).or_insert_with(|| {
            mesh.positions.push(positions[c.0 as usize]);
            if let Some(t) = key.1 {
                out_uvs.push(uvs[t as usize]);
            }
            if let Some(n) = key.2 {
                out_normals.push(normals[n as usize]);
            }
            (mesh.positions.len() - 1) as u32
        })
    };
    for &(_, first, n) in &faces {
        let c = &corners[first as usize..(first + n) as usize];
        let a = index(c[0], &mut mesh);
        for k in 1..c.len() - 1 {
            let b = index(c[k], &mut mesh);
            let d = index(c[k + 1], &mut mesh);
            mesh.indices.push([a, b, d]);
        }
    }
    if all_uvs {
        mesh.uvs = Some(out_uvs);
    }
    if all_normals {
        mesh.normals = Some(out_normals);
    }
    let mut warnings = Vec::new();
    if let Some((line, word)) = ignored {
        warnings.push(format!(
            "ignored {ignored_count} unsupported statement(s), the first at line {line}: `{word}`"
        ));
    }
    Ok(ObjMesh { mesh, warnings })
}

/// Up to three numbers of a `v`, `vn` or `vt` statement (at least `min`; missing ones are 0); finite, and
/// for positions within the supported extent.
fn point<'a>(
    words: &mut impl Iterator<Item = &'a str>,
    line: usize,
    what: &str,
    min: usize,
) -> Result<[f32; 3], ObjError> {
    let mut v = [0.0f32; 3];
    let mut n = 0;
    for w in words.take(3) {
        let x: f32 = w
            .parse()
            .map_err(|_| ObjError::at(line, format!("{what}: `{w}` is not a number")))?;
        if !x.is_finite() {
            return Err(ObjError::at(
                line,
                format!("{what}: `{w}` is not a finite number"),
            ));
        }
        if what == "vertex position" && x.abs() > MAX_COORDINATE {
            return Err(ObjError::at(
                line,
                format!(
                    "{what}: coordinate {x:e} lies outside the supported extent ±{MAX_COORDINATE:e}"
                ),
            ));
        }
        v[n] = x;
        n += 1;
    }
    if n < min {
        return Err(ObjError::at(
            line,
            format!("{what}: expected {min} numbers, found {n}"),
        ));
    }
    Ok(v)
}

/// One `v`, `v/vt`, `v//vn` or `v/vt/vn` corner of a face, as 0-based indices; negative indices count back
/// from the elements defined so far.
fn corner(
    word: &str,
    line: usize,
    positions: &[Vec3],
    uvs: &[Vec2],
    normals: &[Vec3],
) -> Result<Corner, ObjError> {
    let mut parts = word.split('/');
    let resolve = |s: &str, count: usize, what: &str| -> Result<u32, ObjError> {
        let i: i64 = s.parse().map_err(|_| {
            ObjError::at(line, format!("face corner `{word}`: `{s}` is not an index"))
        })?;
        match i {
            0 => Err(ObjError::at(
                line,
                format!("face corner `{word}`: {what} index 0 is invalid (OBJ indices start at 1)"),
            )),
            i if i < 0 => {
                let j = count as i64 + i;
                if j < 0 {
                    Err(ObjError::at(
                        line,
                        format!(
                            "face corner `{word}`: relative {what} index {i} reaches before the first (only {count} defined so far)"
                        ),
                    ))
                } else {
                    Ok(j as u32)
                }
            }
            i if i > u32::MAX as i64 => Err(ObjError::at(
                line,
                format!("face corner `{word}`: {what} index {i} is out of range"),
            )),
            i => Ok((i - 1) as u32),
        }
    };
    let v = resolve(parts.next().unwrap_or(""), positions.len(), "vertex")?;
    let t = match parts.next() {
        None | Some("") => None,
        Some(s) => Some(resolve(s, uvs.len(), "texture coordinate")?),
    };
    let n = match parts.next() {
        None | Some("") => None,
        Some(s) => Some(resolve(s, normals.len(), "normal")?),
    };
    if parts.next().is_some() {
        return Err(ObjError::at(
            line,
            format!("face corner `{word}`: expected v, v/vt, v//vn or v/vt/vn"),
        ));
    }
    Ok((v, t, n))
}

fn check_index(i: u32, count: usize, line: usize, what: &str) -> Result<(), ObjError> {
    if i as usize >= count {
        Err(ObjError::at(
            line,
            format!(
                "{what} index {} is out of range: the file defines {count}",
                i as u64 + 1
            ),
        ))
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quads_are_fans_and_negative_indices_count_back() {
        let m = parse_obj(b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n").unwrap();
        assert_eq!(m.mesh.indices, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.mesh.positions[2], Vec3::new(1.0, 1.0, 0.0));
        assert!(m.mesh.normals.is_none() && m.mesh.uvs.is_none());
    }

    #[test]
    fn corners_with_uvs_and_normals_become_distinct_vertices() {
        let text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvn 0 0 1\nvn 0 0 -1\n\
                     f 1/1/1 2/2/1 3/1/1\nf 1/1/2 3/1/2 2/2/2\n";
        let m = parse_obj(text).unwrap();
        assert_eq!(m.mesh.positions.len(), 6);
        assert_eq!(
            m.mesh.normals.as_ref().unwrap()[3],
            Vec3::new(0.0, 0.0, -1.0)
        );
        assert_eq!(m.mesh.uvs.as_ref().unwrap()[1], Vec2::new(1.0, 0.0));
    }

    #[test]
    fn errors_give_the_line() {
        let e = |t: &[u8]| parse_obj(t).err().unwrap();
        assert_eq!(e(b"v 0 0 0\nv 1 0 0\n\nf 1 2 0\n").line, Some(4));
        assert_eq!(e(b"v 0 0 0\nv 1 0 0\nf 1 2 3\n").line, Some(3));
        assert_eq!(e(b"v 0 nan 0\n").line, Some(1));
        assert_eq!(e(b"v 0 0 0\nv 1e30 0 0\n").line, Some(2));
        assert_eq!(e(b"v 0 0\n").line, Some(1));
        assert_eq!(e(b"v 0 0 0\nf 1 1\n").line, Some(2));
        assert_eq!(e(b"v 0 0 0\n\xff\n").line, Some(2));
        assert_eq!(e(b"").line, None);
    }
}
