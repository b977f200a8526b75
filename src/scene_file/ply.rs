//! PLY ("Polygon File Format", Greg Turk, Stanford 1994) triangle meshes, read by hand. The format as
//! documented by Paul Bourke (<https://paulbourke.net/dataformats/ply/>):
//!
//! - a text header: the line `ply`, one `format ascii|binary_little_endian|binary_big_endian 1.0` line,
//!   `element NAME COUNT` lines each followed by its `property TYPE NAME` and
//!   `property list COUNT_TYPE ITEM_TYPE NAME` lines, `comment` / `obj_info` lines anywhere, and
//!   `end_header`. The header ends at the first `end_header` line and its line ending (`\n` or `\r\n`),
//!   as in rply and Mitsuba: binary data starts right after it.
//! - then the elements in header order, each `COUNT` times, each its properties in header order. In
//!   binary, scalars are packed without padding; a list is its count followed by that many items.
//!
//! Types: `char uchar short ushort int uint float double` and their aliases `int8 uint8 int16 uint16 int32
//! uint32 float32 float64`, plus Mitsuba's unofficial `long ulong half` (aliases `int64 uint64 float16`).
//!
//! What veach reads: element `vertex` with `x y z` (required), `nx ny nz` (all three or none) and texture
//! coordinates under the first complete pair of `u v`, `s t`, `texture_u texture_v`, `texture_s
//! texture_t` (stored as in the file); element `face` with a list `vertex_indices` (or `vertex_index`) of
//! an integer type. Polygons with n > 3 vertices become a fan (v0, v_i, v_i+1); a face with fewer than 3
//! vertices is an error (the caller has no channel for a count of dropped faces, and such a file is
//! broken). Every other element and property is skipped.
//!
//! ASCII bodies are read one element per line (blank lines skipped): a line with too few or too many
//! values is an error, as is text after the last element (Mitsuba rejects trailing tokens too). Bytes
//! after the last element of a binary file are ignored.
//!
//! Robustness: errors name the place (`header line N`, or `element `vertex` number i` — counting from 0 —
//! with the property and the line or byte offset) and the problem; nothing is preallocated from a count
//! beyond what the remaining bytes can hold; every loop consumes input, except skipping elements without
//! properties, which takes no time at all.
use crate::geometry::Mesh;
use glam::{Vec2, Vec3};
use std::path::Path;

/// Loads a PLY mesh. Errors are plain messages; the caller adds the file name.
pub fn load_ply(path: &Path) -> Result<Mesh, String> {
    if !path.is_file() {
        return Err(if path.exists() {
            "not a file".into()
        } else {
            "no such file".into()
        });
    }
    let data = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    parse_ply(&data)
}

