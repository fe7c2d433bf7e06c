"""Paired comparisons: exact McNemar, Newcombe's paired interval, pairing and refusals, combining results."""
from __future__ import annotations

import copy
import math

import pytest

from workbench.analysis.stats.compare import (
    combine,
    compare,
    format_comparisons,
    format_p,
    mcnemar_exact,
    newcombe_paired,
    paired_counts,
    paired_difference_ci,
)
from workbench.errors import WorkbenchError
from workbench.rates import wilson

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out

# --- McNemar ---------------------------------------------------------------------------------------------

def test_mcnemar_by_hand():
    assert mcnemar_exact(1, 9) == 2 * (math.comb(10, 0) + math.comb(10, 1)) / 2 ** 10 == 0.021484375
    assert mcnemar_exact(9, 1) == 0.021484375
    assert mcnemar_exact(0, 5) == 2 / 32
    assert mcnemar_exact(0, 1) == 1.0          # 2 * 0.5, capped


@pytest.mark.parametrize("b", [0, 1, 4, 30])
def test_mcnemar_no_evidence_is_one(b):
    assert mcnemar_exact(b, b) == 1.0


def test_mcnemar_large_counts_stay_exact_and_small():
    assert mcnemar_exact(0, 200) == 2 / 2 ** 200
    assert mcnemar_exact(0, 2000) == 0.0           # 2**-1999 is below float range: no OverflowError
    with pytest.raises(ValueError):
        mcnemar_exact(-1, 3)


# --- Newcombe's paired interval (method 10) ---------------------------------------------------------------

# Newcombe (1998) Table II, method 10, as the worked examples are quoted (cells: both, only A, only B, neither).
NEWCOMBE_1998 = [
    ((36, 12, 2, 0), 0.0569, 0.3404),
    ((18, 12, 2, 18), 0.0562, 0.3290),
    ((53, 0, 0, 1), -0.0729, 0.0729),
    ((0, 30, 0, 0), 0.8395, 1.0),
]


@pytest.mark.parametrize("cells, lo, hi", NEWCOMBE_1998)
def test_newcombe_published_examples(cells, lo, hi):
    a, b = newcombe_paired(*cells)
    assert a == pytest.approx(lo, abs=5e-5) and b == pytest.approx(hi, abs=5e-5)


