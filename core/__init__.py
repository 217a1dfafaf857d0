"""The shared base every layer uses: nothing here imports geometry, fem, analysis, lab or the pipeline.

- :mod:`~handarm.core.errors`: the error types (``ParameterError``, ``DataFileError``) and the checks that raise them;
- :mod:`~handarm.core.io`: atomic writes (CSV, JSON, TOML, text, figures), the one matplotlib backend, readers;
- :mod:`~handarm.core.reference`: the papers' and standards' tables in ``core/data`` (sources in
  ``core/data/SOURCES.md``), parsed once into typed rows;
- :mod:`~handarm.core.settings`: typed run parameters with ``extra="forbid"``-style validation;
- :mod:`~handarm.core.deps`: the source files a module depends on, from its imports (the make prerequisites).
"""
