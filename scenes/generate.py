#!/usr/bin/env python3
"""Writes the procedurally built gallery scenes (veach-mis, veach-bidir, water-caustic, point-caustic) and
their meshes. Run from the repository root: python3 scenes/generate.py. The outputs are committed; this
script documents how they were made."""
import json, math, os

HERE = os.path.dirname(os.path.abspath(__file__))


def sub(a, b): return [a[i] - b[i] for i in range(3)]
def add(a, b): return [a[i] + b[i] for i in range(3)]
def mul(a, s): return [x * s for x in a]
def dot(a, b): return sum(a[i] * b[i] for i in range(3))
def cross(a, b): return [a[1]*b[2]-a[2]*b[1], a[2]*b[0]-a[0]*b[2], a[0]*b[1]-a[1]*b[0]]
def norm(a):
    l = math.sqrt(dot(a, a)); return [x / l for x in a]
def r(v): return [round(x, 5) for x in v]


def quad(name, corner, eu, ev, material, **kw):
    d = {"type": "quad", "name": name, "corner": r(corner), "edge_u": r(eu), "edge_v": r(ev), "material": material}
    d.update(kw)
    return d


def write(name, scene):
    with open(os.path.join(HERE, name + ".json"), "w") as f:
        json.dump(scene, f, indent=1)
        f.write("\n")


def veach_mis():
    """Veach 1997, fig. 9.2: four glossy plates of increasing roughness reflect four spherical lights of
    increasing size and equal power."""
    cam = [0.0, 2.0, 15.0]
    target = [0.0, -0.6, 2.5]
    lights_y, lights_z = 4.0, -3.5
    radii = [0.03, 0.1, 0.3, 0.9]
    xs = [-3.75, -1.25, 1.25, 3.75]
    mats = {
        "floor": {"type": "diffuse", "albedo": [0.3, 0.3, 0.3]},
        "wall": {"type": "diffuse", "albedo": [0.25, 0.25, 0.25]},
        "lamp": {"type": "diffuse", "albedo": [0.0, 0.0, 0.0]},
    }
    shapes = [
        quad("floor", [-12, -4, 8], [24, 0, 0], [0, 0, -20], "floor"),
        quad("back wall", [-12, -4, -12], [24, 0, 0], [0, 16, 0], "wall"),
    ]
    alphas = [0.005, 0.02, 0.06, 0.15]
    plates = [([0.0, -2.71, 4.8], alphas[0]), ([0.0, -2.0, 3.6], alphas[1]), ([0.0, -1.13, 2.45], alphas[2]), ([0.0, -0.14, 1.35], alphas[3])]
    light_c = [0.0, lights_y, lights_z]
    for i, (c, a) in enumerate(plates):
        mname = "plate%d" % i
        mats[mname] = {"type": "conductor", "material": "none", "reflectance": [0.35, 0.35, 0.35], "alpha": a}
        n = norm(add(norm(sub(cam, c)), norm(sub(light_c, c))))
        # plate spans x in [-4, 4] and 0.9 deep, tilted so its normal is n
        u = [1.0, 0.0, 0.0]
        v = norm(cross(n, u))  # in the plate, perpendicular to x
        eu = mul(u, 8.0)
        ev = mul(v, 0.9)
        corner = sub(sub(c, mul(eu, 0.5)), mul(ev, 0.5))
        # edges ordered so edge_u x edge_v = n
        if dot(cross(eu, ev), n) < 0:
            corner, eu, ev = add(corner, ev), eu, mul(ev, -1)
        shapes.append(quad("plate %d (alpha %g)" % (i, a), corner, eu, ev, mname))
    power = 100.0
    for x, rad in zip(xs, radii):
        le = power / (4 * math.pi ** 2 * rad * rad)
        shapes.append({"type": "sphere", "name": "light r=%g" % rad, "center": [x, lights_y, lights_z], "radius": rad,
                       "material": "lamp", "emission": [round(le, 4)] * 3})
    # a dim fill light so the plates' bodies are visible
    shapes.append({"type": "sphere", "name": "fill light", "center": [10.0, 10.0, 4.0], "radius": 0.5, "material": "lamp",
                   "emission": [8.0, 8.0, 8.0]})
    write("veach-mis", {
        "camera": {"position": cam, "look_at": target, "up": [0, 1, 0], "fov": 34, "resolution": [384, 256]},
        "render": {"integrator": "bdpt", "spp": 32, "max_depth": 8, "seed": 0},
        "materials": mats, "shapes": shapes})


def box(name, lo, hi, material, **kw):
    d = {"type": "box", "name": name, "min": lo, "max": hi, "material": material}
    d.update(kw)
    return d