/// Parses the bytes of a PLY file (see the module documentation).
pub fn parse_ply(data: &[u8]) -> Result<Mesh, String> {
    let header = parse_header(data)?;
    let body = &data[header.body_start..];
    match header.format {
        Format::Ascii => read_body(
            &mut Ascii {
                data: body,
                pos: 0,
                line: header.lines,
                cur: &[],
            },
            &header,
        ),
        Format::BinaryLe => read_body(
            &mut Binary {
                data: body,
                pos: 0,
                base: header.body_start,
                big: false,
            },
            &header,
        ),
        Format::BinaryBe => read_body(
            &mut Binary {
                data: body,
                pos: 0,
                base: header.body_start,
                big: true,
            },
            &header,
        ),
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F16,
    F32,
    F64,
}

impl Scalar {
    fn from_name(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "long" | "int64" => Scalar::I64,
            "ulong" | "uint64" => Scalar::U64,
            "half" | "float16" => Scalar::F16,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 | Scalar::F16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }

    fn is_int(self) -> bool {
        !matches!(self, Scalar::F16 | Scalar::F32 | Scalar::F64)
    }

    /// Range of an integer type (as i128, which holds every one of them).
    fn int_range(self) -> (i128, i128) {
        match self {
            Scalar::I8 => (i8::MIN as i128, i8::MAX as i128),
            Scalar::U8 => (0, u8::MAX as i128),
            Scalar::I16 => (i16::MIN as i128, i16::MAX as i128),
            Scalar::U16 => (0, u16::MAX as i128),
            Scalar::I32 => (i32::MIN as i128, i32::MAX as i128),
            Scalar::U32 => (0, u32::MAX as i128),
            Scalar::I64 => (i64::MIN as i128, i64::MAX as i128),
            Scalar::U64 => (0, u64::MAX as i128),
            Scalar::F16 | Scalar::F32 | Scalar::F64 => (0, 0),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Scalar::I8 => "char",
            Scalar::U8 => "uchar",
            Scalar::I16 => "short",
            Scalar::U16 => "ushort",
            Scalar::I32 => "int",
            Scalar::U32 => "uint",
            Scalar::I64 => "long",
            Scalar::U64 => "ulong",
            Scalar::F16 => "half",
            Scalar::F32 => "float",
            Scalar::F64 => "double",
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
    /// header line of the `element` keyword
    line: usize,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Format {
    Ascii,
    BinaryLe,
    BinaryBe,
}

#[derive(Debug)]
struct Header {
    format: Format,
    elements: Vec<Element>,
    /// byte offset of the first byte after `end_header` and its line ending
    body_start: usize,
    /// number of header lines (the body's first line is `lines + 1`)
    lines: usize,
}

fn parse_header(data: &[u8]) -> Result<Header, String> {
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        if pos >= data.len() {
            return Err(if line_no == 0 {
                "not a PLY file: the file is empty".into()
            } else {
                format!("the header has no `end_header` line (the file ends after header line {line_no})")
            });
        }
        let end = data[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(data.len(), |e| pos + e);
        let raw = &data[pos..end];
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        pos = (end + 1).min(data.len());
        line_no += 1;
        let here = |msg: String| format!("header line {line_no}: {msg}");

        if line_no == 1 {
            if raw.trim_ascii() != b"ply" {
                return Err("not a PLY file: it does not start with the line `ply`".into());
            }
            continue;
        }
        // comments may hold any bytes; everything else must be ASCII text
        let first = raw
            .split(|b| b.is_ascii_whitespace())
            .find(|t| !t.is_empty())
            .unwrap_or(b"");
        if first == b"comment" || first == b"obj_info" {
            continue;
        }
        let Ok(text) = std::str::from_utf8(raw) else {
            return Err(here("not text (bytes that are not UTF-8)".into()));
        };
        if !text.is_ascii() {
            return Err(here("non-ASCII characters outside a comment".into()));
        }
        let toks: Vec<&str> = text.split_ascii_whitespace().collect();
        match toks.as_slice() {
            [] => continue,
            ["end_header"] => {
                let Some(format) = format else {
                    return Err(here("`end_header` before any `format` line".into()));
                };
                return Ok(Header {
                    format,
                    elements,
                    body_start: pos,
                    lines: line_no,
                });
            }
            ["end_header", ..] => return Err(here("extra words after `end_header`".into())),
            ["format", rest @ ..] => {
                if format.is_some() {
                    return Err(here("a second `format` line".into()));
                }
                let [f, version] = rest else {
                    return Err(here(
                        "expected `format ascii|binary_little_endian|binary_big_endian 1.0`".into(),
                    ));
                };
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::BinaryLe,
                    "binary_big_endian" => Format::BinaryBe,
                    other => {
                        return Err(here(format!(
                        "unknown format `{other}` (expected ascii, binary_little_endian or binary_big_endian)"
                    )))
                    }
                });
                if *version != "1.0" {
                    return Err(here(format!(
                        "unsupported format version `{version}` (expected 1.0)"
                    )));
                }
            }
            ["element", rest @ ..] => {
                let [name, count] = rest else {
                    return Err(here("expected `element NAME COUNT`".into()));
                };
                let count: u64 = count.parse().map_err(|_| {
                    here(format!(
                        "element count `{count}` is not a non-negative integer"
                    ))
                })?;
                if (*name == "vertex" || *name == "face")
                    && elements.iter().any(|e| e.name == *name)
                {
                    return Err(here(format!("a second `{name}` element")));
                }
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                    line: line_no,
                });
            }
            ["property", rest @ ..] => {
                let Some(el) = elements.last_mut() else {
                    return Err(here("`property` before any `element`".into()));
                };
                let ty = |t: &str| {
                    Scalar::from_name(t).ok_or_else(|| here(format!("unknown type `{t}`")))
                };
                let (name, kind) = match rest {
                    ["list", count, item, name] => {
                        let (count, item) = (ty(count)?, ty(item)?);
                        if !count.is_int() {
                            return Err(here(format!(
                                "the count type of list `{name}` must be an integer type, not `{}`",
                                count.name()
                            )));
                        }
                        (name, Kind::List { count, item })
                    }
                    ["list", ..] => {
                        return Err(here(
                            "expected `property list COUNT_TYPE ITEM_TYPE NAME`".into(),
                        ))
                    }
                    [t, name] => (name, Kind::Scalar(ty(t)?)),
                    _ => return Err(here("expected `property TYPE NAME`".into())),
                };
                if el.props.iter().any(|p| p.name == *name) {
                    return Err(here(format!(
                        "a second property `{name}` in element `{}`",
                        el.name
                    )));
                }
                el.props.push(Property {
                    name: name.to_string(),
                    kind,
                });
            }
            ["ply", ..] => return Err(here("a second `ply` line".into())),
            [word, ..] => {
                let shown: String = word.chars().take(40).collect();
                return Err(here(format!("unknown keyword `{shown}`")));
            }
        }
    }
}

