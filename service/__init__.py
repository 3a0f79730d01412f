"""flowsentry's streaming service (FastAPI): streams managed over REST, tracks streamed over
a WebSocket, each stream run by a worker process (see docs/service.md).

It uses the tracker only through its public API (``tracker.__all__``; checked by
tests/test_boundary.py); its shared types live in :mod:`service.model`.
"""
