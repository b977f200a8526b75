/* Embree 3 beside veach's BVH on the same mesh and rays (benches/embree/compare.py; not part of CI).
 *
 * Reads the dump that `VEACH_BVH_DUMP=DIR target/release/deps/bvh-HASH` writes (benches/bvh.rs: vertices.f32,
 * indices.u32 and SET.rays with seven little-endian f32 per ray: origin, direction, t_max), builds one Embree
 * scene with one triangle geometry, then traces every named set REPEAT times on the calling thread and prints,
 * per pass, in the format of veach's driver mode:
 *
 *     SET: X M rays/CPU-s (N rays; H hits, sum t T)      closest hits (rtcIntersect1)
 *     occlusion: X M rays/CPU-s (N rays; B blocked)      occlusion (rtcOccluded1)
 *
 * SET is camera, incoherent or occlusion (rtcOccluded1 on the occlusion rays), or occlusion-closest
 * (rtcIntersect1 on the occlusion rays). Rays span [0, t_max], like veach's (0, t_max). Times are the calling
 * thread's CPU time (CLOCK_THREAD_CPUTIME_ID) around the loop over the rays, which includes copying each ray
 * into an RTCRayHit, as veach's driver includes reading its Ray.
 *
 * Usage: driver DIR [--sets camera,incoherent,occlusion] [--repeat R] [--quality medium|high]
 *                   [--isa avx2|avx512|sse4.2|...] [--threads N] [--robust] [--verbose] [--config STR]
 *        driver --version
 * --threads is the TBB thread count for the build (default 1; traversal always runs on the calling thread).
 * --isa caps the instruction set Embree selects (its `isa=` device option); by default it picks the best one
 * this CPU has. --robust sets RTC_SCENE_FLAG_ROBUST (watertight-ish, slower); the default, like Embree's, is off.
 * --verbose prints Embree's device information (verbose=1); --config appends STR to the device configuration
 * string (e.g. `--config verbose=2` also prints the BVH Embree builds). The MXCSR flush-to-zero and denormals-are-zero modes are set, as Embree's documentation recommends.
 *
 * Embree API: https://github.com/embree/embree/blob/v3.13.5/doc/src/api.md (public documentation).
 */
#define _POSIX_C_SOURCE 200809L
#include <embree3/rtcore.h>
#include <errno.h>
#include <math.h>
#include <pmmintrin.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <xmmintrin.h>

static void die(const char *fmt, const char *arg) {
    fprintf(stderr, "embree driver: ");
    fprintf(stderr, fmt, arg);
    fputc('\n', stderr);
    exit(1);
}

static void on_error(void *user, enum RTCError code, const char *msg) {
    (void)user;
    fprintf(stderr, "embree driver: Embree error %d: %s\n", (int)code, msg ? msg : "");
    exit(1);
}

static double clock_s(clockid_t id) {
    struct timespec ts;
    if (clock_gettime(id, &ts) != 0) {
        die("clock_gettime failed%s", "");
    }
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The whole of DIR/NAME, its size in *bytes. */
static void *read_file(const char *dir, const char *name, size_t *bytes) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "rb");
    if (!f) {
        die("cannot open %s (run the dump mode of benches/bvh.rs first)", path);
    }
    if (fseek(f, 0, SEEK_END) != 0) {
        die("cannot seek %s", path);
    }
    long n = ftell(f);
    rewind(f);
    void *buf = malloc(n > 0 ? (size_t)n : 1);
    if (!buf || fread(buf, 1, (size_t)n, f) != (size_t)n) {
        die("cannot read %s", path);
    }
    fclose(f);
    *bytes = (size_t)n;
    return buf;
}

/* Closest hits of `n` rays (7 floats each): hit count and sum of hit distances. Not inlined, so that callgrind's
 * --toggle-collect='trace_*' can count only the ray loops. */
__attribute__((noinline)) static void trace_closest(RTCScene scene, const float *rays, size_t n, size_t *hits, double *sum_t) {
    struct RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    size_t h = 0;
    double t = 0.0;
    for (size_t i = 0; i < n; i++) {
        const float *r = rays + 7 * i;
        struct RTCRayHit rh;
        rh.ray.org_x = r[0];
        rh.ray.org_y = r[1];
        rh.ray.org_z = r[2];
        rh.ray.tnear = 0.0f;
        rh.ray.dir_x = r[3];
        rh.ray.dir_y = r[4];
        rh.ray.dir_z = r[5];
        rh.ray.time = 0.0f;
        rh.ray.tfar = r[6];
        rh.ray.mask = 0xFFFFFFFFu;
        rh.ray.id = 0;
        rh.ray.flags = 0;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(scene, &ctx, &rh);
        if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
            h++;
            t += (double)rh.ray.tfar;
        }
    }
    *hits = h;
    *sum_t = t;
}

/* Blocked segments of `n` rays. */
__attribute__((noinline)) static size_t trace_occluded(RTCScene scene, const float *rays, size_t n) {
    struct RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    size_t blocked = 0;
    for (size_t i = 0; i < n; i++) {
        const float *r = rays + 7 * i;
        struct RTCRay ray;
        ray.org_x = r[0];
        ray.org_y = r[1];
        ray.org_z = r[2];
        ray.tnear = 0.0f;
        ray.dir_x = r[3];
        ray.dir_y = r[4];
        ray.dir_z = r[5];
        ray.time = 0.0f;
        ray.tfar = r[6];
        ray.mask = 0xFFFFFFFFu;
        ray.id = 0;
        ray.flags = 0;
        rtcOccluded1(scene, &ctx, &ray);
        /* rtcOccluded1 sets tfar to -inf when it finds a hit */
        if (ray.tfar < 0.0f) {
            blocked++;
        }
    }
    return blocked;
}

