"""Shared test settings: hypothesis runs derandomized, so every run draws the same cases;
the shipped missions are flown at most once per pytest run (``flights``)."""

import importlib

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "formation",
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("formation")


@pytest.fixture(scope="session")
def flights(tmp_path_factory):
    """fly(name) -> Flight: each shipped mission flown at most once per pytest run."""
    # Imported when the fixture is first used, not at the top: every test run loads this
    # conftest, and the flights module pulls in the whole simulator (run_mission, pymavlink,
    # the truth records), so only the mission tests should pay for it.
    flights_module = importlib.import_module("flights")
    return flights_module.flight_cache(tmp_path_factory.mktemp)
