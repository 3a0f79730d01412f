"""Settings from the environment (the names are a public contract) and their docs."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from service.settings import Settings, default_data_dir

REPO = Path(__file__).resolve().parents[2]


def test_environment_names(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("FLOWSENTRY_HOST", "0.0.0.0")
    monkeypatch.setenv("FLOWSENTRY_PORT", "9001")
    monkeypatch.setenv("FLOWSENTRY_DB", str(tmp_path / "s.db"))
    monkeypatch.setenv("FLOWSENTRY_MEDIA_DIR", str(tmp_path / "media"))
    monkeypatch.setenv("FLOWSENTRY_API_KEY", "s3cr3t-key")
    monkeypatch.setenv("FLOWSENTRY_DEMO", "false")
    monkeypatch.setenv("FLOWSENTRY_ALLOWED_HOSTS", '["cam.local", "*.site"]')
    monkeypatch.setenv("FLOWSENTRY_TRACKER", '{"window_frames": 8}')
    s = Settings()
    assert (s.host, s.port, s.db, s.media_dir) == (
        "0.0.0.0",
        9001,
        tmp_path / "s.db",
        tmp_path / "media",
    )
    assert s.api_key is not None and s.api_key.get_secret_value() == "s3cr3t-key"
    assert s.demo is False and s.allowed_hosts == ["cam.local", "*.site"]
    assert s.tracker_config().window_frames == 8
    assert s.tracker_config({"window_frames": 5}).window_frames == 5  # a stream's own wins
    assert "s3cr3t-key" not in repr(s)  # the key is a secret


def test_defaults(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    s = Settings()
    assert (s.host, s.port, s.demo, s.api_key) == ("127.0.0.1", 8000, True, None)
    assert s.db == tmp_path / "flowsentry" / "streams.db" == default_data_dir() / "streams.db"
    assert s.snapshot_dir == tmp_path / "flowsentry" / "snapshots"  # beside the store
    assert (s.events_max, s.events_max_age_days) == (10_000, 10.0)
    monkeypatch.setenv("FLOWSENTRY_API_KEY", "")
    assert Settings().api_key is None  # blank means no key, not an empty key


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("port", 70000),
        ("tracker", {"alpha": 1}),
        ("tracker", {"window_frames": 0}),
        ("max_streams", 0),
        ("streams", [{"name": "no url"}]),
        ("read_timeout_s", 0),
        ("mqtt_ca_file", "/no/such/ca.pem"),
        ("events_max", 0),
        ("events_max_age_days", 0),
    ],
)
def test_invalid_values(field: str, value: object) -> None:
    with pytest.raises(ValidationError) as e:
        Settings(**{field: value})
    assert field in str(e.value)


def test_every_setting_is_documented() -> None:
    doc = (REPO / "docs" / "service.md").read_text()
    missing = [f for f in Settings.model_fields if f"FLOWSENTRY_{f.upper()}" not in doc]
    assert not missing, f"docs/service.md does not document {missing}"
