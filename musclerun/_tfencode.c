/* The /tf messages in C (musclerun.scene.FrameTransformsEncoder.encode).

   encode(frames, values, times) -> list of bytes: one foxglove.FrameTransforms message per
   instant, the bytes of the Python encoder (tests/test_scene.py compares the two).

   frames: per transform, the bytes of its parent_frame_id and child_frame_id fields;
   values: float64 (k, n, 7), per instant and transform the translation x, y, z and the
   rotation x, y, z, w; times: uint64 (k,), the timestamps [ns].

   Each FrameTransform is written as timestamp (field 1; a google.protobuf.Timestamp
   whose zero fields are left out, as protobuf does), the two frame fields, translation
   (field 4) and rotation (field 5) with every double present (fixed64).

   poses(xpos, xquat, xmat, parents, out): the values of encode from world poses, the
   operations of musclerun.scene.relative_poses one by one (its bits: compiled without
   fused multiply-add). */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <stdint.h>
#include <string.h>

static size_t put_varint(unsigned char *out, uint64_t v) {
    size_t i = 0;
    while (v >= 0x80) {
        out[i++] = (unsigned char)(v & 0x7F) | 0x80;
        v >>= 7;
    }
    out[i++] = (unsigned char)v;
    return i;
}

static size_t varint_len(uint64_t v) {
    size_t n = 1;
    while (v >= 0x80) {
        v >>= 7;
        n++;
    }
    return n;
}

/* a google.protobuf.Timestamp payload of t nanoseconds into out (at most 22 bytes) */
static size_t put_timestamp(unsigned char *out, uint64_t t) {
    const uint64_t seconds = t / 1000000000u, nanos = t % 1000000000u;
    size_t i = 0;
    if (seconds) {
        out[i++] = 0x08;
        i += put_varint(out + i, seconds);
    }
    if (nanos) {
        out[i++] = 0x10;
        i += put_varint(out + i, nanos);
    }
    return i;
}

/* tag (field, wire type 1) and a little-endian double */
static size_t put_fixed64(unsigned char *out, int field, double value) {
    out[0] = (unsigned char)(field << 3 | 1);
    uint64_t bits;
    memcpy(&bits, &value, sizeof bits);
    for (int b = 0; b < 8; b++) out[1 + b] = (unsigned char)(bits >> (8 * b));
    return 9;
}

enum { TRANSLATION_LEN = 3 * 9, ROTATION_LEN = 4 * 9 };

static PyObject *encode(PyObject *self, PyObject *args) {
    PyObject *frames;
    Py_buffer values, times;
    if (!PyArg_ParseTuple(args, "O!y*y*", &PyTuple_Type, &frames, &values, &times)) return NULL;
    PyObject *out = NULL;
    unsigned char *buf = NULL;
    const Py_ssize_t n = PyTuple_GET_SIZE(frames);
    const Py_ssize_t k = times.len / (Py_ssize_t)sizeof(uint64_t);
    if (times.len != k * (Py_ssize_t)sizeof(uint64_t) ||
        values.len != k * n * 7 * (Py_ssize_t)sizeof(double)) {
        PyErr_SetString(PyExc_ValueError, "values must be (k, n, 7) float64, times (k,) uint64");
        goto done;
    }
    /* the transforms' frame fields, and the largest message */
    size_t frames_len = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyTuple_GET_ITEM(frames, i);
        if (!PyBytes_Check(f)) {
            PyErr_SetString(PyExc_TypeError, "frames must be bytes");
            goto done;
        }
        frames_len += (size_t)PyBytes_GET_SIZE(f);
    }
    /* per transform: 2 tags, 2 lengths (<= 10 bytes each), the timestamp (<= 22 bytes) */
    const size_t fixed = 2 + TRANSLATION_LEN + 2 + ROTATION_LEN;
    buf = (unsigned char *)PyMem_Malloc(frames_len + (size_t)n * (fixed + 2 + 20 + 22) + 1);
    if (buf == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    out = PyList_New(k);
    if (out == NULL) goto done;
    const double *v = (const double *)values.buf;
    const uint64_t *t = (const uint64_t *)times.buf;
    for (Py_ssize_t j = 0; j < k; j++) {
        unsigned char stamp[22];
        const size_t ts_len = put_timestamp(stamp, t[j]);
        size_t pos = 0;
        for (Py_ssize_t i = 0; i < n; i++) {
            PyObject *f = PyTuple_GET_ITEM(frames, i);
            const size_t f_len = (size_t)PyBytes_GET_SIZE(f);
            const size_t body = 1 + varint_len(ts_len) + ts_len + f_len + fixed;
            buf[pos++] = 0x0a; /* FrameTransforms.transforms (field 1) */
            pos += put_varint(buf + pos, body);
            buf[pos++] = 0x0a; /* FrameTransform.timestamp (field 1) */
            pos += put_varint(buf + pos, ts_len);
            memcpy(buf + pos, stamp, ts_len);
            pos += ts_len;
            memcpy(buf + pos, PyBytes_AS_STRING(f), f_len);
            pos += f_len;
            const double *x = v + ((size_t)j * (size_t)n + (size_t)i) * 7;
            buf[pos++] = 0x22; /* translation (field 4) */
            buf[pos++] = TRANSLATION_LEN;
            for (int c = 0; c < 3; c++) pos += put_fixed64(buf + pos, c + 1, x[c]);
            buf[pos++] = 0x2a; /* rotation (field 5) */
            buf[pos++] = ROTATION_LEN;
            for (int c = 0; c < 4; c++) pos += put_fixed64(buf + pos, c + 1, x[3 + c]);
        }
        PyObject *message = PyBytes_FromStringAndSize((const char *)buf, (Py_ssize_t)pos);
        if (message == NULL) {
            Py_CLEAR(out);
            goto done;
        }
        PyList_SET_ITEM(out, j, message);
    }
done:
    PyMem_Free(buf);
    PyBuffer_Release(&values);
    PyBuffer_Release(&times);
    return out;
}

