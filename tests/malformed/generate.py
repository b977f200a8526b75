#!/usr/bin/env python3
"""Writes the malformed-input corpus of tests/malformed.rs: scene files (*.json) and the meshes and images
they refer to (meshes/, textures/). Every file is made here from first principles (the PNG and OpenEXR
encoders below follow the PNG specification and the OpenEXR file layout), not by veach.

    python3 tests/malformed/generate.py
"""
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))


def write(rel, data):
    path = os.path.join(HERE, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(path, "wb") as f:
        f.write(data)


# ---------------------------------------------------------------------------------------------------------
# images


def png(width, height, rgb_rows):
    """An 8-bit RGB PNG (PNG specification, 2nd ed.: signature, IHDR, IDAT with filter byte 0, IEND)."""

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    raw = b"".join(b"\x00" + bytes(row) for row in rgb_rows)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )


def exr(width, height, pixel, data_window=None):
    """An uncompressed scanline OpenEXR file of 32-bit float B, G, R channels, every pixel `pixel` (r, g, b)
    ("The OpenEXR File Layout": magic 20000630, version 2, header attributes, line offset table, one
    scanline per chunk)."""

    def attr(name, kind, body):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(body)) + body

    chlist = b"".join(c + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1) for c in (b"B", b"G", b"R")) + b"\0"
    dw = data_window or (0, 0, width - 1, height - 1)
    header = (
        struct.pack("<ii", 20000630, 2)
        + attr("channels", "chlist", chlist)
        + attr("compression", "compression", b"\0")
        + attr("dataWindow", "box2i", struct.pack("<iiii", *dw))
        + attr("displayWindow", "box2i", struct.pack("<iiii", *dw))
        + attr("lineOrder", "lineOrder", b"\0")
        + attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
        + attr("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0))
        + attr("screenWindowWidth", "float", struct.pack("<f", 1.0))
        + b"\0"
    )
    r, g, b = pixel
    line = b"".join(struct.pack("<f", c) * width for c in (b, g, r))
    chunk_size = 8 + len(line)
    start = len(header) + 8 * height
    offsets = b"".join(struct.pack("<Q", start + y * chunk_size) for y in range(height))
    chunks = b"".join(struct.pack("<ii", y, len(line)) + line for y in range(height))
    return header + offsets + chunks


def garbage(n, seed):
    """Deterministic bytes that are no format at all (a linear congruential generator)."""
    out = bytearray()
    x = seed
    for _ in range(n):
        x = (1103515245 * x + 12345) % (1 << 31)
        out.append((x >> 16) & 0xFF)
    return bytes(out)


good_png = png(2, 2, [[200, 100, 50, 10, 20, 30], [0, 0, 0, 255, 255, 255]])
good_exr = exr(2, 2, (0.5, 0.25, 0.125))
write("textures/good.png", good_png)
write("textures/good.exr", good_exr)
write("textures/truncated.png", good_png[: len(good_png) // 2])
write("textures/truncated.exr", good_exr[: len(good_exr) // 2])
write("textures/empty.png", b"")
write("textures/empty.exr", b"")
write("textures/garbage.png", garbage(300, 1))
write("textures/garbage.exr", garbage(300, 2))
write("textures/png-named.exr", good_png)
write("textures/exr-named.png", good_exr)
write("textures/texture.bmp", b"BM" + garbage(60, 3))
write("textures/nan.exr", exr(2, 2, (float("nan"), 0.5, 0.5)))
write("textures/too-bright.exr", exr(2, 2, (2.0, 0.5, 0.5)))
# a valid header claiming 100000 x 100000 pixels, and no pixel data
write("textures/huge.exr", exr(1, 1, (0.5, 0.5, 0.5), data_window=(0, 0, 99999, 99999))[:400])
huge_png = bytearray(png(2, 2, [[0] * 6, [0] * 6]))
struct.pack_into(">II", huge_png, 16, 100000, 100000)
struct.pack_into(">I", huge_png, 29, zlib.crc32(bytes(huge_png[12:29])))
write("textures/huge.png", bytes(huge_png))

# ---------------------------------------------------------------------------------------------------------
# meshes (line numbers matter: tests/malformed.rs names them)

TRI = "v 0 0 0\nv 1 0 0\nv 0 0 1\n"
write("meshes/index-out-of-range.obj", TRI + "f 1 2 7\n")
write("meshes/zero-index.obj", TRI + "f 0 1 2\n")
write("meshes/negative-index.obj", TRI + "f -1 -2 -9\n")
write("meshes/normal-index.obj", TRI + "vn 0 1 0\nf 1//1 2//1 3//5\n")
write("meshes/nan-coordinate.obj", "v 0 0 0\nv 1 nan 0\nv 0 0 1\nf 1 2 3\n")
write("meshes/inf-coordinate.obj", "v 0 0 0\nv 1 0 0\nv 0 inf 1\nf 1 2 3\n")
write("meshes/huge-coordinate.obj", "v 0 0 0\nv 1e30 0 0\nv 0 0 1\nf 1 2 3\n")
write("meshes/bad-number.obj", "v 0 0 0\nv 1 0 zero\nv 0 0 1\nf 1 2 3\n")
write("meshes/short-vertex.obj", "v 0 0 0\nv 1 0\nv 0 0 1\nf 1 2 3\n")
write("meshes/short-face.obj", TRI + "f 1 2\n")
write("meshes/bad-corner.obj", TRI + "f 1/1/1/1 2 3\n")
# every triangle has zero area: collinear, repeated vertices
write("meshes/only-degenerate.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n")
# one good triangle, one collinear
write("meshes/some-degenerate.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 0 1\nf 1 2 4\nf 1 2 3\n")
write("meshes/empty.obj", "")
write("meshes/no-faces.obj", "# only vertices\n" + TRI)
write("meshes/binary-garbage.obj", b"v 0 0 0\n" + garbage(200, 4).replace(b"\n", b"\xff"))
write("meshes/text-garbage.obj", "Lorem ipsum dolor sit amet,\nconsectetur adipiscing elit.\n")
write("meshes/garbage.mtl", garbage(200, 5))
write("meshes/garbage-mtl.obj", "mtllib garbage.mtl\nusemtl nothing\n" + TRI + "f 1 2 3\n")
write("meshes/missing-mtl.obj", "mtllib nowhere.mtl\n" + TRI + "f 1 2 3\n")
write("meshes/unsupported.obj", TRI + "f 1 2 3\ncstype bspline\ncurv 0 1 1 2\n")
# tobj checks face indices when an object ends: here at the `o` statement on line 5
write("meshes/index-before-object.obj", TRI + "f 1 2 7\no second\nf 1 2 3\n")
# an index whose arithmetic overflows in tobj (6148914691236517207 * 3 wraps around 2^64)
write("meshes/overflowing-index.obj", TRI + "vn 0 1 0\nvn 0 0 1\nf 1//6148914691236517207 2//1 3//1\n")
# one corner of three has a normal
write("meshes/partial-normals.obj", TRI + "vn 0 1 0\nf 1//1 2 3\n")
# tobj allows no comment after a statement: `# origin` reads as two more numbers of a vertex colour
write("meshes/comment-after-vertex.obj", "v 0 0 0 # origin\nv 1 0 0\nv 0 0 1\nf 1 2 3\n")
# a colour of two numbers: tobj's MTL parser panics on it, so the load shows that MTL files are not read
write("meshes/short-colour.mtl", "newmtl m\nKd 1 2\n")
write("meshes/short-colour-mtl.obj", "mtllib short-colour.mtl\nusemtl m\n" + TRI + "f 1 2 3\n")

# ---------------------------------------------------------------------------------------------------------
# scenes: a camera, one material, one shape, one light, one member per line, so that line numbers are known:
# line 1 "{", 2 camera, 3 render, 4 materials, 5 shapes, 6 lights, 7 "}"

CAMERA = '"camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "fov": 40, "resolution": [8, 6]}'
RENDER = '"render": {"spp": 1}'
WHITE = '"materials": {"white": {"type": "diffuse", "albedo": [0.7, 0.7, 0.7]}}'
QUAD = '{"type": "quad", "corner": [-1, 0, -1], "edge_u": [2, 0, 0], "edge_v": [0, 0, 2], "material": "white"}'
POINT = '{"type": "point", "position": [0, 2, 1], "intensity": [2, 2, 2]}'


def scene(camera=CAMERA, render=RENDER, materials=WHITE, shape=QUAD, light=POINT):
    members = [camera, render, materials, f'"shapes": [{shape}]', f'"lights": [{light}]']
    return "{\n" + ",\n".join(members) + "\n}\n"


def obj_shape(name, extra=""):
    return f'{{"type": "obj", "file": "meshes/{name}.obj", "material": "white"{extra}}}'


def textured(name):
    return f'"materials": {{"white": {{"type": "diffuse", "albedo": {{"texture": "textures/{name}"}}}}}}'


write("scene-wrong-type.json", scene(camera=CAMERA.replace('"fov": 40', '"fov": "wide"')))
write("scene-wrong-type-in-shape.json", scene(shape=QUAD.replace('"corner": [-1, 0, -1]', '"corner": "origin"')))
write("scene-unknown-field.json", scene(shape=QUAD.replace('"material"', '"colour": 1, "material"')))
write("scene-unknown-top-level.json", scene(render='"rendr": {"spp": 1}'))
write("scene-bad-material-reference.json", scene(shape=QUAD.replace('"white"}', '"gold"}')))
write("scene-unknown-shape-type.json", scene(shape='{"type": "torus", "material": "white"}'))
write("scene-missing-type.json", scene(light='{"position": [0, 2, 1], "intensity": [2, 2, 2]}'))
write("scene-huge-number.json", scene(light=POINT.replace("[2, 2, 2]", "[2, 1e39, 2]")))
write("scene-overflowing-number.json", scene(camera=CAMERA.replace('"fov": 40', '"fov": 1e999')))
write("scene-nan-literal.json", scene(camera=CAMERA.replace('"fov": 40', '"fov": NaN')))
write("scene-huge-coordinate.json", scene(shape=QUAD.replace('"corner": [-1, 0, -1]', '"corner": [-1e30, 0, -1]')))
write("scene-huge-after-transform.json", scene(shape=QUAD.replace('"white"}', '"white", "transform": [{"scale": 1e12}]}')))
write("scene-overflowing-transform.json", scene(shape=QUAD.replace('"white"}', '"white", "transform": [{"scale": 1e20}]}')))
write("scene-too-bright.json", scene(light=POINT.replace("[2, 2, 2]", "[2, 1e30, 2]")))
write("scene-huge-light-position.json", scene(light=POINT.replace("[0, 2, 1]", "[0, 2e12, 1]")))
write("scene-negative-resolution.json", scene(camera=CAMERA.replace("[8, 6]", "[-8, 6]")))
write("scene-zero-resolution.json", scene(camera=CAMERA.replace("[8, 6]", "[0, 10]")))
write("scene-absurd-resolution.json", scene(camera=CAMERA.replace("[8, 6]", "[100000, 100000]")))
write("scene-zero-spp.json", scene(render='"render": {"spp": 0}'))
write("scene-huge-spp.json", scene(render='"render": {"spp": 1099511627776}'))
write("scene-absurd-depth.json", scene(render='"render": {"max_depth": 1000000}'))
write("scene-zero-radius.json", scene(shape='{"type": "sphere", "center": [0, 0, 0], "radius": 0, "material": "white"}'))
write("scene-singular-transform.json", scene(shape=QUAD.replace('"white"}', '"white", "transform": [{"scale": [1, 0, 1]}]}')))
write("scene-syntax-error.json", scene(materials=WHITE.replace('"diffuse",', '"diffuse"')))
write("scene-truncated.json", scene()[:200])
write("scene-empty.json", "")
# 1000 nested arrays as a light: the parser's recursion limit, not a stack overflow
write("scene-deep-nesting.json", scene(light="[" * 1000 + "]" * 1000))
write("scene-not-an-object.json", "[1, 2, 3]\n")
write("scene-binary-garbage.json", garbage(300, 6))
for name in [
    "index-out-of-range", "zero-index", "negative-index", "normal-index", "nan-coordinate", "inf-coordinate",
    "huge-coordinate", "bad-number", "short-vertex", "short-face", "bad-corner", "only-degenerate",
    "some-degenerate", "empty", "no-faces", "binary-garbage", "text-garbage", "garbage-mtl", "missing-mtl",
    "unsupported", "index-before-object", "overflowing-index", "partial-normals", "comment-after-vertex",
    "short-colour-mtl",
]:
    # beside the lit quad, so that a mesh dropped whole still leaves a lit scene (no probe warning)
    write(f"obj-{name}.json", scene(shape=obj_shape(name) + ", " + QUAD))
write("obj-missing-file.json", scene(shape=obj_shape("nowhere")))
for name in [
    "truncated.png", "truncated.exr", "empty.png", "empty.exr", "garbage.png", "garbage.exr",
    "png-named.exr", "exr-named.png", "texture.bmp", "nan.exr", "too-bright.exr", "huge.exr", "huge.png",
    "missing.png",
]:
    write(f"texture-{name.replace('.', '-')}.json", scene(materials=textured(name)))
write(
    "environment-garbage-exr.json",
    scene(light='{"type": "environment", "file": "textures/garbage.exr"}'),
)
write("good-textures.json", scene(materials=textured("good.png"), light='{"type": "environment", "file": "textures/good.exr"}'))
