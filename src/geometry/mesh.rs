use crate::math::Transform;
use glam::{Vec2, Vec3};

/// A triangle mesh in world space. `normals` and `uvs`, when present, are per vertex and indexed like
/// `positions` (OBJ files are loaded with a single index per vertex).
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Option<Vec<Vec3>>,
    pub uvs: Option<Vec<Vec2>>,
    pub indices: Vec<[u32; 3]>,
}

/// What one triangle needs for intersection, laid out contiguously for the BVH's inner loop.
#[derive(Clone, Copy, Debug)]
pub struct TriangleData {
    pub v0: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
}

/// Möller–Trumbore ray/triangle intersection. Returns (t, b1, b2) with t in (0, t_max): the hit point is
/// (1 − b1 − b2) v0 + b1 v1 + b2 v2.
///
/// A determinant of 0, ±∞ or NaN needs no test of its own: for 0 (and subnormals whose inverse overflows)
/// b1 = (s·p)/det is ±∞ or NaN, which fails the range test; for NaN every later value is NaN; for ±∞ the
/// inverse is ±0, so t is ±0 or NaN and fails t > 0.
#[inline(always)]
pub fn intersect_triangle(
    tri: &TriangleData,
    o: Vec3,
    d: Vec3,
    t_max: f32,
) -> Option<(f32, f32, f32)> {
    let p = d.cross(tri.e2);
    let det = tri.e1.dot(p);
    let inv = 1.0 / det;
    let s = o - tri.v0;
    let b1 = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&b1) {
        return None;
    }
    let q = s.cross(tri.e1);
    let b2 = d.dot(q) * inv;
    if b2 < 0.0 || b1 + b2 > 1.0 {
        return None;
    }
    let t = tri.e2.dot(q) * inv;
    if t > 0.0 && t < t_max {
        Some((t, b1, b2))
    } else {
        None
    }
}

impl Mesh {
    /// Applies a transform to positions and normals; reverses winding if it flips handedness so the
    /// geometric normal (from the winding) keeps pointing the same way relative to the surface.
    pub fn transform(&mut self, xf: &Transform) {
        for p in &mut self.positions {
            *p = xf.point(*p);
        }
        if let Some(ns) = &mut self.normals {
            for n in ns {
                *n = xf.normal(*n);
            }
        }
        if xf.flips_handedness() {
            for t in &mut self.indices {
                t.swap(1, 2);
            }
        }
    }

