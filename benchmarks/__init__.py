"""The benchmarks of dcji-pin: one module per study, a shared runner (:mod:`benchmarks._runner`).

``python -m benchmarks --markdown docs/performance.md`` runs every study and writes the
performance page; ``--quick`` runs them on tiny sizes (the smoke test of ``tests/test_bench.py``).
"""
