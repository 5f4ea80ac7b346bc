import pytest

from recast_policy.utils import median_ms, time_ms


def test_time_ms_counts_calls_and_warmup():
    calls = []
    out = time_ms(lambda: calls.append(1), repeats=5, warmup=2)
    assert len(out) == 5 and len(calls) == 7 and all(t >= 0 for t in out)
    assert median_ms(lambda: None, repeats=3, warmup=0) >= 0
    with pytest.raises(ValueError, match="repeats"):
        time_ms(lambda: None, repeats=0)
