"""De-duplication of solutions (compared through exp(i angle), so also near half-angles at infinity) and the
bookkeeping of which roots the found solutions explain."""
from __future__ import annotations

import numpy as np


def _unclaimed(raw, known, counts, far=0.5):
    """Which eigenvalues no known root claims: each known y3 claims up to counts of the eigenvalues
    nearest to it (among those nearer to it than to any other known y3, relative distance < far)."""
    if known.size == 0:
        return np.ones(raw.size, bool)
    D = np.abs(raw[:, None] - known[None, :]) / (1 + np.abs(known[None, :]))
    owner = np.argmin(D, axis=1)
    d = D[np.arange(raw.size), owner]
    order = np.lexsort((d, owner))                     # by owner, nearest first
    o = owner[order]
    first = np.searchsorted(o, o)                       # where each owner's run starts
    rank = np.arange(raw.size) - first
    claimed = np.zeros(raw.size, bool)
    claimed[order] = (rank < np.asarray(counts)[o]) & (d[order] < far)
    return ~claimed


def _values_and_counts(ys, rel=1e-9):
    """Distinct values among ys (relative tolerance) and how many of ys share each (the first of
    each set of equal values stands for it)."""
    ys = np.asarray(ys, dtype=complex).ravel()
    if ys.size == 0:
        return np.zeros(0, complex), np.zeros(0, float)
    close = np.abs(ys[:, None] - ys[None, :]) <= rel * (1 + np.abs(ys[None, :]))
    owner = np.argmax(close, axis=1)                    # the first value equal to each
    for _ in range(4):                                  # chains of near-equal values: to the head
        nxt = owner[owner]
        if np.array_equal(nxt, owner):
            break
        owner = nxt
    idx = np.flatnonzero(owner == np.arange(ys.size))
    return ys[idx], np.bincount(owner, minlength=ys.size)[idx].astype(float)


def _new_rows(old, new, tol=1e-7):
    """Which rows of new (rotated half-angles) are not among the rows of old."""
    if len(new) == 0 or len(old) == 0:
        return np.ones(len(new), bool)
    keep = _distinct_z(np.concatenate([old, new]), tol)
    return np.isin(np.arange(len(new)) + len(old), keep)


def _near(y3, ys, rel):
    """Which of y3 have some ys within rel (relative)."""
    if ys.size == 0:
        return np.zeros(y3.size, bool)
    return (np.abs(y3[:, None] - ys[None, :]) <= rel * (1 + np.abs(ys[None, :]))).any(axis=1)


_PROBE = np.array([0.31, -0.57, 0.73, 0.11, -0.89, 0.43]) * (1 + 0.6j)


def _distinct(angles: np.ndarray, tol=1e-6) -> np.ndarray:
    """Indices of the distinct rows among complex angle vectors (compared through exp(i angle)).

    Rows are first compared through one generic linear combination (equal rows give equal values);
    only pairs that agree there are compared in full.  The first row of each set of equal ones stays."""
    return _distinct_unit(np.exp(1j * np.asarray(angles)), tol)


def _distinct_z(z: np.ndarray, tol=1e-6) -> np.ndarray:
    """_distinct of the angles 2 atan(z) of half-angle rows z, through exp(2i atan z) = (1 + iz)/(1 - iz)."""
    z = np.asarray(z)
    with np.errstate(all="ignore"):
        return _distinct_unit((1 + 1j * z) / (1 - 1j * z), tol)


def _distinct_unit(f: np.ndarray, tol) -> np.ndarray:
    n = len(f)
    if n == 0:
        return np.zeros(0, int)
    proj = f @ _PROBE[:f.shape[1]]
    order = np.argsort(proj.real)
    pr = proj.real[order]
    dup = np.zeros(n, bool)
    # candidate pairs: neighbours in the sorted projection closer than the tolerance; the gap grows
    # with the shift, so the first shift without candidates ends the search
    for shift in range(1, n):
        cand = (pr[shift:] - pr[:n - shift]) < 4 * tol
        if not cand.any():
            break
        i = order[:n - shift][cand]
        j = order[shift:][cand]
        near = (np.abs(proj[i] - proj[j]) < 4 * tol) & (np.abs(f[i] - f[j]).max(axis=1) < tol)
        dup[np.maximum(i, j)[near]] = True
    return np.flatnonzero(~dup)
