"""Statistics against closed forms and textbook values, and the thesis' printed p-values."""

from __future__ import annotations

import math

import pytest

from escagent.metrics import stats
from escagent.metrics.anchors import anchor
from escagent.metrics.recorded import thesis_tables

Z95 = 1.959963984540054  # the 97.5% normal quantile


def _wilson_closed_form(k: int, n: int) -> tuple[float, float]:
    p = k / n
    centre = (p + Z95**2 / (2 * n)) / (1 + Z95**2 / n)
    half = Z95 / (1 + Z95**2 / n) * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n))
    return centre - half, centre + half


def _chi2_sf_1dof(x: float) -> float:
    return math.erfc(math.sqrt(x / 2))


@pytest.mark.parametrize(("k", "n"), [(0, 10), (5, 10), (10, 10), (3, 216), (22, 216), (1, 1)])
def test_wilson_matches_the_closed_form(k: int, n: int) -> None:
    rate = stats.wilson(k, n)
    low, high = _wilson_closed_form(k, n)
    assert rate.rate == k / n
    assert rate.low == pytest.approx(max(low, 0.0), abs=1e-9)
    assert rate.high == pytest.approx(min(high, 1.0), abs=1e-9)


def test_wilson_textbook_values_and_errors() -> None:
    assert (round(stats.wilson(0, 10).high, 4), round(stats.wilson(5, 10).low, 4)) == (
        0.2775,
        0.2366,
    )
    assert str(stats.wilson(1, 4)) == "1/4 = 25.0% [4.6%, 69.9%]"
    with pytest.raises(ValueError, match="total must be positive"):
        stats.wilson(0, 0)
    with pytest.raises(ValueError, match=r"successes must be in 0\.\.5"):
        stats.wilson(6, 5)


def test_chi2_yates_and_pearson_match_the_closed_forms() -> None:
    a, b, c, d = 25, 191, 43, 173  # encoding: Interaction matrix vs text
    n = a + b + c + d
    den = (a + b) * (c + d) * (a + c) * (b + d)
    yates = n * (abs(a * d - b * c) - n / 2) ** 2 / den
    pearson = n * (a * d - b * c) ** 2 / den
    res = stats.chi2_2x2(25, 216, 43, 216)
    assert res.yates and res.dof == 1
    assert res.statistic == pytest.approx(yates) and res.p_value == pytest.approx(
        _chi2_sf_1dof(yates)
    )
    plain = stats.chi2_2x2(25, 216, 43, 216, yates=False)
    assert plain.statistic == pytest.approx(pearson)
    assert plain.p_value == pytest.approx(_chi2_sf_1dof(pearson))
    assert res.expected[0][0] == pytest.approx(34.0)


def test_z_test_equals_pearson_chi_square_and_has_the_right_sign() -> None:
    for counts in [(25, 216, 43, 216), (7, 216, 18, 216), (11, 144, 5, 144), (0, 10, 4, 12)]:
        z = stats.two_proportion_z(*counts)
        assert z.p_value == pytest.approx(stats.chi2_2x2(*counts, yates=False).p_value)
    assert stats.two_proportion_z(25, 216, 43, 216).z > 0
    assert stats.two_proportion_z(0, 5, 0, 7) == stats.ZResult(0.0, 1.0)


def test_degenerate_tables() -> None:
    res = stats.chi2_2x2(0, 10, 0, 12)
    assert (res.statistic, res.p_value) == (0.0, 1.0)
    assert stats.chi2_2x2(10, 10, 12, 12).p_value == 1.0
    with pytest.raises(ValueError, match="condition b"):
        stats.chi2_2x2(1, 10, 13, 12)


def test_fisher_lady_tasting_tea() -> None:
    # Fisher's own example: 3 of 4 milk-first cups identified. Two-sided p = 34/70, one-sided
    # 17/70, odds ratio 9.
    res = stats.fisher_2x2(3, 4, 1, 4)
    assert res.p_value == pytest.approx(34 / 70) and res.odds_ratio == pytest.approx(9.0)
    assert stats.fisher_2x2(3, 4, 1, 4, alternative="greater").p_value == pytest.approx(17 / 70)


