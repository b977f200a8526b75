//! Materials: the parameters a scene file names, turned into a [`Bsdf`] at each surface point.
use crate::bsdf::{Bsdf, Diffuse};
use crate::geometry::SurfaceInteraction;
use crate::math::Rgb;

/// A spatially varying RGB parameter.
#[derive(Clone, Debug)]
pub enum Texture {
    Constant(Rgb),
}

impl Texture {
    #[inline]
    pub fn eval(&self, _si: &SurfaceInteraction) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
        }
    }

    /// The largest value it can take (for validation and energy checks).
    pub fn max_value(&self) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
        }
    }
}

#[derive(Clone, Debug)]
pub enum MaterialKind {
    Diffuse { albedo: Texture },
}

#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    pub kind: MaterialKind,
    /// Scatter the same way from both sides of the surface (the shading frame follows the viewer).
    pub two_sided: bool,
}

impl Material {
    pub fn diffuse(name: &str, albedo: Rgb) -> Self {
        Material {
            name: name.to_string(),
            kind: MaterialKind::Diffuse {
                albedo: Texture::Constant(albedo),
            },
            two_sided: true,
        }
    }

    #[inline]
    pub fn bsdf(&self, si: &SurfaceInteraction) -> Bsdf {
        match &self.kind {
            MaterialKind::Diffuse { albedo } => Bsdf::Diffuse(Diffuse {
                albedo: albedo.eval(si),
            }),
        }
    }
}
