//! The Mitsuba 3 XML document: elements read with roxmltree into a tree of objects (`<shape>`, `<bsdf>`,
//! …) holding typed properties, with Mitsuba's structural rules applied while reading (Mitsuba 3
//! documentation, "Scene file format"; `src/core/parser.cpp`):
//! - `$name` in any attribute is replaced by a parameter: `-D name=value` from the command line first, then
//!   `<default name value>` elements in document order (a default never overrides a given value); `\$` is a
//!   literal dollar; an unknown `$name` is an error;
//! - `<include filename>` reads another file relative to the including one: a `<scene>` root merges its
//!   children into the parent, any other root becomes one child object;
//! - `<ref id name>` refers to an object declared elsewhere with `id` (resolved after the whole document is
//!   read, so forward references work); ids are unique;
//! - property elements (`float`, `integer`, `boolean`, `string`, `point`, `vector`, `rgb`, `srgb`,
//!   `spectrum`, `transform`) take `name` and `value` (or `x`, `y`, `z`), and cannot have children.
//!
//! Every object and property keeps its file and position, so later stages can report
//! `scene.xml:LINE:COL: <shape type="obj">: message`. Properties record whether a plugin read them; what
//! was never read is reported (see `Object::finish` in the loader).
use super::transform;
use crate::scene_file::SceneError;
use glam::{DMat4, DVec3};
use std::cell::Cell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Where something is: file index in [`Document::files`], line and column (from 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Loc {
    pub file: usize,
    pub line: u32,
    pub col: u32,
}

/// A property value as written (double precision, like Mitsuba's parser).
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Float(f64),
    Integer(i64),
    Boolean(bool),
    String(String),
    /// `<point>` and `<vector>`.
    Vector(DVec3),
    /// `<rgb>` (linear), or `<srgb>` already decoded to linear.
    Rgb(DVec3),
    /// `<spectrum value="v">`: a constant over wavelength.
    Spectrum(f64),
    Transform(DMat4),
}

impl Value {
    pub fn kind(&self) -> &'static str {
        match self {
            Value::Float(_) => "float",
            Value::Integer(_) => "integer",
            Value::Boolean(_) => "boolean",
            Value::String(_) => "string",
            Value::Vector(_) => "point/vector",
            Value::Rgb(_) => "rgb",
            Value::Spectrum(_) => "spectrum",
            Value::Transform(_) => "transform",
        }
    }
}

#[derive(Debug)]
pub struct Property {
    pub name: String,
    pub value: Value,
    pub loc: Loc,
    pub used: Cell<bool>,
}

/// A nested object or a `<ref>` to one: `target` indexes [`Document::objects`].
#[derive(Debug)]
pub struct Child {
    /// The `name` attribute (the role of the child in its parent, e.g. `reflectance`), if any.
    pub name: Option<String>,
    pub target: usize,
    pub loc: Loc,
    pub used: Cell<bool>,
}

/// One object element: `<scene>`, `<shape type="obj">`, `<bsdf type="diffuse" id="white">`, …
#[derive(Debug)]
pub struct Object {
    /// Element name: `scene`, `shape`, `bsdf`, `emitter`, `sensor`, `film`, `sampler`, `integrator`,
    /// `texture`, `rfilter`, `medium`, `phase`, `volume`, `spectrum` (with a type).
    pub tag: String,
    /// The `type` attribute (`scene` for the root).
    pub plugin: String,
    pub id: Option<String>,
    pub loc: Loc,
    pub props: Vec<Property>,
    pub children: Vec<Child>,
}

impl Object {
    /// `<shape type="obj">` or `<bsdf type="diffuse" id="white">`, as errors name it.
    pub fn describe(&self) -> String {
        if self.tag == "scene" {
            return "<scene>".into();
        }
        match &self.id {
            Some(id) => format!("<{} type=\"{}\" id=\"{}\">", self.tag, self.plugin, id),
            None => format!("<{} type=\"{}\">", self.tag, self.plugin),
        }
    }
}

