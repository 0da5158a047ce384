"""Benchmarks of vrteach: one ``bench_<area>.py`` module per area, collected by ``run``."""
