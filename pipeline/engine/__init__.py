"""The stage machinery, derived from the table in ``pipeline.stages.graph``.

``code`` (what code a stage runs, hashed), ``keys`` (each stage's inputs, digests, stamps and
locks), ``runner`` (brings stages up to date in this process), ``frames`` (renders frames here,
on Dask, or for Make's per-frame rules) and ``makefile`` (the per-config Make include).
"""
