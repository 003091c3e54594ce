/* The C API from C, driven by tests/c_api.rs:
 *
 *   trace open BLOB RAYS ANSWERS FILTERED
 *       Open BLOB, trace the rays of the *.rays file RAYS one at a time and
 *       in a batch (which must agree), writing the answers to ANSWERS (*.occ)
 *       and the answers with the half-mask filter to FILTERED; a filter that
 *       rejects every hit must answer 0 for every ray.
 *   trace bake MESH RAYS BLOB ANSWERS FILTERED
 *       Bake the mesh file MESH (uint32 vertex count, uint32 triangle count,
 *       3 floats per vertex, 3 uint32 indices per triangle) trained on RAYS
 *       with the half-mask filter, write it to BLOB, open BLOB again and
 *       trace RAYS as `open` does.
 *   trace errors BLOB
 *       Check that bad arguments give the documented status and a message.
 *
 * Exits 0 when every check passed, else prints what failed and exits 1. */
#include "srdh.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The half mask: a primitive id's hashed bit, as tests/c_api.rs hashes it. */
static int kept(uint32_t primitive) { return ((primitive * 0x9E3779B1u) >> 16 & 1u) == 0; }

static int calls; /* Filter calls, to check that the filter ran. */

static int half_mask(void *user, uint32_t primitive, float t, float u, float v) {
    (void)t;
    ++*(int *)user;
    /* Barycentrics of an accepted hit are inside the triangle. */
    if (u < 0.0f || v < 0.0f || u > 1.0f || v > 1.0f) {
        fprintf(stderr, "barycentrics out of range: %g %g\n", u, v);
        exit(1);
    }
    return kept(primitive);
}

/* The half mask with no state: safe to call from several threads at once. */
static int half_mask_pure(void *user, uint32_t primitive, float t, float u, float v) {
    (void)user, (void)t, (void)u, (void)v;
    return kept(primitive);
}

static int reject_all(void *user, uint32_t primitive, float t, float u, float v) {
    (void)user, (void)primitive, (void)t, (void)u, (void)v;
    return 0;
}

static void fail(const char *what) {
    fprintf(stderr, "%s: %s\n", what, srdh_last_error());
    exit(1);
}

static void *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        perror(path);
        exit(1);
    }
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    void *data = malloc(size > 0 ? (size_t)size : 1);
    if (!data || fread(data, 1, (size_t)size, f) != (size_t)size) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(1);
    }
    fclose(f);
    *len = (size_t)size;
    return data;
}

static void write_file(const char *path, const void *data, size_t len) {
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(data, 1, len, f) != len || fclose(f) != 0) {
        fprintf(stderr, "cannot write %s\n", path);
        exit(1);
    }
}

/* The rays of a *.rays file (FORMATS.md): a 16-byte header, then records. */
static srdh_ray *read_rays(const char *path, size_t *count) {
    size_t len;
    unsigned char *bytes = read_file(path, &len);
    uint32_t version, n;
    if (len < 16 || memcmp(bytes, "SRDHRAYS", 8) != 0) {
        fprintf(stderr, "%s is not a ray file\n", path);
        exit(1);
    }
    memcpy(&version, bytes + 8, 4);
    memcpy(&n, bytes + 12, 4);
    if (version != 1 || len != 16 + 32 * (size_t)n) {
        fprintf(stderr, "%s: bad version or size\n", path);
        exit(1);
    }
    srdh_ray *rays = malloc(n ? n * sizeof(srdh_ray) : 1);
    memcpy(rays, bytes + 16, n * sizeof(srdh_ray));
    free(bytes);
    *count = n;
    return rays;
}