/* poses(xpos, xquat, xmat, parents, out): xpos float64 (k, nb, 3), xquat (k, nb, 4)
   w x y z, xmat (k, nb, 9), parents intp (n,) with n = nb - 1, out float64 (k, n, 7):
   per transform R_p^T (x_c - x_p) and conj(q_p) q_c as x, y, z, w */
static PyObject *poses(PyObject *self, PyObject *args) {
    Py_buffer xpos, xquat, xmat, parents, out;
    if (!PyArg_ParseTuple(args, "y*y*y*y*w*", &xpos, &xquat, &xmat, &parents, &out))
        return NULL;
    PyObject *result = NULL;
    const Py_ssize_t n = parents.len / (Py_ssize_t)sizeof(Py_ssize_t), nb = n + 1;
    const Py_ssize_t k = xpos.len / (Py_ssize_t)(nb * 3 * sizeof(double));
    if (parents.len != n * (Py_ssize_t)sizeof(Py_ssize_t) ||
        xpos.len != k * nb * 3 * (Py_ssize_t)sizeof(double) ||
        xquat.len != k * nb * 4 * (Py_ssize_t)sizeof(double) ||
        xmat.len != k * nb * 9 * (Py_ssize_t)sizeof(double) ||
        out.len != k * n * 7 * (Py_ssize_t)sizeof(double)) {
        PyErr_SetString(PyExc_ValueError,
                        "xpos (k, nb, 3), xquat (k, nb, 4), xmat (k, nb, 9) float64, parents "
                        "(nb - 1,) intp, out (k, nb - 1, 7) float64");
        goto done;
    }
    const Py_ssize_t *par = (const Py_ssize_t *)parents.buf;
    for (Py_ssize_t i = 0; i < n; i++) {
        if (par[i] < 0 || par[i] >= nb) {
            PyErr_SetString(PyExc_ValueError, "a parent is not a body");
            goto done;
        }
    }
    for (Py_ssize_t j = 0; j < k; j++) {
        const double *pos = (const double *)xpos.buf + j * nb * 3;
        const double *quat = (const double *)xquat.buf + j * nb * 4;
        const double *mat = (const double *)xmat.buf + j * nb * 9;
        double *o = (double *)out.buf + j * n * 7;
        for (Py_ssize_t i = 0; i < n; i++, o += 7) {
            const Py_ssize_t pb = par[i], cb = i + 1;
            const double *r = mat + pb * 9, *p = quat + pb * 4, *c = quat + cb * 4;
            const double d0 = pos[cb * 3] - pos[pb * 3], d1 = pos[cb * 3 + 1] - pos[pb * 3 + 1],
                         d2 = pos[cb * 3 + 2] - pos[pb * 3 + 2];
            for (int a = 0; a < 3; a++) {
                double t = r[a] * d0;
                t += r[3 + a] * d1;
                t += r[6 + a] * d2;
                o[a] = t;
            }
            const double pw = p[0], px = p[1], py = p[2], pz = p[3];
            const double cw = c[0], cx = c[1], cy = c[2], cz = c[3];
            double q;
            q = pw * cx; q -= px * cw; q -= py * cz; q += pz * cy; o[3] = q; /* x */
            q = pw * cy; q += px * cz; q -= py * cw; q -= pz * cx; o[4] = q; /* y */
            q = pw * cz; q -= px * cy; q += py * cx; q -= pz * cw; o[5] = q; /* z */
            q = pw * cw; q += px * cx; q += py * cy; q += pz * cz; o[6] = q; /* w */
        }
    }
    result = Py_None;
    Py_INCREF(result);
done:
    PyBuffer_Release(&xpos);
    PyBuffer_Release(&xquat);
    PyBuffer_Release(&xmat);
    PyBuffer_Release(&parents);
    PyBuffer_Release(&out);
    return result;
}

static PyMethodDef methods[] = {
    {"encode", encode, METH_VARARGS, "foxglove.FrameTransforms messages, one per instant."},
    {"poses", poses, METH_VARARGS, "The values of encode from world poses."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_tfencode", "The /tf messages in C.", -1, methods,
};

#ifndef MUSCLERUN_SOURCE_SHA256 /* setup.py defines it: the SHA-256 of this file */
#define MUSCLERUN_SOURCE_SHA256 ""
#endif

PyMODINIT_FUNC PyInit__tfencode(void) {
    PyObject *mod = PyModule_Create(&module);
    if (mod == NULL) return NULL;
    if (PyModule_AddStringConstant(mod, "SOURCE_SHA256", MUSCLERUN_SOURCE_SHA256) < 0) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