/// What a property of a read element is used for.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Role {
    Skip,
    /// component 0..3 of the position
    Pos(usize),
    Normal(usize),
    Uv(usize),
    Indices,
}

fn find(el: &Element, name: &str) -> Option<usize> {
    el.props.iter().position(|p| p.name == name)
}

/// Roles of the vertex element's properties; checks that x, y, z exist and are scalars.
fn vertex_roles(el: &Element) -> Result<(Vec<Role>, bool, bool), String> {
    let at = |msg: String| format!("element `vertex` (header line {}): {msg}", el.line);
    let mut roles = vec![Role::Skip; el.props.len()];
    let scalar = |i: usize| -> Result<usize, String> {
        match el.props[i].kind {
            Kind::Scalar(_) => Ok(i),
            Kind::List { .. } => Err(at(format!(
                "property `{}` must be a scalar, not a list",
                el.props[i].name
            ))),
        }
    };
    for (c, n) in ["x", "y", "z"].iter().enumerate() {
        let i = find(el, n).ok_or_else(|| at(format!("no property `{n}`")))?;
        roles[scalar(i)?] = Role::Pos(c);
    }
    let normals: Vec<Option<usize>> = ["nx", "ny", "nz"].iter().map(|n| find(el, n)).collect();
    let has_normals = normals.iter().all(Option::is_some);
    if has_normals {
        for (c, i) in normals.iter().enumerate() {
            roles[scalar(i.unwrap_or_default())?] = Role::Normal(c);
        }
    } else if let Some(c) = normals.iter().position(Option::is_some) {
        let missing: Vec<&str> = ["nx", "ny", "nz"]
            .iter()
            .zip(&normals)
            .filter(|(_, i)| i.is_none())
            .map(|(n, _)| *n)
            .collect();
        return Err(at(format!(
            "has normal component `{}` but no `{}`",
            ["nx", "ny", "nz"][c],
            missing.join("`, `")
        )));
    }
    let mut has_uvs = false;
    for (u, v) in [
        ("u", "v"),
        ("s", "t"),
        ("texture_u", "texture_v"),
        ("texture_s", "texture_t"),
    ] {
        if let (Some(iu), Some(iv)) = (find(el, u), find(el, v)) {
            roles[scalar(iu)?] = Role::Uv(0);
            roles[scalar(iv)?] = Role::Uv(1);
            has_uvs = true;
            break;
        }
    }
    Ok((roles, has_normals, has_uvs))
}

