"""Differentiator gains: the STA's (eq. 10) and the HOSM's, binomial (the paper) or Levant's."""

from __future__ import annotations

import math

from codegen.errors import UserError

#: Eq. (10): k2 = 1.1 L, k1 = 2.028 sqrt(k2).
STA_K2_PER_L = 1.1
STA_K1_PER_SQRT_K2 = 2.028
#: Levant's recursive-form parameters lambda_0..lambda_5 (Levant 2003), valid for n <= 5
#: derivatives, that is N <= 6 differentiator states.
LEVANT_LAMBDAS = (1.1, 1.5, 2.0, 3.0, 5.0, 8.0)


def sta_gains(L: float) -> tuple[float, float]:
    """(k1, k2) of eq. (10) for the acceleration bound L."""
    k2 = STA_K2_PER_L * L
    return STA_K1_PER_SQRT_K2 * math.sqrt(k2), k2


def binomial_gains(order: int, rounded: bool = True) -> tuple[float, ...]:
    """k_i = C(N, i) 1.1^(i/N), i = 1..N: the paper's rule, rounded to 0.1 as it prints them
    (4.1, 6.3, 4.3, 1.1 for N = 4) unless `rounded` is False."""
    exact = [math.comb(order, i) * 1.1 ** (i / order) for i in range(1, order + 1)]
    return tuple(round(k, 1) for k in exact) if rounded else tuple(exact)


def levant_gains(order: int) -> tuple[float, ...]:
    """Levant's table in the non-recursive form of eq. (24): with n = N - 1, k_1 = lambda_n
    and k_(i+1) = lambda_(n-i) k_i^((n-i)/(n-i+1)) (substituting the recursive form's
    injections into each other). N = 4 gives 3, 4.16, 3.06, 1.1."""
    n = order - 1
    if not 1 <= n < len(LEVANT_LAMBDAS):
        raise UserError(f"hosm.order = {order}: Levant's table covers N = 2 to "
                        f"{len(LEVANT_LAMBDAS)}; use tune.hosm_gains = \"binomial\" or give "
                        "hosm.gains")
    gains = [LEVANT_LAMBDAS[n]]
    for i in range(1, n + 1):
        gains.append(LEVANT_LAMBDAS[n - i] * gains[-1] ** ((n - i) / (n - i + 1)))
    return tuple(gains)
