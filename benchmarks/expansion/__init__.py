"""The expansion benchmark: one workload, three implementations, firings per second.

``workload`` generates the commands and the world, ``reference`` is the plain
Python loop, ``clips_expand`` the CLIPS rules (through clipspy),
``vrteach_expand`` the same workload as a vrteach ruleset run by
:class:`vrteach.rules.Engine`, and ``bench`` times them side by side.
"""