def test_newcombe_by_hand_small_case():
    """3 both, 2 only A, 0 only B, 1 neither (n = 6), step by step."""
    n, p1, p2 = 6, 5 / 6, 3 / 6
    l1, u1 = wilson(5, 6)
    l2, u2 = wilson(3, 6)
    # phi: ad - bc = 3*1 - 2*0 = 3 > 0, corrected to max(3 - n/2, 0) = 0, so phi = 0 here
    phi = max(3 - n / 2, 0) / math.sqrt(5 * 1 * 3 * 3)
    assert phi == 0
    lo = (p1 - p2) - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2)
    hi = (p1 - p2) + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2)
    assert newcombe_paired(3, 2, 0, 1) == pytest.approx((lo, hi), abs=1e-12)
    # and a case where the corrected phi is not 0: 10 both, 1 only A, 0 only B, 9 neither (ad - bc = 90 > n/2 = 10)
    p1, p2 = 11 / 20, 10 / 20
    (l1, u1), (l2, u2) = wilson(11, 20), wilson(10, 20)
    phi = (90 - 10) / math.sqrt(11 * 9 * 10 * 10)
    lo = (p1 - p2) - math.sqrt((p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2)
    hi = (p1 - p2) + math.sqrt((u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2)
    assert newcombe_paired(10, 1, 0, 9) == pytest.approx((lo, hi), abs=1e-12)


def test_newcombe_contains_estimate_and_stays_in_range():
    for n in range(1, 13):
        for both in range(n + 1):
            for a_only in range(n - both + 1):
                for b_only in range(n - both - a_only + 1):
                    neither = n - both - a_only - b_only
                    lo, hi = newcombe_paired(both, a_only, b_only, neither)
                    d = (a_only - b_only) / n
                    assert -1.0 <= lo <= d <= hi <= 1.0, (both, a_only, b_only, neither)


def test_newcombe_shrinks_with_n():
    widths = [(lambda lo, hi: hi - lo)(*newcombe_paired(8 * k, 12 * k, 2 * k, 12 * k)) for k in (1, 2, 4, 8)]
    assert all(w1 > w2 for w1, w2 in zip(widths, widths[1:]))


def test_newcombe_antisymmetric_in_swapping_models():
    lo, hi = newcombe_paired(8, 12, 2, 12)
    lo2, hi2 = newcombe_paired(8, 2, 12, 12)
    assert (lo2, hi2) == pytest.approx((-hi, -lo), abs=1e-12)


def test_newcombe_edge_cases():
    assert newcombe_paired(0, 0, 0, 0) == (-1.0, 1.0)
    u = wilson(0, 10)[1]
    assert newcombe_paired(0, 0, 0, 10) == pytest.approx((-u, u))       # all wrong on both: an empty margin
    assert newcombe_paired(10, 0, 0, 0) == pytest.approx((-u, u))
    assert newcombe_paired(0, 10, 0, 0)[1] == 1.0


def test_paired_difference_ci_counts_positions():
    a = [True, True, False, False, True]
    b = [True, False, True, False, False]
    assert paired_counts(a, b) == (1, 2, 1, 1)
    assert paired_difference_ci(a, b) == newcombe_paired(1, 2, 1, 1)
    assert paired_difference_ci([], []) == (-1.0, 1.0)
    with pytest.raises(ValueError):
        paired_difference_ci([True], [True, False])


# --- compare() ----------------------------------------------------------------------------------------------

def results(outcomes: dict[str, tuple[bool, bool]], task: str | None = None, **over) -> dict:
    """A minimal workbench-results dict: demo -> (success at 4.5, success at 2.25)."""
    tasks = ["press", "pick", "place"]
    samples = [{"demo": d, "task": task or tasks[int(d.split("_")[1]) % 3], "scene": "simple", "pred_task": None,
                "success": {"4.5": s45, "2.25": s2}} for d, (s45, s2) in outcomes.items()]
    base = {"format": "workbench-results", "version": 1, "checkpoint": "runs/x/checkpoint.pt",
            "dataset": "data/cm.hdf5", "split": "test", "scenes": "all", "radii_cm": [4.5, 2.25],
            "samples": samples}
    return base | over


A = {"demo_0": (True, True), "demo_1": (True, False), "demo_2": (True, True), "demo_3": (False, False),
     "demo_4": (True, False), "demo_5": (True, True)}
B = {"demo_0": (True, False), "demo_1": (False, False), "demo_2": (True, True), "demo_3": (True, False),
     "demo_4": (False, False), "demo_5": (True, False)}


def test_compare_counts_and_rates():
    row = compare(results(A), results(B), "4.5", "MT", "TS")
    assert row["a"] == "MT" and row["b"] == "TS" and row["radius"] == "4.5" and row["n"] == 6
    assert row["rate_a"] == 5 / 6 and row["rate_b"] == 4 / 6 and row["diff"] == pytest.approx(1 / 6)
    assert row["b_only_a"] == 2 and row["c_only_b"] == 1
    assert row["p_mcnemar"] == mcnemar_exact(2, 1) == 1.0
    assert row["ci95"] == list(newcombe_paired(3, 2, 1, 0))
    assert row["test_set"]["split"] == "test" and row["test_set"]["dataset"] == "data/cm.hdf5"
    r2 = compare(results(A), results(B), 2.25, "MT", "TS")
    assert r2["radius"] == "2.25" and (r2["b_only_a"], r2["c_only_b"]) == (2, 0)


def test_compare_pairs_by_demo_not_position():
    ra, rb = results(A), results(B)
    shuffled = copy.deepcopy(rb)
    shuffled["samples"] = shuffled["samples"][::-1]
    assert compare(ra, shuffled, "4.5", "a", "b") == compare(ra, rb, "4.5", "a", "b")


@pytest.mark.parametrize("change, words", [
    ({"split": "valid"}, "split"),
    ({"scenes": "simple"}, "scenes"),
    ({"dataset": "data/other.hdf5"}, "different datasets"),
])
def test_compare_refuses_other_test_sets(change, words):
    with pytest.raises(WorkbenchError, match=words):
        compare(results(A), results(B, **change), "4.5", "a", "b")


def test_compare_uses_fingerprint_when_both_have_one():
    same = compare(results(A, dataset_fingerprint="abcd" * 4), results(B, dataset="/mnt/cm.hdf5",
                   dataset_fingerprint="abcd" * 4), "4.5", "a", "b")
    assert same["n"] == 6 and same["test_set"]["dataset_fingerprint"] == "abcd" * 4
    with pytest.raises(WorkbenchError, match="fingerprint"):
        compare(results(A, dataset_fingerprint="abcd" * 4), results(B, dataset_fingerprint="ef01" * 4), "4.5", "a", "b")
    # only one side has a fingerprint (an old file): paths decide
    with pytest.raises(WorkbenchError, match="different datasets"):
        compare(results(A, dataset_fingerprint="abcd" * 4), results(B, dataset="/mnt/cm.hdf5"), "4.5", "a", "b")


def test_compare_refuses_different_demo_lists():
    fewer = dict(list(B.items())[:-1])
    with pytest.raises(WorkbenchError, match="different demos: 1 only in a"):
        compare(results(A), results(fewer), "4.5", "a", "b")
    renamed = {("demo_9" if k == "demo_3" else k): v for k, v in B.items()}
    with pytest.raises(WorkbenchError, match="different demos"):
        compare(results(A), results(renamed), "4.5", "a", "b")


def test_compare_refuses_bad_radius_duplicates_and_task_mismatch():
    with pytest.raises(WorkbenchError, match="radius 3"):
        compare(results(A), results(B), "3", "a", "b")
    dup = results(B)
    dup["samples"].append(dict(dup["samples"][0]))
    with pytest.raises(WorkbenchError, match="twice"):
        compare(results(A), dup, "4.5", "a", "b")
    with pytest.raises(WorkbenchError, match="task"):
        compare(results(A), results(B, task="press"), "4.5", "a", "b")


def test_refusal_is_one_line():
    with pytest.raises(WorkbenchError) as e:
        compare(results(A), results(B, split="valid"), "4.5", "a", "b")
    assert "\n" not in str(e.value)


# --- combine() ----------------------------------------------------------------------------------------------

def _part(task: str, demos: list[str]) -> dict:
    return results({d: A[d] for d in demos}, checkpoint=f"runs/ts-{task}/checkpoint.pt")


def test_combine_pools_disjoint_parts_and_recomputes_overall():
    parts = [_part("press", ["demo_0", "demo_3"]), _part("pick", ["demo_1", "demo_4"]),
             _part("place", ["demo_2", "demo_5"])]
    c = combine(parts)
    assert sorted(s["demo"] for s in c["samples"]) == sorted(A)
    assert c["overall"]["n"] == 6 and c["overall"]["pre_rate"]["4.5"]["k"] == 5
    assert c["overall"]["pre_rate"]["2.25"]["rate"] == 3 / 6 and c["overall"]["rea_rate"] is None
    assert c["per_task"]["pick"]["n"] == 2 and c["per_task"]["pick"]["pre_rate"]["2.25"]["k"] == 0
    assert c["model"]["variant"] == "combined" and len(c["combined_from"]) == 3
    # and it compares, paired, with a model evaluated on all the demos
    row = compare(results(B), c, "4.5", "multi-task", "task-specific")
    assert row["n"] == 6 and row["diff"] == pytest.approx(-1 / 6)


def test_combine_refuses_overlap_and_other_test_sets():
    with pytest.raises(WorkbenchError, match="demo_1 is in both"):
        combine([_part("press", ["demo_0", "demo_1"]), _part("pick", ["demo_1", "demo_4"])])
    other = _part("pick", ["demo_1"]) | {"split": "valid"}
    with pytest.raises(WorkbenchError, match="split"):
        combine([_part("press", ["demo_0"]), other])
    with pytest.raises(WorkbenchError, match="radii"):
        combine([_part("press", ["demo_0"]), _part("pick", ["demo_1"]) | {"radii_cm": [4.5]}])
    with pytest.raises(WorkbenchError):
        combine([])


# --- table ---------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("p, text", [(1.0, "1.00"), (0.021484375, "0.0215"), (0.5, "0.500"), (0.00099, "<0.001"),
                                     (0.001, "0.00100"), (1e-12, "<0.001")])
