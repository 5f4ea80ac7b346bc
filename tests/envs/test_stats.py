import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from envs.protocol import summarize, summary_markdown
from envs.stats import mcnemar_exact, paired_count, wilson_interval


@given(st.integers(0, 500).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_the_wilson_interval_holds_the_rate_inside_zero_one(kn):
    k, n = kn
    lo, hi = wilson_interval(k, n)
    assert 0.0 <= lo <= hi <= 1.0
    if n:
        assert lo - 1e-12 <= k / n <= hi + 1e-12
        # Mirror symmetry: failures' interval is the mirror of successes'.
        lo2, hi2 = wilson_interval(n - k, n)
        assert math.isclose(lo, 1 - hi2, abs_tol=1e-12) and math.isclose(hi, 1 - lo2, abs_tol=1e-12)


def test_the_wilson_interval_matches_the_textbook_value_and_narrows_with_n():
    # 59 of 85 (RECAST-MPC's SR at offset 0): centre 0.6828, half-width 0.0962.
    lo, hi = wilson_interval(59, 85)
    assert lo == pytest.approx(0.58954, abs=1e-4) and hi == pytest.approx(0.78191, abs=1e-4)
    w = [wilson_interval(n // 2, n) for n in (10, 100, 1000)]
    widths = [b - a for a, b in w]
    assert widths[0] > widths[1] > widths[2]
    assert wilson_interval(0, 0) == (0.0, 1.0)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0


@pytest.mark.parametrize("k, n, z", [(-1, 5, 1.96), (6, 5, 1.96), (1, 5, 0.0), (1, 5, float("nan"))])
def test_the_wilson_interval_rejects_impossible_counts(k, n, z):
    with pytest.raises(ValueError, match="wilson_interval"):
        wilson_interval(k, n, z)


@given(st.integers(0, 60), st.integers(0, 60))
def test_mcnemar_is_a_symmetric_probability(b, c):
    p = mcnemar_exact(b, c)
    assert 0.0 < p <= 1.0
    assert p == mcnemar_exact(c, b)
    if b == c:
        assert p == 1.0


def test_mcnemar_matches_the_binomial_tail():
    # 1 against 3 discordant: 2 * P[Bin(4, 1/2) <= 1] = 2 * 5/16.
    assert mcnemar_exact(1, 3) == pytest.approx(0.625)
    # 0 against 6: 2 / 64.
    assert mcnemar_exact(0, 6) == pytest.approx(1 / 32)
    assert mcnemar_exact(0, 0) == 1.0
    with pytest.raises(ValueError, match=">= 0"):
        mcnemar_exact(-1, 2)


def test_paired_counts_split_the_episodes_and_need_equal_runs():
    pc = paired_count([True, True, False, False, True], [True, False, True, False, False])
    assert (pc.both, pc.a_only, pc.b_only, pc.neither, pc.n) == (1, 2, 1, 1, 5)
    assert pc.p_value == mcnemar_exact(2, 1)
    with pytest.raises(ValueError, match="same episodes"):
        paired_count([True], [True, False])


def _rec(family, index, success, collision, compliant):
    return {
        "suite": "s", "offset": 0, "family": family, "index": index, "success": success,
        "collision": collision, "compliant": compliant, "instruction": None if compliant is None else "yield",
        "NE": 1.0, "SPL": float(success), "clean_success": success and not collision,
        "path_length": 1.0, "time": 1.0, "min_person_dist": 1.0, "env_steps_per_s": 100.0,
    }  # fmt: skip


def test_the_summary_carries_wilson_intervals_and_prints_them():
    recs = [_rec("office", i, i < 3, i == 0, True if i < 2 else None) for i in range(4)]
    s = summarize("m", "s", 0, recs, "h")
    lo, hi = wilson_interval(3, 4)
    assert s["overall"]["SR_ci95"] == pytest.approx([100 * lo, 100 * hi])
    assert s["overall"]["compliance_ci95"] == pytest.approx([100 * x for x in wilson_interval(2, 2)])
    assert "95 % Wilson intervals, overall: SR [" in summary_markdown(s)
    # No instructed episode: no compliance interval.
    s = summarize("m", "s", 0, [_rec("office", 0, True, False, None)], "h")
    assert s["overall"]["compliance_ci95"] is None
    assert "compliance [" not in summary_markdown(s)


def test_the_summary_aggregates_compliance_over_instructed_and_successful_episodes_and_clean_sr():
    recs = [
        _rec("office", 0, True, False, True),  # instructed, successful, compliant, clean
        _rec("office", 1, True, False, False),  # instructed, successful, broke it
        _rec("office", 2, False, False, True),  # instructed, failed, compliant
        _rec("office", 3, True, True, None),  # uninstructed, successful, collided
        _rec("hospital", 0, True, False, None),  # uninstructed, clean
    ]
    recs[1]["clean_success"] = False  # a broken instruction is not a clean success
    s = summarize("m", "s", 0, recs, "h")
    o, office = s["overall"], s["per_scene"]["office"]
    assert o["SR"] == pytest.approx(80.0) and o["CR"] == pytest.approx(20.0)
    assert o["compliance"] == pytest.approx(100 * 2 / 3)  # over the 3 instructed episodes
    assert o["compliance_success"] == pytest.approx(50.0)  # over the 2 instructed successes
    assert o["clean_SR"] == pytest.approx(40.0)  # office 0 and hospital 0
    assert office["episodes"] == 4 and office["clean_SR"] == pytest.approx(25.0)
    assert s["per_scene"]["hospital"]["compliance"] is None  # nothing instructed there
    assert list(s["per_scene"]) == ["hospital", "office"]  # the suite's family order
