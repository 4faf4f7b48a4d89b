"""Smoothing lengths with an exact neighbour number, and CSR neighbour lists, on a k-d tree.

Parallel loops run over blocks of tree-ordered particles: neighbouring iterations then
touch neighbouring memory, and scratch arrays are allocated once per block, not per
particle. Each iteration writes only its own particle's entries, so results do not depend
on the thread count.

With n_query, only the first n_query particles (original order) are queried, their
neighbours still sought among all particles: periodic images appended after the real
particles are found as neighbours without costing searches of their own. The queried
particles are taken in tree order, so blocks stay compact and balanced.
"""

import numba
import numpy as np
from numba import prange

from stages.particles.tree import (
    MAX_DEPTH,
    as_positions,
    ball_others,
    ball_others_capped,
    build_tree,
    knn_others,
    knn_others_indexed,
    node_max,
    select_kth,
)

__all__ = ["build_tree", "smoothing_lengths", "neighbour_lists", "smoothing_lengths_and_neighbours",
           "VerletLists"]

_BLOCK = 64  # particles per parallel task
_SKIN = 0.1  # ball radius 2 h_guess (1 + _SKIN) of the guessed search
_CAP = 4  # the guessed search gives up beyond _CAP (n_nb + 1) candidates


def smoothing_lengths(pos, n_nb, tree=None, n_query=None):
    """h (n_query,) such that exactly `n_nb` other particles lie strictly inside 2h of each of
    the first `n_query` particles (all of them if None), the others counted among ALL of `pos`.

    With d_k the distance to the k-th nearest other particle, 2h = (d_{n_nb} + d_{n_nb+1}) / 2:
    the midpoint keeps the count exact and away from round-off whenever d_{n_nb} < d_{n_nb+1}.
    """
    pos, n_nb = _checked(pos, n_nb)
    tree = _tree_for(pos, tree)
    qj = _query_points(tree, n_query)
    args = (tree.pos, tree.perm, tree.start, tree.end, tree.lo, tree.hi)
    return _smoothing_lengths(*args, n_nb, qj)


def smoothing_lengths_and_neighbours(pos, n_nb, tree=None, n_query=None, h_guess=None):
    """(h, offsets, indices): h as smoothing_lengths(pos, n_nb) gives it and the CSR gather
    lists that neighbour_lists(pos, h, mode="gather") returns for it, from one k-NN search.

    n_query: only particles 0..n_query-1 are queried (None: all). h has shape (n_query,) and
    offsets (n_query+1,); their neighbours are still searched among ALL of `pos` and indices
    refer to `pos`. For periodic images appended after the real particles: the images serve
    as neighbours and get no h or list of their own. Row a equals row a of the full result.

    With the midpoint rule the gather list of a particle is its n_nb nearest others whenever
    d_{n_nb} < d_{n_nb+1}, so the (n_nb+1)-nearest search that fixes h also yields the list.
    Ties and round-off are decided by the gather test itself, r^2 < (2h)^2, on the same
    squared distances: if every particle left out of the search lies at or beyond 2h, the
    list is the searched points inside 2h (n_nb of them without a tie at d_{n_nb}, fewer with
    one); otherwise (a tie at d_{n_nb+1} reaching inside 2h) that particle's list comes from a
    ball query. Rows are sorted ascending and hold int64 original indices, self excluded.

    h_guess: optional estimate of h, shape (n_query,) like h (e.g. the h of the previous
    evaluation). It only speeds the search up and never changes the result: each particle
    first collects the others within R = 2 h_guess (1 + _SKIN) by a ball query; with at least
    n_nb+1 of them (and 2h <= R) those hold its n_nb+1 nearest and its whole gather list, and
    h follows from a partial selection on the same squared distances. Otherwise (the guess
    too small, or so large that more than _CAP (n_nb+1) points lie within R) that particle
    takes the k-NN search.
    """
    pos, n_nb = _checked(pos, n_nb)
    tree = _tree_for(pos, tree)
    qj = _query_points(tree, n_query)
    args = (tree.pos, tree.perm, tree.start, tree.end, tree.lo, tree.hi)
    if h_guess is None:
        t_guess = np.empty(0)
    else:
        h_guess = np.ascontiguousarray(h_guess, dtype=np.float64)
        if h_guess.shape != (qj.size,):
            raise ValueError(f"h_guess must have shape ({qj.size},), got {h_guess.shape}")
        if not np.all(np.isfinite(h_guess) & (h_guess >= 0.0)):
            raise ValueError("h_guess must be finite and non-negative")
        t_guess = np.zeros(tree.perm.size)
        t_guess[qj] = h_guess[tree.perm[qj]]
    h, rows, counts, by_ball = _knn_rows(*args, n_nb, qj, t_guess)
    n_out = qj.size
    if not by_ball.any() and np.all(counts == n_nb):
        return h, np.arange(n_out + 1, dtype=np.int64) * n_nb, rows.reshape(-1)
    offsets = np.zeros(n_out + 1, dtype=np.int64)
    offsets[1:] = np.cumsum(counts)
    return h, offsets, _pack_rows(*args, h, rows, by_ball, offsets, qj)


