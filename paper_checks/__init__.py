"""Reproduction of the paper's Tables 2–9 and Figs. 5–11 (``python -m paper_checks``)."""
