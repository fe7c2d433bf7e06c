"""Training MSRnet and the paper's baselines from a workbench HDF5 dataset."""
