"""What the studies print and draw: Tables I-III beside the paper's numbers (tables.py, paper_tables.json), markdown
tables (markdown.py), failure heatmaps (heatmap.py)."""
