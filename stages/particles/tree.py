"""A balanced k-d tree on flat arrays, for neighbour search across large density contrasts.

The tree is complete and implicit (binary-heap layout): node i has children 2i+1 and 2i+2,
every leaf sits on the deepest level, and node i owns the tree-ordered particles
start[i]:end[i]. Each node is split at the median of its particles along the widest axis
of their bounding box, so every leaf holds between leaf_size/2 and leaf_size particles
whatever the density contrast (a uniform grid would hold thousands in a dense core and
none in the ejecta). lo/hi are the tight bounding boxes of each node's particles.

The query functions here answer for one tree-ordered particle j and allocate nothing;
callers run them in parallel over particles with per-block scratch arrays.
"""

from typing import NamedTuple

import numba
import numpy as np
from numba import prange

# Depth bound for traversal stacks: a depth-first walk holds at most depth+1 nodes.
MAX_DEPTH = 64


class Tree(NamedTuple):
    pos: np.ndarray  # (N, 3) float64, positions in tree order: pos[i] = original[perm[i]]
    perm: np.ndarray  # (N,) int64, original index of each tree-ordered particle
    start: np.ndarray  # (n_nodes,) int64, first tree-ordered particle of each node
    end: np.ndarray  # (n_nodes,) int64, one past the last
    lo: np.ndarray  # (n_nodes, 3) float64, bounding-box corners
    hi: np.ndarray  # (n_nodes, 3) float64


def as_positions(pos):
    """Positions as a contiguous float64 (N, 3) array, or a ValueError saying what is wrong."""
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ValueError(f"positions must have shape (N, 3), got {pos.shape}")
    if not np.all(np.isfinite(pos)):
        raise ValueError("positions contain NaN or infinite values")
    return pos


def in_spatial_order(arrays):
    """The per-particle arrays of a dict, all permuted into the k-d tree's order, so that
    particles near in space lie near in memory: the mesh interpolation's, the SPH loops' and
    the LRE gathers' reads then hit the cache (a star from the APM comes in no such order;
    its consecutive particles lie about nine spacings apart)."""
    perm = build_tree(arrays["position"]).perm
    return {k: a[perm] for k, a in arrays.items()}


