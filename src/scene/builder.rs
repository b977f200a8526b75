use super::{RenderDefaults, Scene, Shape, ShapeGeometry};
use crate::camera::Camera;
use crate::geometry::{Accel, Mesh, Sphere};
use crate::light::{
    AreaEmission, DirectionalLight, EnvironmentLight, Light, LightSampler, PointLight,
    RectangleLight, SceneSphere, SphereLight, SpotLight, TriangleLight,
};
use crate::material::Material;
use crate::math::Rgb;
use crate::texture::Image;
use glam::Vec3;
use std::sync::Arc;

/// Assembles a [`Scene`] from parts: used by the scene-file loaders and by tests' tiny scene builders.
pub struct SceneBuilder {
    meshes: Vec<Mesh>,
    mesh_shape: Vec<u32>,
    spheres: Vec<Sphere>,
    sphere_shape: Vec<u32>,
    shapes: Vec<Shape>,
    materials: Vec<Material>,
    point_lights: Vec<PointLight>,
    spot_lights: Vec<SpotLight>,
    /// (direction toward the light, irradiance)
    directional: Vec<(Vec3, Rgb)>,
    environment: Option<EnvironmentDef>,
    camera: Option<Camera>,
    defaults: RenderDefaults,
    source: String,
    /// Problems worth telling the user about (the scene still builds).
    pub warnings: Vec<String>,
}

impl Default for SceneBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl SceneBuilder {
    pub fn new() -> Self {
        SceneBuilder {
            meshes: Vec::new(),
            mesh_shape: Vec::new(),
            spheres: Vec::new(),
            sphere_shape: Vec::new(),
            shapes: Vec::new(),
            materials: Vec::new(),
            point_lights: Vec::new(),
            spot_lights: Vec::new(),
            directional: Vec::new(),
            environment: None,
            camera: None,
            defaults: RenderDefaults::default(),
            source: String::from("(built in code)"),
            warnings: Vec::new(),
        }
    }

    pub fn material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        (self.materials.len() - 1) as u32
    }

    pub fn material_id(&self, name: &str) -> Option<u32> {
        self.materials
            .iter()
            .position(|m| m.name == name)
            .map(|i| i as u32)
    }

    /// Adds a mesh (degenerate triangles are dropped; returns how many).
    pub fn mesh(
        &mut self,
        name: &str,
        mut mesh: Mesh,
        material: u32,
        emission: Option<AreaEmission>,
    ) -> usize {
        let dropped = mesh.drop_degenerate();
        self.shapes.push(Shape {
            geometry: ShapeGeometry::Mesh(self.meshes.len() as u32),
            material,
            emission: emission.filter(|e| e.radiance.max_element() > 0.0),
            first_light: 0,
            triangles_per_light: 1,
            name: name.to_string(),
        });
        self.mesh_shape.push((self.shapes.len() - 1) as u32);
        self.meshes.push(mesh);
        dropped
    }

    pub fn sphere(
        &mut self,
        name: &str,
        sphere: Sphere,
        material: u32,
        emission: Option<AreaEmission>,
    ) {
        self.shapes.push(Shape {
            geometry: ShapeGeometry::Sphere(self.spheres.len() as u32),
            material,
            emission: emission.filter(|e| e.radiance.max_element() > 0.0),
            first_light: 0,
            triangles_per_light: 1,
            name: name.to_string(),
        });
        self.sphere_shape.push((self.shapes.len() - 1) as u32);
        self.spheres.push(sphere);
    }

    pub fn point_light(&mut self, position: Vec3, intensity: Rgb) {
        self.point_lights.push(PointLight {
            position,
            intensity,
        });
    }

    pub fn spot_light(&mut self, light: SpotLight) {
        self.spot_lights.push(light);
    }

    /// A directional light: parallel light arriving from direction `toward_light` (pointing from the scene to
    /// the light) with `irradiance` on a surface facing it.
    pub fn directional_light(&mut self, toward_light: Vec3, irradiance: Rgb) {
        self.directional
            .push((toward_light.normalize(), irradiance));
    }

    /// The environment: a constant radiance, or a lat-long map times `scale`, rotated by `to_local`
    /// (world → map). At most one; a second replaces the first.
    pub fn environment(&mut self, map: Option<Arc<Image>>, scale: Rgb, to_local: glam::Mat3) {
        self.environment = Some(EnvironmentDef {
            map,
            scale,
            to_local,
        });
    }

    pub fn camera(&mut self, camera: Camera) {
        self.camera = Some(camera);
    }

    pub fn defaults(&mut self, d: RenderDefaults) {
        self.defaults = d;
    }

    pub fn source(&mut self, s: &str) {
        self.source = s.to_string();
    }

    pub fn build(mut self) -> Result<Scene, String> {
        let camera = self.camera.take().ok_or("the scene has no camera")?;
        let mut lights = Vec::new();
        for shape in &mut self.shapes {
            let Some(em) = shape.emission else { continue };
            shape.first_light = lights.len() as u32;
            match shape.geometry {
                ShapeGeometry::Mesh(mi) => {
                    let m = &self.meshes[mi as usize];
                    let tris: Vec<([Vec3; 3], Vec3)> = (0..m.indices.len())
                        .map(|ti| (m.triangle(ti), light_normal(m, ti)))
                        .collect();
                    match rectangles(&tris, em) {
                        Some(rects) => {
                            shape.triangles_per_light = 2;
                            lights.extend(rects.into_iter().map(Light::Rectangle));
                        }
                        None => lights.extend(
                            tris.iter()
                                .map(|&(v, n)| Light::Triangle(TriangleLight::new(v, n, em))),
                        ),
                    }
                }
                ShapeGeometry::Sphere(si) => {
                    lights.push(Light::Sphere(SphereLight {
                        sphere: self.spheres[si as usize],
                        emission: em,
                    }));
                }
            }
        }
        for p in self.point_lights {
            lights.push(Light::Point(p));
        }
        for p in self.spot_lights {
            lights.push(Light::Spot(p));
        }
        check_triangle_count(self.meshes.iter().map(|m| m.indices.len()).sum())?;
        let accel = Accel::new(&self.meshes, &self.spheres);
        let mut bounds = accel.bounds();
        bounds.include(camera.position);
        let (center, radius) = bounds.bounding_sphere();
        let scene_sphere = SceneSphere {
            center,
            radius: radius.max(1e-3) * 1.01,
        };
        for (w, e) in self.directional {
            lights.push(Light::Directional(DirectionalLight {
                w_env: w,
                irradiance: e,
                sphere: scene_sphere,
            }));
        }
        let mut environment = None;
        if let Some(env) = self.environment {
            let l = match env.map {
                Some(m) => EnvironmentLight::from_map(m, env.scale, env.to_local, scene_sphere),
                None => EnvironmentLight::constant(env.scale, scene_sphere),
            };
            environment = Some(lights.len() as u32);
            lights.push(Light::Environment(l));
        }
        let light_sampler = LightSampler::new(&lights);
        if !lights.is_empty() && light_sampler.is_empty() {
            self.warnings
                .push("every light has zero power: the image will be black".into());
        }
        // flat triangles keep their shading frame (Scene::flat_frames); the barycentric point is unused
        // without vertex normals
        let flat_frames = self
            .meshes
            .iter()
            .map(|m| match m.normals {
                Some(_) => Vec::new(),
                None => (0..m.indices.len())
                    .map(|t| super::triangle_shading(m, t, (1.0, 0.0, 0.0)).1)
                    .collect(),
            })
            .collect();
        let mut scene = Scene {
            specular_spheres: Vec::new(),
            area_light_share: 0.0,
            flat_frames,
            meshes: self.meshes,
            mesh_shape: self.mesh_shape,
            spheres: self.spheres,
            sphere_shape: self.sphere_shape,
            shapes: self.shapes,
            materials: self.materials,
            lights,
            light_sampler,
            environment,
            scene_sphere,
            warnings: self.warnings,
            camera,
            defaults: self.defaults,
            accel,
            source: self.source,
        };
        scene.refresh_specular_spheres();
        Ok(scene)
    }
}

