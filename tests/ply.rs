//! The PLY reader (src/scene_file/ply.rs) against files written here by a small independent writer
//! (`to_le_bytes` / `to_be_bytes` and `format!`), not by the reader: one mesh, a unit quad and a
//! pentagon, in ASCII, binary little-endian and binary big-endian, with and without normals and texture
//! coordinates, with unknown elements and properties (lists included) mixed in, loads to the arrays
//! written out by hand below; broken files give errors naming the problem and the place.
use glam::{Vec2, Vec3};
use std::path::Path;
use veach::geometry::Mesh;
use veach::scene_file::ply::{load_ply, parse_ply};

// ---------------------------------------------------------------- the mesh, by hand

fn positions() -> Vec<Vec3> {
    vec![
        // the quad, z = 0
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        // the pentagon, z = 2
        Vec3::new(-1.0, 0.1, 2.0),
        Vec3::new(2.0, 0.1, 2.0),
        Vec3::new(2.5, 1.5, 2.0),
        Vec3::new(0.5, 3.0, 2.0),
        Vec3::new(-1.5, 1.5, 2.0),
    ]
}

fn normals() -> Vec<Vec3> {
    let mut n = vec![Vec3::new(0.0, 0.0, 1.0); 4];
    n.extend([Vec3::new(0.0, 0.6, -0.8); 5]);
    n
}

fn uvs() -> Vec<Vec2> {
    vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(0.0, 1.0),
        Vec2::new(0.1, 0.2),
        Vec2::new(0.3, 0.25),
        Vec2::new(0.5, 0.75),
        Vec2::new(-2.0, 4.0),
        Vec2::new(0.125, 1e-3),
    ]
}

/// The quad as a fan from its first vertex, then the pentagon's fan.
const TRIANGLES: [[u32; 3]; 5] = [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7], [4, 7, 8]];
const FACES: [&[u32]; 2] = [&[0, 1, 2, 3], &[4, 5, 6, 7, 8]];

// ---------------------------------------------------------------- an independent PLY writer

#[derive(Clone, Copy, PartialEq, Debug)]
enum Fmt {
    Ascii,
    Le,
    Be,
}

const FMTS: [Fmt; 3] = [Fmt::Ascii, Fmt::Le, Fmt::Be];

#[derive(Clone)]
enum Val {
    S(f64),
    L(Vec<f64>),
}

#[derive(Clone)]
struct Prop {
    /// `None`: a scalar; `Some(count type)`: a list
    list: Option<&'static str>,
    ty: &'static str,
    name: &'static str,
}

fn sc(ty: &'static str, name: &'static str) -> Prop {
    Prop {
        list: None,
        ty,
        name,
    }
}

fn li(count: &'static str, ty: &'static str, name: &'static str) -> Prop {
    Prop {
        list: Some(count),
        ty,
        name,
    }
}

#[derive(Clone)]
struct El {
    name: &'static str,
    props: Vec<Prop>,
    rows: Vec<Vec<Val>>,
}

fn encode(out: &mut Vec<u8>, ty: &str, v: f64, fmt: Fmt) {
    if fmt == Fmt::Ascii {
        let s = match ty {
            "float" | "float32" => format!("{}", v as f32),
            "double" | "float64" => format!("{v}"),
            _ => format!("{}", v as i64),
        };
        out.extend_from_slice(s.as_bytes());
        return;
    }
    let be = fmt == Fmt::Be;
    let bytes: Vec<u8> = match ty {
        "char" | "int8" => vec![v as i8 as u8],
        "uchar" | "uint8" => vec![v as u8],
        "short" | "int16" if be => (v as i16).to_be_bytes().to_vec(),
        "short" | "int16" => (v as i16).to_le_bytes().to_vec(),
        "ushort" | "uint16" if be => (v as u16).to_be_bytes().to_vec(),
        "ushort" | "uint16" => (v as u16).to_le_bytes().to_vec(),
        "int" | "int32" if be => (v as i32).to_be_bytes().to_vec(),
        "int" | "int32" => (v as i32).to_le_bytes().to_vec(),
        "uint" | "uint32" if be => (v as u32).to_be_bytes().to_vec(),
        "uint" | "uint32" => (v as u32).to_le_bytes().to_vec(),
        "float" | "float32" if be => (v as f32).to_be_bytes().to_vec(),
        "float" | "float32" => (v as f32).to_le_bytes().to_vec(),
        "double" | "float64" if be => v.to_be_bytes().to_vec(),
        "double" | "float64" => v.to_le_bytes().to_vec(),
        other => panic!("writer: unknown type {other}"),
    };
    out.extend_from_slice(&bytes);
}

