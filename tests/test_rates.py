"""Wilson intervals against known values."""
from __future__ import annotations

import pytest

from analysis.rates import rate, wilson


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
