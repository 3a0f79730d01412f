"""MQTT (service/mqtt.py) against a real Mosquitto broker and a real subscriber: what a node
publishes, a broker that goes away and comes back, two nodes on one broker, passwords."""

from __future__ import annotations

import json
import re
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from .conftest import Broker, Forwarder, Server, Subscriber, collect, conforms, wait_until

GATE = {"name": "gate", "a": [0.6, 0.6], "b": [0.6, 1.0]}
STOP = {"name": "stop", "points": [[0.40, 0.70], [0.55, 0.70], [0.55, 0.95], [0.40, 0.95]]}
DEMO = {"url": "synthetic://demo?fps=100", "loop": True, "zones": [STOP], "lines": [GATE]}


def _node(make_server: Callable[..., Server], broker: Broker, node: str, **kw: Any) -> Server:
    return make_server(mqtt_url=broker.url, node_id=node, **kw)


def test_a_node_publishes_states_zones_lines_and_events(
    make_server: Callable[..., Server], mosquitto: Callable[..., Broker]
) -> None:
    broker = mosquitto()
    sub = Subscriber(broker)
    server = _node(make_server, broker, "node-a")
    sid = server.http.post("/v1/streams", json=DEMO).json()["id"]
    base = f"flowsentry/node-a/{sid}"
    assert conforms("available", sub.wait("flowsentry/node-a/available")) == "online"
    assert conforms("state", sub.wait(f"{base}/state", lambda v: v == "running")) == "running"
    gate = conforms(
        "lineCounts", sub.wait(f"{base}/lines/gate", lambda v: json.loads(v)["in"] >= 1)
    )
    assert set(gate) == {"in", "out"}
    conforms("occupancy", sub.wait(f"{base}/stop/occupancy", lambda v: v == "1"))  # walker 1 in it
    # Events: the lifecycle messages with the event's fields (docs/service.md).
    entered = conforms(
        "mqttEvent",
        sub.wait(
            "flowsentry/node-a/events",
            lambda v: {"what": "entered", "zone": "stop"} in json.loads(v)["changes"],
        ),
    )
    ev = entered["event"]
    assert entered["stream_id"] == sid and entered["kind"] == "update"
    assert ev["stream_id"] == sid and ev["id"].startswith(sid) and ev["end_time"] is None
    assert ev["current_zones"] == ["stop"] and "stop" in ev["entered_zones"]
    assert ev["area"] > 0 and len(ev["box"]) == 4 and ev["positions"]
    sub.wait(
        "flowsentry/node-a/events",
        lambda v: any(c["what"] == "crossed" for c in json.loads(v)["changes"]),
    )
    stats = conforms("stats", sub.wait("flowsentry/node-a/stats", timeout_s=20))
    assert stats[sid]["state"] == "running" and stats[sid]["fps_out"] > 0
    assert server.http.get("/readyz").json()["mqtt"] == {"connected": True, "dropped": 0}
    metrics = server.http.get("/metrics").text
    assert "flowsentry_mqtt_connected 1.0" in metrics
    assert "flowsentry_mqtt_dropped_total 0.0" in metrics
    # Home Assistant: one device config with the stream's entities (service/homeassistant.py).
    ha = Subscriber(broker, topic="homeassistant/#")
    device = "homeassistant/device/flowsentry_node-a/config"
    config = json.loads(ha.wait(device))
    assert config["dev"]["ids"] == ["flowsentry_node-a"] and config["dev"]["sw"]
    assert config["o"]["name"] == "flowsentry" and config["o"]["sw"]
    assert config["availability_topic"] == "flowsentry/node-a/available"
    cmps = config["cmps"]
    state = cmps[f"{sid}_state"]
    assert state["p"] == "sensor" and state["device_class"] == "enum"
    assert "running" in state["options"] and state["state_topic"] == f"{base}/state"
    occupied = cmps[f"{sid}_stop_occupied"]
    assert occupied["p"] == "binary_sensor" and occupied["device_class"] == "occupancy"
    assert occupied["state_topic"] == f"{base}/stop/occupancy"
    assert cmps[f"{sid}_stop_occupancy"]["state_class"] == "measurement"
    gate_in = cmps[f"{sid}_gate_in"]
    assert gate_in["state_topic"] == f"{base}/lines/gate" and "in" in gate_in["value_template"]
    assert gate_in["state_class"] == "total_increasing"
    assert cmps[f"{sid}_activity"]["p"] == "event"
    assert all(c["unique_id"].startswith("flowsentry_node-a_") for c in cmps.values())
    # The event entity's messages: one per crossing, an event type it declares.
    crossed = conforms("activity", sub.wait(f"{base}/activity", lambda v: "crossed" in v))
    assert crossed["event_type"] in cmps[f"{sid}_activity"]["event_types"]
    assert crossed["line"] == "gate" and crossed["direction"] in ("in", "out")
    # Home Assistant's birth message (it restarted): the node sends its discovery again.
    seen = sum(t == device for t, _ in list(ha.all))
    sub.client.publish("homeassistant/status", "online", qos=1)
    wait_until(
        lambda: sum(t == device for t, _ in list(ha.all)) > seen, 20, "the discovery sent again"
    )
    # A zone removed: its entities removed (their platform alone), the rest kept.
    r = server.http.patch(f"/v1/streams/{sid}", json={"zones": []})
    assert r.status_code == 200, r.text
    cmps = json.loads(ha.wait(device, lambda v: 'stop_occupied": {"p"' in v))["cmps"]
    assert cmps[f"{sid}_stop_occupied"] == {"p": "binary_sensor"}
    assert cmps[f"{sid}_stop_occupancy"] == {"p": "sensor"}
    assert cmps[f"{sid}_gate_in"]["state_class"] == "total_increasing"
    # The stream deleted: every entity of it removed, its retained values cleared.
    assert server.http.delete(f"/v1/streams/{sid}").status_code == 204
    gone = f'{sid}_gate_in": {{"p": "sensor"}}'
    cmps = json.loads(ha.wait(device, lambda v: gone in v))["cmps"]
    assert all(set(c) == {"p"} for c in cmps.values())
    late = Subscriber(broker, topic=f"{base}/#")  # retained values come to a new client
    time.sleep(1.0)
    assert not [t for t, v in late.all if v], late.all
    late.close()
    ha.close()
    server.stop()  # a clean stop says offline (the broker's last will says it otherwise)
    sub.wait("flowsentry/node-a/available", lambda v: v == "offline")
    sub.close()


