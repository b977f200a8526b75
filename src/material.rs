//! Materials: the parameters a scene file names, turned into a [`Bsdf`] at each surface point.
use crate::bsdf::{
    fresnel, Bsdf, Conductor, ConductorFresnel, Dielectric, Diffuse, Ggx, Plastic, RoughConductor,
    RoughDielectric, ThinDielectric,
};
use crate::geometry::SurfaceInteraction;
use crate::math::Rgb;
pub use crate::texture::Texture;

/// GGX roughness (α along the shading frame's s and t axes); `None` for a smooth surface.
pub type Roughness = Option<(f32, f32)>;

#[derive(Clone, Debug)]
pub enum MaterialKind {
    Diffuse {
        albedo: Texture,
    },
    /// Smooth (or, with roughness, rough) dielectric interface; `eta` = η_inside / η_outside.
    Dielectric {
        eta: f32,
        roughness: Roughness,
        reflectance: Rgb,
        transmittance: Rgb,
    },
    ThinDielectric {
        eta: f32,
        reflectance: Rgb,
        transmittance: Rgb,
    },
    Conductor {
        fresnel: ConductorFresnel,
        roughness: Roughness,
        reflectance: Rgb,
    },
    Plastic {
        diffuse: Texture,
        specular: Rgb,
        eta: f32,
        fdr_int: f32,
    },
}

#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    pub kind: MaterialKind,
    /// Scatter the same way from both sides of the surface (the shading frame follows the viewer).
    /// Never set for transmissive materials, which need to know inside from outside.
    pub two_sided: bool,
}

impl Material {
    /// True if the material's BSDF has a Dirac-delta lobe (smooth glass, mirrors, a plastic's coat): a walk
    /// through specular vertices only can continue on it.
    pub fn has_delta_lobe(&self) -> bool {
        match &self.kind {
            MaterialKind::Diffuse { .. } => false,
            MaterialKind::Dielectric { roughness, .. }
            | MaterialKind::Conductor { roughness, .. } => roughness.is_none(),
            MaterialKind::ThinDielectric { .. } | MaterialKind::Plastic { .. } => true,
        }
    }

    pub fn diffuse(name: &str, albedo: Rgb) -> Self {
        Material {
            name: name.to_string(),
            kind: MaterialKind::Diffuse {
                albedo: Texture::Constant(albedo),
            },
            two_sided: true,
        }
    }

    pub fn dielectric(name: &str, eta: f32, roughness: Roughness) -> Self {
        Material {
            name: name.to_string(),
            kind: MaterialKind::Dielectric {
                eta,
                roughness,
                reflectance: Rgb::ONE,
                transmittance: Rgb::ONE,
            },
            two_sided: false,
        }
    }

    pub fn thin_dielectric(name: &str, eta: f32) -> Self {
        Material {
            name: name.to_string(),
            kind: MaterialKind::ThinDielectric {
                eta,
                reflectance: Rgb::ONE,
                transmittance: Rgb::ONE,
            },
            two_sided: false,
        }
    }

    /// A perfect mirror tinted by `reflectance`.
    pub fn mirror(name: &str, reflectance: Rgb) -> Self {
        Self::conductor(name, ConductorFresnel::None, None, reflectance)
    }

    pub fn conductor(
        name: &str,
        fresnel: ConductorFresnel,
        roughness: Roughness,
        reflectance: Rgb,
    ) -> Self {
        Material {
            name: name.to_string(),
            kind: MaterialKind::Conductor {
                fresnel,
                roughness,
                reflectance,
            },
            two_sided: true,
        }
    }

    pub fn plastic(name: &str, diffuse: Rgb, eta: f32) -> Self {
        Material {
            name: name.to_string(),
            kind: MaterialKind::Plastic {
                diffuse: Texture::Constant(diffuse),
                specular: Rgb::ONE,
                eta,
                fdr_int: fresnel::diffuse_reflectance(1.0 / eta),
            },
            two_sided: true,
        }
    }

    /// Whether [`Self::bsdf`] reads the interaction's surface coordinates (an image texture): where it
    /// does not, [`crate::scene::Scene::interaction`] skips a sphere's (an atan2 and an acos). Every kind is
    /// listed, so that a kind given a texture later must decide here too.
    #[inline]
    pub fn reads_uv(&self) -> bool {
        match &self.kind {
            MaterialKind::Diffuse { albedo: t } | MaterialKind::Plastic { diffuse: t, .. } => {
                !matches!(t, Texture::Constant(_))
            }
            MaterialKind::Dielectric { .. }
            | MaterialKind::ThinDielectric { .. }
            | MaterialKind::Conductor { .. } => false,
        }
    }

    #[inline]
    pub fn bsdf(&self, si: &SurfaceInteraction) -> Bsdf {
        match &self.kind {
            MaterialKind::Diffuse { albedo } => Bsdf::Diffuse(Diffuse {
                albedo: albedo.eval(si.uv),
            }),
            MaterialKind::Dielectric {
                eta,
                roughness,
                reflectance,
                transmittance,
            } => match roughness {
                None => Bsdf::Dielectric(Dielectric {
                    eta: *eta,
                    reflectance: *reflectance,
                    transmittance: *transmittance,
                }),
                Some((ax, ay)) => Bsdf::RoughDielectric(RoughDielectric {
                    ggx: Ggx::new(*ax, *ay),
                    eta: *eta,
                    reflectance: *reflectance,
                    transmittance: *transmittance,
                }),
            },
            MaterialKind::ThinDielectric {
                eta,
                reflectance,
                transmittance,
            } => Bsdf::ThinDielectric(ThinDielectric {
                eta: *eta,
                reflectance: *reflectance,
                transmittance: *transmittance,
            }),
            MaterialKind::Conductor {
                fresnel,
                roughness,
                reflectance,
            } => match roughness {
                None => Bsdf::Conductor(Conductor {
                    fresnel: *fresnel,
                    reflectance: *reflectance,
                }),
                Some((ax, ay)) => Bsdf::RoughConductor(RoughConductor {
                    ggx: Ggx::new(*ax, *ay),
                    fresnel: *fresnel,
                    reflectance: *reflectance,
                }),
            },
            MaterialKind::Plastic {
                diffuse,
                specular,
                eta,
                fdr_int,
            } => Bsdf::Plastic(Plastic {
                diffuse: diffuse.eval(si.uv),
                specular: *specular,
                eta: *eta,
                fdr_int: *fdr_int,
            }),
        }
    }
}