def neighbour_lists(pos, h, tree=None, mode="gather", n_query=None):
    """CSR neighbour lists (offsets int64 (n_query+1,), indices int64 (M,)), self excluded.

    mode "gather": b != a with r_ab < 2 h_a; mode "symmetric": b != a with r_ab < 2 max(h_a, h_b),
    which makes the lists symmetric as pairwise force loops need. Each row is sorted ascending.
    n_query: rows only for particles 0..n_query-1 (None: all), each equal to that row of the
    full result; `h` still has one entry per particle of `pos`, as the symmetric test needs.
    """
    pos = as_positions(pos)
    h = np.ascontiguousarray(h, dtype=np.float64)
    if h.shape != (pos.shape[0],):
        raise ValueError(f"smoothing lengths must have shape ({pos.shape[0]},), got {h.shape}")
    if not np.all(np.isfinite(h) & (h >= 0.0)):
        raise ValueError("smoothing lengths must be finite and non-negative")
    tree = _tree_for(pos, tree)
    qj = _query_points(tree, n_query)
    th_own = h[tree.perm]
    if mode == "gather":
        th_other, node_h_other = np.zeros_like(th_own), np.zeros(tree.start.size)
    elif mode == "symmetric":
        th_other, node_h_other = th_own, node_max(tree, h)
    else:
        raise ValueError(f"unknown neighbour mode {mode!r}; choose 'gather' or 'symmetric'")
    args = (tree.pos, th_own, th_other, node_h_other, tree.start, tree.end, tree.lo, tree.hi)
    counts = np.empty(qj.size, dtype=np.int64)
    counts[tree.perm[qj]] = _count(*args, qj)
    offsets = np.zeros(qj.size + 1, dtype=np.int64)
    offsets[1:] = np.cumsum(counts)
    indices = _fill(*args, tree.perm, offsets, qj)
    return offsets, indices


def _checked(pos, n_nb):
    pos = as_positions(pos)
    n_nb = int(n_nb)
    if n_nb < 1:
        raise ValueError(f"the neighbour number must be at least 1, got {n_nb}")
    if pos.shape[0] < n_nb + 2:
        raise ValueError(
            f"need at least n_nb+2 = {n_nb + 2} particles to give each one {n_nb} neighbours, "
            f"got {pos.shape[0]}"
        )
    return pos, n_nb


def _tree_for(pos, tree):
    """`tree` if it was built from `pos`, a new tree if None; a stale tree is an error."""
    if tree is None:
        return build_tree(pos)
    if tree.pos.shape != pos.shape or not np.array_equal(tree.pos, pos[tree.perm]):
        raise ValueError("the tree was built from other positions; rebuild it or pass tree=None")
    return tree