fn face_roles(el: &Element) -> Result<Vec<Role>, String> {
    let at = |msg: String| format!("element `face` (header line {}): {msg}", el.line);
    let i = find(el, "vertex_indices")
        .or_else(|| find(el, "vertex_index"))
        .ok_or_else(|| at("no list property `vertex_indices` (or `vertex_index`)".into()))?;
    match el.props[i].kind {
        Kind::List { item, .. } if item.is_int() => {}
        Kind::List { item, .. } => {
            return Err(at(format!(
                "`{}` must hold an integer type, not `{}`",
                el.props[i].name,
                item.name()
            )))
        }
        Kind::Scalar(_) => return Err(at(format!("`{}` must be a list", el.props[i].name))),
    }
    let mut roles = vec![Role::Skip; el.props.len()];
    roles[i] = Role::Indices;
    Ok(roles)
}

/// The body of a PLY file, element by element: ASCII (one element per line) or binary.
trait Body {
    /// Moves to the start of the next element.
    fn begin(&mut self) -> Result<(), String>;
    /// Checks the element is complete (ASCII: nothing left on its line).
    fn end(&mut self) -> Result<(), String>;
    /// Reads one scalar. Integer types give exact integers.
    fn scalar(&mut self, ty: Scalar) -> Result<f64, String>;
    /// Reads a list's count, checked against what is left of the input (binary).
    fn list_len(&mut self, count: Scalar, item: Scalar) -> Result<u64, String>;
    fn skip(&mut self, ty: Scalar, n: u64) -> Result<(), String>;
    /// Skips `count` elements whose properties are all scalars of `size` bytes in total, in O(1) when
    /// the encoding allows it; returns false when it does not (ASCII).
    fn skip_fixed(&mut self, count: u64, size: usize) -> Result<bool, String>;
    /// A position (line or byte offset) for error messages, cheap to take.
    fn place(&self) -> usize;
    fn describe(&self, pos: usize) -> String;
    /// Bytes left: bounds every preallocation.
    fn remaining(&self) -> usize;
    /// Fewest bytes an element with these properties can take (for preallocation bounds).
    fn min_size(&self, props: &[Property]) -> usize;
    /// Checks nothing but whitespace or padding is left.
    fn finish(&mut self) -> Result<(), String>;
}

struct Binary<'a> {
    data: &'a [u8],
    pos: usize,
    /// offset of `data` in the file, for messages
    base: usize,
    big: bool,
}

/// The first N bytes of `b` in little-endian order (reversed when the file is big-endian).
fn le<const N: usize>(b: &[u8], big: bool) -> [u8; N] {
    let mut a = [0u8; N];
    a.copy_from_slice(&b[..N]);
    if big {
        a.reverse();
    }
    a
}

/// IEEE 754 binary16 to f64 (exact).
fn half_to_f64(h: u16) -> f64 {
    let sign = if h >> 15 == 1 { -1.0 } else { 1.0 };
    let exp = ((h >> 10) & 0x1f) as i32;
    let frac = (h & 0x3ff) as f64;
    match exp {
        0 => sign * frac * 2f64.powi(-24),
        31 if frac == 0.0 => sign * f64::INFINITY,
        31 => f64::NAN,
        e => sign * (1.0 + frac / 1024.0) * 2f64.powi(e - 15),
    }
}

impl Binary<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        if self.data.len() - self.pos < n {
            return Err(format!(
                "the file ends here: {} byte(s) needed, {} left (truncated, or the header's counts are wrong)",
                n,
                self.data.len() - self.pos
            ));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
}

