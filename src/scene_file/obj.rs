//! Wavefront OBJ meshes, parsed by the [tobj](https://docs.rs/tobj/4) crate (`tobj::load_obj_buf` with
//! `single_index` and `triangulate`: polygons become triangle fans, one index per distinct
//! position/uv/normal corner; points and lines ignored). Every object and group of the file is merged
//! into one mesh. veach assigns materials in the scene file, so the material loader given to tobj never
//! reads an MTL file: it returns an empty material list for every `mtllib`, and a missing or garbage MTL
//! file cannot fail the load (tobj's own MTL parser can panic on a short colour such as `Kd 1 2`).
//!
//! tobj reports an error as a bare `tobj::LoadError` without a place. The file is read through
//! [`LineCounter`], a `BufRead` adapter that counts the lines tobj has consumed and keeps the start of
//! the current one, so a parse error names the line tobj was reading. tobj checks face indices only when
//! an object is complete (at the next `o`/`g` statement or at the end of the file): those errors name
//! the line at which the object ended, not the face. After parsing, every position, normal and texture
//! coordinate is checked to be finite and within the supported extent
//! ([`crate::geometry::MAX_COORDINATE`]), naming the object and the vertex.
//!
//! tobj ignores statements it does not know (free-form curves and surfaces) silently.
use crate::geometry::{Mesh, MAX_COORDINATE};
use glam::{Vec2, Vec3};
use std::io::{self, BufRead, Read};
use std::panic::{catch_unwind, AssertUnwindSafe};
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
    let file =
        std::fs::File::open(path).map_err(|e| ObjError::whole(format!("cannot open: {e}")))?;
    parse(file)
}

/// Parses the bytes of an OBJ file.
pub fn parse_obj(bytes: &[u8]) -> Result<ObjMesh, ObjError> {
    parse(bytes)
}

/// The options veach loads every OBJ file with.
const OPTIONS: tobj::LoadOptions = tobj::LoadOptions {
    single_index: true,
    triangulate: true,
    ignore_points: true,
    ignore_lines: true,
};

fn parse(source: impl Read) -> Result<ObjMesh, ObjError> {
    let mut reader = LineCounter::new(source);
    // tobj's index arithmetic can overflow on absurd face indices (e.g. `f 1/-5 2/1 3/1` before any
    // `vt`, or `f 1//6148914691236517207 …`): a panic with overflow checks (Cargo.toml enables them for
    // tobj in every profile), otherwise a silently wrong normal. The panic is caught and reported.
    let result = quietly(|| {
        tobj::load_obj_buf(&mut reader, &OPTIONS, |_| {
            Ok((Vec::new(), Default::default()))
        })
    });
    let models = match result {
        Ok(Ok((models, _no_materials))) => models,
        Ok(Err(e)) => return Err(reader.explain(e)),
        Err(_) => {
            return Err(ObjError::at(
                reader.line.max(1),
                format!(
                    "{}: tobj panicked (the known cause: a face index so large that tobj's index \
                     arithmetic overflows)",
                    reader.where_objects_end()
                ),
            ))
        }
    };
    if reader.bytes == 0 {
        return Err(ObjError::whole("the OBJ file is empty (0 bytes)"));
    }
    merge(&models, reader.line)
}

thread_local! {
    /// Set while [`quietly`] runs a closure on this thread.
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// `f()`, with a panic caught and returned as an error, and without the panic message and backtrace the
/// default panic hook would print: the caller reports the failure itself. Panics on other threads, or on
/// this one outside `f`, still reach the hook that was installed before.
fn quietly<R>(f: impl FnOnce() -> R) -> std::thread::Result<R> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(|q| q.get()) {
                previous(info)
            }
        }));
    });
    let was = QUIET.with(|q| q.replace(true));
    let result = catch_unwind(AssertUnwindSafe(f));
    QUIET.with(|q| q.set(was));
    result
}

/// How much of a line an error message quotes.
const QUOTE_MAX: usize = 60;

/// A `BufRead` over `R` that counts the lines consumed so far and keeps the start of the current one,
/// so that errors of a line-by-line parser reading through it can name their line.
struct LineCounter<R> {
    inner: R,
    buf: Box<[u8]>,
    pos: usize,
    filled: usize,
    /// Number (from 1) of the line the last consumed byte belongs to; 0 before any.
    line: usize,
    at_line_start: bool,
    /// The first bytes of that line.
    text: Vec<u8>,
    bytes: u64,
    /// The reader returned end of file.
    eof: bool,
    /// The last I/O error the reader returned, if any (tobj reports it only as `ReadError`).
    io_error: Option<String>,
}

