"""The Ant Lion Optimizer as a reader of Toz 2017 / Mirjalili 2015 would write it in NumPy, vectorised over the
ants of an iteration: the baseline the C version (runtime/c/alo.c) is benchmarked against. Same algorithm and
options (see alo.h); its own random stream, so results agree with the C version in distribution, not bit for bit.
"""
from __future__ import annotations

import numpy as np


def shrink_ratio(t: int, T: int, w_last: float = 6.0) -> float:
    """I of eqs (11)-(13) as in Mirjalili's code: 1 up to T/10, then 1 + 10^w t/T."""
    for frac, w in ((0.95, w_last), (0.9, 5), (0.75, 4), (0.5, 3), (0.1, 2)):
        if t > frac * T:
            return 1 + 10.0 ** w * t / T
    return 1.0


def random_walks_around(antlions, lb, ub, t, T, rng, w_last=6.0):
    """Eqs (6)-(8), (10)-(11) for a stack of antlions (k, dim): per antlion and dimension a walk of T +-1 steps,
    min-max normalised into the shrunk bounds moved onto the antlion, read at step t-1."""
    k, dim = antlions.shape
    I = shrink_ratio(t, T, w_last)
    lo = np.where(rng.random((k, 1)) < 0.5, lb / I, -lb / I) + antlions
    hi = np.where(rng.random((k, 1)) >= 0.5, ub / I, -ub / I) + antlions
    steps = np.where(rng.random((k, T, dim)) > 0.5, 1, -1)
    X = np.concatenate([np.zeros((k, 1, dim)), np.cumsum(steps, axis=1)], axis=1)
    a, b = X.min(axis=1), X.max(axis=1)
    return (X[:, t - 1] - a) * (hi - lo) / (b - a) + lo


def alo(objective, lb, ub, n_agents=40, max_iter=80, seed=0, w_last=6.0, reference_code=False):
    """Minimise objective over [lb, ub]; objective maps (k, dim) -> (k,). Returns (best_x, best_f, curve)."""
    rng = np.random.default_rng(seed)
    lb, ub = np.asarray(lb, float), np.asarray(ub, float)
    dim = lb.size
    antlions = lb + rng.random((n_agents, dim)) * (ub - lb)
    fit = objective(antlions)
    order = np.argsort(fit, kind="stable")
    antlions, fit = antlions[order], fit[order]
    frozen = fit.copy()
    elite, elite_f = antlions[0].copy(), fit[0]
    curve = np.empty(max_iter)
    curve[0] = elite_f
    for t in range(2, max_iter + 1):
        f_used = frozen if reference_code else fit
        acc = np.cumsum(np.where(f_used > 1e-300, 1.0 / np.maximum(f_used, 1e-300), 1e300))
        chosen = np.minimum(np.searchsorted(acc, rng.random(n_agents) * acc[-1], side="right"), n_agents - 1)
        ra = random_walks_around(antlions[chosen], lb, ub, t, max_iter, rng, w_last)       # roulette antlion
        re = random_walks_around(np.tile(elite, (n_agents, 1)), lb, ub, t, max_iter, rng, w_last)   # elite
        ants = np.clip((ra + re) / 2, lb, ub)                                           # eq (15)
        ant_fit = objective(ants)
        pop = np.vstack([antlions, ants])                                               # eq (14)
        pop_fit = np.concatenate([f_used, ant_fit])
        order = np.argsort(pop_fit, kind="stable")[:n_agents]
        antlions, fit = pop[order], pop_fit[order]
        if fit[0] < elite_f:
            elite, elite_f = antlions[0].copy(), fit[0]
        antlions[0], fit[0] = elite, elite_f
        curve[t - 1] = elite_f
    return elite, float(elite_f), curve


def position_objective(model, target):
    """Eq (19) through the generated fk_position, over a stack of configurations (the batch loops in C)."""
    target = np.asarray(target, float)

    def f(Q):
        return np.linalg.norm(model.fk_position(Q) - target, axis=1)
    return f