fn header(els: &[El], fmt: Fmt, eol: &str) -> String {
    let f = match fmt {
        Fmt::Ascii => "ascii",
        Fmt::Le => "binary_little_endian",
        Fmt::Be => "binary_big_endian",
    };
    let mut h = format!("ply{eol}format {f} 1.0{eol}comment written by tests/ply.rs{eol}");
    for e in els {
        h += &format!("element {} {}{eol}", e.name, e.rows.len());
        for p in &e.props {
            match p.list {
                None => h += &format!("property {} {}{eol}", p.ty, p.name),
                Some(c) => h += &format!("property list {c} {} {}{eol}", p.ty, p.name),
            }
        }
    }
    h + "end_header" + eol
}

fn write(els: &[El], fmt: Fmt, eol: &str) -> Vec<u8> {
    let mut out = header(els, fmt, eol).into_bytes();
    for e in els {
        for row in &e.rows {
            assert_eq!(row.len(), e.props.len(), "writer: row of {}", e.name);
            for (k, (p, v)) in e.props.iter().zip(row).enumerate() {
                if fmt == Fmt::Ascii && k > 0 {
                    out.push(b' ');
                }
                match (p.list, v) {
                    (None, Val::S(x)) => encode(&mut out, p.ty, *x, fmt),
                    (Some(c), Val::L(xs)) => {
                        encode(&mut out, c, xs.len() as f64, fmt);
                        for x in xs {
                            if fmt == Fmt::Ascii {
                                out.push(b' ');
                            }
                            encode(&mut out, p.ty, *x, fmt);
                        }
                    }
                    _ => panic!("writer: value kind of {}", p.name),
                }
            }
            if fmt == Fmt::Ascii {
                out.extend_from_slice(eol.as_bytes());
            }
        }
    }
    out
}

/// Which vertex attributes a file carries, and under which names.
#[derive(Clone, Copy)]
struct Attrs {
    normals: bool,
    uv: Option<(&'static str, &'static str)>,
}

fn vertex_element(a: Attrs, pos_ty: &'static str) -> El {
    let mut props = vec![sc(pos_ty, "x"), sc(pos_ty, "y"), sc(pos_ty, "z")];
    if a.normals {
        props.extend([sc("float", "nx"), sc("float", "ny"), sc("float", "nz")]);
    }
    if let Some((u, v)) = a.uv {
        props.extend([sc("float", u), sc("float", v)]);
    }
    let (p, n, t) = (positions(), normals(), uvs());
    let rows = (0..p.len())
        .map(|i| {
            let mut r: Vec<Val> = p[i].to_array().iter().map(|&x| Val::S(x as f64)).collect();
            if a.normals {
                r.extend(n[i].to_array().iter().map(|&x| Val::S(x as f64)));
            }
            if a.uv.is_some() {
                r.extend(t[i].to_array().iter().map(|&x| Val::S(x as f64)));
            }
            r
        })
        .collect();
    El {
        name: "vertex",
        props,
        rows,
    }
}

fn face_element(count: &'static str, index: &'static str, name: &'static str) -> El {
    El {
        name: "face",
        props: vec![li(count, index, name)],
        rows: FACES
            .iter()
            .map(|f| vec![Val::L(f.iter().map(|&i| i as f64).collect())])
            .collect(),
    }
}

fn plain(a: Attrs) -> Vec<El> {
    vec![
        vertex_element(a, "float"),
        face_element("uchar", "int", "vertex_indices"),
    ]
}

const FULL: Attrs = Attrs {
    normals: true,
    uv: Some(("u", "v")),
};
const BARE: Attrs = Attrs {
    normals: false,
    uv: None,
};

fn check(m: &Mesh, a: Attrs, what: &str) {
    assert_eq!(m.positions, positions(), "{what}: positions");
    assert_eq!(m.indices, TRIANGLES.to_vec(), "{what}: triangles");
    if a.normals {
        assert_eq!(m.normals.as_ref(), Some(&normals()), "{what}: normals");
    } else {
        assert!(
            m.normals.is_none(),
            "{what}: normals where the file has none"
        );
    }
    if a.uv.is_some() {
        assert_eq!(m.uvs.as_ref(), Some(&uvs()), "{what}: uvs");
    } else {
        assert!(m.uvs.is_none(), "{what}: uvs where the file has none");
    }
}

