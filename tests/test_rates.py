"""Wilson intervals against known values."""
from __future__ import annotations

import pytest

from workbench.rates import rate, wilson


@pytest.mark.parametrize("k, n, lo, hi", [
    (8, 10, 0.4902, 0.9433),       # the textbook example
    (0, 10, 0.0, 0.2775),
    (10, 10, 0.7225, 1.0),
    (25, 30, 0.6644, 0.9266),      # the paper's 83.3% on 30 test demos
    (1, 2, 0.0945, 0.9055),
])
def test_wilson_known_values(k, n, lo, hi):
    a, b = wilson(k, n)
    assert a == pytest.approx(lo, abs=1e-4) and b == pytest.approx(hi, abs=1e-4)


def test_rate_and_empty():
    r = rate([True, False, True, True])
    assert r["rate"] == 0.75 and r["k"] == 3 and r["n"] == 4 and r["ci95"][0] < 0.75 < r["ci95"][1]
    assert rate([]) == {"rate": None, "ci95": [0.0, 1.0], "k": 0, "n": 0}


@pytest.mark.parametrize("n", range(1, 101))
def test_wilson_exact_ends(n):
    """0 and 1 exactly at k = 0 and k = n: the bare formula gives 5.6e-17 or 1 - eps at some n."""
    assert wilson(0, n)[0] == 0.0
    assert wilson(n, n)[1] == 1.0


def test_wilson_contains_rate_and_is_symmetric():
    for n in range(1, 61):
        for k in range(n + 1):
            lo, hi = wilson(k, n)
            assert 0.0 <= lo <= k / n <= hi <= 1.0, (k, n)
            lo2, hi2 = wilson(n - k, n)
            assert lo == pytest.approx(1 - hi2, abs=1e-12) and hi == pytest.approx(1 - lo2, abs=1e-12)


@pytest.mark.parametrize("k, n", [(-1, 5), (6, 5), (1, 0)])
def test_wilson_refuses_impossible_counts(k, n):
    with pytest.raises(ValueError):
        wilson(k, n)