    /// Removes triangles with zero area, non-finite vertices or out-of-range indices; returns how many it removed.
    pub fn drop_degenerate(&mut self) -> usize {
        let before = self.indices.len();
        let n = self.positions.len() as u32;
        let pos = &self.positions;
        self.indices.retain(|t| {
            if t.iter().any(|&i| i >= n) {
                return false;
            }
            let (a, b, c) = (pos[t[0] as usize], pos[t[1] as usize], pos[t[2] as usize]);
            let cr = (b - a).cross(c - a);
            crate::math::is_finite3(a)
                && crate::math::is_finite3(b)
                && crate::math::is_finite3(c)
                && cr.length_squared() > 0.0
                && cr.length_squared().is_finite()
        });
        if let Some(ns) = &mut self.normals {
            for n in ns.iter_mut() {
                if !crate::math::is_finite3(*n) || n.length_squared() == 0.0 {
                    *n = Vec3::ZERO; // replaced by the geometric normal at shading time
                } else {
                    *n = n.normalize();
                }
            }
        }
        before - self.indices.len()
    }

    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let t = self.indices[i];
        [
            self.positions[t[0] as usize],
            self.positions[t[1] as usize],
            self.positions[t[2] as usize],
        ]
    }

    /// An axis-aligned quad `corner + s·edge_u + t·edge_v`, s, t ∈ [0, 1], normal along edge_u × edge_v.
    pub fn quad(corner: Vec3, edge_u: Vec3, edge_v: Vec3) -> Mesh {
        Mesh {
            positions: vec![
                corner,
                corner + edge_u,
                corner + edge_u + edge_v,
                corner + edge_v,
            ],
            normals: None,
            uvs: Some(vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(1.0, 1.0),
                Vec2::new(0.0, 1.0),
            ]),
            indices: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    /// The unit cube [-1, 1]³ with outward-facing normals (12 triangles, flat shaded).
    pub fn cube() -> Mesh {
        let mut m = Mesh::default();
        let faces: [(Vec3, Vec3, Vec3); 6] = [
            (
                Vec3::new(1.0, -1.0, 1.0),
                Vec3::new(0.0, 0.0, -2.0),
                Vec3::new(0.0, 2.0, 0.0),
            ), // +x
            (
                Vec3::new(-1.0, -1.0, -1.0),
                Vec3::new(0.0, 0.0, 2.0),
                Vec3::new(0.0, 2.0, 0.0),
            ), // -x
            (
                Vec3::new(-1.0, 1.0, 1.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 0.0, -2.0),
            ), // +y
            (
                Vec3::new(-1.0, -1.0, -1.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 0.0, 2.0),
            ), // -y
            (
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
            ), // +z
            (
                Vec3::new(1.0, -1.0, -1.0),
                Vec3::new(-2.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
            ), // -z
        ];
        for (c, u, v) in faces {
            m.append(&Mesh::quad(c, u, v));
        }
        m
    }

    /// A UV sphere of `n_theta` × `n_phi` quads with smooth per-vertex normals (for tests and scenes).
    pub fn uv_sphere(center: Vec3, radius: f32, n_theta: u32, n_phi: u32) -> Mesh {
        let mut m = Mesh {
            normals: Some(Vec::new()),
            uvs: Some(Vec::new()),
            ..Default::default()
        };
        for i in 0..=n_theta {
            let theta = std::f32::consts::PI * i as f32 / n_theta as f32;
            for j in 0..=n_phi {
                let phi = 2.0 * std::f32::consts::PI * j as f32 / n_phi as f32;
                let n = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                );
                m.positions.push(center + radius * n);
                m.normals.as_mut().unwrap().push(n);
                m.uvs.as_mut().unwrap().push(Vec2::new(
                    j as f32 / n_phi as f32,
                    i as f32 / n_theta as f32,
                ));
            }
        }
        let row = n_phi + 1;
        for i in 0..n_theta {
            for j in 0..n_phi {
                let a = i * row + j;
                let b = a + row;
                // outward winding: (a, a+1, b) has normal along +radial
                if i != 0 {
                    m.indices.push([a, a + 1, b]);
                }
                if i != n_theta - 1 {
                    m.indices.push([a + 1, b + 1, b]);
                }
            }
        }
        m
    }

    /// Appends another mesh (attributes dropped if either lacks them).
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        let was_empty = self.positions.is_empty();
        self.positions.extend_from_slice(&other.positions);
        self.indices.extend(
            other
                .indices
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
        match (&mut self.normals, &other.normals) {
            (Some(a), Some(b)) => a.extend_from_slice(b),
            (None, Some(b)) if was_empty => self.normals = Some(b.clone()),
            _ => self.normals = None,
        }
        match (&mut self.uvs, &other.uvs) {
            (Some(a), Some(b)) => a.extend_from_slice(b),
            (None, Some(b)) if was_empty => self.uvs = Some(b.clone()),
            _ => self.uvs = None,
        }
    }

    pub fn area(&self) -> f32 {
        (0..self.indices.len())
            .map(|i| {
                let [a, b, c] = self.triangle(i);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_normals_point_outward() {
        let m = Mesh::cube();
        assert_eq!(m.indices.len(), 12);
        for i in 0..12 {
            let [a, b, c] = m.triangle(i);
            let n = (b - a).cross(c - a);
            let centroid = (a + b + c) / 3.0;
            assert!(n.dot(centroid) > 0.0, "face {i} points inward");
        }
        assert!((m.area() - 24.0).abs() < 1e-4);
    }

    #[test]
    fn uv_sphere_winding_is_outward() {
        let m = Mesh::uv_sphere(Vec3::ZERO, 1.0, 8, 16);
        for i in 0..m.indices.len() {
            let [a, b, c] = m.triangle(i);
            assert!((b - a).cross(c - a).dot(a + b + c) > 0.0);
        }
    }

    #[test]
    fn triangle_hit_and_miss() {
        let tri = TriangleData {
            v0: Vec3::ZERO,
            e1: Vec3::X,
            e2: Vec3::Y,
        };
        let (t, b1, b2) =
            intersect_triangle(&tri, Vec3::new(0.25, 0.25, 1.0), -Vec3::Z, 10.0).unwrap();
        assert!((t - 1.0).abs() < 1e-6 && (b1 - 0.25).abs() < 1e-6 && (b2 - 0.25).abs() < 1e-6);
        assert!(intersect_triangle(&tri, Vec3::new(0.75, 0.75, 1.0), -Vec3::Z, 10.0).is_none());
        assert!(intersect_triangle(&tri, Vec3::new(0.25, 0.25, 1.0), -Vec3::Z, 0.5).is_none());
    }

    #[test]
    fn zero_infinite_and_nan_determinants_miss() {
        let tri = TriangleData {
            v0: Vec3::ZERO,
            e1: Vec3::X,
            e2: Vec3::Y,
        };
        // a ray in the triangle's plane (det = 0), through the triangle and from its vertex
        for o in [
            Vec3::new(-1.0, 0.25, 0.0),
            Vec3::ZERO,
            Vec3::new(0.2, 0.2, 0.0),
        ] {
            assert!(intersect_triangle(&tri, o, Vec3::X, f32::INFINITY).is_none());
        }
        // an infinite edge makes det infinite; NaN coordinates make it NaN
        let inf = TriangleData {
            e1: Vec3::new(f32::INFINITY, 0.0, 0.0),
            ..tri
        };
        let nan = TriangleData {
            v0: Vec3::new(f32::NAN, 0.0, 0.0),
            e2: Vec3::new(0.0, f32::NAN, 0.0),
            ..tri
        };
        for t in [inf, nan] {
            for o in [Vec3::new(0.25, 0.25, 1.0), Vec3::new(0.0, 0.0, 1.0)] {
                assert!(intersect_triangle(&t, o, -Vec3::Z, f32::INFINITY).is_none());
            }
        }
    }
}