fn load(bytes: &[u8]) -> Result<Mesh, String> {
    parse_ply(bytes)
}

fn err(bytes: &[u8]) -> String {
    match load(bytes) {
        Ok(m) => panic!(
            "loaded a broken file ({} triangles):\n{}",
            m.indices.len(),
            String::from_utf8_lossy(bytes)
        ),
        Err(e) => e,
    }
}

fn assert_has(e: &str, words: &[&str]) {
    for w in words {
        assert!(e.contains(w), "error {e:?} lacks {w:?}");
    }
}

// ---------------------------------------------------------------- the mesh loads exactly

#[test]
fn the_mesh_loads_exactly_in_every_format_with_and_without_attributes() {
    let variants = [
        FULL,
        BARE,
        Attrs {
            normals: true,
            uv: None,
        },
        Attrs {
            normals: false,
            uv: Some(("s", "t")),
        },
        Attrs {
            normals: true,
            uv: Some(("texture_u", "texture_v")),
        },
        Attrs {
            normals: false,
            uv: Some(("texture_s", "texture_t")),
        },
    ];
    for a in variants {
        for fmt in FMTS {
            for eol in ["\n", "\r\n"] {
                let what = format!("{fmt:?}, eol {eol:?}, normals {}, uv {:?}", a.normals, a.uv);
                let bytes = write(&plain(a), fmt, eol);
                let m = load(&bytes).unwrap_or_else(|e| panic!("{what}: {e}"));
                check(&m, a, &what);
            }
        }
    }
}

#[test]
fn a_file_on_disk_loads_and_a_missing_one_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.ply");
    std::fs::write(&p, write(&plain(FULL), Fmt::Be, "\n")).unwrap();
    check(&load_ply(&p).unwrap(), FULL, "file");
    assert_has(
        &load_ply(&dir.path().join("nope.ply")).unwrap_err(),
        &["no such file"],
    );
    assert_has(&load_ply(dir.path()).unwrap_err(), &["not a file"]);
}

/// Every scalar type and alias, as the positions' type, the list's count type and its index type; the
/// endianness of each multi-byte type matters (a reader that ignored it would read other numbers).
#[test]
fn every_scalar_type_reads_its_values() {
    // positions that every type holds exactly (small non-negative integers), indices up to 8
    let int_pos = |ty: &'static str| {
        let mut v = vertex_element(BARE, ty);
        for (r, row) in v.rows.iter_mut().enumerate() {
            *row = vec![
                Val::S(r as f64),
                Val::S((2 * r) as f64),
                Val::S(100.0 + r as f64),
            ];
        }
        v
    };
    let types = [
        "char", "uchar", "short", "ushort", "int", "uint", "float", "double", "int8", "uint8",
        "int16", "uint16", "int32", "uint32", "float32", "float64",
    ];
    let int_types = [
        "char", "uchar", "short", "ushort", "int", "uint", "int8", "uint8", "int16", "uint16",
        "int32", "uint32",
    ];
    for (k, ty) in types.iter().enumerate() {
        let count = int_types[k % int_types.len()];
        let index = int_types[(k + 5) % int_types.len()];
        for fmt in FMTS {
            let els = vec![int_pos(ty), face_element(count, index, "vertex_indices")];
            let m = load(&write(&els, fmt, "\n"))
                .unwrap_or_else(|e| panic!("{ty} / list {count} {index}, {fmt:?}: {e}"));
            let want: Vec<Vec3> = (0..9)
                .map(|r| Vec3::new(r as f32, (2 * r) as f32, 100.0 + r as f32))
                .collect();
            assert_eq!(m.positions, want, "{ty}, {fmt:?}");
            assert_eq!(
                m.indices,
                TRIANGLES.to_vec(),
                "list {count} {index}, {fmt:?}"
            );
        }
    }
    // negative values in signed types, and values that need all their bytes
    for (ty, v) in [
        ("char", -100.0),
        ("short", -30000.0),
        ("ushort", 65000.0),
        ("int", -2_000_000_000.0),
        ("uint", 4_000_000_000.0),
        ("double", -1234.5),
    ] {
        for fmt in FMTS {
            let mut els = vec![int_pos(ty), face_element("uchar", "int", "vertex_index")];
            els[0].rows[3][1] = Val::S(v);
            let m = load(&write(&els, fmt, "\n")).unwrap();
            assert_eq!(m.positions[3].y, v as f32, "{ty} {v}, {fmt:?}");
        }
    }
}

