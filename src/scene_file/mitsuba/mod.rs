//! Mitsuba 3 XML scenes (`.xml`): a subset of Mitsuba's plugins turned into a veach [`Scene`], with
//! Mitsuba's default for every parameter left out (Mitsuba 3 documentation, "Plugin reference"; the
//! subset, defaults and approximations are listed in docs/mitsuba.md).
//!
//! - [`xml`]: the document (substitution, includes, references, typed properties with positions);
//! - [`transform`]: `<transform>` operations;
//! - [`sensor`]: sensor, film, sampler and integrator → camera and render defaults;
//! - [`bsdf`]: BSDFs and textures → materials;
//! - [`shape`]: shapes and their area emitters;
//! - [`emitter`]: point, spot, directional and infinite emitters.
//!
//! Strictness: a parameter the plugin does not have is an error (Mitsuba rejects unreferenced properties
//! too); one veach cannot honour is a warning saying what is done instead, or an error when the image would
//! be meaningless. Each kind of warning is printed once, at its first place, with a count of the others.
mod bsdf;
mod emitter;
pub mod ior;
mod sensor;
mod shape;
pub mod transform;
pub mod xml;

use super::{SceneError, Warnings};
use crate::scene::{Scene, SceneBuilder};
use glam::{DMat4, DVec3, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use xml::{Child, Document, Loc, Object, Property, Value};

/// Loads a Mitsuba XML scene file with `-D` parameters.
pub fn load(path: &Path, defines: &[(String, String)]) -> Result<(Scene, Warnings), SceneError> {
    let doc = xml::read_file(path, defines)?;
    build(&doc)
}

/// Loads a Mitsuba XML scene from text; `path` names it and anchors relative file names.
pub fn load_str(
    text: &str,
    path: &Path,
    defines: &[(String, String)],
) -> Result<(Scene, Warnings), SceneError> {
    let doc = xml::read_str(text, path, defines)?;
    build(&doc)
}

/// Warnings, each kind once (its first place), with the count of repeats.
#[derive(Default)]
pub(crate) struct Warn {
    list: Vec<(String, usize)>,
    index: HashMap<String, usize>,
}

impl Warn {
    /// `key` groups repeats (the plugin and message without the place).
    pub fn add(&mut self, place: String, key: String) {
        match self.index.get(&key) {
            Some(&i) => self.list[i].1 += 1,
            None => {
                self.index.insert(key.clone(), self.list.len());
                self.list.push((format!("{place}: {key}"), 0));
            }
        }
    }

    fn into_vec(self) -> Vec<String> {
        self.list
            .into_iter()
            .map(|(m, n)| match n {
                0 => m,
                n => format!("{m} (and {n} more like this)"),
            })
            .collect()
    }
}

/// One object of the document, with typed, use-tracked access to its properties and children.
#[derive(Clone, Copy)]
pub(crate) struct Obj<'d> {
    pub doc: &'d Document,
    pub idx: usize,
}

/// What to do with a parameter that veach reads but cannot honour.
pub(crate) const SILENT: &str = "";