def veach_bidir():
    """After Veach 1997, fig. 10.8: a room lit by a lamp whose bulb sits inside a glass shade under an opaque
    reflector, so nearly all light reaches the room after a reflection or a refraction."""
    mats = {
        "wall": {"type": "diffuse", "albedo": [0.7, 0.68, 0.62]},
        "floor": {"type": "diffuse", "albedo": [0.45, 0.35, 0.25]},
        "table": {"type": "plastic", "diffuse": [0.3, 0.15, 0.07], "ior": 1.5},
        "glass": {"type": "dielectric", "ior": 1.5},
        "reflector": {"type": "conductor", "material": "Al", "alpha": 0.05},
        "bulb": {"type": "diffuse", "albedo": [0.0, 0.0, 0.0]},
        "teapot-ish": {"type": "conductor", "material": "Cu", "alpha": 0.15},
        "blue": {"type": "diffuse", "albedo": [0.1, 0.2, 0.5]},
    }
    W, H, D = 3.0, 2.6, 3.0  # half width, height, half depth
    shapes = [
        quad("floor", [-W, 0, D], [2 * W, 0, 0], [0, 0, -2 * D], "floor"),
        quad("ceiling", [-W, H, -D], [2 * W, 0, 0], [0, 0, 2 * D], "wall"),
        quad("back wall", [-W, 0, -D], [2 * W, 0, 0], [0, H, 0], "wall"),
        quad("front wall", [W, 0, D], [-2 * W, 0, 0], [0, H, 0], "wall"),
        quad("left wall", [-W, 0, D], [0, 0, -2 * D], [0, H, 0], "wall"),
        quad("right wall", [W, 0, -D], [0, 0, 2 * D], [0, H, 0], "wall"),
        box("table top", [-1.2, 0.72, -2.4], [1.2, 0.78, -1.2], "table"),
        box("table leg 1", [-1.15, 0, -2.35], [-1.05, 0.72, -2.25], "table"),
        box("table leg 2", [1.05, 0, -2.35], [1.15, 0.72, -2.25], "table"),
        box("table leg 3", [-1.15, 0, -1.35], [-1.05, 0.72, -1.25], "table"),
        box("table leg 4", [1.05, 0, -1.35], [1.15, 0.72, -1.25], "table"),
        {"type": "sphere", "name": "glass shade", "center": [0.0, 1.08, -1.8], "radius": 0.3, "material": "glass"},
        {"type": "sphere", "name": "bulb", "center": [0.0, 1.08, -1.8], "radius": 0.06, "material": "bulb",
         "emission": [120.0, 100.0, 70.0]},
        # an open-bottomed reflector hood over the shade: light leaves downward onto the table and up only
        # through the gap, so the room is lit indirectly
        box("reflector top", [-0.45, 1.5, -2.25], [0.45, 1.52, -1.35], "reflector"),
        {"type": "sphere", "name": "copper ball", "center": [1.6, 0.35, 0.3], "radius": 0.35, "material": "teapot-ish"},
        box("blue box", [-2.2, 0, -0.3], [-1.4, 0.8, 0.5], "blue", transform=[]),
    ]
    write("veach-bidir", {
        "camera": {"position": [0.3, 1.5, 2.9], "look_at": [-0.1, 0.8, -1.5], "up": [0, 1, 0], "fov": 55,
                   "resolution": [256, 192]},
        "render": {"integrator": "bdpt", "spp": 24, "max_depth": 12, "seed": 0},
        "materials": mats, "shapes": shapes})


def water_mesh(path, n=128, size=4.0, height=0.0, amp=0.06):
    """A wavy water surface: a grid with a sum of sines as height, smooth normals from the analytic gradient."""
    waves = [(1.7, 0.3, 1.0, 0.0), (2.9, -1.1, 0.6, 1.3), (4.3, 2.2, 0.35, 2.1), (7.1, -3.7, 0.2, 0.4)]
    def h(x, z):
        return height + amp * sum(a * math.sin(kx * x + kz * z + ph) for kx, kz, a, ph in waves)
    def grad(x, z):
        gx = amp * sum(a * kx * math.cos(kx * x + kz * z + ph) for kx, kz, a, ph in waves)
        gz = amp * sum(a * kz * math.cos(kx * x + kz * z + ph) for kx, kz, a, ph in waves)
        return gx, gz
    with open(path, "w") as f:
        f.write("# wavy water surface, %dx%d quads, written by scenes/generate.py\n" % (n, n))
        for j in range(n + 1):
            for i in range(n + 1):
                x = -size / 2 + size * i / n
                z = -size / 2 + size * j / n
                f.write("v %.5f %.5f %.5f\n" % (x, h(x, z), z))
        for j in range(n + 1):
            for i in range(n + 1):
                x = -size / 2 + size * i / n
                z = -size / 2 + size * j / n
                gx, gz = grad(x, z)
                nn = norm([-gx, 1.0, -gz])
                f.write("vn %.5f %.5f %.5f\n" % tuple(nn))
        for j in range(n):
            for i in range(n):
                a = j * (n + 1) + i + 1
                b, c, d = a + 1, a + n + 2, a + n + 1
                # counter-clockwise seen from above (+y): normal up
                f.write("f %d//%d %d//%d %d//%d\n" % (a, a, d, d, c, c))
                f.write("f %d//%d %d//%d %d//%d\n" % (a, a, c, c, b, b))