impl Body for Binary<'_> {
    fn begin(&mut self) -> Result<(), String> {
        Ok(())
    }

    fn end(&mut self) -> Result<(), String> {
        Ok(())
    }

    fn scalar(&mut self, ty: Scalar) -> Result<f64, String> {
        let big = self.big;
        let b = self.take(ty.size())?;
        Ok(match ty {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => i16::from_le_bytes(le(b, big)) as f64,
            Scalar::U16 => u16::from_le_bytes(le(b, big)) as f64,
            Scalar::I32 => i32::from_le_bytes(le(b, big)) as f64,
            Scalar::U32 => u32::from_le_bytes(le(b, big)) as f64,
            Scalar::I64 => i64::from_le_bytes(le(b, big)) as f64,
            Scalar::U64 => u64::from_le_bytes(le(b, big)) as f64,
            Scalar::F16 => half_to_f64(u16::from_le_bytes(le(b, big))),
            Scalar::F32 => f32::from_le_bytes(le(b, big)) as f64,
            Scalar::F64 => f64::from_le_bytes(le(b, big)),
        })
    }

    fn list_len(&mut self, count: Scalar, item: Scalar) -> Result<u64, String> {
        let n = self.scalar(count)?;
        if n < 0.0 {
            return Err(format!("negative list length {n}"));
        }
        let left = self.data.len() - self.pos;
        if n * item.size() as f64 > left as f64 {
            return Err(format!(
                "a list of {n} {} value(s) runs past the end of the file ({left} byte(s) left)",
                item.name()
            ));
        }
        Ok(n as u64)
    }

    fn skip(&mut self, ty: Scalar, n: u64) -> Result<(), String> {
        let bytes = (n as u128) * ty.size() as u128;
        let left = self.data.len() - self.pos;
        if bytes > left as u128 {
            return Err(format!(
                "the file ends here: {bytes} byte(s) needed, {left} left (truncated, or the header's counts are wrong)"
            ));
        }
        self.pos += bytes as usize;
        Ok(())
    }

    fn skip_fixed(&mut self, count: u64, size: usize) -> Result<bool, String> {
        self.skip(
            Scalar::U8,
            (count as u128 * size as u128).min(u64::MAX as u128) as u64,
        )?;
        Ok(true)
    }

    fn place(&self) -> usize {
        self.pos
    }

    fn describe(&self, pos: usize) -> String {
        format!("byte offset {}", self.base + pos)
    }

    fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    fn min_size(&self, props: &[Property]) -> usize {
        props
            .iter()
            .map(|p| match p.kind {
                Kind::Scalar(t) => t.size(),
                Kind::List { count, .. } => count.size(),
            })
            .sum()
    }

    fn finish(&mut self) -> Result<(), String> {
        Ok(())
    }
}

struct Ascii<'a> {
    data: &'a [u8],
    /// start of the next line
    pos: usize,
    /// file line number of `cur`
    line: usize,
    /// what is left of the current line
    cur: &'a [u8],
}

impl<'a> Ascii<'a> {
    /// The next non-blank line, or None at the end.
    fn next_line(&mut self) -> Option<&'a [u8]> {
        while self.pos < self.data.len() {
            let end = self.data[self.pos..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(self.data.len(), |e| self.pos + e);
            let l = &self.data[self.pos..end];
            self.pos = (end + 1).min(self.data.len());
            self.line += 1;
            if !l.trim_ascii().is_empty() {
                return Some(l);
            }
        }
        None
    }

    fn token(&mut self) -> Option<&'a [u8]> {
        let s = self.cur.trim_ascii_start();
        if s.is_empty() {
            self.cur = s;
            return None;
        }
        let n = s
            .iter()
            .position(|b| b.is_ascii_whitespace())
            .unwrap_or(s.len());
        self.cur = &s[n..];
        Some(&s[..n])
    }

    fn need(&mut self) -> Result<&'a [u8], String> {
        self.token()
            .ok_or_else(|| "the line ends early: a value is missing".to_string())
    }
}

fn shown(t: &[u8]) -> String {
    let s = String::from_utf8_lossy(&t[..t.len().min(40)]).into_owned();
    if t.len() > 40 {
        s + "…"
    } else {
        s
    }
}

