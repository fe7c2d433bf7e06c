"""The HDF5 episode writer and reader (schema, atomic parts, masks, integrity), `info` and contact sheets."""
if __name__ != "workbench.recorders":     # reachable as a top-level `recorders` from the repository root too: one name only
    raise ImportError("this folder is the subpackage workbench.recorders: import it by that name")