/// The unit normal of triangle `ti` as an emitter: from the winding, flipped to agree with the mesh's
/// shading normals (the same orientation rule as `Scene::interaction`).
fn light_normal(m: &Mesh, ti: usize) -> Vec3 {
    let v = m.triangle(ti);
    let idx = m.indices[ti];
    let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
    match &m.normals {
        Some(ns)
            if n.dot(ns[idx[0] as usize] + ns[idx[1] as usize] + ns[idx[2] as usize]) < 0.0 =>
        {
            -n
        }
        _ => n,
    }
}

/// An emitting mesh's triangles as rectangle lights, when every pair (2k, 2k + 1) of them is a rectangle
/// ([`RectangleLight::from_triangle_pair`]): a `quad`, a `box`, or a mesh of rectangles triangulated two by
/// two (an OBJ rectangle, a Mitsuba `rectangle` or `cube`). Rectangles are sampled by the solid angle they
/// subtend, triangles only by area. A mesh that is not all rectangles stays triangle lights, so that a
/// triangle's light index remains `first_light + tri / triangles_per_light`.
fn rectangles(tris: &[([Vec3; 3], Vec3)], em: AreaEmission) -> Option<Vec<RectangleLight>> {
    if tris.is_empty() || !tris.len().is_multiple_of(2) {
        return None;
    }
    tris.chunks_exact(2)
        .map(|p| RectangleLight::from_triangle_pair(p[0].0, p[0].1, p[1].0, p[1].1, em))
        .collect()
}

struct EnvironmentDef {
    map: Option<Arc<Image>>,
    scale: Rgb,
    to_local: glam::Mat3,
}

/// An error, rather than [`Accel::new`]'s panic, for a scene of more triangles than the BVH holds.
fn check_triangle_count(triangles: usize) -> Result<(), String> {
    if triangles > Accel::MAX_TRIANGLES {
        return Err(format!(
            "the scene has {triangles} triangles; veach's BVH holds at most {}",
            Accel::MAX_TRIANGLES
        ));
    }
    Ok(())
}

#[cfg(test)]
mod triangle_limit_tests {
    use super::*;

    #[test]
    fn a_scene_beyond_the_bvh_limit_is_an_error_not_a_panic() {
        assert!(check_triangle_count(Accel::MAX_TRIANGLES).is_ok());
        let e = check_triangle_count(Accel::MAX_TRIANGLES + 1).unwrap_err();
        assert!(
            e.contains("134217728 triangles") && e.contains("at most 134217727"),
            "{e}"
        );
    }
}
