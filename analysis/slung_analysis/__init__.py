"""Reading and summarising slung results files (docs/FILE_FORMAT.md).

Importing this package needs nothing beyond the standard library; the
modules that do numerics (results, columns, geometry, stats, text) import
numpy/h5py, figures imports matplotlib too. Scripts call
interp.ensure_scientific_python() before importing them.

The report is three layers: stats computes each section's numbers,
figures draws them and text writes them up; analysis/report.py runs them.
"""
