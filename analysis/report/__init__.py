"""What the studies print and draw: Tables I-III beside the paper's numbers (tables.py, paper_tables.json), markdown
tables (markdown.py), failure heatmaps (heatmap.py), the fp32/bf16 seed spread (precision.py), and the docs figures
redrawn from their numbers (docs_figures.py, docs/figures.json)."""
