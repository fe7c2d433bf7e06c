"""Scene catalogue (object variants, table regions, camera) and the seeded scene sampler."""
if __name__ != "workbench.scenes":     # reachable as a top-level `scenes` from the repository root too: one name only
    raise ImportError("this folder is the subpackage workbench.scenes: import it by that name")
