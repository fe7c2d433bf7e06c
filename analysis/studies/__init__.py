"""The studies `workbench reproduce --study NAME` runs, one module a study (grid: Tables I-III with data scaling;
views, robustness, bc, tasks), each registered with its options (registry.py) and run by the one pipeline
(study.py: plan, schedule, train, evaluate, report; scheduler.py: local or Ray)."""
