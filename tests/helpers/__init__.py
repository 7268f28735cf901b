"""Helpers shared by several test modules; no tests here (pytest collects only tests/test_*.py).

``from helpers.models import ...`` works because pytest puts tests/ on sys.path (rootdir-relative
"prepend" imports, no tests/__init__.py). Fixtures live in tests/conftest.py.

* ``helpers.models``: the offline encoder loaded once per session, ``one_thread``, synthetic block scenes.
* ``helpers.serve``: one small seeded model per run, a server on a free loopback port, request builders.
* ``helpers.train``: a tiny encoder and fake dataset for the training and evaluation tests.
* ``helpers.scripts``: a repository script (benchmarks/, examples/) loaded as a module.
"""
