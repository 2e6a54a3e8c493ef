"""Plots of datasets, embeddings and training runs (matplotlib, Agg backend: no display)."""
