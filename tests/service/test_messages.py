"""The message contract (service/messages.py): the committed AsyncAPI document is current and
whole, and what a real server sends over its WebSocket is what the document says."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from service.__main__ import asyncapi_json

from .conftest import Server, conforms

REPO = Path(__file__).resolve().parents[2]
GATE = {"name": "gate", "a": [0.6, 0.6], "b": [0.6, 1.0]}
STOP = {"name": "stop", "points": [[0.40, 0.70], [0.55, 0.70], [0.55, 0.95], [0.40, 0.95]]}


def test_asyncapi_is_current() -> None:
    committed = REPO / "asyncapi" / "asyncapi.json"
    fix = "run: python -m service --asyncapi asyncapi/asyncapi.json"
    assert committed.exists(), fix
    assert json.loads(committed.read_text()) == json.loads(asyncapi_json()), f"stale: {fix}"


def _refs(node: Any) -> list[str]:
    if isinstance(node, dict):
        here = [node["$ref"]] if isinstance(node.get("$ref"), str) else []
        return here + [r for v in node.values() for r in _refs(v)]
    if isinstance(node, list):
        return [r for v in node for r in _refs(v)]
    return []


def _resolve(doc: dict[str, Any], ref: str) -> Any:
    assert ref.startswith("#/"), ref
    node: Any = doc
    for part in ref[2:].split("/"):
        assert isinstance(node, dict) and part in node, f"{ref} does not resolve"
        node = node[part]
    return node


def test_asyncapi_is_whole() -> None:
    doc = json.loads(asyncapi_json())
    assert doc["asyncapi"] == "3.0.0"
    for ref in _refs(doc):
        _resolve(doc, ref)
    # Every channel is sent on, every message is in a channel, every address parameter named.
    sent = {op["channel"]["$ref"].split("/")[-1] for op in doc["operations"].values()}
    assert sent == set(doc["channels"])
    used = {r.split("/")[-1] for ch in doc["channels"].values() for r in _refs(ch["messages"])}
    assert used == set(doc["components"]["messages"])
    for cid, ch in doc["channels"].items():
        names = {p.strip("{}") for p in ch["address"].split("/") if p.startswith("{")}
        assert names == set(ch.get("parameters", {})), cid
    # The WebSocket carries one message per "type" the client can see.
    ws = doc["channels"]["stream"]["messages"]
    schemas = doc["components"]["schemas"]
    types = {
        schemas[_resolve(doc, m["$ref"])["payload"]["$ref"].split("/")[-1]]["properties"]["type"][
            "const"
        ]
        for m in ws.values()
    }
    assert types == {"status", "frame", "event", "lag"}


def test_the_websocket_sends_what_the_contract_says(server: Server) -> None:
    body = {"url": "synthetic://demo?fps=100", "loop": True, "zones": [STOP], "lines": [GATE]}
    sid = server.http.post("/v1/streams", json=body).json()["id"]
    seen: dict[str, int] = {}
    changes: set[str] = set()
    with server.ws(f"/v1/streams/{sid}/ws?points=true") as ws:
        for _ in range(5000):
            text = ws.recv(timeout=30)
            assert isinstance(text, str)
            kind = json.loads(text)["type"]
            m = conforms(kind, text)
            seen[kind] = seen.get(kind, 0) + 1
            if kind == "event":
                changes.update(c["what"] for c in m["changes"])
            if kind == "frame" and m["tracks"]:
                assert {"zones", "crossed", "direction"} <= set(m["tracks"][0])
            if {"entered", "crossed"} <= changes and seen.get("frame", 0) > 50:
                break
    assert seen["status"] >= 1 and seen["frame"] > 50 and seen["event"] >= 2, seen
    assert {"entered", "crossed"} <= changes, changes