/// Unknown elements before, between and after, unknown scalar and list properties between the ones
/// read (lists of varying lengths, some empty), elements without properties, and the face element
/// before the vertex element: all skipped, the mesh exactly as without them.
#[test]
fn unknown_elements_and_properties_are_skipped() {
    let all_types = [
        "char", "uchar", "short", "ushort", "int", "uint", "float", "double", "int8", "uint8",
        "int16", "uint16", "int32", "uint32", "float32", "float64",
    ];
    let material = El {
        name: "material",
        props: vec![
            sc("uchar", "red"),
            li("uchar", "float", "weights"),
            sc("double", "shininess"),
        ],
        rows: vec![
            vec![Val::S(255.0), Val::L(vec![0.5, 0.25]), Val::S(7.5)],
            vec![Val::S(3.0), Val::L(vec![]), Val::S(-1.0)],
        ],
    };
    // one property of every type: an all-scalar element (skipped in one step in binary)
    let stuff = El {
        name: "stuff",
        props: all_types
            .iter()
            .zip([
                "a", "b", "c", "d", "e", "f", "g", "h", "i", "j", "k", "l", "m", "n", "o", "p",
            ])
            .map(|(t, n)| sc(t, n))
            .collect(),
        rows: (0..3)
            .map(|r| (0..16).map(|k| Val::S((r * 16 + k) as f64)).collect())
            .collect(),
    };
    let nothing = El {
        name: "nothing",
        props: vec![],
        rows: vec![vec![]; 4],
    };
    // the vertex element with its attributes interleaved with unknown ones
    let mut vertex = vertex_element(FULL, "float");
    let extra_at = [1, 3, 5, 9];
    let extra = [
        li("ushort", "short", "junk"),
        sc("uchar", "red"),
        li("int8", "double", "more"),
        sc("float64", "confidence"),
    ];
    // inserted in increasing order, so each `at` is the final position
    for (k, (&at, p)) in extra_at.iter().zip(&extra).enumerate() {
        vertex.props.insert(at, p.clone());
        for (r, row) in vertex.rows.iter_mut().enumerate() {
            let v = match p.list {
                // lengths 0, 1, 2 and 3 in turn, with values that differ from row to row
                Some(_) => Val::L((0..(r + k) % 4).map(|j| (j * 7 + r) as f64).collect()),
                None => Val::S((r * 3 + k) as f64),
            };
            row.insert(at, v);
        }
    }
    let mut face = face_element("uint", "uint", "vertex_indices");
    face.props.insert(0, sc("int", "flags"));
    face.props.push(li("uchar", "float", "texcoord"));
    face.props.push(li("uint8", "int", "vertex_index"));
    for (r, row) in face.rows.iter_mut().enumerate() {
        row.insert(0, Val::S(-5.0));
        row.push(Val::L(vec![0.5; 2 * r + 6]));
        row.push(Val::L(vec![8.0, 8.0, 8.0])); // not the indices: vertex_indices comes first
    }
    let edge = El {
        name: "edge",
        props: vec![sc("int", "vertex1"), sc("int", "vertex2")],
        rows: vec![
            vec![Val::S(0.0), Val::S(1.0)],
            vec![Val::S(1.0), Val::S(2.0)],
        ],
    };
    let orders = [
        vec![
            material.clone(),
            vertex.clone(),
            stuff.clone(),
            face.clone(),
            nothing.clone(),
            edge.clone(),
        ],
        vec![nothing, face, stuff, edge, vertex, material],
    ];
    for els in &orders {
        for fmt in FMTS {
            let bytes = write(els, fmt, "\n");
            let m = load(&bytes).unwrap_or_else(|e| panic!("{fmt:?}: {e}"));
            check(&m, FULL, &format!("{fmt:?} with unknown data"));
        }
    }
}

