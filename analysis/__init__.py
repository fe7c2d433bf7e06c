"""Analysis, by concern: eval/ (scoring a checkpoint, closed loop, the floor, results files), studies/ (reproduce's
studies and their pipeline), stats/ (paired comparisons, seeds), report/ (tables, heatmaps); commands.py registers
their subcommands in the CLI."""
if __name__ != "workbench.analysis":     # reachable as a top-level `analysis` from the repository root too: one name only
    raise ImportError("this folder is the subpackage workbench.analysis: import it by that name")
