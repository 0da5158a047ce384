"""The language core: forms, reader, printer, errors and the expression evaluator.

This package imports nothing else of vrteach; everything else builds on it.
"""