def test_home_assistant_per_component_discovery_and_removal(
    make_server: Callable[..., Server], mosquitto: Callable[..., Broker]
) -> None:
    """The form every Home Assistant release reads (FLOWSENTRY_HA_DISCOVERY=component)."""
    broker = mosquitto()
    ha = Subscriber(broker, topic="homeassistant/#")
    server = _node(make_server, broker, "node-c", ha_discovery="component")
    sid = server.http.post("/v1/streams", json=DEMO).json()["id"]
    topic = f"homeassistant/%s/flowsentry_node-c_{sid}_%s/config"
    occupied = json.loads(ha.wait(topic % ("binary_sensor", "stop_occupied")))
    assert occupied["device_class"] == "occupancy" and "p" not in occupied
    assert occupied["device"]["ids"] == ["flowsentry_node-c"] and occupied["origin"]["sw"]
    gate_out = json.loads(ha.wait(topic % ("sensor", "gate_out")))
    assert gate_out["state_class"] == "total_increasing"
    assert gate_out["availability_topic"] == "flowsentry/node-c/available"
    assert json.loads(ha.wait(topic % ("event", "activity")))["event_types"]
    assert server.http.delete(f"/v1/streams/{sid}").status_code == 204
    for platform, key in (("binary_sensor", "stop_occupied"), ("sensor", "gate_out")):
        t = topic % (platform, key)
        wait_until(lambda: ha.get(t) == "", 20, f"an empty retained {t}")  # noqa: B023
    assert not any(t.startswith("homeassistant/device/") for t, _ in ha.all)
    server.stop()
    ha.close()


def test_home_assistant_discovery_off(
    make_server: Callable[..., Server], mosquitto: Callable[..., Broker]
) -> None:
    broker = mosquitto()
    ha = Subscriber(broker, topic="homeassistant/#")
    sub = Subscriber(broker)
    server = _node(make_server, broker, "node-d", ha_discovery="off")
    sid = server.http.post("/v1/streams", json=DEMO).json()["id"]
    sub.wait(f"flowsentry/node-d/{sid}/lines/gate")
    time.sleep(1.0)
    assert ha.all == []
    server.stop()
    ha.close()
    sub.close()


def test_the_broker_going_away_stalls_nothing_and_the_state_comes_back(
    make_server: Callable[..., Server], mosquitto: Callable[..., Broker]
) -> None:
    broker = mosquitto()
    server = _node(make_server, broker, "node-a")
    sid = server.http.post("/v1/streams", json=DEMO).json()["id"]
    wait_until(lambda: server.http.get("/readyz").json()["mqtt"]["connected"], 30, "connected")
    broker.kill()
    wait_until(lambda: not server.http.get("/readyz").json()["mqtt"]["connected"], 30, "lost")
    before = server.stream(sid)["counters"]["frames_processed"]
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        frames = collect(ws, lambda m: m["type"] == "frame" and m["lines"]["gate"]["in"] >= 1, 60)
    assert server.stream(sid)["counters"]["frames_processed"] > before + 50  # tracking went on
    assert frames[-1]["lines"]["gate"]["in"] >= 1
    down_until = time.time()
    again = mosquitto()  # a restarted broker that remembers nothing
    events = Subscriber(again, topic="flowsentry/node-a/events")  # before the node is back
    forward = Forwarder(broker.port, again.port)  # now the node can reach it
    wait_until(lambda: server.http.get("/readyz").json()["mqtt"]["connected"], 60, "reconnected")
    sub = Subscriber(again)  # subscribes after the fact: the retained state is there
    base = f"flowsentry/node-a/{sid}"
    assert sub.wait("flowsentry/node-a/available") == "online"
    assert sub.wait(f"{base}/state") == "running"
    assert json.loads(sub.wait(f"{base}/lines/gate"))["in"] >= 1
    sub.close()
    # The events of the outage were queued (QoS 1, within the limit) and arrive now.
    queued = wait_until(
        lambda: [
            (e["event"]["id"], e["kind"])
            for _, v in list(events.all)
            if (e := json.loads(v))["event"]["last_seen"] < down_until
        ],
        30,
        "the events queued during the outage",
    )
    assert "end" in {kind for _, kind in queued}
    # QoS 1 may deliver a message twice across one reconnection, never more.
    copies = Counter(v for _, v in list(events.all))
    assert max(copies.values()) <= 2, copies.most_common(1)
    assert server.http.get("/readyz").json()["mqtt"]["dropped"] == 0
    events.close()
    forward.close()


