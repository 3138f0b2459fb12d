"""Sparse symmetric block (3 x 3) Cholesky factorisation with a fixed pattern, compiled.

Every matrix of the ANCF engine (mass, and the Newton matrix ``M + h gamma C + h^2 beta K``) couples the
3-vectors (positions and slopes) of each element only, and each block is symmetric. The symbolic work is
done once in Python (:func:`symbolic`): an elimination order (:func:`minimum_degree`: the greedy
minimum-degree ordering of the element graph; it eliminates each cable's private slopes and interior nodes
first, in the order that couples the fewest vectors, and then orders the knot grid itself, where the
cables meet, with less fill than a row-by-row order: half the factor work of eliminating each cable in
chain order and the knots by rows), then the pattern of the factor and, for each column, where its
outer-product updates land. The numeric factorisation and the solves
(:func:`factor`, :func:`solve`) are numba loops over that pattern: no allocation, no pivoting (the matrices
are positive definite).

Storage, in elimination-rank order: ``diag`` (V, 3, 3) the diagonal blocks, ``off`` (nnz, 3, 3) the blocks
strictly below the diagonal, column by column (``col_ptr``, ``row_index`` as in CSC).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np

from sim.ancf.element import SKIP_SLOT
from sim.jit import njit


@dataclass(frozen=True)
class BlockPattern:
    """Symbolic factorisation of a symmetric block matrix over V vectors.

    Attributes
    ----------
    rank : (V,) elimination rank of each vector
    order : (V,) vector eliminated at each rank (inverse of ``rank``)
    col_ptr : (V + 1,) start of each column's blocks in ``row_index`` / ``off``
    row_index : (nnz,) rank of the row of each off-diagonal block
    update_ptr : (V + 1,) start of each column's updates in ``update_target``
    update_a, update_b : (U,) positions in ``off`` of the two factors of each update ``L_a L_b^T``
    update_target : (U,) where it is subtracted (``>= 0`` into ``off``, ``< 0`` into ``diag[-t - 1]``)
    slots : (E, 4, 4) location of each element block (``SKIP_SLOT`` for the upper triangle)
    """

    rank: np.ndarray
    order: np.ndarray
    col_ptr: np.ndarray
    row_index: np.ndarray
    update_ptr: np.ndarray
    update_a: np.ndarray
    update_b: np.ndarray
    update_target: np.ndarray
    slots: np.ndarray

    @property
    def size(self) -> int:
        return self.rank.size

    @property
    def nnz(self) -> int:
        return self.row_index.size

    def empty(self) -> tuple[np.ndarray, np.ndarray]:
        """Zeroed (diag, off) storage."""
        return np.zeros((self.size, 3, 3)), np.zeros((self.nnz, 3, 3))

    def column_buffer(self) -> np.ndarray:
        """The scratch space :func:`factor` takes: one row of 9 per block of the longest column."""
        return np.empty((max(1, int(np.diff(self.col_ptr).max(initial=0))), 9))


def minimum_degree(vector_count: int, elements: np.ndarray) -> np.ndarray:
    """Greedy minimum-degree elimination order (V,) of the graph coupling the vectors of each element.

    At each stage the vector with the fewest uneliminated neighbours (ties: the lowest index, so the order
    is deterministic) is eliminated and its neighbours joined into a clique (the fill of the factor)."""
    adjacency: list[set[int]] = [set() for _ in range(vector_count)]
    for row in np.asarray(elements):
        for a in row:
            adjacency[int(a)].update(int(b) for b in row if b != a)
    heap = [(len(adjacency[i]), i) for i in range(vector_count)]
    heapq.heapify(heap)
    eliminated = np.zeros(vector_count, dtype=bool)
    order = []
    while heap:
        degree, k = heapq.heappop(heap)
        if eliminated[k] or degree != len(adjacency[k]):
            continue  # stale entry: the vector is gone or its degree changed since it was pushed
        eliminated[k] = True
        order.append(k)
        neighbours = adjacency[k]
        for j in neighbours:
            adjacency[j].discard(k)
            adjacency[j].update(i for i in neighbours if i != j)
            heapq.heappush(heap, (len(adjacency[j]), j))
        adjacency[k] = set()
    return np.asarray(order, dtype=np.int64)


def symbolic(vector_count: int, elements: np.ndarray, order: np.ndarray) -> BlockPattern:
    """Pattern of the Cholesky factor for the element connectivity ``elements`` (E, 4) eliminated in
    ``order`` (V,), and the slot table for assembling element blocks."""
    rank = np.empty(vector_count, dtype=np.int64)
    rank[order] = np.arange(vector_count)
    adjacency: list[set[int]] = [set() for _ in range(vector_count)]
    for row in rank[elements]:
        for a in row:
            adjacency[a].update(int(b) for b in row if b != a)
    columns: list[list[int]] = []
    for k in range(vector_count):
        later = sorted(j for j in adjacency[k] if j > k)
        columns.append(later)
        for j in later:
            adjacency[j].update(i for i in later if i != j)
    col_ptr = np.zeros(vector_count + 1, dtype=np.int64)
    col_ptr[1:] = np.cumsum([len(c) for c in columns])
    row_index = np.array([j for c in columns for j in c], dtype=np.int64)
    position = {}
    for k, c in enumerate(columns):
        for p, j in enumerate(c):
            position[(j, k)] = col_ptr[k] + p

    update_a, update_b, update_target, update_ptr = [], [], [], [0]
    for k, c in enumerate(columns):
        base = col_ptr[k]
        for a in range(len(c)):
            for b in range(a, len(c)):
                # L_{c[b], k} L_{c[a], k}^T lands on block (row c[b], column c[a]).
                update_a.append(base + b)
                update_b.append(base + a)
                update_target.append(-c[a] - 1 if a == b else position[(c[b], c[a])])
        update_ptr.append(len(update_a))

    slots = np.full((elements.shape[0], 4, 4), SKIP_SLOT, dtype=np.int64)
    ranked = rank[elements]
    for e in range(elements.shape[0]):
        for a in range(4):
            for b in range(4):
                ra, rb = ranked[e, a], ranked[e, b]
                if ra == rb:
                    slots[e, a, b] = -ra - 1
                elif ra > rb:
                    slots[e, a, b] = position[(ra, rb)]
    as_int = lambda values: np.asarray(values, dtype=np.int64)  # noqa: E731
    return BlockPattern(
        rank, np.asarray(order, dtype=np.int64), col_ptr, row_index, as_int(update_ptr), as_int(update_a),
        as_int(update_b), as_int(update_target), slots,
    )


def add_scalar_element_matrix(pattern: BlockPattern, matrix: np.ndarray, diag: np.ndarray, off: np.ndarray) -> None:
    """Add ``kron(matrix[e], I3)`` of every element, ``matrix`` (E, 4, 4) or (4, 4), into (diag, off)."""
    matrix = np.broadcast_to(matrix, (pattern.slots.shape[0], 4, 4))
    eye = np.eye(3)
    for a in range(4):
        for b in range(4):
            slot = pattern.slots[:, a, b]
            keep = slot != SKIP_SLOT
            contribution = matrix[keep, a, b][:, None, None] * eye
            target = slot[keep]
            on_diag = target < 0
            np.add.at(diag, -target[on_diag] - 1, contribution[on_diag])
            np.add.at(off, target[~on_diag], contribution[~on_diag])


def add_vector_diagonal(pattern: BlockPattern, vectors: np.ndarray, values: np.ndarray, diag: np.ndarray) -> None:
    """Add ``values[i] * I3`` to the diagonal block of vector ``vectors[i]`` (e.g. the bullets' mass)."""
    np.add.at(diag, pattern.rank[vectors], values[:, None, None] * np.eye(3))


@njit(cache=True)
def _cholesky3(blocks, k):
    """In-place lower Cholesky factor of the symmetric positive definite 3 x 3 block ``blocks[k]``; False if
    not SPD. Takes the array and the index, not the block: a view per block cost an atomic reference count
    increment and decrement, most of those of the ANCF run (gdb on ``NRT_incref``); the 0.3 s default run
    4.086 -> 4.030 s of CPU (medians of 3 x 3, alternating with the view; the same metrics and steps)."""
    l00 = blocks[k, 0, 0]
    if not l00 > 0.0:
        return False
    l00 = np.sqrt(l00)
    l10 = blocks[k, 1, 0] / l00
    l20 = blocks[k, 2, 0] / l00
    d1 = blocks[k, 1, 1] - l10 * l10
    if not d1 > 0.0:
        return False
    l11 = np.sqrt(d1)
    l21 = (blocks[k, 2, 1] - l20 * l10) / l11
    d2 = blocks[k, 2, 2] - l20 * l20 - l21 * l21
    if not d2 > 0.0:
        return False
    l22 = np.sqrt(d2)
    blocks[k, 0, 0] = l00
    blocks[k, 1, 0] = l10
    blocks[k, 2, 0] = l20
    blocks[k, 1, 1] = l11
    blocks[k, 2, 1] = l21
    blocks[k, 2, 2] = l22
    blocks[k, 0, 1] = 0.0
    blocks[k, 0, 2] = 0.0
    blocks[k, 1, 2] = 0.0
    return True


@njit(cache=True)
def factor(diag, off, col_ptr, update_ptr, update_target, column):
    """Right-looking block Cholesky in place: on return ``diag`` holds the lower factors of the diagonal
    blocks and ``off`` the blocks of L below them. Returns False if a pivot block is not positive
    definite (the matrix is not SPD). ``column`` is scratch space (:meth:`BlockPattern.column_buffer`).

    Column ``k``'s blocks, once divided by its pivot, are copied to a small local buffer and every pair
    ``(a, b >= a)`` of them updates its target in the order :func:`symbolic` lists them (``update_a``,
    ``update_b`` of the pattern are those pairs; the loop walks them without reading the two index arrays).
    Updates of a diagonal block (``L_a L_a^T``) are symmetric and write its lower triangle only, the part
    :func:`_cholesky3` and :func:`solve` read. Measured on the default net's Newton matrix (every point
    taut): 73 us against 84 us for the loop that gathered both factors of each update from ``off`` through
    ``update_a``/``update_b``, bit-identical results (docs/simulation.md, ANCF speed)."""
    n = diag.shape[0]
    for k in range(n):
        if not _cholesky3(diag, k):
            return False
        l00, l10, l20 = diag[k, 0, 0], diag[k, 1, 0], diag[k, 2, 0]
        l11, l21, l22 = diag[k, 1, 1], diag[k, 2, 1], diag[k, 2, 2]
        i00 = 1.0 / l00
        i11 = 1.0 / l11
        i22 = 1.0 / l22
        base = col_ptr[k]
        m = col_ptr[k + 1] - base
        for i in range(m):
            p = base + i
            for r in range(3):
                x0 = off[p, r, 0] * i00
                x1 = (off[p, r, 1] - l10 * x0) * i11
                x2 = (off[p, r, 2] - l20 * x0 - l21 * x1) * i22
                off[p, r, 0] = x0
                off[p, r, 1] = x1
                off[p, r, 2] = x2
                column[i, 3 * r] = x0
                column[i, 3 * r + 1] = x1
                column[i, 3 * r + 2] = x2
        u = update_ptr[k]
        for first in range(m):
            b00, b01, b02 = column[first, 0], column[first, 1], column[first, 2]
            b10, b11, b12 = column[first, 3], column[first, 4], column[first, 5]
            b20, b21, b22 = column[first, 6], column[first, 7], column[first, 8]
            # The pair (first, first) lands on a diagonal block and is symmetric.
            d = -update_target[u] - 1
            u += 1
            diag[d, 0, 0] -= b00 * b00 + b01 * b01 + b02 * b02
            diag[d, 1, 0] -= b10 * b00 + b11 * b01 + b12 * b02
            diag[d, 1, 1] -= b10 * b10 + b11 * b11 + b12 * b12
            diag[d, 2, 0] -= b20 * b00 + b21 * b01 + b22 * b02
            diag[d, 2, 1] -= b20 * b10 + b21 * b11 + b22 * b12
            diag[d, 2, 2] -= b20 * b20 + b21 * b21 + b22 * b22
            for second in range(first + 1, m):
                a00, a01, a02 = column[second, 0], column[second, 1], column[second, 2]
                a10, a11, a12 = column[second, 3], column[second, 4], column[second, 5]
                a20, a21, a22 = column[second, 6], column[second, 7], column[second, 8]
                t = update_target[u]
                u += 1
                off[t, 0, 0] -= a00 * b00 + a01 * b01 + a02 * b02
                off[t, 0, 1] -= a00 * b10 + a01 * b11 + a02 * b12
                off[t, 0, 2] -= a00 * b20 + a01 * b21 + a02 * b22
                off[t, 1, 0] -= a10 * b00 + a11 * b01 + a12 * b02
                off[t, 1, 1] -= a10 * b10 + a11 * b11 + a12 * b12
                off[t, 1, 2] -= a10 * b20 + a11 * b21 + a12 * b22
                off[t, 2, 0] -= a20 * b00 + a21 * b01 + a22 * b02
                off[t, 2, 1] -= a20 * b10 + a21 * b11 + a22 * b12
                off[t, 2, 2] -= a20 * b20 + a21 * b21 + a22 * b22
    return True


@njit(cache=True)
def solve(diag, off, col_ptr, row_index, rank, rhs, out, work):
    """Solve ``L L^T x = rhs`` for the vectors ``rhs`` (V, 3) in natural order into ``out`` (V, 3).

    ``work`` (V, 3) is scratch space.
    """
    n = diag.shape[0]
    for i in range(n):
        r = rank[i]
        work[r, 0] = rhs[i, 0]
        work[r, 1] = rhs[i, 1]
        work[r, 2] = rhs[i, 2]
    for k in range(n):
        y0 = work[k, 0] / diag[k, 0, 0]
        y1 = (work[k, 1] - diag[k, 1, 0] * y0) / diag[k, 1, 1]
        y2 = (work[k, 2] - diag[k, 2, 0] * y0 - diag[k, 2, 1] * y1) / diag[k, 2, 2]
        work[k, 0] = y0
        work[k, 1] = y1
        work[k, 2] = y2
        for p in range(col_ptr[k], col_ptr[k + 1]):
            j = row_index[p]
            for r in range(3):
                work[j, r] -= off[p, r, 0] * y0 + off[p, r, 1] * y1 + off[p, r, 2] * y2
    for k in range(n - 1, -1, -1):
        x0 = work[k, 0]
        x1 = work[k, 1]
        x2 = work[k, 2]
        for p in range(col_ptr[k], col_ptr[k + 1]):
            j = row_index[p]
            w0 = work[j, 0]
            w1 = work[j, 1]
            w2 = work[j, 2]
            x0 -= off[p, 0, 0] * w0 + off[p, 1, 0] * w1 + off[p, 2, 0] * w2
            x1 -= off[p, 0, 1] * w0 + off[p, 1, 1] * w1 + off[p, 2, 1] * w2
            x2 -= off[p, 0, 2] * w0 + off[p, 1, 2] * w1 + off[p, 2, 2] * w2
        x2 = x2 / diag[k, 2, 2]
        x1 = (x1 - diag[k, 2, 1] * x2) / diag[k, 1, 1]
        x0 = (x0 - diag[k, 1, 0] * x1 - diag[k, 2, 0] * x2) / diag[k, 0, 0]
        work[k, 0] = x0
        work[k, 1] = x1
        work[k, 2] = x2
    for i in range(n):
        r = rank[i]
        out[i, 0] = work[r, 0]
        out[i, 1] = work[r, 1]
        out[i, 2] = work[r, 2]