impl<'d> Obj<'d> {
    pub fn o(&self) -> &'d Object {
        &self.doc.objects[self.idx]
    }

    pub fn plugin(&self) -> &'d str {
        &self.o().plugin
    }

    pub fn describe(&self) -> String {
        self.o().describe()
    }

    pub fn loc(&self) -> Loc {
        self.o().loc
    }

    pub fn err(&self, message: impl Into<String>) -> SceneError {
        self.doc.error(self.loc(), &self.describe(), message)
    }

    pub fn err_at(&self, loc: Loc, message: impl Into<String>) -> SceneError {
        self.doc.error(loc, &self.describe(), message)
    }

    /// Warns at the object (once per kind).
    pub fn warn(&self, w: &mut Warn, message: impl Into<String>) {
        self.warn_at(w, self.loc(), message);
    }

    pub fn warn_at(&self, w: &mut Warn, loc: Loc, message: impl Into<String>) {
        let key = format!(
            "<{} type=\"{}\">: {}",
            self.o().tag,
            self.plugin(),
            message.into()
        );
        w.add(self.doc.place(loc), key);
    }

    /// The folder relative file names written at `loc` are resolved against.
    pub fn base_dir(&self, loc: Loc) -> PathBuf {
        self.doc.files[loc.file]
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    }

    pub fn prop(&self, name: &str) -> Option<&'d Property> {
        let p = self.o().props.iter().find(|p| p.name == name)?;
        p.used.set(true);
        Some(p)
    }

    pub fn has(&self, name: &str) -> bool {
        self.o().props.iter().any(|p| p.name == name)
            || self
                .o()
                .children
                .iter()
                .any(|c| c.name.as_deref() == Some(name))
    }

    fn wrong(&self, p: &Property, expected: &str) -> SceneError {
        self.err_at(
            p.loc,
            format!(
                "parameter \"{}\" must be {expected}, got a {}",
                p.name,
                p.value.kind()
            ),
        )
    }

    pub fn float(&self, name: &str) -> Result<Option<f64>, SceneError> {
        match self.prop(name) {
            None => Ok(None),
            Some(p) => match p.value {
                Value::Float(x) => Ok(Some(x)),
                Value::Integer(i) => Ok(Some(i as f64)),
                _ => Err(self.wrong(p, "a <float>")),
            },
        }
    }

    pub fn float_or(&self, name: &str, dflt: f64) -> Result<f64, SceneError> {
        Ok(self.float(name)?.unwrap_or(dflt))
    }

    pub fn int(&self, name: &str) -> Result<Option<i64>, SceneError> {
        match self.prop(name) {
            None => Ok(None),
            Some(p) => match p.value {
                Value::Integer(i) => Ok(Some(i)),
                _ => Err(self.wrong(p, "an <integer>")),
            },
        }
    }

    pub fn boolean(&self, name: &str, dflt: bool) -> Result<bool, SceneError> {
        match self.prop(name) {
            None => Ok(dflt),
            Some(p) => match p.value {
                Value::Boolean(b) => Ok(b),
                _ => Err(self.wrong(p, "a <boolean>")),
            },
        }
    }

    pub fn string(&self, name: &str) -> Result<Option<&'d str>, SceneError> {
        match self.prop(name) {
            None => Ok(None),
            Some(p) => match &p.value {
                Value::String(s) => Ok(Some(s.as_str())),
                _ => Err(self.wrong(p, "a <string>")),
            },
        }
    }

    pub fn vector(&self, name: &str) -> Result<Option<DVec3>, SceneError> {
        match self.prop(name) {
            None => Ok(None),
            Some(p) => match p.value {
                Value::Vector(v) => Ok(Some(v)),
                _ => Err(self.wrong(p, "a <point> or <vector>")),
            },
        }
    }

    pub fn transform(&self, name: &str) -> Result<Option<DMat4>, SceneError> {
        match self.prop(name) {
            None => Ok(None),
            Some(p) => match p.value {
                Value::Transform(m) => Ok(Some(m)),
                _ => Err(self.wrong(p, "a <transform>")),
            },
        }
    }

    /// A constant colour: `<rgb>`, `<srgb>`, a constant `<spectrum>` or a `<float>`.
    pub fn color_prop(&self, p: &Property) -> Result<Vec3, SceneError> {
        match p.value {
            Value::Rgb(c) => Ok(c.as_vec3()),
            Value::Spectrum(x) | Value::Float(x) => Ok(Vec3::splat(x as f32)),
            Value::Integer(i) => Ok(Vec3::splat(i as f32)),
            _ => Err(self.wrong(p, "an <rgb>, <spectrum> or <float>")),
        }
    }

    /// A constant colour parameter; a texture there is an error naming the parameter.
    pub fn color(&self, name: &str, dflt: Vec3) -> Result<Vec3, SceneError> {
        if let Some(c) = self.child_named(name) {
            let t = self.target(c);
            return Err(self.err_at(
                c.loc,
                format!(
                    "parameter \"{name}\": veach takes a constant colour here, not {}",
                    t.describe()
                ),
            ));
        }
        match self.prop(name) {
            None => Ok(dflt),
            Some(p) => self.color_prop(p),
        }
    }

    pub fn target(&self, c: &Child) -> Obj<'d> {
        c.used.set(true);
        Obj {
            doc: self.doc,
            idx: c.target,
        }
    }

    /// The child object (nested or referenced) called `name`.
    pub fn child_named(&self, name: &str) -> Option<&'d Child> {
        self.o()
            .children
            .iter()
            .find(|c| c.name.as_deref() == Some(name))
    }

    /// Children whose element is `tag` (e.g. every `<bsdf>` and `<ref>` to a BSDF), marked used.
    pub fn children_tagged(&self, tag: &str) -> Vec<(&'d Child, Obj<'d>)> {
        self.o()
            .children
            .iter()
            .filter(|c| self.doc.objects[c.target].tag == tag)
            .map(|c| (c, self.target(c)))
            .collect()
    }

    /// Reports what no plugin code read: `ignored` lists (parameter, what veach does instead) pairs to warn
    /// about (an empty reason: ignored silently, e.g. a sampling-only setting); anything else is an error.
    pub fn finish(&self, ignored: &[(&str, &str)], w: &mut Warn) -> Result<(), SceneError> {
        for p in &self.o().props {
            if p.used.get() {
                continue;
            }
            match ignored.iter().find(|(n, _)| *n == p.name) {
                Some((_, SILENT)) => {}
                Some((_, why)) => self.warn_at(w, p.loc, format!("\"{}\" ignored: {why}", p.name)),
                None => {
                    return Err(self.err_at(
                        p.loc,
                        format!(
                            "unexpected parameter \"{}\" (not a parameter of this plugin, or one veach does \
                             not support)",
                            p.name
                        ),
                    ))
                }
            }
        }
        for c in &self.o().children {
            if c.used.get() {
                continue;
            }
            let t = &self.doc.objects[c.target];
            let name = c.name.as_deref().unwrap_or("");
            match ignored
                .iter()
                .find(|(n, _)| *n == name || *n == t.tag.as_str())
            {
                Some((_, SILENT)) => {}
                Some((_, why)) => {
                    self.warn_at(w, c.loc, format!("{} ignored: {why}", t.describe()))
                }
                None => {
                    return Err(self.err_at(
                        c.loc,
                        format!("unexpected {} inside this plugin", t.describe()),
                    ))
                }
            }
        }
        Ok(())
    }
}

