"""Evaluation harness: ground-truth readers, matching and metrics, variants, the paper's tables.

Its own distribution (``evaluation/pyproject.toml``: ``flowsentry-eval``, with scipy and
matplotlib), beside the library's: nothing of it is in the ``flowsentry`` wheel, and
``import tracker`` never imports it. ``scripts/test`` installs both, editable.
"""
