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
#include "_heap.h"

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

/*
 * lattice_search(blocked uint8[R*C], lookup int32[I*J], pos_i int64[P], pos_j int64[P], pos_x float64[P],
 *                pos_y float64[P], prim_ptr int64[H+1], prim_di int64[K], prim_dj int64[K], prim_end int64[K],
 *                prim_cost float64[K], prim_xy float64[K*S*2], sources int64[k], targets int64[m],
 *                pred_state int64[N] (out), pred_prim int64[N] (out), rows, cols, I, J, S, ox, oy, res)
 *   -> (reached target or -1, its cost)
 *
 * Forward Dijkstra on a state lattice that is not precomputed: state q = p * H + o (position p,
 * heading-speed offset o) is expanded by generating every primitive k of its offset
 * (prim_ptr[o]..prim_ptr[o+1]) at its position: the end position is (pos_i + di, pos_j + dj) if it
 * is a lattice node (lookup >= 0), and the primitive is kept only when each of its S swept
 * points (prim_xy, relative to the position) lies in a free map cell, with the cell of (x, y)
 * taken as (floor((y - oy) / res), floor((x - ox) / res)), outside the map counting as blocked,
 * exactly as the precomputed lattice checks them. The work per expansion is therefore
 * proportional to the number of primitives of the control set (its branching factor). Stops when
 * a target is settled: its label is then optimal (edge costs > 0).
 */
static int swept_free(const uint8_t *blocked, Py_ssize_t rows, Py_ssize_t cols, double x0, double y0,
                      const double *xy, Py_ssize_t n, double ox, double oy, double res) {
    for (Py_ssize_t s = 0; s < n; s++) {
        double col = floor((x0 + xy[2 * s] - ox) / res), row = floor((y0 + xy[2 * s + 1] - oy) / res);
        if (row < 0 || col < 0 || row >= (double)rows || col >= (double)cols) return 0;
        if (blocked[(Py_ssize_t)row * cols + (Py_ssize_t)col]) return 0;
    }
    return 1;
}

#define LARGS 16
static const char *LNAMES[LARGS] = {"blocked", "lookup", "pos_i", "pos_j", "pos_x", "pos_y", "prim_ptr", "prim_di",
                                    "prim_dj", "prim_end", "prim_cost", "prim_xy", "sources", "targets",
                                    "pred_state", "pred_prim"};
static const Py_ssize_t LSIZES[LARGS] = {1, 4, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8};

