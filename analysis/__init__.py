"""Success criteria, rates with intervals, evaluation, Tables I-III, heatmaps and the studies (grid, scaling, views)."""
if __name__ != "workbench.analysis":     # reachable as a top-level `analysis` from the repository root too: one name only
    raise ImportError("this folder is the subpackage workbench.analysis: import it by that name")
