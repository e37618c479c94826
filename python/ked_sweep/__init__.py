"""Design studies of a KED FMU: parameter grids and Monte Carlo samples run on Dask.

``study``: the study description (TOML), its cases, their execution on Dask distributed and
the result tables; ``worker``: one case on a worker (the code Dask workers import);
``plots``: the figures of a result table.
"""