pub struct Document {
    pub files: Vec<PathBuf>,
    /// All objects; index 0 is the root `<scene>`.
    pub objects: Vec<Object>,
    /// Version of the root file (major, minor, patch).
    pub version: (u32, u32, u32),
    /// Notes for the user (e.g. a Mitsuba 0.x file upgraded).
    pub warnings: Vec<String>,
}

impl Document {
    pub fn root(&self) -> &Object {
        &self.objects[0]
    }

    pub fn error(&self, loc: Loc, what: &str, message: impl Into<String>) -> SceneError {
        SceneError {
            file: self.files[loc.file].clone(),
            path: what.to_string(),
            line: Some(loc.line as usize),
            column: Some(loc.col as usize),
            message: message.into(),
        }
    }

    /// `FILE:LINE:COL: ` for warnings.
    pub fn place(&self, loc: Loc) -> String {
        format!(
            "{}:{}:{}",
            self.files[loc.file].display(),
            loc.line,
            loc.col
        )
    }
}

/// A parameter for `$name` substitution.
struct Param {
    key: String,
    value: String,
}

struct Reader<'p> {
    files: Vec<PathBuf>,
    objects: Vec<Object>,
    /// (referring object, child slot, id, location) of every `<ref>`, resolved at the end.
    refs: Vec<(usize, usize, String, Loc)>,
    ids: HashMap<String, usize>,
    /// Sorted longest key first, so that `$ab` is replaced before `$a`.
    params: Vec<Param>,
    version: (u32, u32, u32),
    /// Mitsuba 0.x / 1.x: property names are camelCase, converted as Mitsuba 3 does.
    legacy: bool,
    depth: usize,
    /// The next element is the root of an included file (it may carry `version`).
    included_root: bool,
    warnings: Vec<String>,
    _p: std::marker::PhantomData<&'p ()>,
}

fn plain_err(file: &Path, message: impl Into<String>) -> SceneError {
    SceneError {
        file: file.to_path_buf(),
        path: String::new(),
        line: None,
        column: None,
        message: message.into(),
    }
}

/// Reads `path` (and what it includes) with the `-D` parameters `defines`.
pub fn read_file(path: &Path, defines: &[(String, String)]) -> Result<Document, SceneError> {
    let text = read_text(path)?;
    read_str(&text, path, defines)
}

