"""Batch runs and their sweeps on Dask."""