/* Trace `rays` through `bvh` every way, writing both answer files. */
static void trace_all(const srdh_bvh *bvh, const srdh_ray *rays, size_t count, const char *answers_path,
                      const char *filtered_path) {
    uint8_t *answers = malloc(count ? count : 1);
    uint8_t *filtered = malloc(count ? count : 1);
    uint8_t *none = malloc(count ? count : 1);
    if (srdh_occluded_batch(bvh, rays, count, answers, NULL, NULL) != SRDH_STATUS_OK) fail("batch");
    calls = 0;
    if (srdh_occluded_batch(bvh, rays, count, filtered, half_mask, &calls) != SRDH_STATUS_OK) fail("filtered batch");
    if (srdh_occluded_batch(bvh, rays, count, none, reject_all, NULL) != SRDH_STATUS_OK) fail("reject-all batch");
    size_t occluded = 0;
    for (size_t i = 0; i < count; ++i) {
        int one = srdh_occluded(bvh, &rays[i], NULL, NULL);
        int one_filtered = srdh_occluded(bvh, &rays[i], half_mask, &calls);
        if (one != answers[i] || one_filtered != filtered[i]) {
            fprintf(stderr, "ray %zu: srdh_occluded says %d/%d, the batch %d/%d\n", i, one, one_filtered,
                    answers[i], filtered[i]);
            exit(1);
        }
        if (none[i] != 0 || srdh_occluded(bvh, &rays[i], reject_all, NULL) != 0) {
            fprintf(stderr, "ray %zu: occluded with every hit rejected\n", i);
            exit(1);
        }
        if (filtered[i] > answers[i]) {
            fprintf(stderr, "ray %zu: occluded with a filter, not without\n", i);
            exit(1);
        }
        occluded += answers[i];
    }
    if (occluded > 0 && calls == 0) {
        fprintf(stderr, "the filter was never called\n");
        exit(1);
    }
    write_file(answers_path, answers, count);
    write_file(filtered_path, filtered, count);
    printf("%zu rays, %zu occluded, %d filter calls\n", count, occluded, calls);
    free(answers), free(filtered), free(none);
}

static int open_and_trace(int argc, char **argv) {
    if (argc != 6) return 2;
    srdh_bvh *bvh = NULL;
    if (srdh_bvh_open_path(argv[2], &bvh) != SRDH_STATUS_OK) fail("open");
    size_t count;
    srdh_ray *rays = read_rays(argv[3], &count);
    trace_all(bvh, rays, count, argv[4], argv[5]);
    /* The same blob from bytes answers the same. */
    size_t len;
    void *bytes = read_file(argv[2], &len);
    srdh_bvh *copy = NULL;
    if (srdh_bvh_from_bytes(bytes, len, &copy) != SRDH_STATUS_OK) fail("from bytes");
    free(bytes); /* The handle owns a copy. */
    if (srdh_bvh_triangle_count(copy) != srdh_bvh_triangle_count(bvh)) fail("triangle count");
    for (size_t i = 0; i < count; ++i) {
        if (srdh_occluded(copy, &rays[i], NULL, NULL) != srdh_occluded(bvh, &rays[i], NULL, NULL)) {
            fprintf(stderr, "ray %zu: the copy answers otherwise\n", i);
            return 1;
        }
    }
    srdh_bvh_free(copy);
    srdh_bvh_free(bvh);
    free(rays);
    return 0;
}

static int bake_and_trace(int argc, char **argv) {
    if (argc != 7) return 2;
    size_t len;
    unsigned char *mesh = read_file(argv[2], &len);
    uint32_t vertices, triangles;
    memcpy(&vertices, mesh, 4);
    memcpy(&triangles, mesh + 4, 4);
    if (len != 8 + 12 * (size_t)vertices + 12 * (size_t)triangles) {
        fprintf(stderr, "%s: bad mesh size\n", argv[2]);
        return 1;
    }
    float *positions = malloc(12 * (size_t)vertices + 1);
    uint32_t *indices = malloc(12 * (size_t)triangles + 1);
    memcpy(positions, mesh + 8, 12 * (size_t)vertices);
    memcpy(indices, mesh + 8 + 12 * (size_t)vertices, 12 * (size_t)triangles);
    size_t count;
    srdh_ray *rays = read_rays(argv[3], &count);
    /* The bake calls the filter from several threads: the stateless one. */
    srdh_bvh *bvh = NULL;
    if (srdh_bake(positions, vertices, indices, triangles, rays, count, half_mask_pure, NULL, &bvh) != SRDH_STATUS_OK)
        fail("bake");
    if (srdh_bvh_triangle_count(bvh) != triangles) fail("baked triangle count");
    if (srdh_bvh_write(bvh, argv[4]) != SRDH_STATUS_OK) fail("write");
    srdh_bvh_free(bvh);
    srdh_bvh *opened = NULL;
    if (srdh_bvh_open_path(argv[4], &opened) != SRDH_STATUS_OK) fail("open the baked blob");
    trace_all(opened, rays, count, argv[5], argv[6]);
    srdh_bvh_free(opened);
    free(positions), free(indices), free(rays), free(mesh);
    return 0;
}

static void expect(srdh_status got, srdh_status want, const char *what) {
    if (got != want) {
        fprintf(stderr, "%s: status %d, expected %d (%s)\n", what, (int)got, (int)want, srdh_last_error());
        exit(1);
    }
    if (want != SRDH_STATUS_OK && srdh_last_error()[0] == '\0') {
        fprintf(stderr, "%s: no error message\n", what);
        exit(1);
    }
}

