"""flowsentry's streaming service (FastAPI). Not written yet: see the service issue.

It will use the tracker only through its public API (``tracker.Tracker``,
``tracker.TrackerConfig``).
"""
