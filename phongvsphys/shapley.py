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