impl<R: Read> LineCounter<R> {
    fn new(inner: R) -> Self {
        LineCounter {
            inner,
            buf: vec![0; 64 * 1024].into_boxed_slice(),
            pos: 0,
            filled: 0,
            line: 0,
            at_line_start: true,
            text: Vec::new(),
            bytes: 0,
            eof: false,
            io_error: None,
        }
    }

    /// The current line, quoted for a message (without its line break, shortened if long).
    fn quote(&self) -> String {
        let t = String::from_utf8_lossy(&self.text);
        let t = t.trim_end_matches(['\n', '\r']);
        let short: String = t.chars().take(QUOTE_MAX).collect();
        if short.len() < t.len() {
            format!("`{}…`", short.trim_end())
        } else {
            format!("`{short}`")
        }
    }

    /// Where tobj was when it checked the faces of an object: objects end at an `o`/`g` statement or at
    /// the end of the file.
    fn where_objects_end(&self) -> String {
        if self.eof {
            format!(
                "in the last object (ending at line {}, the end of the file)",
                self.line
            )
        } else {
            format!(
                "in the object ending before line {}, {}",
                self.line,
                self.quote()
            )
        }
    }

    /// A tobj error, rephrased, at the line tobj was reading.
    fn explain(&self, e: tobj::LoadError) -> ObjError {
        use tobj::LoadError::*;
        let q = self.quote();
        let at_line = |what: String| ObjError::at(self.line.max(1), what);
        let faces = |what: &str| at_line(format!("{}: {what}", self.where_objects_end()));
        match e {
            ReadError => match &self.io_error {
                Some(io) => at_line(format!("cannot read: {io}")),
                // `BufRead::lines` fails only on I/O errors (recorded above) and on bytes that are not UTF-8
                None => at_line(
                    "not an OBJ text file (bytes that are not UTF-8 text on this line)".to_string(),
                ),
            },
            PositionParseError => at_line(format!(
                "{q}: a vertex position must be `v x y z` or `v x y z w`, with numbers"
            )),
            ColorParseError => at_line(format!(
                "{q}: a vertex must be `v x y z`, `v x y z w` or `v x y z r g b`: wrong count of \
                 numbers (tobj allows no comment after a statement)"
            )),
            ScalingByZeroError => at_line(format!("{q}: the vertex weight w is 0")),
            TexcoordParseError => at_line(format!(
                "{q}: a texture coordinate must be `vt u v`, with numbers"
            )),
            NormalParseError => {
                at_line(format!("{q}: a normal must be `vn x y z`, with numbers"))
            }
            FaceParseError => at_line(format!(
                "{q}: a face corner is not `v`, `v/vt`, `v//vn` or `v/vt/vn` with integer indices \
                 (tobj allows no comment or line continuation after a face)"
            )),
            MaterialParseError => at_line(format!("{q}: `usemtl` without a material name")),
            InvalidPolygon => faces("a face statement without vertices"),
            FaceVertexOutOfBounds => faces(
                "a face refers to a vertex position that does not exist (index 0, beyond the \
                 positions defined so far, or a negative index reaching before the first)",
            ),
            FaceTexCoordOutOfBounds => faces(
                "a face refers to a texture coordinate that does not exist (beyond the `vt` \
                 defined so far, or a negative index reaching before the first)",
            ),
            FaceNormalOutOfBounds => faces(
                "a face refers to a normal that does not exist (beyond the `vn` defined so far, or \
                 a negative index reaching before the first)",
            ),
            FaceColorOutOfBounds => faces(
                "a face uses a vertex without a colour while other vertices have one \
                 (`v x y z r g b`)",
            ),
            other => at_line(format!("{q}: tobj: {other}")),
        }
    }
}

impl<R: Read> Read for LineCounter<R> {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        let n = {
            let avail = self.fill_buf()?;
            let n = avail.len().min(out.len());
            out[..n].copy_from_slice(&avail[..n]);
            n
        };
        self.consume(n);
        Ok(n)
    }
}

