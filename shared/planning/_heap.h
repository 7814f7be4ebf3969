/* The 4-ary min-heap and the buffer access shared by the shortest-path kernels. */
#ifndef PREFLEET_HEAP_H
#define PREFLEET_HEAP_H
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

typedef struct {
    double key;
    int64_t node;
} entry;

typedef struct {
    entry *data;
    size_t size, cap;
} heap;

static inline int heap_push(heap *h, double key, int64_t node) {
    if (h->size == h->cap) {
        size_t cap = h->cap ? 2 * h->cap : 1024;
        entry *grown = (entry *)realloc(h->data, cap * sizeof(entry));
        if (!grown) return -1;
        h->data = grown;
        h->cap = cap;
    }
    size_t i = h->size++;
    while (i > 0) {
        size_t parent = (i - 1) / 4;
        if (h->data[parent].key <= key) break;
        h->data[i] = h->data[parent];
        i = parent;
    }
    h->data[i].key = key;
    h->data[i].node = node;
    return 0;
}

static inline entry heap_pop(heap *h) {
    entry top = h->data[0];
    entry last = h->data[--h->size];
    size_t i = 0;
    for (;;) {
        size_t first = 4 * i + 1, child = first;
        if (first >= h->size) break;
        size_t end = first + 4 < h->size ? first + 4 : h->size;
        for (size_t c = first + 1; c < end; c++)
            if (h->data[c].key < h->data[child].key) child = c;
        if (last.key <= h->data[child].key) break;
        h->data[i] = h->data[child];
        i = child;
    }
    if (h->size > 0) h->data[i] = last;
    return top;
}

/* Drop stale entries (key above the state's label) from the top of a heap. */
static inline void heap_clean(heap *h, const double *dist) {
    while (h->size > 0 && h->data[0].key > dist[h->data[0].node]) heap_pop(h);
}

static inline int get(PyObject *obj, Py_buffer *view, const char *name, Py_ssize_t itemsize, int writable) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) return -1;
    if (view->itemsize != itemsize || view->ndim != 1) {
        PyErr_Format(PyExc_TypeError, "%s: expected a 1-D contiguous array of %zd-byte items", name, itemsize);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

#endif