def water_caustic():
    water_mesh(os.path.join(HERE, "meshes", "water.obj"))
    mats = {
        "tiles": {"type": "diffuse", "albedo": [0.55, 0.7, 0.75]},
        "water": {"type": "dielectric", "ior": 1.33},
        "lamp": {"type": "diffuse", "albedo": [0.0, 0.0, 0.0]},
        "stone": {"type": "diffuse", "albedo": [0.6, 0.58, 0.5]},
    }
    s = 2.0
    shapes = [
        quad("pool floor", [-s, -1.2, s], [2 * s, 0, 0], [0, 0, -2 * s], "tiles"),
        quad("pool wall back", [-s, -1.2, -s], [2 * s, 0, 0], [0, 1.4, 0], "tiles"),
        quad("pool wall left", [-s, -1.2, s], [0, 0, -2 * s], [0, 1.4, 0], "tiles"),
        quad("pool wall right", [s, -1.2, -s], [0, 0, 2 * s], [0, 1.4, 0], "tiles"),
        quad("pool wall front", [s, -1.2, s], [-2 * s, 0, 0], [0, 1.4, 0], "tiles"),
        {"type": "obj", "name": "water surface", "file": "meshes/water.obj", "material": "water"},
        {"type": "sphere", "name": "pebble", "center": [0.5, -1.0, -0.4], "radius": 0.2, "material": "stone"},
    ]
    write("water-caustic", {
        # an underwater view: the floor is seen directly, the sun (a directional light) only through the
        # waves: E D S L paths from a delta light, which light tracing finds and path tracing cannot
        "camera": {"position": [0.0, -0.45, 1.9], "look_at": [0.0, -1.05, -0.6], "up": [0, 1, 0], "fov": 60,
                   "resolution": [256, 192]},
        "render": {"integrator": "bdpt", "spp": 32, "max_depth": 10, "seed": 0},
        "materials": mats, "shapes": shapes,
        "lights": [{"type": "directional", "direction": [-0.15, -1.0, 0.1], "irradiance": [1.6, 1.5, 1.3]},
                   {"type": "environment", "radiance": [0.05, 0.08, 0.12]}]})


def point_caustic():
    """A point light behind glass: the caustic on the floor is made only of L S+ D E paths from a delta light,
    which a path tracer cannot sample; light tracing and BDPT can."""
    mats = {
        "floor": {"type": "diffuse", "albedo": [0.7, 0.7, 0.7]},
        "wall": {"type": "diffuse", "albedo": [0.6, 0.55, 0.5]},
        "glass": {"type": "dielectric", "ior": 1.5},
        "lamp": {"type": "diffuse", "albedo": [0.0, 0.0, 0.0]},
    }
    shapes = [
        quad("floor", [-3, 0, 3], [6, 0, 0], [0, 0, -6], "floor"),
        quad("back wall", [-3, 0, -2], [6, 0, 0], [0, 4, 0], "wall"),
        {"type": "sphere", "name": "glass ball", "center": [0.0, 0.9, 0.0], "radius": 0.5, "material": "glass"},
        {"type": "sphere", "name": "dim sky light", "center": [-4.0, 6.0, 4.0], "radius": 1.0, "material": "lamp",
         "emission": [0.5, 0.5, 0.6]},
    ]
    write("point-caustic", {
        "camera": {"position": [0.0, 2.2, 4.2], "look_at": [0.0, 0.4, 0.0], "up": [0, 1, 0], "fov": 40,
                   "resolution": [256, 192]},
        "render": {"integrator": "bdpt", "spp": 32, "max_depth": 10, "seed": 0},
        "materials": mats, "shapes": shapes,
        "lights": [{"type": "point", "position": [0.0, 2.2, 0.0], "intensity": [6.0, 5.5, 4.5]}]})


if __name__ == "__main__":
    veach_mis()
    veach_bidir()
    water_caustic()
    point_caustic()