def test_format_p(p, text):
    assert format_p(p) == text


def test_format_comparisons_markdown():
    row = compare(results(A, dataset_fingerprint="abcdef0123456789"),
                  results(B, dataset_fingerprint="abcdef0123456789"), "4.5", "MT", "TS")
    lines = format_comparisons([row]).splitlines()
    assert len(lines) == 3 and lines[0].startswith("| comparison | test set | n |")
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    lo, hi = row["ci95"]
    assert cells == ["MT vs TS (r = 4.5 cm)", "cm.hdf5 [abcdef01] test/all", "6", "83.3", "66.7",
                     f"+16.7 [{100 * lo:+.1f}, {100 * hi:+.1f}]", "2/1", "1.00"]


def test_compare_cli_pairs_and_refuses_other_test_sets_in_one_line(tmp_path, capsys):
    import json

    from tests.helpers import one_line_in_process, run_cli

    def full(r: dict) -> dict:          # what a results file on disk holds beyond the fields compare() reads
        for smp in r["samples"]:
            smp |= {"target_xyz": [0, 0, 0], "pred_tcp_xyz": [0, 0, 0], "distance_xy": 0.0}
        return r | {"model": {}, "overall": {"n": len(r["samples"]), "rea_rate": None,
                                             "pre_rate": {"4.5": {}, "2.25": {}}}}

    (tmp_path / "a.json").write_text(json.dumps(full(results(A))))
    (tmp_path / "b.json").write_text(json.dumps(full(results(B))))
    (tmp_path / "v.json").write_text(json.dumps(full(results(B, split="valid"))))
    gone = full(results(B))
    del gone["samples"][2]["success"]
    (tmp_path / "gone.json").write_text(json.dumps(gone))
    out = run_cli("compare", str(tmp_path / "a.json"), str(tmp_path / "b.json"), "--labels", "MT", "TS",
                  check=True).stdout
    assert "MT vs TS (r = 4.5 cm)" in out and "+16.7" in out
    assert "split" in one_line_in_process(capsys, "compare", str(tmp_path / "a.json"), str(tmp_path / "v.json"))
    assert "samples[2].success" in one_line_in_process(capsys, "compare", str(tmp_path / "a.json"), str(tmp_path / "gone.json"))
    # other training seeds of each: the means over seeds and each seed's difference; another test set refused
    a2 = dict(A, demo_3=(True, True))                      # A's second seed gets demo_3 right at both radii
    (tmp_path / "a2.json").write_text(json.dumps(full(results(a2))))
    out = run_cli("compare", str(tmp_path / "a.json"), str(tmp_path / "b.json"), "--a-seeds", str(tmp_path / "a2.json"),
                  "--b-seeds", str(tmp_path / "b.json"), "--labels", "MT", "TS", "--json", check=True).stdout
    over = json.loads(out)["over_seeds"][0]
    assert (over["seeds_a"], over["seeds_b"], over["radius"]) == (2, 2, "4.5")
    assert over["rate_a"] == pytest.approx((5 / 6 + 1) / 2) and over["diff"] == pytest.approx((5 / 6 + 1) / 2 - 4 / 6)
    assert over["per_seed_diff"] == pytest.approx([1 / 6, 2 / 6])
    assert "split" in one_line_in_process(capsys, "compare", str(tmp_path / "a.json"), str(tmp_path / "b.json"),
                                             "--b-seeds", str(tmp_path / "v.json"))
