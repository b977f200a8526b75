use super::{RenderDefaults, Scene, Shape, ShapeGeometry};
use crate::camera::Camera;
use crate::geometry::{Accel, Mesh, Sphere};
use crate::light::{AreaEmission, Light, LightSampler, PointLight, SphereLight, TriangleLight};
use crate::material::Material;
use crate::math::Rgb;
use glam::Vec3;

/// Assembles a [`Scene`] from parts: used by the scene-file loaders and by tests' tiny scene builders.
pub struct SceneBuilder {
    meshes: Vec<Mesh>,
    mesh_shape: Vec<u32>,
    spheres: Vec<Sphere>,
    sphere_shape: Vec<u32>,
    shapes: Vec<Shape>,
    materials: Vec<Material>,
    point_lights: Vec<PointLight>,
    camera: Option<Camera>,
    defaults: RenderDefaults,
    source: String,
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
            camera: None,
            defaults: RenderDefaults::default(),
            source: String::from("(built in code)"),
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
                    for (ti, idx) in m.indices.iter().enumerate() {
                        let v = m.triangle(ti);
                        let mut n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
                        // the same orientation rule as Scene::interaction
                        if let Some(ns) = &m.normals {
                            if n.dot(
                                ns[idx[0] as usize] + ns[idx[1] as usize] + ns[idx[2] as usize],
                            ) < 0.0
                            {
                                n = -n;
                            }
                        }
                        lights.push(Light::Triangle(TriangleLight::new(v, n, em)));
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
        let light_sampler = LightSampler::new(&lights);
        let accel = Accel::new(&self.meshes, &self.spheres);
        Ok(Scene {
            meshes: self.meshes,
            mesh_shape: self.mesh_shape,
            spheres: self.spheres,
            sphere_shape: self.sphere_shape,
            shapes: self.shapes,
            materials: self.materials,
            lights,
            light_sampler,
            camera,
            defaults: self.defaults,
            accel,
            source: self.source,
        })
    }
}