static int errors(int argc, char **argv) {
    if (argc != 3) return 2;
    srdh_bvh *bvh = NULL;
    expect(srdh_bvh_open_path("/nonexistent/scene.srdh", &bvh), SRDH_STATUS_IO, "a missing file");
    if (strstr(srdh_last_error(), "/nonexistent/scene.srdh") == NULL) fail("the message names the path");
    expect(srdh_bvh_open_path(NULL, &bvh), SRDH_STATUS_NULL_ARGUMENT, "a NULL path");
    expect(srdh_bvh_open_path(argv[2], NULL), SRDH_STATUS_NULL_ARGUMENT, "a NULL out");
    const unsigned char garbage[100] = {1, 2, 3};
    expect(srdh_bvh_from_bytes(garbage, sizeof garbage, &bvh), SRDH_STATUS_INVALID_BLOB, "garbage bytes");
    expect(srdh_bvh_from_bytes(NULL, 10, &bvh), SRDH_STATUS_NULL_ARGUMENT, "NULL bytes");
    if (bvh != NULL) fail("a failed open wrote a handle");
    srdh_ray ray = {{0, 0, 0}, 0.0f, {0, 0, 1}, 1.0f};
    if (srdh_occluded(NULL, &ray, NULL, NULL) != -1) fail("tracing a NULL handle");
    expect(srdh_bvh_open_path(argv[2], &bvh), SRDH_STATUS_OK, "the blob");
    if (srdh_occluded(bvh, NULL, NULL, NULL) != -1) fail("tracing a NULL ray");
    uint8_t out[1];
    expect(srdh_occluded_batch(bvh, NULL, 1, out, NULL, NULL), SRDH_STATUS_NULL_ARGUMENT, "NULL rays");
    expect(srdh_occluded_batch(bvh, &ray, 1, NULL, NULL, NULL), SRDH_STATUS_NULL_ARGUMENT, "NULL answers");
    expect(srdh_occluded_batch(bvh, &ray, SIZE_MAX / 8, out, NULL, NULL), SRDH_STATUS_INVALID_ARGUMENT,
           "an overflowing count");
    expect(srdh_occluded_batch(bvh, NULL, 0, NULL, NULL, NULL), SRDH_STATUS_OK, "an empty batch");
    expect(srdh_bvh_write(bvh, "/nonexistent/dir/out.srdh"), SRDH_STATUS_IO, "an unwritable path");
    srdh_bvh_free(bvh);
    srdh_bvh_free(NULL);
    const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t bad[3] = {0, 1, 3};
    expect(srdh_bake(positions, 3, bad, 1, NULL, 0, NULL, NULL, &bvh), SRDH_STATUS_INVALID_ARGUMENT,
           "an index past the vertices");
    if (strstr(srdh_last_error(), "triangle 0") == NULL) fail("the message names the triangle");
    const float far[9] = {0, 0, 0, 1, 0, 0, 0, 1e38f, 1.0f / 0.0f};
    const uint32_t good[3] = {0, 1, 2};
    expect(srdh_bake(far, 3, good, 1, NULL, 0, NULL, NULL, &bvh), SRDH_STATUS_INVALID_ARGUMENT,
           "an infinite vertex");
    expect(srdh_bake(positions, SIZE_MAX / 2, good, 1, NULL, 0, NULL, NULL, &bvh), SRDH_STATUS_INVALID_ARGUMENT,
           "an overflowing vertex count");
    expect(srdh_bake(positions, 3, good, 1, NULL, 0, NULL, NULL, NULL), SRDH_STATUS_NULL_ARGUMENT, "a NULL out");
    /* An empty mesh bakes an empty tree, which hides nothing. */
    expect(srdh_bake(NULL, 0, NULL, 0, NULL, 0, NULL, NULL, &bvh), SRDH_STATUS_OK, "an empty mesh");
    if (srdh_occluded(bvh, &ray, NULL, NULL) != 0) fail("an empty tree occludes");
    srdh_bvh_free(bvh);
    printf("every error checked\n");
    return 0;
}

int main(int argc, char **argv) {
    int status = 2;
    if (argc >= 2 && strcmp(argv[1], "open") == 0) status = open_and_trace(argc, argv);
    if (argc >= 2 && strcmp(argv[1], "bake") == 0) status = bake_and_trace(argc, argv);
    if (argc >= 2 && strcmp(argv[1], "errors") == 0) status = errors(argc, argv);
    if (status == 2) fprintf(stderr, "usage: trace open|bake|errors ...\n");
    return status;
}