/// State of one conversion.
pub(crate) struct Loader {
    pub b: SceneBuilder,
    pub warn: Warn,
    /// Material of each BSDF object already converted (shared by every shape referring to it).
    pub materials: HashMap<usize, bsdf::Converted>,
    pub default_material: Option<u32>,
    pub has_environment: bool,
}

fn build(doc: &Document) -> Result<(Scene, Warnings), SceneError> {
    let root = Obj { doc, idx: 0 };
    let mut l = Loader {
        b: SceneBuilder::new(),
        warn: Warn::default(),
        materials: HashMap::new(),
        default_material: None,
        has_environment: false,
    };
    let file = &doc.files[0];
    l.b.source(&file.display().to_string());
    let mut sensor = None;
    let mut integrator = None;
    for c in &root.o().children {
        let t = root.target(c);
        match t.o().tag.as_str() {
            "sensor" => {
                if sensor.is_none() {
                    sensor = Some(t);
                } else {
                    t.warn(
                        &mut l.warn,
                        "a second sensor is ignored: veach renders the first",
                    );
                }
            }
            "integrator" => {
                if integrator.is_none() {
                    integrator = Some(t);
                } else {
                    t.warn(&mut l.warn, "a second integrator is ignored");
                }
            }
            "shape" => shape::shape(&mut l, t)?,
            "emitter" => emitter::emitter(&mut l, t)?,
            // declarations used through <ref>: converted (and so checked) even if no shape uses them
            "bsdf" => {
                bsdf::material(&mut l, t)?;
            }
            "texture" => {}
            "medium" | "phase" | "volume" => {
                return Err(t.err(
                    "participating media are not supported: veach renders surfaces in vacuum",
                ))
            }
            _ => {
                return Err(t.err(format!(
                    "unexpected at the top of the scene: <{}> belongs inside a sensor",
                    t.o().tag
                )))
            }
        }
    }
    root.finish(&[], &mut l.warn)?;
    let sensor = sensor.ok_or_else(|| {
        doc.error(
            doc.root().loc,
            "<scene>",
            "the scene has no <sensor>: veach needs a camera",
        )
    })?;
    let defaults = sensor::sensor(&mut l, sensor, integrator)?;
    l.b.defaults(defaults);
    let Loader { b, warn, .. } = l;
    let scene = b
        .build()
        .map_err(|m| doc.error(doc.root().loc, "<scene>", m))?;
    let mut warnings = doc.warnings.clone();
    warnings.extend(warn.into_vec());
    for w in &scene.warnings {
        warnings.push(format!("{}: {w}", file.display()));
    }
    if scene.lights.is_empty() {
        warnings.push(format!(
            "{}: the scene has no emitters: the image will be black",
            file.display()
        ));
    }
    Ok((scene, warnings))
}

/// The f32 transform of a `to_world` (identity when absent); an error at `obj` when singular.
pub(crate) fn to_world(obj: Obj) -> Result<(DMat4, crate::math::Transform), SceneError> {
    let m = obj.transform("to_world")?.unwrap_or(DMat4::IDENTITY);
    let xf = crate::math::Transform::new(m.as_mat4())
        .ok_or_else(|| obj.err("to_world is singular (a zero scale?) or not finite"))?;
    Ok((m, xf))
}