impl<R: Read> BufRead for LineCounter<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        while self.pos == self.filled {
            match self.inner.read(&mut self.buf) {
                Ok(n) => {
                    self.pos = 0;
                    self.filled = n;
                    if n == 0 {
                        self.eof = true;
                        break;
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => {
                    self.io_error = Some(e.to_string());
                    return Err(e);
                }
            }
        }
        Ok(&self.buf[self.pos..self.filled])
    }

    fn consume(&mut self, amt: usize) {
        let amt = amt.min(self.filled - self.pos);
        let mut rest = &self.buf[self.pos..self.pos + amt];
        while !rest.is_empty() {
            if self.at_line_start {
                self.line += 1;
                self.text.clear();
                self.at_line_start = false;
            }
            let end = rest.iter().position(|&b| b == b'\n');
            let part = &rest[..end.map_or(rest.len(), |i| i + 1)];
            let room = (4 * QUOTE_MAX).saturating_sub(self.text.len());
            self.text.extend_from_slice(&part[..part.len().min(room)]);
            self.at_line_start = end.is_some();
            rest = &rest[part.len()..];
        }
        self.pos += amt;
        self.bytes += amt as u64;
    }
}

/// Checks the arrays tobj returned and merges its models into one mesh.
fn merge(models: &[tobj::Model], lines: usize) -> Result<ObjMesh, ObjError> {
    let mut mesh = Mesh::default();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let mut all_normals = true;
    let mut all_uvs = true;
    let mut warnings = Vec::new();
    let with_faces: Vec<&tobj::Model> = models
        .iter()
        .filter(|m| !m.mesh.indices.is_empty())
        .collect();
    if with_faces.is_empty() {
        return Err(ObjError::whole(format!(
            "no faces of 3 or more vertices in {lines} line(s) (tobj drops faces of 1 or 2 \
             vertices as points and lines)"
        )));
    }
    for model in with_faces {
        let m = &model.mesh;
        let object = format!("object `{}`", model.name);
        let n = m.positions.len() / 3;
        let base = mesh.positions.len();
        if base + n > u32::MAX as usize {
            return Err(ObjError::whole(format!(
                "{object}: more than {} vertices in all",
                u32::MAX
            )));
        }
        // tobj numbers the vertices of an object in order of first use by its faces
        let vertex =
            |k: usize| format!("{object}: vertex {} of {n} (in order of first use)", k + 1);
        for (k, p) in m.positions.chunks_exact(3).enumerate() {
            let p = Vec3::from_slice(p);
            check(p.to_array().as_slice(), || {
                format!("{}: position {}", vertex(k), show(&p.to_array()))
            })?;
            mesh.positions.push(p);
        }
        for (t, tri) in m.indices.chunks_exact(3).enumerate() {
            if let Some(&i) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(ObjError::whole(format!(
                    "{object}: triangle {}: vertex index {i} is out of range ({n} vertices)",
                    t + 1
                )));
            }
            mesh.indices.push([0, 1, 2].map(|c| tri[c] + base as u32));
        }
        if m.indices.len() % 3 != 0 {
            return Err(ObjError::whole(format!(
                "{object}: {} indices do not make whole triangles",
                m.indices.len()
            )));
        }
        // tobj stores a normal (uv) only for corners that have one, so a partial array is unusable
        let has = |len: usize, per: usize, what: &str, warnings: &mut Vec<String>| -> bool {
            if len == per * n {
                return true;
            }
            if len > 0 {
                warnings.push(format!(
                    "{object}: only {} of {n} vertices have {what}: the mesh's {what} are ignored \
                     (every face corner needs one; tobj reads index 0 as none)",
                    len / per
                ));
            }
            false
        };
        if all_normals && has(m.normals.len(), 3, "normals", &mut warnings) {
            for (k, v) in m.normals.chunks_exact(3).enumerate() {
                check(v, || format!("{}: normal {}", vertex(k), show(v)))?;
                normals.push(Vec3::from_slice(v));
            }
        } else {
            all_normals = false;
        }
        if all_uvs && has(m.texcoords.len(), 2, "texture coordinates", &mut warnings) {
            for (k, v) in m.texcoords.chunks_exact(2).enumerate() {
                check(v, || {
                    format!("{}: texture coordinate {}", vertex(k), show(v))
                })?;
                uvs.push(Vec2::from_slice(v));
            }
        } else {
            all_uvs = false;
        }
    }
    if all_normals {
        mesh.normals = Some(normals);
    }
    if all_uvs {
        mesh.uvs = Some(uvs);
    }
    Ok(ObjMesh { mesh, warnings })
}

