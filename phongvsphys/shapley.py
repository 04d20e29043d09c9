"""Shapley values (Shapley, "A value for n-person games", 1953): the order-independent share
of each factor in a difference that several factors make together."""

from __future__ import annotations

import itertools
import math


def shapley_values(players, value) -> dict:
    """Exact Shapley values of ``players`` for the set function ``value(frozenset) -> float``.

    ``phi_i = sum over S not containing i of |S|! (n - |S| - 1)! / n! (v(S + i) - v(S))``
    (Shapley, "A value for n-person games", 1953). ``value`` is called once per subset
    (2^n calls). The values add up to ``v(all) - v(empty)``.
    """
    players = tuple(players)
    n = len(players)
    values = {frozenset(c): float(value(frozenset(c)))
              for k in range(n + 1) for c in itertools.combinations(players, k)}
    result = {}
    for player in players:
        others = [p for p in players if p != player]
        total = 0.0
        for k in range(n):
            weight = math.factorial(k) * math.factorial(n - k - 1) / math.factorial(n)
            for coalition in itertools.combinations(others, k):
                s = frozenset(coalition)
                total += weight * (values[s | {player}] - values[s])
        result[player] = total
    return result


def shapley_matrix(players) -> tuple[list, "np.ndarray"]:
    """The Shapley values as a linear map of the coalitions' values: ``(coalitions, M)`` with
    ``phi = M @ v`` for ``v`` the values of ``coalitions`` (every subset of ``players``, as
    frozensets, in order of size). Linear, so the values of bootstrap replicates of ``v`` are
    one matrix product."""
    import numpy as np

    players = tuple(players)
    n = len(players)
    coalitions = [frozenset(c) for k in range(n + 1) for c in itertools.combinations(players, k)]
    where = {c: i for i, c in enumerate(coalitions)}
    matrix = np.zeros((n, len(coalitions)))
    for row, player in enumerate(players):
        for s in coalitions:
            if player in s:
                continue
            weight = math.factorial(len(s)) * math.factorial(n - len(s) - 1) / math.factorial(n)
            matrix[row, where[s | {player}]] += weight
            matrix[row, where[s]] -= weight
    return coalitions, matrix


def shares_with_intervals(players, distance: dict, deviations, confidence: float) -> dict:
    """Shapley shares of the distance that the players remove, with percentile intervals.

    ``distance``: coalition -> estimated distance of its image to the image of all players
    (the value of a coalition is ``distance[empty] - distance[coalition]``); ``deviations``:
    (R, coalitions) bootstrap replicates of the noise of those estimates, in the order of
    :func:`shapley_matrix`; ``confidence``: of the intervals. Returns ``{"total", "total_low",
    "total_high", "values", "shares", "low", "high"}`` (shares: fractions of the total).
    """
    import numpy as np

    coalitions, matrix = shapley_matrix(players)
    d = np.array([distance[c] for c in coalitions])
    values_of = lambda dist: dist[..., :1] - dist  # noqa: E731  v(S) = d(empty) - d(S)
    # The point estimate pairs each marginal contribution exactly (a null player gets exactly 0).
    exact = shapley_values(players, lambda c: distance[frozenset()] - distance[c])
    phi = [exact[p] for p in players]
    total = float(d[0])
    replicas = (d[None, :] + np.asarray(deviations))
    phi_r = values_of(replicas) @ matrix.T
    total_r = replicas[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        shares_r = np.where(total_r[:, None] > 0, phi_r / total_r[:, None], 0.0)
    tail = 50.0 * (1.0 - confidence)
    low, high = np.percentile(shares_r, [tail, 100.0 - tail], axis=0)
    t_low, t_high = np.percentile(total_r, [tail, 100.0 - tail])
    players = tuple(players)
    return {"total": total, "total_low": float(t_low), "total_high": float(t_high),
            "values": {p: float(v) for p, v in zip(players, phi)},
            "shares": {p: (float(v) / total if total > 0 else 0.0) for p, v in zip(players, phi)},
            "low": {p: float(x) for p, x in zip(players, low)}, "high": {p: float(x) for p, x in zip(players, high)}}