def _query_points(tree, n_query):
    """Tree-order indices j (ascending) of the particles to query: those with original index
    below n_query, all if None. Blocks of consecutive entries stay spatially compact, so the
    parallel loops over them stay balanced and cache-friendly whichever particles are queried.
    """
    n = tree.perm.size
    if n_query is None:
        return np.arange(n, dtype=np.int64)
    if isinstance(n_query, bool | np.bool_) or not isinstance(n_query, int | np.integer):
        raise ValueError(f"n_query must be an integer or None, got {n_query!r}")
    if not 0 <= n_query <= n:
        raise ValueError(f"n_query must lie in [0, {n}] (the number of particles), got {n_query}")
    return np.flatnonzero(tree.perm < n_query).astype(np.int64)


# Each kernel queries the tree-ordered particles j = qj[k], in blocks of _BLOCK entries of qj,
# and writes the entries of original index perm[j] < qj.size only.


@numba.njit(parallel=True, cache=True)
def _smoothing_lengths(tpos, perm, start, end, lo, hi, n_nb, qj):
    n_q = qj.size
    h = np.empty(n_q)
    for block in prange((n_q + _BLOCK - 1) // _BLOCK):
        heap = np.empty(n_nb + 1)
        stack = np.empty(MAX_DEPTH, np.int64)
        stack_d2 = np.empty(MAX_DEPTH)
        for k in range(block * _BLOCK, min(n_q, (block + 1) * _BLOCK)):
            j = qj[k]
            knn_others(j, tpos, start, end, lo, hi, heap, stack, stack_d2)
            # heap[0] = d_{n_nb+1}^2; the largest of its children is d_{n_nb}^2.
            d2_n = heap[1] if n_nb == 1 else max(heap[1], heap[2])
            h[perm[j]] = 0.25 * (np.sqrt(d2_n) + np.sqrt(heap[0]))
    return h


@numba.njit(parallel=True, cache=True)
def _count(tpos, th_own, th_other, node_h_other, start, end, lo, hi, qj):
    """Neighbour count of each queried particle, in the order of qj."""
    n_q = qj.size
    counts = np.empty(n_q, np.int64)
    no_output = np.empty(0, np.int64)
    for block in prange((n_q + _BLOCK - 1) // _BLOCK):
        stack = np.empty(MAX_DEPTH, np.int64)
        for k in range(block * _BLOCK, min(n_q, (block + 1) * _BLOCK)):
            j = qj[k]
            counts[k] = ball_others(
                j, tpos, th_own[j], th_other, node_h_other, start, end, lo, hi, stack, no_output,
                False,
            )
    return counts


@numba.njit(parallel=True, cache=True)
def _fill(tpos, th_own, th_other, node_h_other, start, end, lo, hi, perm, offsets, qj):
    """Neighbour indices (original order) into the rows given by `offsets`, each row sorted."""
    n_q = qj.size
    indices = np.empty(offsets[n_q], np.int64)
    width, n_pass = _radix_plan(tpos.shape[0])
    for block in prange((n_q + _BLOCK - 1) // _BLOCK):
        first, stop = block * _BLOCK, min(n_q, (block + 1) * _BLOCK)
        stack = np.empty(MAX_DEPTH, np.int64)
        tmp = np.empty(_longest_row(perm, offsets, qj, first, stop), np.int64)
        hist = np.empty((1 << width) + 1, np.int64)
        for k in range(first, stop):
            j = qj[k]
            row = indices[offsets[perm[j]] : offsets[perm[j] + 1]]
            ball_others(
                j, tpos, th_own[j], th_other, node_h_other, start, end, lo, hi, stack, row, True
            )
            for m in range(row.size):
                row[m] = perm[row[m]]
            _sort_row(row, tmp, hist, width, n_pass)
    return indices


@numba.njit(parallel=True, cache=True)
def _knn_rows(tpos, perm, start, end, lo, hi, n_nb, qj, t_guess):
    """h, the gather rows (n_q, n_nb) with their lengths, and which particles need a ball query.

    Row a (original order) holds counts[a] sorted original indices, unless by_ball[a], when
    counts[a] is the length of its gather list and the row is left for _pack_rows.
    t_guess: guessed h by tree order (read at queried points only), or empty for none.
    """
    n, n_q = tpos.shape[0], qj.size
    h = np.empty(n_q)
    rows = np.empty((n_q, n_nb), np.int64)
    counts = np.empty(n_q, np.int64)
    by_ball = np.zeros(n_q, np.bool_)
    zero_h, zero_node_h = np.zeros(n), np.zeros(start.size)  # gather: h_other = 0
    no_output = np.empty(0, np.int64)
    width, n_pass = _radix_plan(n)
    guessed = t_guess.size > 0
    cap = _CAP * (n_nb + 1) if guessed else 0
    for block in prange((n_q + _BLOCK - 1) // _BLOCK):
        heap = np.empty(n_nb + 1)
        heap_idx = np.empty(n_nb + 1, np.int64)
        stack = np.empty(MAX_DEPTH, np.int64)
        stack_d2 = np.empty(MAX_DEPTH)
        tmp = np.empty(n_nb, np.int64)
        hist = np.empty((1 << width) + 1, np.int64)
        cand_idx = np.empty(cap, np.int64)
        cand_d2 = np.empty(cap)
        sel = np.empty(cap)
        for k in range(block * _BLOCK, min(n_q, (block + 1) * _BLOCK)):
            j = qj[k]
            if guessed and _guessed_row(
                j, tpos, perm, start, end, lo, hi, n_nb, t_guess[j], cand_idx, cand_d2, sel,
                stack, h, rows, counts, by_ball, tmp, hist, width, n_pass,
            ):
                continue
            knn_others_indexed(j, tpos, start, end, lo, hi, heap, heap_idx, stack, stack_d2)
            a = perm[j]
            # heap[0] = d_{n_nb+1}^2; the largest of its children is d_{n_nb}^2.
            d2_n = heap[1] if n_nb == 1 else max(heap[1], heap[2])
            h_a = 0.25 * (np.sqrt(d2_n) + np.sqrt(heap[0]))
            h[a] = h_a
            reach = 2.0 * h_a  # as ball_others forms it
            reach2 = reach * reach
            if heap[0] < reach2:
                # Points outside the heap lie at >= heap[0] and may be inside 2h: only for a
                # tie at d_{n_nb+1} that the midpoint's round-off puts inside.
                by_ball[a] = True
                counts[a] = ball_others(
                    j, tpos, h_a, zero_h, zero_node_h, start, end, lo, hi, stack, no_output, False
                )
                continue
            # Everything outside the heap lies at >= heap[0] >= (2h)^2, heap[0] included.
            row = rows[a]
            count = 0
            for m in range(1, n_nb + 1):
                if heap[m] < reach2:
                    row[count] = perm[heap_idx[m]]
                    count += 1
            _sort_row(row[:count], tmp, hist, width, n_pass)
            counts[a] = count
    return h, rows, counts, by_ball


@numba.njit(cache=True)
def _guessed_row(
    j, tpos, perm, start, end, lo, hi, n_nb, h_guess, cand_idx, cand_d2, sel, stack, h, rows,
    counts, by_ball, tmp, hist, width, n_pass,
):
    """_knn_rows' work for tree point j from a ball of radius 2 h_guess (1 + _SKIN): True if
    done, False (nothing written) if the ball holds too few or too many points.

    Every point left out lies at d^2 >= R^2, so with c >= n_nb+1 candidates the n_nb+1
    smallest candidate d^2 are those of the k-NN search, bit for bit, and give the same h;
    with (2h)^2 <= R^2 the gather list is the candidates with d^2 < (2h)^2.
    """
    reach_g = 2.0 * h_guess * (1.0 + _SKIN)
    reach_g2 = reach_g * reach_g
    c = ball_others_capped(j, tpos, reach_g2, start, end, lo, hi, stack, cand_idx, cand_d2)
    if c < n_nb + 1:
        return False  # too few (or, c = -1, too many)
    s = sel[:c]
    s[:] = cand_d2[:c]
    select_kth(s, n_nb)
    d2_n1 = s[n_nb]
    d2_n = s[0]
    for m in range(1, n_nb):
        d2_n = max(d2_n, s[m])
    h_a = 0.25 * (np.sqrt(d2_n) + np.sqrt(d2_n1))
    reach = 2.0 * h_a  # as ball_others forms it
    reach2 = reach * reach
    if reach2 > reach_g2:
        return False
    a = perm[j]
    h[a] = h_a
    if d2_n1 < reach2:
        # A tie at d_{n_nb+1} inside 2h: more than n_nb in the list, left to _pack_rows.
        count = 0
        for m in range(c):
            if cand_d2[m] < reach2:
                count += 1
        by_ball[a] = True
        counts[a] = count
        return True
    row = rows[a]
    count = 0
    for m in range(c):
        if cand_d2[m] < reach2:
            row[count] = perm[cand_idx[m]]
            count += 1
    _sort_row(row[:count], tmp, hist, width, n_pass)
    counts[a] = count
    return True


@numba.njit(parallel=True, cache=True)
def _pack_rows(tpos, perm, start, end, lo, hi, h, rows, by_ball, offsets, qj):
    """CSR indices from the rows of _knn_rows, with ball queries where by_ball."""
    n, n_q = tpos.shape[0], qj.size
    indices = np.empty(offsets[n_q], np.int64)
    zero_h, zero_node_h = np.zeros(n), np.zeros(start.size)  # gather: h_other = 0
    width, n_pass = _radix_plan(n)
    for block in prange((n_q + _BLOCK - 1) // _BLOCK):
        first, stop = block * _BLOCK, min(n_q, (block + 1) * _BLOCK)
        stack = np.empty(MAX_DEPTH, np.int64)
        tmp = np.empty(_longest_row(perm, offsets, qj, first, stop), np.int64)
        hist = np.empty((1 << width) + 1, np.int64)
        for k in range(first, stop):
            j = qj[k]
            a = perm[j]
            row = indices[offsets[a] : offsets[a + 1]]
            if by_ball[a]:
                ball_others(
                    j, tpos, h[a], zero_h, zero_node_h, start, end, lo, hi, stack, row, True
                )
                for m in range(row.size):
                    row[m] = perm[row[m]]
                _sort_row(row, tmp, hist, width, n_pass)
            else:
                row[:] = rows[a, : row.size]
    return indices


# --- lists kept between evaluations -------------------------------------------------------
VERLET_SKIN = 0.2  # candidate radius 2 h (1 + VERLET_SKIN) of VerletLists
_BRACKET = 0.05  # VerletLists select h among the candidates within 2 h_prev (1 +- _BRACKET)


class VerletLists:
    """Exact-neighbour h and symmetric lists, as smoothing_lengths_and_neighbours and
    neighbour_lists(mode="symmetric") give them, reused between evaluations (a Verlet list).

    A build keeps, at its positions x0, the candidates of each particle: the others within
    max(R_a, R_b), R_a = 2 h_a (1 + skin). With every particle moved by at most delta since,
    a particle left out lies at r >= max(R_a, R_b) - 2 delta now. So if each particle's
    (n_nb+1)-th nearest candidate lies inside R_a - 2 delta, its n_nb+1 nearest others are all
    candidates (h is the same, bit for bit, as a new search gives), and every pair with
    r < 2 max(h_a, h_b) <= max(R_a, R_b) - 2 delta is a candidate pair: the lists are the
    candidates that pass the symmetric test, in the same ascending order. Otherwise, or when
    the number of particles changed, the candidates are rebuilt by a tree search.
    `builds` and `reuses` count the two cases.
    """

    def __init__(self, n_nb, skin=VERLET_SKIN):
        if not skin > 0.0:
            raise ValueError(f"the Verlet skin must be positive, got {skin!r}")
        self.n_nb, self.skin = int(n_nb), float(skin)
        self.x0 = None
        self.builds = self.reuses = 0

    def __call__(self, pos, h_guess=None):
        """(h, offsets, indices) at positions pos (n, 3); h_guess seeds a rebuild's search."""
        pos = as_positions(pos)
        if self.x0 is not None and self.x0.shape == pos.shape:
            shift = 2.0 * _max_displacement(pos, self.x0)
            h, ok = _candidate_h(pos, self.offsets, self.indices, self.reach, shift, self.n_nb,
                                 self.h)
            if ok:
                self.reuses += 1
                self.h = h
                return (h, *_symmetric_subset(pos, h, self.offsets, self.indices))
        tree = build_tree(pos)
        h, _, _ = smoothing_lengths_and_neighbours(pos, self.n_nb, tree, h_guess=h_guess)
        self.reach = 2.0 * h * (1.0 + self.skin)
        self.offsets, self.indices = neighbour_lists(pos, 0.5 * self.reach, tree, mode="symmetric")
        self.x0, self.h = pos.copy(), h
        self.builds += 1
        return (h, *_symmetric_subset(pos, h, self.offsets, self.indices))


@numba.njit(parallel=True, cache=True)
def _max_displacement(pos, x0):
    n = pos.shape[0]
    d2 = np.empty(n)
    for a in prange(n):
        d2[a] = (pos[a, 0] - x0[a, 0]) ** 2 + (pos[a, 1] - x0[a, 1]) ** 2 + (pos[a, 2] - x0[a, 2]) ** 2
    return np.sqrt(np.max(d2)) if n else 0.0


@numba.njit(parallel=True, cache=True)
def _candidate_h(pos, offsets, indices, reach, shift, n_nb, h_prev):
    """h from the candidates (the midpoint rule of smoothing_lengths, on squared distances
    formed as the tree search forms them), and whether every particle's (n_nb+1)-th nearest
    candidate lies inside reach - shift (with a relative margin for round-off).

    The two order statistics are selected among the candidates within 2 h_prev (1 +- _BRACKET)
    when those hold them (h moves little between evaluations), else among all candidates:
    the same values either way."""
    n = pos.shape[0]
    h = np.empty(n)
    ok = np.ones(n, np.bool_)
    for block in prange((n + _BLOCK - 1) // _BLOCK):
        first, stop = block * _BLOCK, min(n, (block + 1) * _BLOCK)
        longest = 0
        for a in range(first, stop):
            longest = max(longest, offsets[a + 1] - offsets[a])
        d2 = np.empty(longest)
        mid = np.empty(longest)
        for a in range(first, stop):
            c = offsets[a + 1] - offsets[a]
            inner = reach[a] - shift
            if c < n_nb + 1 or inner <= 0.0:
                ok[a] = False
                continue
            lo = 2.0 * h_prev[a] * (1.0 - _BRACKET)
            hi = 2.0 * h_prev[a] * (1.0 + _BRACKET)
            lo2, hi2 = lo * lo, hi * hi
            below = between = 0
            for m in range(c):  # without branches: the comparisons are unpredictable
                b = indices[offsets[a] + m]
                dx, dy, dz = pos[b, 0] - pos[a, 0], pos[b, 1] - pos[a, 1], pos[b, 2] - pos[a, 2]
                r2 = dx * dx + dy * dy + dz * dz
                d2[m] = r2
                mid[between] = r2
                below += r2 < lo2
                between += (r2 >= lo2) & (r2 < hi2)
            if below < n_nb and below + between > n_nb:  # ranks n_nb - 1, n_nb in the bracket
                s, k = mid[:between], n_nb - below
            else:
                s, k = d2[:c], n_nb
            select_kth(s, k)  # s[k] = d_{n_nb+1}^2; s[:k] holds d_{n_nb}^2 as its largest
            d2_n = s[0]
            for m in range(1, k):
                d2_n = max(d2_n, s[m])
            h[a] = 0.25 * (np.sqrt(d2_n) + np.sqrt(s[k]))
            ok[a] = s[k] < inner * inner * (1.0 - 1e-12)
    return h, ok.all()


def _symmetric_subset(pos, h, offsets, indices):
    """The candidates with r_ab < 2 max(h_a, h_b): CSR (offsets, indices), rows ascending."""
    counts = _symmetric_counts(pos, h, offsets, indices)
    out = np.zeros(len(h) + 1, dtype=np.int64)
    out[1:] = np.cumsum(counts)
    return out, _symmetric_fill(pos, h, offsets, indices, out)


@numba.njit(cache=True, inline="always")
def _inside(pos, h, a, b):
    dx, dy, dz = pos[b, 0] - pos[a, 0], pos[b, 1] - pos[a, 1], pos[b, 2] - pos[a, 2]
    reach = 2.0 * max(h[a], h[b])  # as ball_others forms it
    return dx * dx + dy * dy + dz * dz < reach * reach


@numba.njit(parallel=True, cache=True)
def _symmetric_counts(pos, h, offsets, indices):
    n = pos.shape[0]
    counts = np.zeros(n, np.int64)
    for a in prange(n):
        count = 0
        for k in range(offsets[a], offsets[a + 1]):
            count += _inside(pos, h, a, indices[k])
        counts[a] = count
    return counts


@numba.njit(parallel=True, cache=True)
def _symmetric_fill(pos, h, offsets, indices, out_offsets):
    n = pos.shape[0]
    out = np.empty(out_offsets[n], np.int64)
    for a in prange(n):
        m, end = out_offsets[a], out_offsets[a + 1]
        for k in range(offsets[a], offsets[a + 1]):
            if m < end:  # predictable; the test itself is not, so it only moves m
                out[m] = indices[k]
            m += _inside(pos, h, a, indices[k])
    return out


# --- row sorting ----------------------------------------------------------------------------
# Rows hold a few tens to hundreds of indices below N; an LSD radix sort on <= 9-bit digits
# measured 4x (32 per row) to 7x (300 per row) faster than numba's quicksort on N = 1e5.


@numba.njit(cache=True)
def _radix_plan(n):
    """(digit width in bits, number of passes) for radix sorting keys in [0, n)."""
    bits = 1
    while (1 << bits) < n:
        bits += 1
    n_pass = (bits + 8) // 9
    return (bits + n_pass - 1) // n_pass, n_pass


@numba.njit(cache=True)
def _longest_row(perm, offsets, qj, first, stop):
    """Longest row among the queried particles qj[first:stop]."""
    longest = 0
    for k in range(first, stop):
        a = perm[qj[k]]
        longest = max(longest, offsets[a + 1] - offsets[a])
    return longest


@numba.njit(cache=True)
def _sort_row(row, tmp, hist, width, n_pass):
    """Sort `row` (int64 keys in [0, 2**(width * n_pass))) ascending in place; `tmp` (at least
    row.size) and `hist` (2**width + 1) are scratch."""
    if row.size < 16:
        row.sort()
        return
    mask = (1 << width) - 1
    src, dst = row, tmp[: row.size]
    for p in range(n_pass):
        shift = p * width
        hist[:] = 0
        for v in src:
            hist[((v >> shift) & mask) + 1] += 1
        for b in range(1, hist.size):
            hist[b] += hist[b - 1]
        for v in src:
            digit = (v >> shift) & mask
            dst[hist[digit]] = v
            hist[digit] += 1
        src, dst = dst, src
    if n_pass % 2 == 1:
        row[:] = src
