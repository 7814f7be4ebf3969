/*
 * Bidirectional Dijkstra on a CSR graph, from a set of source states to a set of target states.
 *
 * search(indptr int64[N+1], dst int32[E], rev_indptr int64[N+1], rev_edge int64[E], src int32[E],
 *        cost float64[E], sources int64[k], targets int64[m],
 *        pred_fwd int64[N] (out), pred_bwd int64[N] (out), limit float) -> meeting state or -1
 *
 * The forward search grows from the sources over out-edges, the backward search from the
 * targets over in-edges (rev_edge lists the edge ids entering each state, rev_indptr indexes
 * it, src[e] is the tail of edge e). mu is the cheapest source-to-target cost seen so far at a
 * state labelled by both searches; the search stops when the two heaps' minimum keys sum to at
 * least mu (or one heap is empty), at which point mu is optimal. pred_fwd[v] is the edge that
 * reaches v from the source side, pred_bwd[v] the edge that leaves v towards the target side
 * (-1 if none). Edge costs must be > 0 or +inf; states costlier than `limit` are not queued.
 * Arrays are read through the buffer protocol; the GIL is released during the search.
 */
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

static int heap_push(heap *h, double key, int64_t node) {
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

static entry heap_pop(heap *h) {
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
static void heap_clean(heap *h, const double *dist) {
    while (h->size > 0 && h->data[0].key > dist[h->data[0].node]) heap_pop(h);
}

/* Settle `u` (popped at `key`) on one side: relax its edges (`ids[k]`, or `k` itself when ids is
 * NULL, for k in ptr[u]..ptr[u+1]) towards the states `ends[e]`, updating this side's labels,
 * the meeting cost mu and state meet. Returns -1 when out of memory. */
static int expand(heap *h, double key, int64_t u, const int64_t *ptr, const int64_t *ids, const int32_t *ends,
                  const double *cost, double *d_this, const double *d_other, int64_t *pred, double limit,
                  double *mu, int64_t *meet) {
    for (int64_t k = ptr[u]; k < ptr[u + 1]; k++) {
        int64_t e = ids ? ids[k] : k;
        double nd = key + cost[e];
        int64_t v = ends[e];
        if (nd < d_this[v] && nd <= limit) {
            d_this[v] = nd;
            pred[v] = e;
            if (nd + d_other[v] < *mu) {
                *mu = nd + d_other[v];
                *meet = v;
            }
            if (heap_push(h, nd, v) < 0) return -1;
        }
    }
    return 0;
}

static int get(PyObject *obj, Py_buffer *view, const char *name, Py_ssize_t itemsize, int writable) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) return -1;
    if (view->itemsize != itemsize || view->ndim != 1) {
        PyErr_Format(PyExc_TypeError, "%s: expected a 1-D contiguous array of %zd-byte items", name, itemsize);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

#define NARGS 10
static const char *NAMES[NARGS] = {"indptr", "dst", "rev_indptr", "rev_edge", "src", "cost",
                                   "sources", "targets", "pred_fwd", "pred_bwd"};
static const Py_ssize_t SIZES[NARGS] = {8, 4, 8, 8, 4, 8, 8, 8, 8, 8};

static PyObject *search(PyObject *self, PyObject *args) {
    PyObject *obj[NARGS];
    double limit;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOd", &obj[0], &obj[1], &obj[2], &obj[3], &obj[4], &obj[5], &obj[6],
                          &obj[7], &obj[8], &obj[9], &limit))
        return NULL;
    Py_buffer b[NARGS];
    int held = 0;
    for (; held < NARGS; held++)
        if (get(obj[held], &b[held], NAMES[held], SIZES[held], held >= 8) < 0) goto fail;

    Py_ssize_t n = b[0].shape[0] - 1, m = b[1].shape[0];
    int ok = n >= 0 && b[2].shape[0] == n + 1 && b[3].shape[0] == m && b[4].shape[0] == m && b[5].shape[0] == m &&
             b[8].shape[0] == n && b[9].shape[0] == n;
    if (!ok) {
        PyErr_SetString(PyExc_ValueError, "array lengths do not match the graph (N states, E edges)");
        goto fail;
    }
    const int64_t *indptr = b[0].buf, *rev_indptr = b[2].buf, *rev_edge = b[3].buf;
    const int32_t *dst = b[1].buf, *tail = b[4].buf;
    const double *cost = b[5].buf;
    const int64_t *sources = b[6].buf, *targets = b[7].buf;
    int64_t *pred_f = b[8].buf, *pred_b = b[9].buf;
    Py_ssize_t ns = b[6].shape[0], nt = b[7].shape[0];
    if (indptr[n] != m || rev_indptr[n] != m) {
        PyErr_SetString(PyExc_ValueError, "indptr[-1] and rev_indptr[-1] must equal the number of edges");
        goto fail;
    }
    for (Py_ssize_t i = 0; i < ns + nt; i++) {
        int64_t s = i < ns ? sources[i] : targets[i - ns];
        if (s < 0 || s >= n) {
            PyErr_SetString(PyExc_ValueError, "source or target state out of range");
            goto fail;
        }
    }

    int64_t meet = -1;
    int oom = 0;
    double *df = malloc(sizeof(double) * (size_t)(n ? n : 1)), *db = malloc(sizeof(double) * (size_t)(n ? n : 1));
    if (!df || !db) {
        free(df);
        free(db);
        for (int i = held - 1; i >= 0; i--) PyBuffer_Release(&b[i]);
        return PyErr_NoMemory();
    }
    Py_BEGIN_ALLOW_THREADS
    heap hf = {NULL, 0, 0}, hb = {NULL, 0, 0};
    double mu = INFINITY;
    for (Py_ssize_t v = 0; v < n; v++) {
        df[v] = db[v] = INFINITY;
        pred_f[v] = pred_b[v] = -1;
    }
    for (Py_ssize_t i = 0; i < ns && !oom; i++) {
        df[sources[i]] = 0.0;
        oom = heap_push(&hf, 0.0, sources[i]) < 0;
    }
    for (Py_ssize_t i = 0; i < nt && !oom; i++) {
        int64_t t = targets[i];
        db[t] = 0.0;
        if (df[t] == 0.0 && mu > 0.0) {
            mu = 0.0;
            meet = t;
        }
        oom = heap_push(&hb, 0.0, t) < 0;
    }
    while (!oom) {
        heap_clean(&hf, df);
        heap_clean(&hb, db);
        if (hf.size == 0 || hb.size == 0 || hf.data[0].key + hb.data[0].key >= mu) break;
        if (hf.data[0].key <= hb.data[0].key) {
            entry top = heap_pop(&hf);
            oom = expand(&hf, top.key, top.node, indptr, NULL, dst, cost, df, db, pred_f, limit, &mu, &meet) < 0;
        } else {
            entry top = heap_pop(&hb);
            oom = expand(&hb, top.key, top.node, rev_indptr, rev_edge, tail, cost, db, df, pred_b, limit, &mu, &meet) < 0;
        }
    }
    free(hf.data);
    free(hb.data);
    Py_END_ALLOW_THREADS
    free(df);
    free(db);
    for (int i = held - 1; i >= 0; i--) PyBuffer_Release(&b[i]);
    if (oom) return PyErr_NoMemory();
    return PyLong_FromLongLong((long long)meet);

fail:
    for (int i = held - 1; i >= 0; i--) PyBuffer_Release(&b[i]);
    return NULL;
}

static PyMethodDef methods[] = {
    {"search", search, METH_VARARGS, "Bidirectional Dijkstra between two state sets; returns the meeting state."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_dijkstra", NULL, -1, methods};

PyMODINIT_FUNC PyInit__dijkstra(void) { return PyModule_Create(&module); }
