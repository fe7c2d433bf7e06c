"""Paired statistics over results files: McNemar's exact test and Newcombe's interval for two models on the same
demos (compare.py), and differences over training seeds (seeds.py). The Wilson interval of one rate is the core's
(workbench/rates.py), since rollout reports it too."""