/// The header ends at the first `end_header` and its line ending, LF or CRLF: binary data that starts
/// with the bytes `\r\n` is data, not part of the line ending (rply's and Mitsuba's rule).
#[test]
fn binary_data_after_end_header_starts_right_after_its_line_ending() {
    let tri = |x0: f64, y0: f64| {
        vec![
            El {
                name: "vertex",
                props: vec![sc("uchar", "x"), sc("uchar", "y"), sc("uchar", "z")],
                rows: [[x0, y0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
                    .iter()
                    .map(|r| r.iter().map(|&v| Val::S(v)).collect())
                    .collect(),
            },
            El {
                name: "face",
                props: vec![li("uchar", "uchar", "vertex_indices")],
                rows: vec![vec![Val::L(vec![0.0, 1.0, 2.0])]],
            },
        ]
    };
    for eol in ["\n", "\r\n"] {
        for fmt in [Fmt::Le, Fmt::Be] {
            for (x0, y0) in [(13.0, 10.0), (10.0, 13.0), (10.0, 10.0)] {
                let bytes = write(&tri(x0, y0), fmt, eol);
                let m = load(&bytes).unwrap_or_else(|e| panic!("{eol:?} {x0} {y0}: {e}"));
                assert_eq!(
                    m.positions[0],
                    Vec3::new(x0 as f32, y0 as f32, 0.0),
                    "{eol:?}"
                );
                assert_eq!(m.indices, vec![[0, 1, 2]]);
            }
        }
    }
}

// ---------------------------------------------------------------- broken files

fn ascii_text(a: Attrs) -> String {
    String::from_utf8(write(&plain(a), Fmt::Ascii, "\n")).unwrap()
}

/// Header lines of the plain files: ply, format, comment, 2 + vertex properties, 2, end_header.
fn header_lines(a: Attrs) -> usize {
    header(&plain(a), Fmt::Ascii, "\n").lines().count()
}

#[test]
fn broken_headers_name_the_line_and_the_problem() {
    let good = ascii_text(BARE);
    let cases: Vec<(String, Vec<&str>)> = vec![
        (good.replace("ply\n", "PLY\n"), vec!["not a PLY file"]),
        (String::new(), vec!["not a PLY file", "empty"]),
        (
            good.replace("ascii 1.0", "ascii 1.1"),
            vec!["header line 2", "version"],
        ),
        (
            good.replace("ascii 1.0", "binary 1.0"),
            vec!["header line 2", "unknown format"],
        ),
        (
            good.replace("float x", "flot x"),
            vec!["header line 5", "unknown type `flot`"],
        ),
        (
            good.replace("property float y\n", ""),
            vec!["`vertex`", "no property `y`"],
        ),
        (
            good.replace("property float x\n", ""),
            vec!["no property `x`"],
        ),
        (
            good.replace("property float z", "property list uchar float z"),
            vec!["property `z` must be a scalar"],
        ),
        (
            good.replace("list uchar int", "list float int"),
            vec!["header line 9", "count type", "integer"],
        ),
        (
            good.replace("list uchar int", "list uchar float"),
            vec!["`face`", "integer type"],
        ),
        (
            good.replace(
                "property list uchar int vertex_indices",
                "property int vertex_indices",
            ),
            vec!["`vertex_indices` must be a list"],
        ),
        (
            good.replace("vertex_indices", "corners"),
            vec!["no list property `vertex_indices`"],
        ),
        (
            good.replace("element vertex 9", "elemnt vertex 9"),
            vec!["header line 4", "unknown keyword"],
        ),
        (
            good.replace("element vertex 9", "element vertex nine"),
            vec!["header line 4", "`nine`"],
        ),
        (
            good.replace("element vertex 9", "element vertex"),
            vec!["header line 4", "element NAME COUNT"],
        ),
        (
            good.replace("end_header", "end_header now"),
            vec!["end_header"],
        ),
        (good.replace("end_header\n", ""), vec!["header line"]),
        (
            good.split("end_header").next().unwrap().to_string(),
            vec!["no `end_header`"],
        ),
        (
            good.replace("format ascii 1.0\n", ""),
            vec!["`end_header` before any `format`"],
        ),
        (
            good.replace("ply\n", "ply\nply\n"),
            vec!["header line 2", "a second `ply`"],
        ),
        (
            good.replace("float y", "float x"),
            vec!["header line 6", "a second property `x`"],
        ),
        (
            good.replace("element face 2", "element vertex 2"),
            vec!["header line 8", "a second `vertex` element"],
        ),
        (
            good.replace(
                "element face 2\nproperty list uchar int vertex_indices\n",
                "",
            ),
            vec!["no `face` element"],
        ),
        (
            ascii_text(FULL).replace("property float ny\n", ""),
            vec!["`nx`", "no `ny`"],
        ),
    ];
    for (text, words) in cases {
        let e = err(text.as_bytes());
        assert_has(&e, &words);
    }
}

#[test]
fn broken_ascii_bodies_name_the_element_the_property_and_the_line() {
    let good = ascii_text(BARE);
    let h = header_lines(BARE);
    let body_line = |i: usize| h + 1 + i; // file line of body line i (0-based)
    let lines: Vec<&str> = good.lines().collect();
    let with = |i: usize, new: &str| {
        let mut l = lines.clone();
        l[h + i] = new;
        l.join("\n") + "\n"
    };
    let cases: Vec<(String, Vec<String>)> = vec![
        (
            with(2, "1 nan 0"),
            vec![
                "element `vertex` number 2".into(),
                "property `y`".into(),
                format!("line {}", body_line(2)),
                "not finite".into(),
            ],
        ),
        (
            with(4, "-inf 0.1 2"),
            vec![
                "number 4".into(),
                "property `x`".into(),
                "not finite".into(),
            ],
        ),
        (
            with(4, "1e39 0.1 2"),
            vec!["number 4".into(), "not finite".into()],
        ),
        (
            with(1, "1 zero 0"),
            vec!["number 1".into(), "`zero` is not a number".into()],
        ),
        (
            with(1, "1 \u{fffd}\u{1} 0"),
            vec![
                "number 1".into(),
                "property `y`".into(),
                "is not a number".into(),
            ],
        ),
        (
            with(3, "0 1"),
            vec!["number 3".into(), "property `z`".into(), "missing".into()],
        ),
        (
            with(3, "0 1 0 7"),
            vec!["number 3".into(), "extra value `7`".into()],
        ),
        (
            with(10, "5 4 5 6 7 9"),
            vec![
                "element `face` number 1".into(),
                "property `vertex_indices`".into(),
                format!("line {}", body_line(10)),
                "vertex index 9 is out of range".into(),
                "9 vertices".into(),
            ],
        ),
        (
            with(9, "3 0 -1 2"),
            vec!["face` number 0".into(), "index -1 is out of range".into()],
        ),
        (
            with(9, "3 0 1.5 2"),
            vec!["face` number 0".into(), "`1.5` is not an integer".into()],
        ),
        (
            with(9, "2 0 1"),
            vec!["face` number 0".into(), "at least 3 vertices".into()],
        ),
        (
            with(9, "0"),
            vec!["face` number 0".into(), "at least 3 vertices".into()],
        ),
        (
            with(9, "300 0 1 2"),
            vec![
                "face` number 0".into(),
                "300 is out of range for type uchar".into(),
            ],
        ),
        (
            with(9, "4 0 1 2"),
            vec!["face` number 0".into(), "missing".into()],
        ),
        (
            with(9, "255 0 1 2"),
            vec!["face` number 0".into(), "missing".into()],
        ),
        (
            good.clone() + "3 0 1 2\n",
            vec![
                format!("line {}", body_line(11)),
                "text after the last element".into(),
            ],
        ),
        (
            lines[..h + 10].join("\n"),
            vec![
                "element `face` number 1".into(),
                "the file ends before this element".into(),
            ],
        ),
        (
            good.replace("element vertex 9", "element vertex 4000000000"),
            // vertex 9 is read from the first face's line, which has 5 values
            vec!["element `vertex` number 9".into(), "extra value".into()],
        ),
        (
            good.replace("element vertex 9", "element vertex 5000000000"),
            vec!["5000000000 vertices".into(), "32-bit".into()],
        ),
        (
            good.replace("element face 2", "element face 18446744073709551615"),
            vec!["element `face` number 2".into(), "ends".into()],
        ),
        (
            good.replace(
                "element face",
                "element junk 1000000000000\nproperty uchar q\nelement face",
            ),
            vec!["element `junk` number 0".into()],
        ),
    ];
    // bytes that are not UTF-8 where a number should be
    let mut bytes = lines[..h + 1].join("\n").into_bytes();
    bytes.extend_from_slice(b"\n0 \xff\xfe 0\n");
    assert_has(
        &err(&bytes),
        &[
            "element `vertex` number 1",
            "property `y`",
            "is not a number",
        ],
    );
    for (text, words) in cases {
        let e = err(text.as_bytes());
        let words: Vec<&str> = words.iter().map(String::as_str).collect();
        assert_has(&e, &words);
    }
    // an element without properties takes no lines, however many there are
    let t = good.replace(
        "element face",
        "element nothing 18446744073709551615\nelement face",
    );
    check(
        &load(t.as_bytes()).unwrap(),
        BARE,
        "an empty element of huge count",
    );
}

#[test]
fn broken_binary_bodies_name_the_element_and_the_byte_offset() {
    for fmt in [Fmt::Le, Fmt::Be] {
        let els = plain(BARE);
        let good = write(&els, fmt, "\n");
        let h = header(&els, fmt, "\n").len();
        // vertices: 9 × 3 floats; face 0: uchar count + 4 ints; face 1: count, then 5 ints
        let face1_first_index = h + 9 * 12 + (1 + 16) + 1;
        let mut bad = els.clone();
        bad[1].rows[1] = vec![Val::L(vec![9.0, 5.0, 6.0])];
        let e = err(&write(&bad, fmt, "\n"));
        assert_has(
            &e,
            &[
                "element `face` number 1",
                "property `vertex_indices`",
                &format!("byte offset {face1_first_index}"),
                "vertex index 9 is out of range",
            ],
        );
        let mut bad = els.clone();
        bad[0].rows[6][2] = Val::S(f64::NAN);
        assert_has(
            &err(&write(&bad, fmt, "\n")),
            &[
                "element `vertex` number 6",
                "property `z`",
                &format!("byte offset {}", h + 6 * 12 + 8),
                "not finite",
            ],
        );
        let mut bad = els.clone();
        bad[0].rows[0][0] = Val::S(f64::INFINITY);
        assert_has(
            &err(&write(&bad, fmt, "\n")),
            &["number 0", "property `x`", "not finite"],
        );
        let mut bad = els.clone();
        bad[1].props[0] = li("uchar", "short", "vertex_indices");
        bad[1].rows[0] = vec![Val::L(vec![0.0, -2.0, 1.0])];
        assert_has(
            &err(&write(&bad, fmt, "\n")),
            &["face` number 0", "index -2 is out of range"],
        );
        let mut bad = els.clone();
        bad[1].rows[0] = vec![Val::L(vec![0.0, 1.0])];
        assert_has(
            &err(&write(&bad, fmt, "\n")),
            &["face` number 0", "at least 3 vertices, this one has 2"],
        );

        // truncated: every strict prefix fails (never panics), with a message naming where
        for len in 0..good.len() {
            let e = err(&good[..len]);
            assert!(!e.is_empty());
        }
        assert_has(
            &err(&good[..good.len() - 3]),
            &[
                "element `face` number 1",
                "property `vertex_indices`",
                &format!("byte offset {}", face1_first_index - 1),
                "a list of 5 int value(s) runs past the end of the file (17 byte(s) left)",
            ],
        );
        assert_has(
            &err(&good[..h + 5]),
            &[
                "element `vertex` number 0",
                "property `y`",
                &format!("byte offset {}", h + 4),
                "the file ends here: 4 byte(s) needed, 1 left",
            ],
        );

        // counts the file cannot hold: refused without a huge allocation
        let huge = |from: &str, to: &str| {
            let text = header(&els, fmt, "\n").replace(from, to);
            let mut b = text.into_bytes();
            b.extend_from_slice(&good[h..]);
            b
        };
        assert_has(
            &err(&huge("element vertex 9", "element vertex 4294967295")),
            &["element `vertex` number", "the file ends here"],
        );
        assert_has(
            &err(&huge("element face 2", "element face 18446744073709551615")),
            &["element `face` number 2", "the file ends here"],
        );
        assert_has(
            &err(&huge(
                "element face",
                "element junk 18446744073709551615\nproperty double a\nelement face",
            )),
            &["element `junk`", "the file ends here"],
        );
        let empty_huge = huge(
            "element face",
            "element nothing 18446744073709551615\nelement face",
        );
        check(
            &load(&empty_huge).unwrap(),
            BARE,
            "a huge element without properties",
        );
        // a list count far beyond the file
        let mut bad = els.clone();
        bad[1].props[0] = li("uint", "int", "vertex_indices");
        let mut b = write(&bad, fmt, "\n");
        let at = header(&bad, fmt, "\n").len() + 9 * 12;
        b[at..at + 4].copy_from_slice(&[0xff; 4]);
        assert_has(
            &err(&b),
            &[
                "face` number 0",
                &format!("byte offset {at}"),
                "4294967295",
                "runs past the end",
            ],
        );
        // the same in an unknown list
        let mut bad = els.clone();
        bad[0].props.push(li("int", "double", "junk"));
        for row in &mut bad[0].rows {
            row.push(Val::L(vec![1.0]));
        }
        let mut b = write(&bad, fmt, "\n");
        let at = header(&bad, fmt, "\n").len() + 12;
        b[at..at + 4].copy_from_slice(&[0x7f, 0xff, 0xff, 0x7f]);
        assert_has(
            &err(&b),
            &["vertex` number 0", "property `junk`", "runs past the end"],
        );
    }
}

/// Random corruption of valid files and random bytes: every outcome is Ok or Err, never a panic, and
/// each file is dealt with quickly.
#[test]
fn garbage_never_panics() {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let start = std::time::Instant::now();
    for fmt in FMTS {
        let mut els = vec![El {
            name: "junk",
            props: vec![li("uchar", "float", "l"), sc("short", "s")],
            rows: vec![vec![Val::L(vec![1.0, 2.0]), Val::S(3.0)]; 3],
        }];
        els.extend(plain(FULL));
        let good = write(&els, fmt, "\n");
        for _ in 0..3000 {
            let mut b = good.clone();
            for _ in 0..1 + next() % 4 {
                let i = (next() % b.len() as u64) as usize;
                b[i] = next() as u8;
            }
            let _ = load(&b);
            let cut = (next() % b.len() as u64) as usize;
            let _ = load(&b[..cut]);
        }
        let h = header(&els, fmt, "\n").len();
        for _ in 0..300 {
            let mut b = good[..h].to_vec();
            b.extend((0..next() % 400).map(|_| next() as u8));
            let _ = load(&b);
        }
    }
    for _ in 0..300 {
        let b: Vec<u8> = (0..next() % 200).map(|_| next() as u8).collect();
        assert!(load(&b).is_err());
    }
    assert!(start.elapsed().as_secs() < 20, "{:?}", start.elapsed());
}

// ---------------------------------------------------------------- a JSON scene with a ply shape

#[test]
fn a_json_scene_with_a_ply_shape_loads_with_the_expected_bounds() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("mesh.ply"),
        write(&plain(FULL), Fmt::Le, "\n"),
    )
    .unwrap();
    let scene_text = |shape: &str| {
        format!(
            r#"{{
  "camera": {{ "position": [0, 1, 9], "look_at": [0, 1, 0], "fov": 40, "resolution": [16, 12] }},
  "materials": {{ "white": {{ "type": "diffuse", "albedo": [0.5, 0.5, 0.5] }} }},
  "shapes": [ {shape} ],
  "lights": [ {{ "type": "point", "position": [0, 2, 5], "intensity": [1, 1, 1] }} ]
}}"#
        )
    };
    let path = dir.path().join("scene.json");
    for flat in [false, true] {
        std::fs::write(
            &path,
            scene_text(&format!(
                r#"{{ "type": "ply", "file": "mesh.ply", "flat": {flat}, "material": "white",
                     "transform": [ {{ "translate": [1, 2, 3] }} ] }}"#
            )),
        )
        .unwrap();
        let (scene, warnings) = veach::scene_file::load(&path).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let b = scene.bounds();
        // x ∈ [-1.5, 2.5], y ∈ [0, 3], z ∈ [0, 2], moved by (1, 2, 3)
        assert!(
            (b.min - Vec3::new(-0.5, 2.0, 3.0)).abs().max_element() < 1e-5,
            "{b:?}"
        );
        assert!(
            (b.max - Vec3::new(3.5, 5.0, 5.0)).abs().max_element() < 1e-5,
            "{b:?}"
        );
        assert_eq!(scene.triangle_count(), 5);
        assert_eq!(scene.meshes.len(), 1);
        assert_eq!(scene.meshes[0].normals.is_some(), !flat, "flat {flat}");
        assert!(scene.meshes[0].uvs.is_some());
    }
    // a broken ply file: the scene error names the shape's file field, the ply path and the problem
    std::fs::write(
        dir.path().join("bad.ply"),
        b"ply\nformat ascii 1.0\nelement vertex 1\n",
    )
    .unwrap();
    std::fs::write(
        &path,
        scene_text(r#"{ "type": "ply", "file": "bad.ply", "material": "white" }"#),
    )
    .unwrap();
    let e = veach::scene_file::load(&path)
        .err()
        .expect("a broken ply file loaded")
        .to_string();
    assert_has(
        &e,
        &["scene.json", "shapes[0].file", "bad.ply", "end_header"],
    );
    std::fs::write(
        &path,
        scene_text(r#"{ "type": "ply", "file": "gone.ply", "material": "white" }"#),
    )
    .unwrap();
    let e = veach::scene_file::load(&path)
        .err()
        .expect("a broken ply file loaded")
        .to_string();
    assert_has(&e, &["shapes[0].file", "gone.ply", "no such file"]);
    assert!(Path::new(&dir.path().join("mesh.ply")).exists());
}