static PyObject *lattice_search(PyObject *self, PyObject *args) {
    PyObject *obj[LARGS];
    Py_ssize_t rows, cols, ni, nj, npts;
    double ox, oy, res;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOOOOOOOnnnnnddd", &obj[0], &obj[1], &obj[2], &obj[3], &obj[4], &obj[5],
                          &obj[6], &obj[7], &obj[8], &obj[9], &obj[10], &obj[11], &obj[12], &obj[13], &obj[14],
                          &obj[15], &rows, &cols, &ni, &nj, &npts, &ox, &oy, &res))
        return NULL;
    Py_buffer b[LARGS];
    int held = 0;
    for (; held < LARGS; held++)
        if (get(obj[held], &b[held], LNAMES[held], LSIZES[held], held >= 14) < 0) goto fail;
    Py_ssize_t np_ = b[2].shape[0], nh = b[6].shape[0] - 1, nk = b[7].shape[0], n = b[14].shape[0];
    const int64_t *prim_ptr = b[6].buf;
    int ok = rows > 0 && cols > 0 && ni > 0 && nj > 0 && npts > 0 && res > 0 && nh > 0 &&
             b[0].shape[0] == rows * cols && b[1].shape[0] == ni * nj && b[3].shape[0] == np_ &&
             b[4].shape[0] == np_ && b[5].shape[0] == np_ && b[8].shape[0] == nk && b[9].shape[0] == nk &&
             b[10].shape[0] == nk && b[11].shape[0] == nk * npts * 2 && n == np_ * nh && b[15].shape[0] == n &&
             prim_ptr[0] == 0 && prim_ptr[nh] == nk;
    if (!ok) {
        PyErr_SetString(PyExc_ValueError, "array lengths do not match the map, the positions or the primitives");
        goto fail;
    }
    const uint8_t *blocked = b[0].buf;
    const int32_t *lookup = b[1].buf;
    const int64_t *pi = b[2].buf, *pj = b[3].buf, *di = b[7].buf, *dj = b[8].buf, *pend = b[9].buf;
    const double *px = b[4].buf, *py = b[5].buf, *pcost = b[10].buf, *pxy = b[11].buf;
    const int64_t *sources = b[12].buf, *targets = b[13].buf;
    int64_t *pred_s = b[14].buf, *pred_k = b[15].buf;
    Py_ssize_t ns = b[12].shape[0], nt = b[13].shape[0];
    for (Py_ssize_t i = 0; i < ns + nt; i++) {
        int64_t s = i < ns ? sources[i] : targets[i - ns];
        if (s < 0 || s >= n) {
            PyErr_SetString(PyExc_ValueError, "source or target state out of range");
            goto fail;
        }
    }
    for (Py_ssize_t k = 0; k < nk; k++) {
        if (pend[k] < 0 || pend[k] >= nh || !(pcost[k] > 0)) {
            PyErr_SetString(PyExc_ValueError, "a primitive's end offset is out of range or its cost is not > 0");
            goto fail;
        }
    }
    double *dist = malloc(sizeof(double) * (size_t)n);
    uint8_t *flag = calloc((size_t)n, 1); /* bit 0: target, bit 1: settled */
    if (!dist || !flag) {
        free(dist);
        free(flag);
        for (int i = held - 1; i >= 0; i--) PyBuffer_Release(&b[i]);
        return PyErr_NoMemory();
    }
    int64_t reached = -1;
    double best = INFINITY;
    int oom = 0;
    Py_BEGIN_ALLOW_THREADS
    heap h = {NULL, 0, 0};
    for (Py_ssize_t v = 0; v < n; v++) {
        dist[v] = INFINITY;
        pred_s[v] = pred_k[v] = -1;
    }
    for (Py_ssize_t i = 0; i < nt; i++) flag[targets[i]] |= 1;
    for (Py_ssize_t i = 0; i < ns && !oom; i++) {
        dist[sources[i]] = 0.0;
        oom = heap_push(&h, 0.0, sources[i]) < 0;
    }
    while (!oom && h.size > 0) {
        entry top = heap_pop(&h);
        int64_t u = top.node;
        if (flag[u] & 2 || top.key > dist[u]) continue;
        flag[u] |= 2;
        if (flag[u] & 1) {
            reached = u;
            best = top.key;
            break;
        }
        int64_t p = u / nh, o = u % nh;
        for (int64_t k = prim_ptr[o]; k < prim_ptr[o + 1]; k++) {
            int64_t ti = pi[p] + di[k], tj = pj[p] + dj[k];
            if (ti < 0 || tj < 0 || ti >= ni || tj >= nj) continue;
            int32_t q = lookup[ti * nj + tj];
            if (q < 0) continue;
            /* every successor is generated and checked, as a planner without a precomputed graph does */
            if (!swept_free(blocked, rows, cols, px[p], py[p], pxy + k * npts * 2, npts, ox, oy, res)) continue;
            int64_t v = (int64_t)q * nh + pend[k];
            double nd = top.key + pcost[k];
            if (!(nd < dist[v])) continue;
            dist[v] = nd;
            pred_s[v] = u;
            pred_k[v] = k;
            oom = heap_push(&h, nd, v) < 0;
            if (oom) break;
        }
    }
    free(h.data);
    Py_END_ALLOW_THREADS
    free(dist);
    free(flag);
    for (int i = held - 1; i >= 0; i--) PyBuffer_Release(&b[i]);
    if (oom) return PyErr_NoMemory();
    return Py_BuildValue("(Ld)", (long long)reached, best);

fail:
    for (int i = held - 1; i >= 0; i--) PyBuffer_Release(&b[i]);
    return NULL;
}

PyObject *distances(PyObject *self, PyObject *args); /* _astar.c */
PyObject *astar_w(PyObject *self, PyObject *args);

static PyMethodDef methods[] = {
    {"search", search, METH_VARARGS, "Bidirectional Dijkstra between two state sets; returns the meeting state."},
    {"lattice_search", lattice_search, METH_VARARGS, "Forward Dijkstra expanding states by their primitives."},
    {"distances", distances, METH_VARARGS, "Backward Dijkstra: every state's cheapest cost to a target."},
    {"astar_w", astar_w, METH_VARARGS, "A* with a consistent heuristic, costing each edge from Phi's row and the weights when reached."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_dijkstra", NULL, -1, methods};

PyMODINIT_FUNC PyInit__dijkstra(void) { return PyModule_Create(&module); }