def test_a_full_queue_drops_events_beyond_its_limit_and_counts_them(
    make_server: Callable[..., Server], mosquitto: Callable[..., Broker]
) -> None:
    broker = mosquitto()
    server = _node(make_server, broker, "node-a", mqtt_queue=3)
    server.http.post("/v1/streams", json=DEMO)
    wait_until(lambda: server.http.get("/readyz").json()["mqtt"]["connected"], 30, "connected")
    broker.kill()
    dropped = wait_until(
        lambda: server.http.get("/readyz").json()["mqtt"]["dropped"], 60, "events dropped"
    )
    counted = re.search(
        r"^flowsentry_mqtt_dropped_total (\S+)$", server.http.get("/metrics").text, re.M
    )
    assert counted and float(counted.group(1)) >= dropped  # more may drop meanwhile
    down_until = time.time()
    # The broker back on a port of its own, both clients subscribed there, and only then
    # reachable on the node's port: the node cannot deliver before they listen (it came
    # back within a second of the restart, before a client subscribed, CI 2026-12-21).
    again = mosquitto()
    events = Subscriber(again, topic="flowsentry/node-a/events")
    state = Subscriber(again)
    with Forwarder(broker.port, again.port):
        # The states came back (kept as values, not queued), then the queued events only.
        state.wait("flowsentry/node-a/available", lambda v: v == "online", timeout_s=60)
        time.sleep(1.0)
        queued = [
            v for _, v in list(events.all) if json.loads(v)["event"]["last_seen"] < down_until
        ]
        assert 1 <= len(queued) <= 3, len(queued)
    events.close()
    state.close()


def test_two_nodes_one_broker_one_consumer(
    make_server: Callable[..., Server], mosquitto: Callable[..., Broker], tmp_path: Any
) -> None:
    broker = mosquitto()
    sub = Subscriber(broker)
    a = _node(make_server, broker, "node-a")
    b = _node(make_server, broker, "node-b", db=tmp_path / "b.db")
    ids = {
        n: s.http.post("/v1/streams", json=DEMO).json()["id"]
        for n, s in (("node-a", a), ("node-b", b))
    }
    for node, sid in ids.items():
        assert sub.wait(f"flowsentry/{node}/available") == "online"
        assert sub.wait(f"flowsentry/{node}/{sid}/state", lambda v: v == "running") == "running"
    sub.close()


def test_a_broker_with_a_password(
    make_server: Callable[..., Server], mosquitto: Callable[..., Broker]
) -> None:
    broker = mosquitto(user="fleet")
    sub = Subscriber(broker, user="fleet")
    good = _node(make_server, broker, "node-a")
    assert sub.wait("flowsentry/node-a/available") == "online"
    wrong = broker.url.replace(":secret@", ":wrong@")
    bad = make_server(mqtt_url=wrong, node_id="node-b", db=good.settings.db.with_name("b.db"))
    assert bad.http.get("/readyz").json()["mqtt"]["connected"] is False
    sid = bad.http.post("/v1/streams", json=DEMO).json()["id"]  # tracking works regardless
    bad.wait_state(sid, "running")
    assert sub.get("flowsentry/node-b/available") is None
    sub.close()


def test_a_broker_over_tls_with_the_sites_ca(
    make_server: Callable[..., Server], mosquitto: Callable[..., Broker]
) -> None:
    broker = mosquitto(tls=True)
    assert broker.url.startswith("mqtts://") and broker.ca is not None
    sub = Subscriber(broker)
    server = _node(make_server, broker, "node-a", mqtt_ca_file=broker.ca)
    sid = server.http.post("/v1/streams", json=DEMO).json()["id"]
    assert sub.wait(f"flowsentry/node-a/{sid}/state", lambda v: v == "running") == "running"
    sub.close()
    server.stop()
    # Without the CA the broker's certificate is not trusted: no connection, tracking goes on.
    untrusting = _node(make_server, broker, "node-b")
    sid = untrusting.http.post("/v1/streams", json=DEMO).json()["id"]
    untrusting.wait_state(sid, "running")
    wait_until(lambda: untrusting.stream(sid)["counters"]["frames_processed"] > 50, 20, "frames")
    assert untrusting.http.get("/readyz").json()["mqtt"]["connected"] is False