/// Every component finite and within ±[`MAX_COORDINATE`]; `what` names the value.
fn check(v: &[f32], what: impl Fn() -> String) -> Result<(), ObjError> {
    if v.iter().any(|x| !x.is_finite()) {
        return Err(ObjError::whole(format!("{}: not finite", what())));
    }
    if let Some(x) = v.iter().find(|x| x.abs() > MAX_COORDINATE) {
        return Err(ObjError::whole(format!(
            "{}: {x:e} lies outside the supported extent ±{MAX_COORDINATE:e}",
            what()
        )));
    }
    Ok(())
}

fn show(v: &[f32]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("({})", parts.join(", "))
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
    fn objects_are_merged_with_offset_indices() {
        let text = b"o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no b\nv 0 0 1\nf 1 2 4\n";
        let m = parse_obj(text).unwrap();
        assert_eq!(m.mesh.indices, vec![[0, 1, 2], [3, 4, 5]]);
        assert_eq!(m.mesh.positions[5], Vec3::new(0.0, 0.0, 1.0));
    }

    #[test]
    fn parse_errors_give_the_line_tobj_was_reading() {
        let e = |t: &[u8]| parse_obj(t).err().unwrap();
        assert_eq!(e(b"v 0 0 0\nv 1 0 zero\nv 0 0 1\n").line, Some(2));
        assert_eq!(e(b"v 0 0 0\nv 0 0\n").line, Some(2));
        assert_eq!(e(b"v 0 0 0\nv 1 0 0\n\nf 1 2 x\n").line, Some(4));
        assert_eq!(e(b"v 0 0 0\n\xff\nv 0 0 0\n").line, Some(2));
        assert_eq!(e(b"v 0 0 0\r\nvt 0\r\n").line, Some(2));
        // without a final line break
        assert_eq!(e(b"v 0 0 0\nvn 0 0").line, Some(2));
        assert!(e(b"v 0 0 0\nv 0 0\n").message.contains("`v 0 0`"));
    }

    #[test]
    fn index_errors_name_where_the_object_ended() {
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n\n")
            .err()
            .unwrap();
        // the blank line 5 is the end of the file, where tobj checked the object's indices
        assert_eq!(e.line, Some(5));
        assert!(e.message.contains("last object"), "{}", e.message);
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\nf 1 2 3\no next\nf 1 2 3\n")
            .err()
            .unwrap();
        assert_eq!(e.line, Some(6));
        assert!(
            e.message.contains("ending before line 6, `o next`"),
            "{}",
            e.message
        );
    }

    #[test]
    fn overflowing_indices_are_errors() {
        let text =
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 1 0\nf 1//6148914691236517207 2//1 3//1\n";
        let e = parse_obj(text).err().unwrap();
        assert!(e.message.contains("overflows"), "{}", e.message);
    }

    #[test]
    fn values_are_checked_by_object_and_vertex() {
        let e = parse_obj(b"o box\nv 0 0 0\nv 1 nan 0\nv 0 0 1\nf 1 2 3\n")
            .err()
            .unwrap();
        assert!(
            e.message.contains("object `box`: vertex 2 of 3"),
            "{}",
            e.message
        );
        assert!(
            e.message.contains("(1.0, NaN, 0.0): not finite"),
            "{}",
            e.message
        );
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 0 1\nvn 0 1e30 0\nf 1//1 2//1 3//1\n")
            .err()
            .unwrap();
        assert!(
            e.message.contains("normal (0.0, 1e30, 0.0)"),
            "{}",
            e.message
        );
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 0 1\nvt 0 inf\nf 1/1 2/1 3/1\n")
            .err()
            .unwrap();
        assert!(
            e.message.contains("texture coordinate (0.0, inf)"),
            "{}",
            e.message
        );
    }

    #[test]
    fn partial_normals_are_dropped_with_a_warning() {
        let m = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2 3\n").unwrap();
        assert!(m.mesh.normals.is_none());
        assert_eq!(m.warnings.len(), 1);
        assert!(
            m.warnings[0].contains("only 1 of 3 vertices have normals"),
            "{:?}",
            m.warnings
        );
    }

    #[test]
    fn empty_and_faceless_files_are_errors() {
        assert!(parse_obj(b"").err().unwrap().message.contains("empty"));
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nf 1 2\n").err().unwrap();
        assert!(e.message.contains("no faces"), "{}", e.message);
    }
}