int main(int argc, char **argv) {
    const char *dir = NULL;
    const char *sets = "camera,incoherent,occlusion";
    const char *quality = "medium";
    const char *isa = NULL;
    const char *extra = NULL;
    int repeat = 1;
    int threads = 1;
    int robust = 0;
    int verbose = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--version")) {
            verbose = -1;
        } else if (!strcmp(a, "--robust")) {
            robust = 1;
        } else if (!strcmp(a, "--verbose")) {
            verbose = 1;
        } else if (v && !strcmp(a, "--sets")) {
            sets = v, i++;
        } else if (v && !strcmp(a, "--repeat")) {
            repeat = atoi(v), i++;
        } else if (v && !strcmp(a, "--quality")) {
            quality = v, i++;
        } else if (v && !strcmp(a, "--isa")) {
            isa = v, i++;
        } else if (v && !strcmp(a, "--config")) {
            extra = v, i++;
        } else if (v && !strcmp(a, "--threads")) {
            threads = atoi(v), i++;
        } else if (a[0] != '-' && !dir) {
            dir = a;
        } else {
            die("unknown or incomplete argument %s (see the top of benches/embree/driver.c)", a);
        }
    }
    if (!dir && verbose != -1) {
        die("usage: driver DIR [--sets LIST] [--repeat R] [--quality medium|high] [--isa ISA] "
            "[--threads N] [--robust] [--verbose] [--config STR]%s", "");
    }
    if (repeat < 1 || threads < 1) {
        die("--repeat and --threads must be at least 1%s", "");
    }
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);

    char config[512];
    snprintf(config, sizeof config, "threads=%d,verbose=%d%s%s%s%s", threads, verbose != 0 ? 1 : 0,
             isa ? ",isa=" : "", isa ? isa : "", extra ? "," : "", extra ? extra : "");
    RTCDevice device = rtcNewDevice(config);
    if (!device) {
        die("rtcNewDevice(\"%s\") failed", config);
    }
    rtcSetDeviceErrorFunction(device, on_error, NULL);
    fflush(stdout);
    if (verbose == -1) {
        printf("embree %s (device \"%s\")\n", RTC_VERSION_STRING, config);
        rtcReleaseDevice(device);
        return 0;
    }

    size_t vbytes, ibytes;
    float *vertices = read_file(dir, "vertices.f32", &vbytes);
    unsigned *indices = read_file(dir, "indices.u32", &ibytes);
    size_t nv = vbytes / (3 * sizeof(float));
    size_t nt = ibytes / (3 * sizeof(unsigned));

    enum RTCBuildQuality q;
    if (!strcmp(quality, "medium")) {
        q = RTC_BUILD_QUALITY_MEDIUM;
    } else if (!strcmp(quality, "high")) {
        q = RTC_BUILD_QUALITY_HIGH;
    } else {
        die("--quality %s: medium or high", quality);
    }
    double w0 = clock_s(CLOCK_MONOTONIC), c0 = clock_s(CLOCK_PROCESS_CPUTIME_ID);
    RTCScene scene = rtcNewScene(device);
    rtcSetSceneBuildQuality(scene, q);
    rtcSetSceneFlags(scene, robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, q);
    /* Embree's own buffers: they carry the padding its vector loads of the last vertex need. */
    float *vb = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                        3 * sizeof(float), nv);
    unsigned *ib = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                           3 * sizeof(unsigned), nt);
    memcpy(vb, vertices, 3 * sizeof(float) * nv);
    memcpy(ib, indices, 3 * sizeof(unsigned) * nt);
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene);
    double wall = clock_s(CLOCK_MONOTONIC) - w0, cpu = clock_s(CLOCK_PROCESS_CPUTIME_ID) - c0;
    printf("embree %s: %zu triangles, %zu vertices, quality %s%s, isa %s, build %.3f s (%.3f CPU-s, %d "
           "thread%s)\n",
           RTC_VERSION_STRING, nt, nv, quality, robust ? " robust" : "", isa ? isa : "best", wall, cpu,
           threads, threads == 1 ? "" : "s");

    char *list = strdup(sets);
    for (char *save = NULL, *kind = strtok_r(list, ",", &save); kind; kind = strtok_r(NULL, ",", &save)) {
        int closest;
        const char *file;
        if (!strcmp(kind, "camera") || !strcmp(kind, "incoherent")) {
            closest = 1;
            file = kind;
        } else if (!strcmp(kind, "occlusion")) {
            closest = 0;
            file = "occlusion";
        } else if (!strcmp(kind, "occlusion-closest")) {
            closest = 1;
            file = "occlusion";
        } else {
            die("unknown ray set %s (camera, incoherent, occlusion, occlusion-closest)", kind);
        }
        char name[64];
        snprintf(name, sizeof name, "%s.rays", file);
        size_t bytes;
        float *rays = read_file(dir, name, &bytes);
        size_t n = bytes / (7 * sizeof(float));
        for (int pass = 0; pass < repeat; pass++) {
            char check[128];
            double t0 = clock_s(CLOCK_THREAD_CPUTIME_ID);
            if (closest) {
                size_t hits;
                double sum_t;
                trace_closest(scene, rays, n, &hits, &sum_t);
                snprintf(check, sizeof check, "%zu hits, sum t %.6f", hits, sum_t);
            } else {
                snprintf(check, sizeof check, "%zu blocked", trace_occluded(scene, rays, n));
            }
            double dt = clock_s(CLOCK_THREAD_CPUTIME_ID) - t0;
            printf("%s: %.3f M rays/CPU-s (%zu rays; %s)\n", kind, (double)n / dt * 1e-6, n, check);
            fflush(stdout);
        }
        free(rays);
    }
    free(list);
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
    free(vertices);
    free(indices);
    return 0;
}
