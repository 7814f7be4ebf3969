/*
 * A* guided by exact distances of a cheaper graph, and those distances.
 *
 * distances(rev_indptr int64[N+1], rev_edge int64[E], src int32[E], cost float64[E],
 *           targets int64[m], dist float64[N] (out)) -> None
 *
 *   Backward Dijkstra from every target over in-edges: dist[v] = min over paths from v to any
 *   target of the summed cost (+inf where no target is reachable). Costs must be >= 0 or +inf.
 *
 * astar_w (below): A* from the sources ordered by g(v) + h(v). With h the `distances` of costs
 *   c_h <= the edges' costs, h is consistent (h(u) <= c(u, v) + h(v) for every edge), so the
 *   first target popped is optimal and no state is expanded twice. pred[v] is the edge reaching
 *   v (-1 if none). States whose g + h exceeds `limit` are not queued; a state with h = +inf
 *   cannot reach a target and is never queued. Precomputed edge costs are planned as `duration`
 *   with an empty Phi.
 *
 * Arrays are read through the buffer protocol; the GIL is released during the search.
 */
#include "_heap.h"

PyObject *distances(PyObject *self, PyObject *args) {
    PyObject *obj[6];
    if (!PyArg_ParseTuple(args, "OOOOOO", &obj[0], &obj[1], &obj[2], &obj[3], &obj[4], &obj[5])) return NULL;
    static const char *names[6] = {"rev_indptr", "rev_edge", "src", "cost", "targets", "dist"};
    static const Py_ssize_t sizes[6] = {8, 8, 4, 8, 8, 8};
    Py_buffer b[6];
    int held = 0;
    for (; held < 6; held++)
        if (get(obj[held], &b[held], names[held], sizes[held], held == 5) < 0) goto fail;
    Py_ssize_t n = b[0].shape[0] - 1, m = b[1].shape[0], nt = b[4].shape[0];
    if (n < 0 || b[2].shape[0] != m || b[3].shape[0] != m || b[5].shape[0] != n ||
        ((const int64_t *)b[0].buf)[n] != m) {
        PyErr_SetString(PyExc_ValueError, "array lengths do not match the graph (N states, E edges)");
        goto fail;
    }
    const int64_t *ptr = b[0].buf, *ids = b[1].buf, *targets = b[4].buf;
    const int32_t *tail = b[2].buf;
    const double *cost = b[3].buf;
    double *dist = b[5].buf;
    for (Py_ssize_t i = 0; i < nt; i++)
        if (targets[i] < 0 || targets[i] >= n) {
            PyErr_SetString(PyExc_ValueError, "target state out of range");
            goto fail;
        }
    int oom = 0;
    Py_BEGIN_ALLOW_THREADS
    heap hp = {NULL, 0, 0};
    for (Py_ssize_t v = 0; v < n; v++) dist[v] = INFINITY;
    for (Py_ssize_t i = 0; i < nt && !oom; i++) {
        dist[targets[i]] = 0.0;
        oom = heap_push(&hp, 0.0, targets[i]) < 0;
    }
    while (!oom && hp.size > 0) {
        entry top = heap_pop(&hp);
        if (top.key > dist[top.node]) continue;
        for (int64_t k = ptr[top.node]; k < ptr[top.node + 1] && !oom; k++) {
            int64_t e = ids[k];
            double nd = top.key + cost[e];
            int64_t u = tail[e];
            if (nd < dist[u]) {
                dist[u] = nd;
                oom = heap_push(&hp, nd, u) < 0;
            }
        }
    }
    free(hp.data);
    Py_END_ALLOW_THREADS
    for (int i = held - 1; i >= 0; i--) PyBuffer_Release(&b[i]);
    if (oom) return PyErr_NoMemory();
    Py_RETURN_NONE;

fail:
    for (int i = held - 1; i >= 0; i--) PyBuffer_Release(&b[i]);
    return NULL;
}

/*
 * astar_w(indptr int64[N+1], dst int32[E], duration float64[E], phi_ptr int64[E+1], phi_col int64[K],
 *         phi_val float64[K], w float64[d], h float64[N], sources int64[k], targets int64[m],
 *         pred int64[N] (out), limit float) -> (reached target or -1, its cost)
 *
 *   A* with each edge's cost computed when the search relaxes it, from the CSR rows of Phi:
 *   c(e) = (sum_k phi_val[k] w[phi_col[k]]) + duration[e] over k in phi_ptr[e]..phi_ptr[e+1] (the
 *   order and so the rounding of Phi @ w + t), +inf if a weight of the row is +inf (a hard rule).
 *   Only the edges the search reaches are costed, not all E.
 */
