"""Rates and two-condition tests for binary episode outcomes (completion, interaction), via scipy.

- :func:`wilson`: a rate with its Wilson score interval (95% by default).
- :func:`chi2_2x2`: Pearson's chi-square on a 2x2 table, with Yates' continuity correction by
  default, as the thesis' analysis notebook computed it.
- :func:`two_proportion_z`: the pooled two-proportion z-test. This is the p-value the thesis'
  text quotes (its notebook printed both); it equals :func:`chi2_2x2` with ``yates=False``.
- :func:`fisher_2x2`: Fisher's exact test, for small counts.
- :func:`mcnemar` / :func:`mcnemar_paired` / :func:`mcnemar_by_key`: paired designs (the same level
  and seed under two conditions), exact binomial or chi-square.
- :func:`compare`: both rates and all three unpaired tests at once, for report tables.

Every function takes counts (successes out of totals) and returns a small frozen dataclass. The
distributions come from :mod:`scipy.stats`; only the statistics are arithmetic here.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal, TypeVar

from scipy import stats as _st

K = TypeVar("K", bound=Hashable)


def _check_counts(successes: int, total: int, what: str = "") -> None:
    label = f"{what}: " if what else ""
    if total <= 0:
        raise ValueError(f"{label}total must be positive, got {total}")
    if not 0 <= successes <= total:
        raise ValueError(f"{label}successes must be in 0..{total}, got {successes}")


@dataclass(frozen=True, slots=True)
class Rate:
    """``successes / total`` with its confidence interval ``[low, high]``."""

    successes: int
    total: int
    rate: float
    low: float
    high: float
    confidence: float = 0.95

    def __str__(self) -> str:
        return f"{self.successes}/{self.total} = {self.rate:.1%} [{self.low:.1%}, {self.high:.1%}]"


def wilson(successes: int, total: int, confidence: float = 0.95) -> Rate:
    """The rate and its Wilson score interval (no continuity correction); unlike the normal
    approximation it stays inside [0, 1] and is sensible at 0 and at ``total`` successes."""
    _check_counts(successes, total)
    ci = _st.binomtest(successes, total).proportion_ci(confidence_level=confidence, method="wilson")
    return Rate(successes, total, successes / total, float(ci.low), float(ci.high), confidence)


def table_2x2(a_successes: int, a_total: int, b_successes: int, b_total: int) -> list[list[int]]:
    """``[[a successes, a failures], [b successes, b failures]]`` (the thesis' layout)."""
    _check_counts(a_successes, a_total, "condition a")
    _check_counts(b_successes, b_total, "condition b")
    return [[a_successes, a_total - a_successes], [b_successes, b_total - b_successes]]


@dataclass(frozen=True, slots=True)
class Chi2Result:
    """Pearson's chi-square on a 2x2 table (1 degree of freedom)."""

    statistic: float
    p_value: float
    dof: int
    expected: tuple[tuple[float, float], tuple[float, float]]
    yates: bool


def chi2_2x2(
    a_successes: int, a_total: int, b_successes: int, b_total: int, *, yates: bool = True
) -> Chi2Result:
    """Chi-square test of independence of condition and outcome
    (``scipy.stats.chi2_contingency``, ``correction=yates``).

    When every episode succeeded or every one failed the table has an empty column and no
    difference can be observed: the result is statistic 0, p-value 1 (scipy would refuse it).
    """
    table = table_2x2(a_successes, a_total, b_successes, b_total)
    col = (table[0][0] + table[1][0], table[0][1] + table[1][1])
    n = a_total + b_total
    expected = (
        (a_total * col[0] / n, a_total * col[1] / n),
        (b_total * col[0] / n, b_total * col[1] / n),
    )
    if 0 in col:
        return Chi2Result(0.0, 1.0, 1, expected, yates)
    res = _st.chi2_contingency(table, correction=yates)
    return Chi2Result(float(res.statistic), float(res.pvalue), int(res.dof), expected, yates)


@dataclass(frozen=True, slots=True)
class ZResult:
    """Pooled two-proportion z-test; ``z`` > 0 when condition b's rate is higher."""

    z: float
    p_value: float


def two_proportion_z(a_successes: int, a_total: int, b_successes: int, b_total: int) -> ZResult:
    """Two-sided z-test of equal rates with the pooled standard error (as the thesis' notebook
    computed it); with a pooled rate of 0 or 1 there is no variance: z 0, p-value 1."""
    table_2x2(a_successes, a_total, b_successes, b_total)
    p1, p2 = a_successes / a_total, b_successes / b_total
    pooled = (a_successes + b_successes) / (a_total + b_total)
    se = math.sqrt(pooled * (1 - pooled) * (1 / a_total + 1 / b_total))
    if se == 0:
        return ZResult(0.0, 1.0)
    z = (p2 - p1) / se
    return ZResult(z, float(2 * _st.norm.sf(abs(z))))


@dataclass(frozen=True, slots=True)
class FisherResult:
    """Fisher's exact test on the 2x2 table (odds ratio of condition a over b)."""

    odds_ratio: float
    p_value: float
    alternative: str


def fisher_2x2(
    a_successes: int,
    a_total: int,
    b_successes: int,
    b_total: int,
    *,
    alternative: Literal["two-sided", "less", "greater"] = "two-sided",
) -> FisherResult:
    """Fisher's exact test (``scipy.stats.fisher_exact``): exact at any count, so prefer it when
    some expected cell count is below 5."""
    table = table_2x2(a_successes, a_total, b_successes, b_total)
    res = _st.fisher_exact(table, alternative=alternative)
    return FisherResult(float(res.statistic), float(res.pvalue), alternative)


# ----------------------------------------------------------------------------- paired designs


@dataclass(frozen=True, slots=True)
class McNemarResult:
    """McNemar's test on the discordant pairs: ``b`` = success under a only, ``c`` = under b
    only. ``method`` "exact" (binomial, statistic = min(b, c)) or "chi2" (1 dof)."""

    b: int
    c: int
    statistic: float
    p_value: float
    method: Literal["exact", "chi2"]
    correction: bool


def mcnemar(b: int, c: int, *, exact: bool = True, correction: bool = True) -> McNemarResult:
    """McNemar's test from the two discordant counts.

    ``exact``: two-sided binomial test of ``b`` out of ``b + c`` at 1/2
    (``scipy.stats.binomtest``), right for few discordant pairs. Otherwise the chi-square variant
    ``(|b - c| - 1)^2 / (b + c)`` (without the ``- 1`` when ``correction`` is False) against
    ``scipy.stats.chi2`` with 1 dof. No discordant pair: statistic 0, p-value 1.
    """
    if b < 0 or c < 0:
        raise ValueError(f"discordant counts must be >= 0, got b={b}, c={c}")
    method: Literal["exact", "chi2"] = "exact" if exact else "chi2"
    if b + c == 0:
        return McNemarResult(b, c, 0.0, 1.0, method, correction)
    if exact:
        p = _st.binomtest(b, b + c, 0.5).pvalue
        return McNemarResult(b, c, float(min(b, c)), float(p), method, correction)
    diff = max(abs(b - c) - (1 if correction else 0), 0)
    statistic = diff**2 / (b + c)
    return McNemarResult(b, c, statistic, float(_st.chi2.sf(statistic, 1)), method, correction)


def mcnemar_paired(
    a: Sequence[bool], b: Sequence[bool], *, exact: bool = True, correction: bool = True
) -> McNemarResult:
    """McNemar's test on aligned outcomes (``a[i]`` and ``b[i]`` are the same level and seed
    under the two conditions)."""
    if len(a) != len(b):
        raise ValueError(f"paired outcomes need equal lengths, got {len(a)} and {len(b)}")
    only_a = sum(1 for x, y in zip(a, b, strict=True) if x and not y)
    only_b = sum(1 for x, y in zip(a, b, strict=True) if y and not x)
    return mcnemar(only_a, only_b, exact=exact, correction=correction)


def mcnemar_by_key(
    a: Mapping[K, bool],
    b: Mapping[K, bool],
    *,
    exact: bool = True,
    correction: bool = True,
) -> McNemarResult:
    """McNemar's test on outcomes keyed by pairing key, e.g. ``(level, seed)``; keys present
    under one condition only are left out. Raises when no key is shared."""
    keys = [k for k in a if k in b]
    if not keys:
        raise ValueError("no pairing key (e.g. level and seed) is shared by the two conditions")
    return mcnemar_paired(
        [a[k] for k in keys], [b[k] for k in keys], exact=exact, correction=correction
    )


# ----------------------------------------------------------------------------- all at once


@dataclass(frozen=True, slots=True)
class Comparison:
    """Two conditions' rates with the unpaired tests of their difference."""

    a: Rate
    b: Rate
    chi2_yates: Chi2Result
    z: ZResult
    fisher: FisherResult

    @property
    def difference(self) -> float:
        """``b.rate - a.rate``."""
        return self.b.rate - self.a.rate


def compare(
    a_successes: int,
    a_total: int,
    b_successes: int,
    b_total: int,
    confidence: float = 0.95,
) -> Comparison:
    """Wilson rates of both conditions, the Yates chi-square, the z-test and Fisher's test."""
    return Comparison(
        wilson(a_successes, a_total, confidence),
        wilson(b_successes, b_total, confidence),
        chi2_2x2(a_successes, a_total, b_successes, b_total, yates=True),
        two_proportion_z(a_successes, a_total, b_successes, b_total),
        fisher_2x2(a_successes, a_total, b_successes, b_total),
    )