fn read_text(path: &Path) -> Result<String, SceneError> {
    let bytes = std::fs::read(path)
        .map_err(|e| plain_err(path, format!("cannot read the scene file: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        plain_err(
            path,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

/// Reads a document from text; `path` names it in errors and anchors relative file names.
pub fn read_str(
    text: &str,
    path: &Path,
    defines: &[(String, String)],
) -> Result<Document, SceneError> {
    let mut params: Vec<Param> = Vec::new();
    for (k, v) in defines {
        if k.is_empty() || !k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(plain_err(
                path,
                format!("-D {k}={v}: a parameter name is letters, digits and '_'"),
            ));
        }
        params.retain(|p| p.key[1..] != *k);
        params.push(Param {
            key: format!("${k}"),
            value: v.clone(),
        });
    }
    params.sort_by_key(|p| std::cmp::Reverse(p.key.len()));
    let mut r = Reader {
        files: Vec::new(),
        objects: Vec::new(),
        refs: Vec::new(),
        ids: HashMap::new(),
        params,
        version: (3, 0, 0),
        legacy: false,
        depth: 0,
        included_root: false,
        warnings: Vec::new(),
        _p: std::marker::PhantomData,
    };
    r.read_root(text, path, None)?;
    // references, now that every id is known
    for (obj, slot, id, loc) in std::mem::take(&mut r.refs) {
        let Some(&target) = r.ids.get(&id) else {
            let what = r.objects[obj].describe();
            return Err(r.err(
                loc,
                &what,
                format!("<ref id=\"{id}\">: no object has this id"),
            ));
        };
        r.objects[obj].children[slot].target = target;
    }
    Ok(Document {
        files: r.files,
        objects: r.objects,
        version: r.version,
        warnings: r.warnings,
    })
}

const OBJECT_TAGS: &[&str] = &[
    "scene",
    "shape",
    "bsdf",
    "emitter",
    "sensor",
    "film",
    "sampler",
    "integrator",
    "texture",
    "rfilter",
    "medium",
    "phase",
    "volume",
];

fn parse_version(s: &str) -> Option<(u32, u32, u32)> {
    let mut it = s.trim().split('.');
    let a = it.next()?.parse().ok()?;
    let b = it.next().map_or(Some(0), |x| x.parse().ok())?;
    let c = it.next().map_or(Some(0), |x| x.parse().ok())?;
    if it.next().is_some() {
        return None;
    }
    Some((a, b, c))
}

/// Mitsuba 3's upgrade of 0.x names: `toWorld` → `to_world`, `intIOR` → `int_ior`.
fn camel_to_underscore(s: &str) -> String {
    let c: Vec<char> = s.chars().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < c.len() {
        if i > 0 && c[i - 1].is_ascii_lowercase() && c[i].is_ascii_uppercase() {
            out.push('_');
            out.push(c[i].to_ascii_lowercase());
            while i + 1 < c.len() && c[i + 1].is_ascii_uppercase() {
                i += 1;
                out.push(c[i].to_ascii_lowercase());
            }
        } else {
            out.push(c[i]);
        }
        i += 1;
    }
    out
}

/// Splits a list of numbers written with commas and/or white space.
fn tokens(s: &str) -> Vec<&str> {
    s.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .collect()
}

fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl Reader<'_> {
    fn err(&self, loc: Loc, what: &str, message: impl Into<String>) -> SceneError {
        SceneError {
            file: self.files[loc.file].clone(),
            path: what.to_string(),
            line: Some(loc.line as usize),
            column: Some(loc.col as usize),
            message: message.into(),
        }
    }

    /// Parses one file; its root is the scene (`parent` None) or is merged into object `parent`.
    fn read_root(
        &mut self,
        text: &str,
        path: &Path,
        parent: Option<(usize, Option<String>)>,
    ) -> Result<(), SceneError> {
        let file = self.files.len();
        self.files.push(path.to_path_buf());
        let opts = roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        };
        let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| {
            let p = e.pos();
            SceneError {
                file: path.to_path_buf(),
                path: String::new(),
                line: Some(p.row as usize),
                column: Some(p.col as usize),
                message: format!("malformed XML: {e}"),
            }
        })?;
        let root = doc.root_element();
        let loc = self.loc(&doc, root, file);
        let tag = root.tag_name().name();
        let version = root.attribute("version").ok_or_else(|| {
            self.err(
                loc,
                &format!("<{tag}>"),
                "the root element needs a version attribute (e.g. version=\"3.0.0\")",
            )
        })?;
        let version = self.substitute(version, loc, tag)?;
        let v = parse_version(&version).ok_or_else(|| {
            self.err(
                loc,
                &format!("<{tag}>"),
                format!("invalid version \"{version}\": expected e.g. 3.0.0"),
            )
        })?;
        let legacy = v.0 < 2;
        if parent.is_none() {
            self.version = v;
            self.legacy = legacy;
            if legacy {
                self.warnings.push(format!(
                    "{}: <{tag} version=\"{version}\">: a Mitsuba {}.x scene: property names are converted \
                     from camelCase as Mitsuba 3 does (toWorld → to_world, intIOR → int_ior); other \
                     differences of the old format are not upgraded",
                    self.place(loc),
                    v.0
                ));
            }
        } else if legacy != self.legacy {
            return Err(self.err(
                loc,
                &format!("<{tag}>"),
                format!(
                    "an included file of version {version} in a scene of another major version"
                ),
            ));
        }
        match parent {
            None => {
                if tag != "scene" {
                    return Err(self.err(
                        loc,
                        &format!("<{tag}>"),
                        "the root element of a scene file must be <scene>",
                    ));
                }
                self.objects.push(Object {
                    tag: "scene".into(),
                    plugin: "scene".into(),
                    id: None,
                    loc,
                    props: Vec::new(),
                    children: Vec::new(),
                });
                self.check_attrs(root, loc, &["version"], &[])?;
                for c in root.children().filter(|c| c.is_element()) {
                    self.element(&doc, c, 0, file)?;
                }
            }
            Some((p, name)) => {
                if tag == "scene" {
                    for c in root.children().filter(|c| c.is_element()) {
                        self.element(&doc, c, p, file)?;
                    }
                } else {
                    let before = self.objects[p].children.len();
                    self.included_root = true;
                    self.element(&doc, root, p, file)?;
                    if let (Some(n), Some(ch)) = (name, self.objects[p].children.get_mut(before)) {
                        ch.name = Some(n);
                    }
                }
            }
        }
        Ok(())
    }

    fn loc(&self, doc: &roxmltree::Document, n: roxmltree::Node, file: usize) -> Loc {
        let p = doc.text_pos_at(n.range().start);
        Loc {
            file,
            line: p.row,
            col: p.col,
        }
    }

    fn place(&self, loc: Loc) -> String {
        format!(
            "{}:{}:{}",
            self.files[loc.file].display(),
            loc.line,
            loc.col
        )
    }

    /// Applies `$name` substitution to an attribute value.
    fn substitute(&mut self, v: &str, loc: Loc, tag: &str) -> Result<String, SceneError> {
        if !v.contains('$') {
            return Ok(v.to_string());
        }
        let mut s = v.to_string();
        for p in &self.params {
            let mut pos = 0;
            while let Some(i) = s[pos..].find(&p.key) {
                let at = pos + i;
                if at > 0 && s.as_bytes()[at - 1] == b'\\' {
                    pos = at + p.key.len();
                } else {
                    s.replace_range(at..at + p.key.len(), &p.value);
                    pos = at + p.value.len();
                }
            }
        }
        let b = s.as_bytes();
        for (i, &c) in b.iter().enumerate() {
            if c == b'$' && (i == 0 || b[i - 1] != b'\\') {
                let name: String = s[i + 1..]
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                return Err(self.err(
                    loc,
                    &format!("<{tag}>"),
                    format!(
                        "undefined parameter ${name}: give it with -D {name}=VALUE or a <default name=\"{name}\" value=…/>"
                    ),
                ));
            }
        }
        Ok(s.replace("\\$", "$"))
    }

    fn attr(
        &mut self,
        n: roxmltree::Node,
        name: &str,
        loc: Loc,
    ) -> Result<Option<String>, SceneError> {
        match n.attribute(name) {
            None => Ok(None),
            Some(v) => self.substitute(v, loc, n.tag_name().name()).map(Some),
        }
    }

    fn need(&mut self, n: roxmltree::Node, name: &str, loc: Loc) -> Result<String, SceneError> {
        let tag = n.tag_name().name().to_string();
        self.attr(n, name, loc)?.ok_or_else(|| {
            self.err(
                loc,
                &format!("<{tag}>"),
                format!("missing attribute \"{name}\""),
            )
        })
    }

    /// Every attribute must be one of `required` or `optional`.
    fn check_attrs(
        &self,
        n: roxmltree::Node,
        loc: Loc,
        required: &[&str],
        optional: &[&str],
    ) -> Result<(), SceneError> {
        let tag = n.tag_name().name();
        for a in n.attributes() {
            if !required.contains(&a.name()) && !optional.contains(&a.name()) {
                let mut all: Vec<&str> = required.to_vec();
                all.extend_from_slice(optional);
                return Err(self.err(
                    loc,
                    &format!("<{tag}>"),
                    format!(
                        "unexpected attribute \"{}\" (expected {})",
                        a.name(),
                        all.join(", ")
                    ),
                ));
            }
        }
        for r in required {
            if n.attribute(*r).is_none() {
                return Err(self.err(
                    loc,
                    &format!("<{tag}>"),
                    format!("missing attribute \"{r}\""),
                ));
            }
        }
        Ok(())
    }

    fn prop_name(&mut self, n: roxmltree::Node, loc: Loc) -> Result<String, SceneError> {
        let name = self.need(n, "name", loc)?;
        Ok(if self.legacy {
            camel_to_underscore(&name)
        } else {
            name
        })
    }

    fn number(&self, s: &str, loc: Loc, tag: &str) -> Result<f64, SceneError> {
        let x: f64 = s
            .trim()
            .parse()
            .map_err(|_| self.err(loc, &format!("<{tag}>"), format!("\"{s}\" is not a number")))?;
        if !x.is_finite() || !(x as f32).is_finite() {
            return Err(self.err(
                loc,
                &format!("<{tag}>"),
                format!("{s} is not finite in single precision"),
            ));
        }
        Ok(x)
    }

    /// `value="x, y, z"` (or one number for all three), or `x`, `y`, `z` attributes defaulting to `dflt`.
    fn xyz(&mut self, n: roxmltree::Node, loc: Loc, dflt: f64) -> Result<DVec3, SceneError> {
        let tag = n.tag_name().name().to_string();
        if let Some(v) = self.attr(n, "value", loc)? {
            if n.attribute("x").is_some()
                || n.attribute("y").is_some()
                || n.attribute("z").is_some()
            {
                return Err(self.err(
                    loc,
                    &format!("<{tag}>"),
                    "give either value or x, y, z, not both",
                ));
            }
            return self.triple(&v, loc, &tag, true);
        }
        let mut out = DVec3::splat(dflt);
        for (i, a) in ["x", "y", "z"].iter().enumerate() {
            if let Some(s) = self.attr(n, a, loc)? {
                out[i] = self.number(&s, loc, &tag)?;
            }
        }
        Ok(out)
    }

    /// Three numbers, or (if `broadcast`) one number for all three.
    fn triple(&self, v: &str, loc: Loc, tag: &str, broadcast: bool) -> Result<DVec3, SceneError> {
        let t = tokens(v);
        match t.len() {
            1 if broadcast => Ok(DVec3::splat(self.number(t[0], loc, tag)?)),
            3 => Ok(DVec3::new(
                self.number(t[0], loc, tag)?,
                self.number(t[1], loc, tag)?,
                self.number(t[2], loc, tag)?,
            )),
            k => Err(self.err(
                loc,
                &format!("<{tag}>"),
                format!(
                    "expected {}3 numbers, got {k} in \"{v}\"",
                    if broadcast { "1 or " } else { "" }
                ),
            )),
        }
    }

    fn no_children(&self, n: roxmltree::Node, loc: Loc) -> Result<(), SceneError> {
        if let Some(c) = n.children().find(|c| c.is_element()) {
            return Err(self.err(
                loc,
                &format!("<{}>", n.tag_name().name()),
                format!(
                    "a property element cannot contain <{}>",
                    c.tag_name().name()
                ),
            ));
        }
        Ok(())
    }

    fn push_prop(&mut self, parent: usize, name: String, value: Value, loc: Loc) {
        let props = &mut self.objects[parent].props;
        // a later definition replaces an earlier one (Mitsuba's Properties::set)
        props.retain(|p| p.name != name);
        props.push(Property {
            name,
            value,
            loc,
            used: Cell::new(false),
        });
    }

    fn element(
        &mut self,
        doc: &roxmltree::Document,
        n: roxmltree::Node,
        parent: usize,
        file: usize,
    ) -> Result<(), SceneError> {
        let loc = self.loc(doc, n, file);
        let tag = n.tag_name().name().to_string();
        let is_typed_spectrum = tag == "spectrum" && n.attribute("type").is_some();
        if OBJECT_TAGS.contains(&tag.as_str()) || is_typed_spectrum {
            if tag == "scene" {
                return Err(self.err(loc, "<scene>", "a <scene> cannot be nested"));
            }
            // the root of an included file that is not a scene carries the version too
            let optional: &[&str] = if std::mem::take(&mut self.included_root) {
                &["id", "name", "version"]
            } else {
                &["id", "name"]
            };
            self.check_attrs(n, loc, &["type"], optional)?;
            let plugin = self.need(n, "type", loc)?;
            let id = self.attr(n, "id", loc)?;
            let name = match self.attr(n, "name", loc)? {
                Some(s) if self.legacy => Some(camel_to_underscore(&s)),
                o => o,
            };
            let idx = self.objects.len();
            if let Some(id) = &id {
                if let Some(&prev) = self.ids.get(id) {
                    let p = self.place(self.objects[prev].loc);
                    return Err(self.err(
                        loc,
                        &format!("<{tag} type=\"{plugin}\" id=\"{id}\">"),
                        format!("duplicate id \"{id}\" (first defined at {p})"),
                    ));
                }
                self.ids.insert(id.clone(), idx);
            }
            self.objects.push(Object {
                tag: if is_typed_spectrum {
                    "texture".into()
                } else {
                    tag.clone()
                },
                plugin,
                id,
                loc,
                props: Vec::new(),
                children: Vec::new(),
            });
            self.objects[parent].children.push(Child {
                name,
                target: idx,
                loc,
                used: Cell::new(false),
            });
            for c in n.children().filter(|c| c.is_element()) {
                self.element(doc, c, idx, file)?;
            }
            return Ok(());
        }
        match tag.as_str() {
            "default" => {
                self.check_attrs(n, loc, &["name", "value"], &[])?;
                let name = n.attribute("name").unwrap_or_default().to_string();
                let value = n.attribute("value").unwrap_or_default().to_string();
                if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                    return Err(self.err(
                        loc,
                        "<default>",
                        format!("invalid parameter name \"{name}\""),
                    ));
                }
                let key = format!("${name}");
                if !self.params.iter().any(|p| p.key == key) {
                    let at = self
                        .params
                        .iter()
                        .position(|p| p.key.len() < key.len())
                        .unwrap_or(self.params.len());
                    self.params.insert(at, Param { key, value });
                }
                self.no_children(n, loc)?;
            }
            "include" => {
                self.check_attrs(n, loc, &["filename"], &["name"])?;
                let f = self.need(n, "filename", loc)?;
                let name = self.attr(n, "name", loc)?;
                let base = self.files[file]
                    .parent()
                    .map(Path::to_path_buf)
                    .unwrap_or_default();
                let full = base.join(&f);
                if self.depth >= 16 {
                    return Err(self.err(
                        loc,
                        "<include>",
                        "includes nested more than 16 deep (a cycle?)",
                    ));
                }
                crate::scene_file::note_input(&full);
                let text = read_text(&full).map_err(|e| {
                    self.err(
                        loc,
                        "<include>",
                        format!("{}: {}", full.display(), e.message),
                    )
                })?;
                self.depth += 1;
                self.read_root(&text, &full, Some((parent, name)))?;
                self.depth -= 1;
            }
            "ref" => {
                self.check_attrs(n, loc, &["id"], &["name"])?;
                let id = self.need(n, "id", loc)?;
                let name = self.attr(n, "name", loc)?;
                let slot = self.objects[parent].children.len();
                self.objects[parent].children.push(Child {
                    name,
                    target: usize::MAX,
                    loc,
                    used: Cell::new(false),
                });
                self.refs.push((parent, slot, id, loc));
                self.no_children(n, loc)?;
            }
            "alias" => {
                self.check_attrs(n, loc, &["id", "as"], &[])?;
                let (src, dst) = (self.need(n, "id", loc)?, self.need(n, "as", loc)?);
                let Some(&t) = self.ids.get(&src) else {
                    return Err(self.err(
                        loc,
                        "<alias>",
                        format!("no object has id \"{src}\" (declare it before the alias)"),
                    ));
                };
                if self.ids.insert(dst.clone(), t).is_some() {
                    return Err(self.err(loc, "<alias>", format!("duplicate id \"{dst}\"")));
                }
            }
            "path" => {
                return Err(self.err(
                    loc,
                    "<path>",
                    "search paths are not supported: file names are relative to the scene file",
                ));
            }
            "float" | "integer" | "boolean" | "string" => {
                self.check_attrs(n, loc, &["name", "value"], &[])?;
                let name = self.prop_name(n, loc)?;
                let v = self.need(n, "value", loc)?;
                let value = match tag.as_str() {
                    "float" => Value::Float(self.number(&v, loc, &tag)?),
                    "integer" => Value::Integer(v.trim().parse().map_err(|_| {
                        self.err(loc, "<integer>", format!("\"{v}\" is not an integer"))
                    })?),
                    "boolean" => Value::Boolean(match v.trim().to_ascii_lowercase().as_str() {
                        "true" => true,
                        "false" => false,
                        _ => {
                            return Err(self.err(
                                loc,
                                "<boolean>",
                                format!("\"{v}\" is not true or false"),
                            ))
                        }
                    }),
                    _ => Value::String(v),
                };
                self.no_children(n, loc)?;
                self.push_prop(parent, name, value, loc);
            }
            "point" | "vector" => {
                self.check_attrs(n, loc, &["name"], &["value", "x", "y", "z"])?;
                let name = self.prop_name(n, loc)?;
                let has_all = n.attribute("value").is_some()
                    || (n.attribute("x").is_some()
                        && n.attribute("y").is_some()
                        && n.attribute("z").is_some());
                if !has_all {
                    return Err(self.err(
                        loc,
                        &format!("<{tag}>"),
                        "give value=\"x, y, z\" or all of x, y, z",
                    ));
                }
                let v = self.xyz(n, loc, 0.0)?;
                self.no_children(n, loc)?;
                self.push_prop(parent, name, Value::Vector(v), loc);
            }
            "rgb" | "srgb" | "color" => {
                self.check_attrs(n, loc, &["name", "value"], &[])?;
                let name = self.prop_name(n, loc)?;
                let v = self.need(n, "value", loc)?;
                let mut c = if tag == "srgb" && v.trim_start().starts_with('#') {
                    let h = v.trim().trim_start_matches('#');
                    let bad = || self.err(loc, "<srgb>", format!("\"{v}\" is not #rrggbb"));
                    if h.len() != 6 {
                        return Err(bad());
                    }
                    let ch = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).map_err(|_| bad());
                    DVec3::new(ch(0)? as f64, ch(2)? as f64, ch(4)? as f64) / 255.0
                } else {
                    self.triple(&v, loc, &tag, true)?
                };
                if tag == "srgb" {
                    c = DVec3::new(
                        srgb_to_linear(c.x),
                        srgb_to_linear(c.y),
                        srgb_to_linear(c.z),
                    );
                }
                self.no_children(n, loc)?;
                self.push_prop(parent, name, Value::Rgb(c), loc);
            }
            "spectrum" => {
                self.check_attrs(n, loc, &["name"], &["value", "filename"])?;
                let name = self.prop_name(n, loc)?;
                if n.attribute("filename").is_some() {
                    return Err(self.err(
                        loc,
                        "<spectrum>",
                        "spectra from files are not supported: veach renders in RGB; give a constant \
                         value or an <rgb>",
                    ));
                }
                let v = self.need(n, "value", loc)?;
                let t = tokens(&v);
                if t.len() != 1 || t[0].contains(':') {
                    return Err(self.err(
                        loc,
                        "<spectrum>",
                        format!(
                            "\"{v}\": only a constant spectrum (one number) is supported: veach renders \
                             in RGB; give an <rgb> instead"
                        ),
                    ));
                }
                let x = self.number(t[0], loc, &tag)?;
                self.no_children(n, loc)?;
                self.push_prop(parent, name, Value::Spectrum(x), loc);
            }
            "transform" | "animation" => {
                if tag == "animation" {
                    return Err(self.err(
                        loc,
                        "<animation>",
                        "animated transforms are not supported",
                    ));
                }
                self.check_attrs(n, loc, &["name"], &[])?;
                let name = self.prop_name(n, loc)?;
                let mut m = DMat4::IDENTITY;
                for c in n.children().filter(|c| c.is_element()) {
                    let cl = self.loc(doc, c, file);
                    let op = self.transform_op(c, cl)?;
                    m = op * m;
                }
                self.push_prop(parent, name, Value::Transform(m), loc);
            }
            "translate" | "rotate" | "scale" | "matrix" | "lookat" => {
                return Err(self.err(
                    loc,
                    &format!("<{tag}>"),
                    "a transform operation must sit inside <transform>",
                ));
            }
            other => {
                return Err(self.err(
                    loc,
                    &format!("<{other}>"),
                    "unknown element: expected an object (shape, bsdf, emitter, sensor, film, sampler, \
                     integrator, texture, rfilter) or a property (float, integer, boolean, string, point, \
                     vector, rgb, srgb, spectrum, transform), default, include or ref",
                ));
            }
        }
        Ok(())
    }

    /// One operation inside `<transform>`, as a matrix (Mitsuba's `parse_transform_node`).
    fn transform_op(&mut self, c: roxmltree::Node, loc: Loc) -> Result<DMat4, SceneError> {
        let tag = c.tag_name().name().to_string();
        self.no_children(c, loc)?;
        let what = format!("<{tag}>");
        match tag.as_str() {
            "translate" => {
                self.check_attrs(c, loc, &[], &["value", "x", "y", "z"])?;
                Ok(transform::translate(self.xyz(c, loc, 0.0)?))
            }
            "scale" => {
                self.check_attrs(c, loc, &[], &["value", "x", "y", "z"])?;
                Ok(transform::scale(self.xyz(c, loc, 1.0)?))
            }
            "rotate" => {
                self.check_attrs(c, loc, &["angle"], &["value", "x", "y", "z"])?;
                let axis = self.xyz(c, loc, 0.0)?;
                let a = self.need(c, "angle", loc)?;
                let angle = self.number(&a, loc, &tag)?;
                transform::rotate(axis, angle)
                    .ok_or_else(|| self.err(loc, &what, "the rotation axis is zero"))
            }
            "matrix" => {
                self.check_attrs(c, loc, &["value"], &[])?;
                let v = self.need(c, "value", loc)?;
                let t = tokens(&v);
                if t.len() != 16 && t.len() != 9 {
                    return Err(self.err(
                        loc,
                        &what,
                        format!("a matrix has 16 (4×4) or 9 (3×3) numbers, got {}", t.len()),
                    ));
                }
                let mut vals = Vec::with_capacity(t.len());
                for x in &t {
                    vals.push(self.number(x, loc, &tag)?);
                }
                Ok(transform::matrix_row_major(&vals))
            }
            "lookat" => {
                self.check_attrs(c, loc, &["origin", "target"], &["up"])?;
                let o = self.need(c, "origin", loc)?;
                let t = self.need(c, "target", loc)?;
                let origin = self.triple(&o, loc, &tag, false)?;
                let target = self.triple(&t, loc, &tag, false)?;
                let up = match self.attr(c, "up", loc)? {
                    Some(u) if !u.trim().is_empty() => self.triple(&u, loc, &tag, false)?,
                    _ => DVec3::ZERO,
                };
                transform::look_at(origin, target, up).ok_or_else(|| {
                    self.err(
                        loc,
                        &what,
                        "invalid lookat: origin equals target, or up is parallel to the viewing direction",
                    )
                })
            }
            other => Err(self.err(
                loc,
                &format!("<{other}>"),
                "unexpected element inside <transform>: expected translate, rotate, scale, matrix or lookat",
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camel_case_upgrade_matches_mitsuba() {
        assert_eq!(camel_to_underscore("toWorld"), "to_world");
        assert_eq!(camel_to_underscore("intIOR"), "int_ior");
        assert_eq!(camel_to_underscore("sampleCount"), "sample_count");
        assert_eq!(camel_to_underscore("fov"), "fov");
    }

    #[test]
    fn tokens_accept_commas_and_spaces() {
        assert_eq!(tokens("1, 2 3,4"), vec!["1", "2", "3", "4"]);
    }
}
