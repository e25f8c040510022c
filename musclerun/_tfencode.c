/* The /tf messages in C (musclerun.scene.FrameTransformsEncoder.encode).

   encode(frames, values, times) -> list of bytes: one foxglove.FrameTransforms message per
   instant, the bytes of the Python encoder (tests/test_scene.py compares the two).

   frames: per transform, the bytes of its parent_frame_id and child_frame_id fields;
   values: float64 (k, n, 7), per instant and transform the translation x, y, z and the
   rotation x, y, z, w; times: uint64 (k,), the timestamps [ns].

   Each FrameTransform is written as timestamp (field 1; a google.protobuf.Timestamp
   whose zero fields are left out, as protobuf does), the two frame fields, translation
   (field 4) and rotation (field 5) with every double present (fixed64). */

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

static PyMethodDef methods[] = {
    {"encode", encode, METH_VARARGS, "foxglove.FrameTransforms messages, one per instant."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_tfencode", "The /tf messages in C.", -1, methods,
};

PyMODINIT_FUNC PyInit__tfencode(void) { return PyModule_Create(&module); }