def test_mcnemar_exact_and_chi_square() -> None:
    exact = stats.mcnemar(1, 9)
    assert exact.p_value == pytest.approx(2 * (1 + 10) / 2**10)  # 2 P(X <= 1), X ~ Bin(10, 1/2)
    assert exact.statistic == 1.0 and exact.method == "exact"
    corrected = stats.mcnemar(1, 9, exact=False)
    assert corrected.statistic == pytest.approx(4.9)
    assert corrected.p_value == pytest.approx(_chi2_sf_1dof(4.9))
    plain = stats.mcnemar(1, 9, exact=False, correction=False)
    assert plain.statistic == pytest.approx(6.4)
    assert stats.mcnemar(0, 0).p_value == 1.0
    with pytest.raises(ValueError):
        stats.mcnemar(-1, 2)


def test_mcnemar_on_paired_outcomes() -> None:
    a = [True, True, False, False, True, False]
    b = [True, False, True, True, True, True]
    res = stats.mcnemar_paired(a, b)
    assert (res.b, res.c) == (1, 3)
    keyed = stats.mcnemar_by_key(
        {("lvl_1", s): v for s, v in enumerate(a)} | {("lvl_9", 0): True},
        {("lvl_1", s): v for s, v in enumerate(b)},
    )
    assert (keyed.b, keyed.c, keyed.p_value) == (1, 3, res.p_value)
    with pytest.raises(ValueError, match="equal lengths"):
        stats.mcnemar_paired([True], [True, False])
    with pytest.raises(ValueError, match="no pairing key"):
        stats.mcnemar_by_key({1: True}, {2: True})


def test_compare_bundles_rates_and_tests() -> None:
    cmp = stats.compare(3, 216, 22, 216)
    assert cmp.difference == pytest.approx(19 / 216)
    assert cmp.a.successes == 3 and cmp.chi2_yates.yates
    assert cmp.z.p_value < 0.0001 and cmp.fisher.p_value < 0.001


def test_the_thesis_notebook_outputs() -> None:
    # The thesis' statistical_analysis notebook (its public repository) printed, for Qwen vs
    # DeepSeek on an earlier run set of 384 episodes each, the Yates chi-square and the z-test:
    # Interaction 79 vs 39: 0.00009519 and 0.00006265; Completion 27 vs 11: 0.01256554 and
    # 0.00776223 (Table 6.1's "< 0.0001 | 0.0078" are the z-test values).
    assert round(stats.chi2_2x2(79, 384, 39, 384).p_value, 8) == 0.00009519
    assert round(stats.two_proportion_z(79, 384, 39, 384).p_value, 8) == 0.00006265
    assert round(stats.chi2_2x2(27, 384, 11, 384).p_value, 8) == 0.01256554
    assert round(stats.two_proportion_z(27, 384, 11, 384).p_value, 8) == 0.00776223


def test_thesis_text_p_values_from_the_recomputed_counts(thesis_scored) -> None:
    counts = thesis_tables(thesis_scored["thesis_runs"])["llm_single_shot"]
    reported = anchor("reported_p_values")
    reproduced = 0
    for name, item in reported.items():
        a, b = counts[item["table"]][item["a"]], counts[item["table"]][item["b"]]
        args = (a[item["metric"]], a["Total"], b[item["metric"]], b["Total"])
        z_p = stats.two_proportion_z(*args).p_value
        yates_p = stats.chi2_2x2(*args).p_value

        def matches(p: float, item: dict = item) -> bool:
            return p < item["p"] if item.get("below") else round(p, 4) == item["p"]

        if item["test"] == "two_proportion_z":
            assert matches(z_p), (name, z_p)
            reproduced += 1
        else:  # printed from an earlier run set: no 2x2 test on the published counts gives it
            assert not matches(z_p) and not matches(yates_p), (name, z_p, yates_p)
    assert reproduced == 5
