"""Evaluation harness: ground-truth readers, matching and metrics, variants, the paper's tables.

Needs the ``eval`` extra (scipy, matplotlib). Not imported by ``import tracker``.
"""