def build_tree(pos, leaf_size=16):
    """Build the k-d tree of positions `pos` (N, 3) with at most `leaf_size` particles per leaf.

    16 measured as fast as 32 for 300-neighbour searches on 1e5 particles and a little faster
    for the ball queries; smaller leaves suit kernels with fewer neighbours.
    """
    pos = as_positions(pos)
    n = pos.shape[0]
    if n == 0:
        raise ValueError("cannot build a tree of zero particles")
    if leaf_size < 2:
        raise ValueError(f"leaf_size must be at least 2, got {leaf_size}")
    n_levels = 0
    while -(-n // 2**n_levels) > leaf_size:
        n_levels += 1
    tpos, perm, start, end = _partition(pos, n_levels)
    lo, hi = _bounds(tpos, start, end)
    return Tree(tpos, perm, start, end, lo, hi)


def node_max(tree, values):
    """Maximum of per-particle `values` (original order) within each node of `tree`."""
    return _node_max(
        np.ascontiguousarray(values[tree.perm], dtype=np.float64), tree.start, tree.end
    )


# --- construction -------------------------------------------------------------------------


@numba.njit(cache=True)
def _swap_rows(tpos, perm, i, j):
    for d in range(3):
        t = tpos[i, d]
        tpos[i, d] = tpos[j, d]
        tpos[j, d] = t
    t = perm[i]
    perm[i] = perm[j]
    perm[j] = t


@numba.njit(cache=True)
def _select(tpos, perm, first, last, k, axis):
    """Reorder rows first..last (inclusive) so that row k holds the k-th smallest coordinate
    along `axis`, smaller ones before it and larger ones after (Hoare quickselect with a
    median-of-three pivot, as in Numerical Recipes `select`; copes with many equal keys)."""
    lo, hi = first, last
    while hi > lo + 1:
        mid = (lo + hi) >> 1
        _swap_rows(tpos, perm, mid, lo + 1)
        if tpos[lo, axis] > tpos[hi, axis]:
            _swap_rows(tpos, perm, lo, hi)
        if tpos[lo + 1, axis] > tpos[hi, axis]:
            _swap_rows(tpos, perm, lo + 1, hi)
        if tpos[lo, axis] > tpos[lo + 1, axis]:
            _swap_rows(tpos, perm, lo, lo + 1)
        pivot = tpos[lo + 1, axis]
        i, j = lo + 1, hi
        while True:
            i += 1
            while tpos[i, axis] < pivot:
                i += 1
            j -= 1
            while tpos[j, axis] > pivot:
                j -= 1
            if j < i:
                break
            _swap_rows(tpos, perm, i, j)
        _swap_rows(tpos, perm, lo + 1, j)
        if j >= k:
            hi = j - 1
        if j <= k:
            lo = i
    if hi == lo + 1 and tpos[hi, axis] < tpos[lo, axis]:
        _swap_rows(tpos, perm, lo, hi)


@numba.njit(cache=True)
def _widest_axis(tpos, first, stop):
    best, best_extent = 0, -1.0
    for d in range(3):
        lo = hi = tpos[first, d]
        for i in range(first + 1, stop):
            lo = min(lo, tpos[i, d])
            hi = max(hi, tpos[i, d])
        if hi - lo > best_extent:
            best, best_extent = d, hi - lo
    return best


@numba.njit(parallel=True, cache=True)
def _partition(pos, n_levels):
    n = pos.shape[0]
    n_nodes = 2 ** (n_levels + 1) - 1
    tpos = pos.copy()
    perm = np.arange(n)
    start = np.empty(n_nodes, np.int64)
    end = np.empty(n_nodes, np.int64)
    start[0], end[0] = 0, n
    for level in range(n_levels):
        first_node = 2**level - 1
        # Nodes of one level own disjoint particle ranges, so they split independently.
        for node in prange(first_node, 2 * first_node + 1):
            s, e = start[node], end[node]
            mid = (s + e) // 2
            _select(tpos, perm, s, e - 1, mid, _widest_axis(tpos, s, e))
            start[2 * node + 1], end[2 * node + 1] = s, mid
            start[2 * node + 2], end[2 * node + 2] = mid, e
    return tpos, perm, start, end


@numba.njit(parallel=True, cache=True)
def _bounds(tpos, start, end):
    n_nodes = start.size
    first_leaf = (n_nodes - 1) // 2
    lo = np.empty((n_nodes, 3))
    hi = np.empty((n_nodes, 3))
    for node in prange(first_leaf, n_nodes):
        for d in range(3):
            lo[node, d] = hi[node, d] = tpos[start[node], d]
            for i in range(start[node] + 1, end[node]):
                lo[node, d] = min(lo[node, d], tpos[i, d])
                hi[node, d] = max(hi[node, d], tpos[i, d])
    for node in range(first_leaf - 1, -1, -1):
        for d in range(3):
            lo[node, d] = min(lo[2 * node + 1, d], lo[2 * node + 2, d])
            hi[node, d] = max(hi[2 * node + 1, d], hi[2 * node + 2, d])
    return lo, hi


@numba.njit(parallel=True, cache=True)
def _node_max(tvalues, start, end):
    n_nodes = start.size
    first_leaf = (n_nodes - 1) // 2
    out = np.empty(n_nodes)
    for node in prange(first_leaf, n_nodes):
        out[node] = tvalues[start[node] : end[node]].max()
    for node in range(first_leaf - 1, -1, -1):
        out[node] = max(out[2 * node + 1], out[2 * node + 2])
    return out


# --- queries ------------------------------------------------------------------------------


@numba.njit(cache=True)
def _box_dist2(x, y, z, lo, hi, node):
    """Squared distance from (x, y, z) to the bounding box of `node` (0 inside it)."""
    dx = max(lo[node, 0] - x, 0.0, x - hi[node, 0])
    dy = max(lo[node, 1] - y, 0.0, y - hi[node, 1])
    dz = max(lo[node, 2] - z, 0.0, z - hi[node, 2])
    return dx * dx + dy * dy + dz * dz


@numba.njit(cache=True)
def _heap_push(heap, size, value):
    """Insert `value` into the max-heap heap[:size]."""
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        if heap[parent] >= value:
            break
        heap[i] = heap[parent]
        i = parent
    heap[i] = value


@numba.njit(cache=True)
def _heap_replace_top(heap, size, value):
    """Replace the largest element of the max-heap heap[:size] by `value`."""
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and heap[child + 1] > heap[child]:
            child += 1
        if heap[child] <= value:
            break
        heap[i] = heap[child]
        i = child
    heap[i] = value


@numba.njit(cache=True)
def knn_others(j, tpos, start, end, lo, hi, heap, stack, stack_d2):
    """Fill the max-heap `heap` with the heap.size smallest squared distances from tree point
    j to the OTHER points (heap[0] is the largest). Requires heap.size <= N - 1.
    `stack` (int64) and `stack_d2` (float64) are scratch of length MAX_DEPTH."""
    k = heap.size
    first_leaf = (start.size - 1) // 2
    x, y, z = tpos[j, 0], tpos[j, 1], tpos[j, 2]
    count = 0
    stack[0], stack_d2[0] = 0, 0.0
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack[sp]
        if count == k and stack_d2[sp] >= heap[0]:
            continue
        if node >= first_leaf:
            for i in range(start[node], end[node]):
                if i == j:
                    continue
                dx, dy, dz = tpos[i, 0] - x, tpos[i, 1] - y, tpos[i, 2] - z
                d2 = dx * dx + dy * dy + dz * dz
                if count < k:
                    _heap_push(heap, count, d2)
                    count += 1
                elif d2 < heap[0]:
                    _heap_replace_top(heap, k, d2)
        else:
            near, far = 2 * node + 1, 2 * node + 2
            d_near = _box_dist2(x, y, z, lo, hi, near)
            d_far = _box_dist2(x, y, z, lo, hi, far)
            if d_near > d_far:
                near, far, d_near, d_far = far, near, d_far, d_near
            # Push the far child first so the near one is searched first and shrinks heap[0].
            stack[sp], stack_d2[sp] = far, d_far
            stack[sp + 1], stack_d2[sp + 1] = near, d_near
            sp += 2


@numba.njit(cache=True)
def ball_others(j, tpos, h_own, h_other, node_h_other, start, end, lo, hi, stack, out, write):
    """Count the other points i with r_ij < 2 max(h_own, h_other[i]) around tree point j, and
    if `write` store their tree-order indices in out[:count]. With h_other = 0 this is the
    plain gather ball r_ij < 2 h_own. node_h_other[node] bounds h_other within each node."""
    first_leaf = (start.size - 1) // 2
    x, y, z = tpos[j, 0], tpos[j, 1], tpos[j, 2]
    count = 0
    stack[0] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack[sp]
        reach = 2.0 * max(h_own, node_h_other[node])
        if _box_dist2(x, y, z, lo, hi, node) >= reach * reach:
            continue
        if node >= first_leaf:
            for i in range(start[node], end[node]):
                dx, dy, dz = tpos[i, 0] - x, tpos[i, 1] - y, tpos[i, 2] - z
                reach = 2.0 * max(h_own, h_other[i])
                if dx * dx + dy * dy + dz * dz < reach * reach and i != j:
                    if write:
                        out[count] = i
                    count += 1
        else:
            stack[sp], stack[sp + 1] = 2 * node + 2, 2 * node + 1
            sp += 2
    return count


@numba.njit(cache=True)
def _pair_heap_push(heap, heap_idx, size, value, index):
    """_heap_push carrying an index alongside each value."""
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        if heap[parent] >= value:
            break
        heap[i] = heap[parent]
        heap_idx[i] = heap_idx[parent]
        i = parent
    heap[i] = value
    heap_idx[i] = index


@numba.njit(cache=True)
def _pair_heap_replace_top(heap, heap_idx, size, value, index):
    """_heap_replace_top carrying an index alongside each value."""
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and heap[child + 1] > heap[child]:
            child += 1
        if heap[child] <= value:
            break
        heap[i] = heap[child]
        heap_idx[i] = heap_idx[child]
        i = child
    heap[i] = value
    heap_idx[i] = index


@numba.njit(cache=True)
def knn_others_indexed(j, tpos, start, end, lo, hi, heap, heap_idx, stack, stack_d2):
    """knn_others that also stores in heap_idx (int64, heap.size) the tree-order index of the
    point behind each squared distance. The distances are the same multiset as knn_others
    gives; which of several equidistant points fill the last places is unspecified. Every
    point left out lies at least sqrt(heap[0]) away."""
    k = heap.size
    first_leaf = (start.size - 1) // 2
    x, y, z = tpos[j, 0], tpos[j, 1], tpos[j, 2]
    count = 0
    stack[0], stack_d2[0] = 0, 0.0
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack[sp]
        if count == k and stack_d2[sp] >= heap[0]:
            continue
        if node >= first_leaf:
            for i in range(start[node], end[node]):
                if i == j:
                    continue
                dx, dy, dz = tpos[i, 0] - x, tpos[i, 1] - y, tpos[i, 2] - z
                d2 = dx * dx + dy * dy + dz * dz
                if count < k:
                    _pair_heap_push(heap, heap_idx, count, d2, i)
                    count += 1
                elif d2 < heap[0]:
                    _pair_heap_replace_top(heap, heap_idx, k, d2, i)
        else:
            near, far = 2 * node + 1, 2 * node + 2
            d_near = _box_dist2(x, y, z, lo, hi, near)
            d_far = _box_dist2(x, y, z, lo, hi, far)
            if d_near > d_far:
                near, far, d_near, d_far = far, near, d_far, d_near
            stack[sp], stack_d2[sp] = far, d_far
            stack[sp + 1], stack_d2[sp + 1] = near, d_near
            sp += 2


@numba.njit(cache=True)
def ball_others_capped(j, tpos, reach2, start, end, lo, hi, stack, out_idx, out_d2):
    """Store the tree-order index and squared distance of every other point i with
    r_ij^2 < reach2 around tree point j in out_idx/out_d2 and return their number, or -1
    as soon as there are more than out_idx.size of them. Squared distances are formed as
    in knn_others, so they are bit-identical to its values."""
    cap = out_idx.size
    first_leaf = (start.size - 1) // 2
    x, y, z = tpos[j, 0], tpos[j, 1], tpos[j, 2]
    count = 0
    stack[0] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack[sp]
        if _box_dist2(x, y, z, lo, hi, node) >= reach2:
            continue
        if node >= first_leaf:
            for i in range(start[node], end[node]):
                if i == j:
                    continue
                dx, dy, dz = tpos[i, 0] - x, tpos[i, 1] - y, tpos[i, 2] - z
                d2 = dx * dx + dy * dy + dz * dz
                if d2 < reach2:
                    if count == cap:
                        return -1
                    out_idx[count] = i
                    out_d2[count] = d2
                    count += 1
        else:
            stack[sp], stack[sp + 1] = 2 * node + 2, 2 * node + 1
            sp += 2
    return count


@numba.njit(cache=True)
def select_kth(a, k):
    """Reorder the float64 array `a` in place so that a[k] is its k-th smallest value (from
    0), a[:k] holding values <= a[k] and a[k+1:] values >= a[k] (Hoare quickselect with a
    median-of-three pivot, as _select)."""
    lo, hi = 0, a.size - 1
    while hi > lo + 1:
        mid = (lo + hi) >> 1
        a[mid], a[lo + 1] = a[lo + 1], a[mid]
        if a[lo] > a[hi]:
            a[lo], a[hi] = a[hi], a[lo]
        if a[lo + 1] > a[hi]:
            a[lo + 1], a[hi] = a[hi], a[lo + 1]
        if a[lo] > a[lo + 1]:
            a[lo], a[lo + 1] = a[lo + 1], a[lo]
        pivot = a[lo + 1]
        i, jj = lo + 1, hi
        while True:
            i += 1
            while a[i] < pivot:
                i += 1
            jj -= 1
            while a[jj] > pivot:
                jj -= 1
            if jj < i:
                break
            a[i], a[jj] = a[jj], a[i]
        a[lo + 1], a[jj] = a[jj], a[lo + 1]
        if jj >= k:
            hi = jj - 1
        if jj <= k:
            lo = i
    if hi == lo + 1 and a[hi] < a[lo]:
        a[lo], a[hi] = a[hi], a[lo]
