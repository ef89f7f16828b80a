/* half_edges.c - half-edge twins from sorted edge keys (see half_edges.h). */
#include "half_edges.h"
#include <stdlib.h>

typedef struct edge_key {
    int64_t key;   /* min * nv + max */
    int32_t he;    /* 3f + i */
} edge_key;

static int edge_key_cmp(const void *a, const void *b)
{
    const edge_key *x = a, *y = b;
    if (x->key != y->key) return x->key < y->key ? -1 : 1;
    return x->he < y->he ? -1 : x->he > y->he;
}

int64_t cm_half_edge_twins(const int32_t *tri, int32_t nf, int32_t nv, int32_t *twin)
{
    size_t nh = 3 * (size_t)nf;
    edge_key *k = malloc((nh + 1) * sizeof *k);
    if (!k) return -1;
    for (size_t h = 0; h < nh; h++) {
        int32_t a = tri[h], b = tri[h % 3 == 2 ? h - 2 : h + 1];
        int32_t lo = a < b ? a : b, hi = a < b ? b : a;
        k[h].key = (int64_t)lo * nv + hi;
        k[h].he = (int32_t)h;
        twin[h] = -1;
    }
    qsort(k, nh, sizeof *k, edge_key_cmp);
    int64_t edges = 0;
    for (size_t i = 0; i < nh;) {
        size_t j = i + 1;
        while (j < nh && k[j].key == k[i].key) j++;
        if (j - i == 2) {
            twin[k[i].he] = k[i + 1].he;
            twin[k[i + 1].he] = k[i].he;
        }
        edges++;
        i = j;
    }
    free(k);
    return edges;
}