impl Body for Ascii<'_> {
    fn begin(&mut self) -> Result<(), String> {
        self.cur = self.next_line().ok_or_else(|| {
            "the file ends before this element (truncated, or the header's counts are wrong)"
                .to_string()
        })?;
        Ok(())
    }

    fn end(&mut self) -> Result<(), String> {
        match self.token() {
            None => Ok(()),
            Some(t) => Err(format!(
                "extra value `{}` on the line (the header declares fewer properties)",
                shown(t)
            )),
        }
    }

    fn scalar(&mut self, ty: Scalar) -> Result<f64, String> {
        let t = self.need()?;
        let text = std::str::from_utf8(t).ok();
        if ty.is_int() {
            let v: i128 = text
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| format!("`{}` is not an integer (type {})", shown(t), ty.name()))?;
            let (lo, hi) = ty.int_range();
            if v < lo || v > hi {
                return Err(format!("{v} is out of range for type {}", ty.name()));
            }
            Ok(v as f64)
        } else {
            let bad = || format!("`{}` is not a number (type {})", shown(t), ty.name());
            let s = text.ok_or_else(bad)?;
            match ty {
                // parse at the declared precision: "0.1" as a float is the f32 nearest 0.1
                Scalar::F32 | Scalar::F16 => s.parse::<f32>().map(f64::from).map_err(|_| bad()),
                _ => s.parse::<f64>().map_err(|_| bad()),
            }
        }
    }

    fn list_len(&mut self, count: Scalar, _item: Scalar) -> Result<u64, String> {
        let n = self.scalar(count)?;
        if n < 0.0 {
            return Err(format!("negative list length {n}"));
        }
        Ok(n as u64)
    }

    fn skip(&mut self, _ty: Scalar, n: u64) -> Result<(), String> {
        for _ in 0..n {
            self.need()?;
        }
        Ok(())
    }

    fn skip_fixed(&mut self, _count: u64, _size: usize) -> Result<bool, String> {
        Ok(false)
    }

    fn place(&self) -> usize {
        self.line
    }

    fn describe(&self, line: usize) -> String {
        format!("line {line}")
    }

    fn remaining(&self) -> usize {
        self.data.len() - self.pos + self.cur.len()
    }

    fn min_size(&self, props: &[Property]) -> usize {
        // a one-digit value and a separator each
        2 * props.len()
    }

    fn finish(&mut self) -> Result<(), String> {
        match self.next_line() {
            None => Ok(()),
            Some(l) => Err(format!(
                "line {}: text after the last element: `{}`",
                self.line,
                shown(l.trim_ascii())
            )),
        }
    }
}