PyObject *astar_w(PyObject *self, PyObject *args) {
    PyObject *obj[11];
    double limit;
    if (!PyArg_ParseTuple(args, "OOOOOOOOOOOd", &obj[0], &obj[1], &obj[2], &obj[3], &obj[4], &obj[5], &obj[6],
                          &obj[7], &obj[8], &obj[9], &obj[10], &limit))
        return NULL;
    static const char *names[11] = {"indptr", "dst", "duration", "phi_ptr", "phi_col", "phi_val",
                                    "w", "h", "sources", "targets", "pred"};
    static const Py_ssize_t sizes[11] = {8, 4, 8, 8, 8, 8, 8, 8, 8, 8, 8};
    Py_buffer b[11];
    int held = 0;
    for (; held < 11; held++)
        if (get(obj[held], &b[held], names[held], sizes[held], held == 10) < 0) goto fail;
    Py_ssize_t n = b[0].shape[0] - 1, m = b[1].shape[0], nk = b[4].shape[0], d = b[6].shape[0];
    Py_ssize_t ns = b[8].shape[0], nt = b[9].shape[0];
    const int64_t *indptr = b[0].buf, *phi_ptr = b[3].buf, *phi_col = b[4].buf;
    if (n < 0 || b[2].shape[0] != m || b[3].shape[0] != m + 1 || b[5].shape[0] != nk || b[7].shape[0] != n ||
        b[10].shape[0] != n || indptr[n] != m || phi_ptr[m] != nk) {
        PyErr_SetString(PyExc_ValueError, "array lengths do not match the graph (N states, E edges) or Phi");
        goto fail;
    }
    const int64_t *sources = b[8].buf, *targets = b[9].buf;
    const int32_t *dst = b[1].buf;
    const double *duration = b[2].buf, *phi_val = b[5].buf, *w = b[6].buf, *h = b[7].buf;
    int64_t *pred = b[10].buf;
    for (Py_ssize_t i = 0; i < ns + nt; i++) {
        int64_t s = i < ns ? sources[i] : targets[i - ns];
        if (s < 0 || s >= n) {
            PyErr_SetString(PyExc_ValueError, "source or target state out of range");
            goto fail;
        }
    }
    double *g = malloc(sizeof(double) * (size_t)(n ? n : 1));
    uint8_t *flag = calloc((size_t)(n ? n : 1), 1); /* bit 0: target, bit 1: settled */
    if (!g || !flag) {
        free(g);
        free(flag);
        for (int i = held - 1; i >= 0; i--) PyBuffer_Release(&b[i]);
        return PyErr_NoMemory();
    }
    int64_t reached = -1;
    double best = INFINITY;
    int oom = 0, bad = 0;
    Py_BEGIN_ALLOW_THREADS
    heap hp = {NULL, 0, 0};
    for (Py_ssize_t v = 0; v < n; v++) {
        g[v] = INFINITY;
        pred[v] = -1;
    }
    for (Py_ssize_t i = 0; i < nt; i++) flag[targets[i]] |= 1;
    for (Py_ssize_t i = 0; i < ns && !oom; i++) {
        int64_t s = sources[i];
        if (!isfinite(h[s]) || !(h[s] <= limit)) continue;
        g[s] = 0.0;
        oom = heap_push(&hp, h[s], s) < 0;
    }
    while (!oom && !bad && hp.size > 0) {
        entry top = heap_pop(&hp);
        int64_t u = top.node;
        if (flag[u] & 2 || top.key > g[u] + h[u]) continue;
        flag[u] |= 2;
        if (flag[u] & 1) {
            reached = u;
            best = g[u];
            break;
        }
        for (int64_t e = indptr[u]; e < indptr[u + 1] && !oom; e++) {
            int64_t v = dst[e];
            if (flag[v] & 2 || !isfinite(h[v])) continue;
            double acc = 0.0;
            for (int64_t k = phi_ptr[e]; k < phi_ptr[e + 1]; k++) {
                if (phi_col[k] < 0 || phi_col[k] >= d || k < 0 || k >= nk) { /* checked where read: O(edges reached) */
                    bad = 1;
                    break;
                }
                double wk = w[phi_col[k]];
                if (isinf(wk)) {
                    acc = INFINITY;
                    break;
                }
                acc += phi_val[k] * wk;
            }
            if (bad) break;
            double nd = g[u] + (acc + duration[e]), f = nd + h[v];
            if (nd < g[v] && f <= limit) {
                g[v] = nd;
                pred[v] = e;
                oom = heap_push(&hp, f, v) < 0;
            }
        }
    }
    free(hp.data);
    Py_END_ALLOW_THREADS
    free(g);
    free(flag);
    for (int i = held - 1; i >= 0; i--) PyBuffer_Release(&b[i]);
    if (oom) return PyErr_NoMemory();
    if (bad) {
        PyErr_SetString(PyExc_ValueError, "Phi's rows point outside its columns or the weights");
        return NULL;
    }
    return Py_BuildValue("(Ld)", (long long)reached, best);

fail:
    for (int i = held - 1; i >= 0; i--) PyBuffer_Release(&b[i]);
    return NULL;
}
