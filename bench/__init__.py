"""The benchmarks and studies of sph_petsc, run from the repository root as

    .venv/bin/python -m bench NAME [options]      (python -m bench: the list)

Each NAME is a module here with a ``main()`` that prints its table and writes it to
``bench/results/``.  They start runs through :mod:`sph_petsc.run.runner` and measure them with
:mod:`sph_petsc.post.analysis`; :mod:`bench.study` declares studies (variants, ladders,
columns, cross-run metrics) and :mod:`bench.common` holds the table helpers.
"""