fn read_body<B: Body>(b: &mut B, h: &Header) -> Result<Mesh, String> {
    let vertex = h
        .elements
        .iter()
        .find(|e| e.name == "vertex")
        .ok_or("the header has no `vertex` element")?;
    let face = h
        .elements
        .iter()
        .find(|e| e.name == "face")
        .ok_or("the header has no `face` element (a point cloud is not a mesh)")?;
    let (vroles, has_normals, has_uvs) = vertex_roles(vertex)?;
    let froles = face_roles(face)?;
    if vertex.count > u32::MAX as u64 {
        return Err(format!(
            "element `vertex` (header line {}): {} vertices, more than 32-bit indices can address",
            vertex.line, vertex.count
        ));
    }
    let nverts = vertex.count;

    let mut mesh = Mesh::default();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let mut poly: Vec<u32> = Vec::new();
    for el in &h.elements {
        let roles: &[Role] = match el.name.as_str() {
            "vertex" => &vroles,
            "face" => &froles,
            _ => &[],
        };
        let is_vertex = el.name == "vertex";
        if roles.is_empty() {
            if el.props.is_empty() {
                continue;
            }
            if el.props.iter().all(|p| matches!(p.kind, Kind::Scalar(_))) {
                let size = b.min_size(&el.props);
                let start = b.place();
                let done = b.skip_fixed(el.count, size).map_err(|m| {
                    format!(
                        "element `{}` ({} of {size} byte(s) each, from {}): {m}",
                        el.name,
                        el.count,
                        b.describe(start)
                    )
                })?;
                if done {
                    continue;
                }
            }
        }
        // bounded preallocation: never more elements than the bytes left can hold
        let cap =
            (el.count as u128).min((b.remaining() / b.min_size(&el.props).max(1)) as u128) as usize;
        if is_vertex {
            mesh.positions.reserve(cap);
            if has_normals {
                normals.reserve(cap);
            }
            if has_uvs {
                uvs.reserve(cap);
            }
        } else if el.name == "face" {
            mesh.indices.reserve(cap);
        }
        for i in 0..el.count {
            let fail = |b: &B, at: usize, prop: Option<&str>, msg: String| -> String {
                let p = prop.map_or(String::new(), |p| format!(", property `{p}`"));
                format!(
                    "element `{}` number {i}{p} ({}): {msg}",
                    el.name,
                    b.describe(at)
                )
            };
            let at = b.place();
            b.begin().map_err(|m| fail(b, at, None, m))?;
            let (mut p, mut n, mut uv) = ([0f32; 3], [0f32; 3], [0f32; 2]);
            for (k, prop) in el.props.iter().enumerate() {
                let role = roles.get(k).copied().unwrap_or(Role::Skip);
                let at = b.place();
                let err = |b: &B, m: String| fail(b, at, Some(&prop.name), m);
                match (prop.kind, role) {
                    (Kind::Scalar(t), Role::Skip) => b.skip(t, 1).map_err(|m| err(b, m))?,
                    (Kind::List { count, item }, Role::Skip) => {
                        let len = b.list_len(count, item).map_err(|m| err(b, m))?;
                        b.skip(item, len).map_err(|m| err(b, m))?;
                    }
                    (Kind::Scalar(t), r) => {
                        let v = b.scalar(t).map_err(|m| err(b, m))? as f32;
                        if !v.is_finite() {
                            return Err(err(b, format!("value {v} is not finite")));
                        }
                        match r {
                            Role::Pos(c) => p[c] = v,
                            Role::Normal(c) => n[c] = v,
                            Role::Uv(c) => uv[c] = v,
                            _ => {}
                        }
                    }
                    (Kind::List { count, item }, _) => {
                        let len = b.list_len(count, item).map_err(|m| err(b, m))?;
                        if len < 3 {
                            return Err(err(
                                b,
                                format!("a face needs at least 3 vertices, this one has {len}"),
                            ));
                        }
                        poly.clear();
                        for _ in 0..len {
                            // the place of the index itself, not of its list
                            let at = b.place();
                            let err = |b: &B, m: String| fail(b, at, Some(&prop.name), m);
                            let v = b.scalar(item).map_err(|m| err(b, m))?;
                            if v < 0.0 || v >= nverts as f64 {
                                return Err(err(
                                    b,
                                    format!(
                                        "vertex index {v} is out of range (the file has {nverts} vertices)"
                                    ),
                                ));
                            }
                            poly.push(v as u32);
                        }
                        for w in 1..poly.len() - 1 {
                            mesh.indices.push([poly[0], poly[w], poly[w + 1]]);
                        }
                    }
                }
            }
            b.end().map_err(|m| fail(b, b.place(), None, m))?;
            if is_vertex {
                mesh.positions.push(Vec3::from(p));
                if has_normals {
                    normals.push(Vec3::from(n));
                }
                if has_uvs {
                    uvs.push(Vec2::from(uv));
                }
            }
        }
    }
    b.finish()?;
    if has_normals {
        mesh.normals = Some(normals);
    }
    if has_uvs {
        mesh.uvs = Some(uvs);
    }
    if mesh.indices.is_empty() {
        return Err("the PLY file contains no faces".into());
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_type_name_and_alias_has_its_size() {
        let cases = [
            ("char", 1),
            ("int8", 1),
            ("uchar", 1),
            ("uint8", 1),
            ("short", 2),
            ("int16", 2),
            ("ushort", 2),
            ("uint16", 2),
            ("int", 4),
            ("int32", 4),
            ("uint", 4),
            ("uint32", 4),
            ("float", 4),
            ("float32", 4),
            ("double", 8),
            ("float64", 8),
            ("long", 8),
            ("ulong", 8),
            ("half", 2),
        ];
        for (name, size) in cases {
            assert_eq!(
                Scalar::from_name(name).map(Scalar::size),
                Some(size),
                "{name}"
            );
        }
        assert_eq!(Scalar::from_name("flaot"), None);
        assert!(!Scalar::from_name("float32").unwrap().is_int());
        assert!(Scalar::from_name("uint16").unwrap().is_int());
    }

    #[test]
    fn half_floats_decode_exactly() {
        // IEEE 754 binary16 bit patterns, from the standard's layout (1 sign, 5 exponent, 10 fraction)
        assert_eq!(half_to_f64(0x3c00), 1.0);
        assert_eq!(half_to_f64(0xc000), -2.0);
        assert_eq!(half_to_f64(0x3555), 0.333251953125);
        assert_eq!(half_to_f64(0x0001), 2f64.powi(-24));
        assert_eq!(half_to_f64(0x7bff), 65504.0);
        assert_eq!(half_to_f64(0x7c00), f64::INFINITY);
        assert!(half_to_f64(0x7e00).is_nan());
    }

    #[test]
    fn header_ends_at_the_first_end_header_and_its_line_ending() {
        let lf = b"ply\nformat binary_little_endian 1.0\nend_header\n\r\nrest";
        assert_eq!(parse_header(lf).unwrap().body_start, lf.len() - 6);
        let crlf = b"ply\r\nformat binary_big_endian 1.0\r\ncomment x\r\nend_header\r\n\nrest";
        let h = parse_header(crlf).unwrap();
        assert_eq!(h.body_start, crlf.len() - 5);
        assert_eq!((h.format, h.lines), (Format::BinaryBe, 4));
    }

    #[test]
    fn header_lines_are_parsed_into_elements_and_properties() {
        let h = parse_header(
            b"ply\nformat ascii 1.0\nobj_info made by hand\nelement vertex 3\nproperty float32 x\n\
              element face 1\nproperty list uint8 int32 vertex_indices\nend_header\n",
        )
        .unwrap();
        assert_eq!(h.format, Format::Ascii);
        assert_eq!(h.elements.len(), 2);
        assert_eq!(
            (h.elements[0].name.as_str(), h.elements[0].count),
            ("vertex", 3)
        );
        assert_eq!(h.elements[1].line, 6);
        assert!(matches!(
            h.elements[1].props[0].kind,
            Kind::List {
                count: Scalar::U8,
                item: Scalar::I32
            }
        ));
    }

    #[test]
    fn bad_header_lines_name_their_line() {
        let cases: [(&[u8], &str); 10] = [
            (b"plx\n", "not a PLY file"),
            (b"", "empty"),
            (
                b"ply\nformat ascii 2.0\nend_header\n",
                "header line 2: unsupported format version",
            ),
            (
                b"ply\nformat utf8 1.0\n",
                "header line 2: unknown format `utf8`",
            ),
            (
                b"ply\nformat ascii 1.0\nproperty float x\n",
                "header line 3: `property` before any `element`",
            ),
            (
                b"ply\nformat ascii 1.0\nelement vertex -1\n",
                "header line 3: element count `-1`",
            ),
            (
                b"ply\nformat ascii 1.0\nelement v 1\nproperty list float int a\n",
                "must be an integer type",
            ),
            (
                b"ply\nformat ascii 1.0\nelemnt vertex 1\n",
                "header line 3: unknown keyword `elemnt`",
            ),
            (
                b"ply\nformat ascii 1.0\nelement v 1\n\xff\xfe\n",
                "header line 4: not text",
            ),
            (
                b"ply\nformat ascii 1.0\nelement vertex 1\n",
                "no `end_header`",
            ),
        ];
        for (text, want) in cases {
            let e = parse_header(text).unwrap_err();
            assert!(e.contains(want), "{e:?} lacks {want:?}");
        }
    }
}
